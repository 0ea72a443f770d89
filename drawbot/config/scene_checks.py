"""Whether a scene can be set up as given: the target and the rack stand on the table, clear of
the robot's base and of each other, the pens fit their sleeves, and the camera sees the target
and the rack (pure; the geometry is :mod:`drawbot.config.layout`'s). The loader asks through
``SceneConfig.validate``; a problem is a ParamError on the scene key to change."""

from __future__ import annotations

from typing import TYPE_CHECKING

from drawbot.bt.registry import ParamError
from drawbot.config.layout import box_corners, box_gap, off_table, on_robot_base
from drawbot.errors import ConfigError

if TYPE_CHECKING:
    from drawbot.config.scene import SceneConfig


def check_scene(scene: SceneConfig) -> None:
    """ParamError on ``target`` when its footprint certainly overhangs the table, meets the
    robot's base or the rack's base plate; on ``rack`` when a pen does not fit its sleeve or the
    plate overhangs the table; on ``camera`` when it cannot see the target or the rack."""
    problem = target_problem(scene, scene.target.position)
    if problem:
        raise ParamError("target", problem + ": move it (scene.target.position)")
    _check_sleeves(scene)
    rack = scene.rack
    for corner in box_corners(rack.position, rack.plate_half_extents(len(scene.pens)), rack.yaw):
        why = off_table(corner, 0.0)
        if why:
            raise ParamError("rack", f"the pen rack at ({rack.position[0]:.3f}, {rack.position[1]:.3f}) m "
                                     f"{why}: move it (scene.rack.position)")
    _check_camera(scene)


def covered_radius(scene: SceneConfig) -> float:
    """The radius [m] of a circle about the target's position that its footprint certainly
    covers: a standing cylinder's or sphere's radius, half a box's or a file's shorter side."""
    t = scene.target
    if t.shape == "bunny":
        return 0.0
    if t.shape in ("cylinder", "sphere") and not t.lying:
        return t.radius
    if t.shape == "mesh":
        from drawbot.surfaces.targets import target_facts

        return 0.5 * float(min(target_facts(t).extents_m[:2]))
    return 0.5 * float(min(t.size[:2])) if t.shape != "cylinder" else min(t.radius, t.height / 2)


def target_problem(scene: SceneConfig, position: tuple[float, float]) -> str:
    """Why the target cannot stand at ``position`` (x, y) [m] ("" when it can): the circle its
    footprint certainly covers overhangs the table, meets the robot's base, or meets the rack's
    base plate."""
    covered = covered_radius(scene)
    at = f"the target at ({position[0]:.3f}, {position[1]:.3f}) m"
    why = off_table(position, covered)
    if why:
        return f"{at} {why}"
    if on_robot_base(position, covered):
        return f"{at} stands on the robot's base (the arm stands at the origin)"
    rack = scene.rack
    if box_gap(position, rack.position, rack.plate_half_extents(len(scene.pens)), rack.yaw) < covered:
        return f"{at} stands on the pen rack at ({rack.position[0]:.3f}, {rack.position[1]:.3f}) m (scene.rack.position)"
    return ""


def _check_sleeves(scene: SceneConfig) -> None:
    """ParamError on ``rack`` when a pen's barrel does not fit in its sleeve, or a sleeve is so
    deep that none of a pen's barrel stands out of it to grasp."""
    r = scene.rack
    for pen in scene.pens:
        if 2 * pen.barrel_radius >= r.slot_inner:
            raise ParamError("rack", f"pen '{pen.name}' ({2 * pen.barrel_radius * 1e3:g} mm across) does not fit "
                                     f"in a sleeve of slot_inner {r.slot_inner * 1e3:g} mm")
        if r.depth >= pen.length - pen.cap_length:
            raise ParamError("rack", f"a sleeve {r.depth * 1e3:g} mm deep hides the barrel of pen '{pen.name}' "
                                     f"(it ends {(pen.length - pen.cap_length) * 1e3:g} mm above the tip): no grasp "
                                     "is left above the sleeve")


def _check_camera(scene: SceneConfig) -> None:
    """ParamError on ``camera`` when it cannot see where the target or the rack stands on the
    table (behind it, outside near..far, or outside the image)."""
    from drawbot.perception.camera import unseen

    camera = scene.camera
    try:
        for what, (x, y) in (("the target", scene.target.position), ("the pen rack", scene.rack.position)):
            why = unseen(camera, (x, y, 0.0))
            if why:
                raise ParamError("camera", f"the camera at {_metres(camera.position)} looking at "
                                           f"{_metres(camera.look_at)} does not see {what} at {_metres((x, y))}: {why}")
    except ConfigError as exc:
        raise ParamError("camera", exc.reason) from exc


def _metres(xyz: tuple[float, ...]) -> str:
    """(0.500, 0.050, 1.000) m."""
    return "(" + ", ".join(f"{v:.3f}" for v in xyz) + ") m"
