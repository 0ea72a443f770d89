"""DetectScene: pens in the rack and the drawing target, from one depth capture."""

from __future__ import annotations

import logging
from dataclasses import dataclass, replace
from typing import Any, Literal

import numpy as np
import py_trees

from drawbot.bt.registry import pen_name, quantity, register_skill
from drawbot.errors import MappingError, PerceptionError
from drawbot.interfaces import Camera
from drawbot.perception.cloud import PointCloud
from drawbot.perception.rack import (
    RackDetectConfig,
    RackLayout,
    detect_rack_pens,
    out_of_slot,
    rack_layout,
    rack_registration,
)
from drawbot.perception.segment import Plane, Segment, fit_plane, valid_points
from drawbot.perception.target import (
    TARGET_REGISTRATION,
    TargetArea,
    in_image,
    register_target,
    target_segment,
    target_yaw_information,
)
from skills import keys
from skills.base import Skill, SkillRun, read_table, set_entry
from skills.progress import LOST, read_progress, store_progress

log = logging.getLogger(__name__)


def pose_list(T: Any) -> list[list[float]]:
    """A pose as [position, quaternion xyzw] lists (the blackboard's plain form)."""
    return [T.position.tolist(), T.quaternion.tolist()]


@dataclass(frozen=True)
class DetectSceneParams:
    pens: tuple[str, ...] = pen_name(())  # empty: every pen of the scene
    target: bool = True
    target_model: Literal["mesh", "cloud"] = "mesh"
    allow_missing: bool = False  # SUCCESS with the missing pens reported, rather than FAILURE
    template: Literal["uneven", "even"] = "uneven"
    min_score: float = 0.6
    target_radius: float = quantity("length", 0.25)


@register_skill("DetectScene", params=DetectSceneParams)
class DetectScene(Skill):
    """Capture one depth cloud and estimate the pens in the rack and the target.

    Writes ``/pens[pen]`` = {"T_world_pen", "slot", "colour", "fitness", "rmse_mm",
    "roll_observable", "roll_spread_deg", "seated"}, ``/target`` = {"kind": "mesh",
    "T_world_object", "fitness", "yaw_observable", "yaw_bound_deg"} (how far the camera's
    model error could turn the yaw, None when nothing fixes it) or {"kind": "cloud", "cloud",
    "surface", "points"}, and ``/perception_failures`` = {pen or "target": reason}; sets
    each pen estimate and the target pose in the belief. SUCCESS when every requested
    pen (and the target) was found; FAILURE naming each pen or area that was not
    (missing, occluded, touching, untrustworthy, out of view) — unless ``allow_missing``,
    which skips missing pens with the reason on the blackboard.
    """

    def __init__(self, name: str, params: DetectSceneParams) -> None:
        super().__init__(name, params)
        self.bb = self.attach_blackboard_client(name=name)
        for key in (keys.PENS, keys.TARGET, keys.PERCEPTION_FAILURES):
            self.bb.register_key(key, access=py_trees.common.Access.WRITE)

    def run(self) -> SkillRun:
        ctx, prm = self.ctx, self.params
        belief = ctx.belief
        unknown = [p for p in prm.pens if p not in belief.pens]
        if unknown:
            raise PerceptionError(f"unknown pen '{unknown[0]}' (known: {', '.join(belief.pens)})")
        self.feedback_message = "capturing"
        cloud = valid_points(ctx.camera.capture())
        yield
        plane, layout, det = rack_scan(ctx, cloud, tuple(prm.pens), prm.template, prm.min_score)
        failures = dict(det.failures)
        pens: dict[str, dict[str, Any]] = {}
        for name, d in det.pens.items():
            belief.set_pen_estimate(name, d.T_world_pen)
            pens[name] = pen_row(d)
        self.bb.set(keys.PENS, pens)
        if prm.target:
            yield
            try:
                self.bb.set(keys.TARGET, self._target(cloud, plane, layout))
            except PerceptionError as exc:
                failures["target"] = str(exc)
        self.bb.set(keys.PERCEPTION_FAILURES, failures)
        ctx.log_event("detect_scene", pens=sorted(pens), failures=failures)
        blocking = {k: v for k, v in failures.items() if k == "target" or not prm.allow_missing}
        if blocking:
            raise PerceptionError("; ".join(blocking.values()))
        skipped = f" ({len(failures)} skipped)" if failures else ""
        self.feedback_message = f"found {len(pens)} pens{skipped}" + (
            " and the target" if prm.target else ""
        )

    def _target(self, cloud: Any, plane: Any, layout: RackLayout) -> dict[str, Any]:
        ctx, prm = self.ctx, self.params
        belief = ctx.belief
        cam = ctx.camera
        seg = target_area_segment(cam, belief, cloud, plane, layout, prm.target_radius)
        if prm.target_model == "cloud":
            return scan_surface(seg, cam, belief)
        config = replace(TARGET_REGISTRATION, seed=ctx.seed)
        reg = register_target(
            seg, belief.target.mesh, cam.T_world_camera.position, belief.target.T_world_object, plane, config
        )
        if reg.score < prm.min_score:
            raise PerceptionError(
                f"target: registration not trustworthy (score {reg.score:.2f} < {prm.min_score})"
            )
        belief.set_target_estimate(reg.T_world_obj)
        bound = target_yaw_information(seg, belief.target.mesh, reg.T_world_obj, config).bound_rad
        return {
            "kind": "mesh",
            "T_world_object": pose_list(reg.T_world_obj),
            "fitness": reg.score,
            "rmse_mm": reg.rmse_m * 1e3,
            "yaw_observable": reg.roll_observable,
            "yaw_bound_deg": round(float(np.degrees(bound)), 3) if np.isfinite(bound) else None,
            "points": len(seg),
        }


def rack_scan(ctx: Any, cloud: PointCloud, pens: tuple[str, ...], template: Literal["uneven", "even"],
              min_score: float) -> tuple[Plane, RackLayout, Any]:
    """The table plane of ``cloud``, the rack's layout in the belief and the detection of
    ``pens`` in their slots (:func:`drawbot.perception.rack.detect_rack_pens`)."""
    plane = fit_plane(cloud.points, seed=ctx.seed)
    layout = rack_layout(ctx.belief.rack, ctx.belief.scene.pens)
    cfg = RackDetectConfig(registration=rack_registration(template, ctx.seed), min_score=min_score)
    return plane, layout, detect_rack_pens(cloud, plane, layout, pens, cfg)


def pen_row(d: Any) -> dict[str, Any]:
    """A pen detection as ``/pens[pen]`` holds it."""
    return {
        "T_world_pen": pose_list(d.T_world_pen),
        "slot": d.slot,
        "colour": list(d.colour),
        "fitness": d.registration.score,
        "rmse_mm": d.registration.rmse_m * 1e3,
        "roll_observable": d.registration.roll_observable,
        "roll_spread_deg": float(np.degrees(d.registration.roll_spread_rad)),
        "seated": d.seated,
    }


def target_area_segment(camera: Camera, belief: Any, cloud: PointCloud, plane: Plane, layout: RackLayout,
                        radius_m: float) -> Segment:
    """The target's points in ``cloud`` (a Segment): the largest cluster within ``radius_m`` of
    where the scene puts the target, table, rack and robot (at the belief's q) removed.
    PerceptionError when that place is out of the camera's view or holds nothing."""
    centre = belief.target.T_world_object.position
    k = camera.intrinsics
    if not in_image(centre, camera.T_world_camera, k.fx, k.fy, k.cx, k.cy, k.width, k.height):
        raise PerceptionError(
            f"target area around ({centre[0]:.3f}, {centre[1]:.3f}) m is "
            "outside the camera's view"
        )
    area = TargetArea((float(centre[0]), float(centre[1])), radius_m=radius_m)
    robot = belief.link_meshes(tuple(range(11)))
    return target_segment(cloud, plane, area, layout, robot)


def scan_surface(seg: Segment, camera: Camera, belief: Any) -> dict[str, Any]:
    """A scanned target from its points: ``/target`` = {"kind": "cloud", "cloud", "surface",
    "mesh", "points"}; the belief's target becomes the scan's mesh. Strokes are mapped on the
    scan itself (a smooth moving-least-squares surface); the ball-pivoted mesh, whose facets
    follow the depth noise, is only the belief's collision model. PerceptionError when no
    surface can be reconstructed."""
    from drawbot.surfaces.cloud import PointCloudSurface, ball_pivot

    scan = PointCloudSurface(seg.points, viewpoint_m=camera.T_world_camera.position, name="target_scan")
    try:
        mesh = ball_pivot(scan)
    except MappingError as exc:
        raise PerceptionError(f"target area: cannot reconstruct a surface: {exc}") from exc
    belief.set_target_surface(mesh.vertices_m, mesh.faces)
    return {"kind": "cloud", "cloud": seg.points, "surface": scan, "mesh": mesh, "points": len(seg)}


def scan_target(camera: Camera, belief: Any, seed: int, radius_m: float = DetectSceneParams.target_radius
                ) -> dict[str, Any]:
    """Scan the target once as ``DetectScene: {target_model: cloud}`` does: one capture, the
    table plane, the target's points, its surface (:func:`scan_surface`; the belief's target
    becomes the scan). Raises PerceptionError as DetectScene fails."""
    cloud = valid_points(camera.capture())
    plane = fit_plane(cloud.points, seed=seed)
    layout = rack_layout(belief.rack, belief.scene.pens)
    return scan_surface(target_area_segment(camera, belief, cloud, plane, layout, radius_m), camera, belief)


@dataclass(frozen=True)
class RescanPenParams:
    pen: str = pen_name()
    template: Literal["uneven", "even"] = "uneven"
    min_score: float = 0.6


@register_skill("RescanPen", params=RescanPenParams)
class RescanPen(Skill):
    """Look at ``pen``'s slot again (one capture, the rack only) after a pick the hand felt
    fail, so the next pick uses where the pen really stands.

    SUCCESS when the pen is found upright in its slot: its belief estimate and ``/pens[pen]``
    are replaced, and ``/rescans[pen]`` gets how far the estimate moved. FAILURE when it is
    not (missing, lying down, leaning out, in another slot): the pen is lost, recorded on
    ``/draw_progress[pen]`` (kind "lost", which ends the work on it: WithinBudget fails) and
    in a ``pen_lost`` event, so the tree gives it up and goes on with the other pens. Marks
    ``/pick_misses[pen]`` rescanned. The arm should be out of the camera's view (home).
    """

    def __init__(self, name: str, params: RescanPenParams) -> None:
        super().__init__(name, params)
        self.bb = self.attach_blackboard_client(name=name)
        for key in (keys.PENS, keys.RESCANS, keys.DRAW_PROGRESS, keys.PICK_MISSES):
            self.bb.register_key(key, access=py_trees.common.Access.WRITE)

    def run(self) -> SkillRun:
        ctx, pen = self.ctx, self.params.pen
        belief = ctx.belief
        if pen not in belief.pens:
            raise PerceptionError(f"unknown pen '{pen}' (known: {', '.join(belief.pens)})")
        self.feedback_message = f"re-scanning the slot of '{pen}'"
        miss = read_table(self.bb, keys.PICK_MISSES).get(pen)
        if miss is not None:
            set_entry(self.bb, keys.PICK_MISSES, pen, {**miss, "rescanned": True})
        cloud = valid_points(ctx.camera.capture())
        yield
        _, layout, det = rack_scan(ctx, cloud, (pen,), self.params.template, self.params.min_score)
        found = det.pens.get(pen)
        if found is None:
            raise self._lost(det.failures.get(pen, f"pen '{pen}': not found"))
        why = out_of_slot(found, layout)
        if why is not None:
            raise self._lost(why)
        moved = found.T_world_pen.distance_to(belief.pen_estimates[pen])
        belief.set_pen_estimate(pen, found.T_world_pen)
        set_entry(self.bb, keys.PENS, pen, pen_row(found))
        self._note({"moved_mm": round(moved * 1e3, 2), "sim_time": round(ctx.robot.sim_time, 3)})
        ctx.log_event("rescan", pen=pen, moved_mm=round(moved * 1e3, 2), fitness=round(found.fitness, 3),
                      seated=found.seated)
        self.feedback_message = f"'{pen}' found in its slot, {moved * 1e3:.1f} mm from the last estimate"

    def _note(self, entry: dict[str, Any]) -> None:
        set_entry(self.bb, keys.RESCANS, self.params.pen,
                  [*read_table(self.bb, keys.RESCANS).get(self.params.pen, []), entry])

    def _lost(self, why: str) -> PerceptionError:
        """Record ``pen`` as lost (``/draw_progress`` kind "lost", a ``pen_lost`` event)."""
        pen = self.params.pen
        miss = read_table(self.bb, keys.PICK_MISSES).get(pen)
        before = f"; the pick before: {miss['reason']}" if miss else ""
        reason = f"pen '{pen}' lost: a re-scan does not find it upright in its slot ({why}){before}"
        progress = read_progress(self.bb, pen)
        progress.update(kind=LOST, reason=reason)
        store_progress(self.bb, pen, progress)
        self._note({"lost": why, "sim_time": round(self.ctx.robot.sim_time, 3)})
        self.ctx.log_event("pen_lost", pen=pen, reason=reason)
        return PerceptionError(reason)
