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
from drawbot.perception.pens import RegistrationConfig
from drawbot.perception.rack import RackDetectConfig, RackLayout, detect_rack_pens, rack_layout
from drawbot.perception.segment import Plane, Segment, fit_plane, valid_points
from drawbot.perception.target import (
    TARGET_REGISTRATION,
    TargetArea,
    in_image,
    register_target,
    target_segment,
)
from skills import keys
from skills.base import Skill, SkillRun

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
    "T_world_object", "fitness", "yaw_observable"} or {"kind": "cloud", "cloud",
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
        plane = fit_plane(cloud.points, seed=ctx.seed)
        layout = rack_layout(belief.rack, belief.scene.pens)
        cfg = RackDetectConfig(
            registration=RegistrationConfig(template=prm.template, seed=ctx.seed),
            min_score=prm.min_score,
        )
        det = detect_rack_pens(cloud, plane, layout, tuple(prm.pens), cfg)
        failures = dict(det.failures)
        pens: dict[str, dict[str, Any]] = {}
        for name, d in det.pens.items():
            belief.set_pen_estimate(name, d.T_world_pen)
            pens[name] = {
                "T_world_pen": pose_list(d.T_world_pen),
                "slot": d.slot,
                "colour": list(d.colour),
                "fitness": d.registration.score,
                "rmse_mm": d.registration.rmse_m * 1e3,
                "roll_observable": d.registration.roll_observable,
                "roll_spread_deg": float(np.degrees(d.registration.roll_spread_rad)),
                "seated": d.seated,
            }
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
        reg = register_target(
            seg, belief.target.mesh, cam.T_world_camera.position, belief.target.T_world_object, plane,
            replace(TARGET_REGISTRATION, seed=ctx.seed),
        )
        if reg.score < prm.min_score:
            raise PerceptionError(
                f"target: registration not trustworthy (score {reg.score:.2f} < {prm.min_score})"
            )
        belief.set_target_estimate(reg.T_world_obj)
        return {
            "kind": "mesh",
            "T_world_object": pose_list(reg.T_world_obj),
            "fitness": reg.score,
            "rmse_mm": reg.rmse_m * 1e3,
            "yaw_observable": reg.roll_observable,
            "points": len(seg),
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
