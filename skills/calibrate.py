"""CalibrateCamera: show the empty hand to the depth camera and correct the camera's pose."""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import py_trees

from drawbot.bt.params import SceneContext
from drawbot.bt.registry import ParamError, quantity, register_skill
from drawbot.errors import ExecutionError, PerceptionError, PlanningFailed
from drawbot.geometry import Pose
from drawbot.perception.calibrate import (
    CalibrationConfig,
    CalibrationView,
    CameraCalibration,
    calibrate_camera,
)
from drawbot.perception.target import in_image
from drawbot.planning.keyposes import calibration_hand_poses
from sim.panda import GRIPPER_LINKS
from skills import keys
from skills.base import Skill, SkillRun
from skills.detect import pose_list
from skills.execution import follow, hold
from skills.planning import ik_checked, joint_motion

#: The links matched against the cloud: panda_link5 to panda_link7, the hand and the fingers.
MODEL_LINKS: tuple[int, ...] = (4, 5, 6, *GRIPPER_LINKS[:3])
#: The links that meet the wrist at the elbow (panda_link3, panda_link4): their points are left
#: out, since near the joint they lie closer to the model than the calibration error is large.
#: The links before them never come that close to the wrist and are not loaded.
OTHER_LINKS: tuple[int, ...] = (2, 3)


@dataclass(frozen=True)
class CalibrateCameraParams:
    views: int = 6  # how many of the reachable hand poses to show
    min_views: int = 3  # fewer captured views than this is a FAILURE
    settle: float = quantity("time", 0.3)
    # Fraction of the Panda's joint limits, as MoveToJoints. The moves are in free space high
    # above the table: at 0.6 the six views took 10.9 s of sim time (18.5 s at 0.3), with the
    # same camera error after (0.03 mm, 0.007 deg against 0.05 mm, 0.006 deg).
    speed: float = 0.6
    # A larger correction is not trusted: the fit's capture range (drawbot.perception.calibrate;
    # on synthetic views every error to 60 mm and 8 deg was recovered within 0.1 mm, 0.01 deg).
    max_offset: float = quantity("length", 0.06)
    max_rotation: float = quantity("angle", 0.1396)  # 8 deg
    max_rms: float = quantity("length", 0.001)  # per view, after the correction
    min_points: int = 400  # per view, near the hand's model
    apply: bool = True  # False: estimate and report, keep the installed calibration

    def validate(self, context: SceneContext | None) -> None:
        """At least one view asked for, and no fewer than ``min_views``. Raises ParamError."""
        if self.min_views < 1:
            raise ParamError("min_views", f"min_views must be at least 1, got {self.min_views}")
        if self.views < self.min_views:
            raise ParamError("views", f"views ({self.views}) must be at least min_views ({self.min_views})")


@register_skill("CalibrateCamera", params=CalibrateCameraParams)
class CalibrateCamera(Skill):
    """Show the empty hand to the depth camera at up to ``views`` poses
    (:func:`drawbot.planning.keyposes.calibration_hand_poses`, those in the image and
    reachable collision-free), capture a cloud at each, and estimate the camera's extrinsic
    error E jointly over the views against the robot's own links at the encoders' forward
    kinematics (:func:`drawbot.perception.calibrate.calibrate_camera`); then move back to
    where it started and, with ``apply``, set the correction on the camera
    (``camera.set_correction``): every later capture is back-projected with the corrected
    pose.

    Writes ``/calibration`` = {"T_camera_correction" (E of this calibration),
    "T_camera_correction_total" (of the installed calibration), "T_world_camera",
    "offset_mm", "rotation_deg" (E's rotation vector), their norms "offset_mm_norm" and
    "rotation_deg_norm", "views", "poses", "points", "rms_before_mm", "rms_after_mm",
    "inliers_after", "sigma_mm", "sigma_deg", "iterations", "time_s" (the estimate's wall
    time), "wall_s" (the skill's), "applied", "reason", "sim_time"}. RUNNING while moving;
    FAILURE when a pen is held, fewer than ``min_views`` poses are reachable or captured, a
    view shows too little of the hand, or the estimate is not trustworthy (a correction
    beyond ``max_offset`` / ``max_rotation``, a view's residual above ``max_rms``); the
    camera is then left as it was.
    """

    def __init__(self, name: str, params: CalibrateCameraParams) -> None:
        super().__init__(name, params)
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(keys.CALIBRATION, access=py_trees.common.Access.WRITE)

    def run(self) -> SkillRun:
        ctx, prm = self.ctx, self.params
        try:
            prm.validate(None)
        except ParamError as exc:
            raise PlanningFailed(f"CalibrateCamera: {exc}") from exc
        held = ctx.belief.attachment
        if held is not None:
            raise ExecutionError(f"cannot calibrate the camera holding '{held.pen}': "
                                 "its in-hand pose is not known well enough to model it")
        wall0 = time.perf_counter()
        q_start = ctx.robot.joint_positions()
        plan = self._poses(q_start)
        views: list[CalibrationView] = []
        used: list[int] = []
        limits = ctx.limits.scaled(prm.speed / 0.3, prm.speed / 0.3, 1.0)
        q = q_start
        for i, q_view in plan:
            try:
                motion = joint_motion(ctx, q, q_view, limits=limits)
            except PlanningFailed as exc:
                ctx.log_event("calibration_view_skipped", pose=i, reason=exc.reason)
                continue
            self.feedback_message = f"showing the hand: pose {i} ({len(views) + 1} of {len(plan)})"
            yield from follow(ctx, motion.trajectory, f"move to calibration pose {i}")
            yield from hold(ctx, prm.settle)
            q = ctx.robot.joint_positions()
            views.append(self._capture(q))
            used.append(i)
            yield
        if len(views) < prm.min_views:
            raise PlanningFailed(f"only {len(views)} calibration views captured (need {prm.min_views})")
        self.feedback_message = "moving back"
        motion = joint_motion(ctx, q, q_start, limits=limits)
        yield from follow(ctx, motion.trajectory, "move back from calibration")
        ctx.belief.set_q(ctx.robot.joint_positions())
        self._estimate(views, used, wall0)

    def _poses(self, q_start: np.ndarray) -> list[tuple[int, np.ndarray]]:
        """Up to ``views`` (candidate index, joint configuration) pairs, each IK seeded from
        the one before; PlanningFailed with the reasons when fewer than ``min_views``."""
        ctx, prm = self.ctx, self.params
        cam = ctx.camera
        k = cam.intrinsics
        plan: list[tuple[int, np.ndarray]] = []
        reasons: list[str] = []
        seed = q_start
        for i, T in enumerate(calibration_hand_poses()):
            if len(plan) == prm.views:
                break
            if not in_image(T.position, cam.T_world_camera, k.fx, k.fy, k.cx, k.cy, k.width, k.height):
                reasons.append(f"pose {i}: outside the camera's view")
                continue
            try:
                seed = ik_checked(ctx, T, seed, f"pose {i}")
            except PlanningFailed as exc:
                reasons.append(exc.reason)
                continue
            plan.append((i, seed))
        if len(plan) < prm.min_views:
            raise PlanningFailed(f"only {len(plan)} calibration poses are reachable (need {prm.min_views}): "
                                 + "; ".join(reasons[:3]))
        return plan

    def _capture(self, q: np.ndarray) -> CalibrationView:
        """One view: the cloud, and the robot's links at ``q`` with the fingers as measured."""
        ctx = self.ctx
        belief = ctx.belief
        belief.set_q(q)
        belief.set_gripper(0.5 * ctx.robot.gripper_width())
        cloud = ctx.camera.capture()
        return CalibrationView(cloud.points, belief.link_meshes(MODEL_LINKS), belief.link_meshes(OTHER_LINKS))

    def _estimate(self, views: list[CalibrationView], used: list[int], wall0: float) -> None:
        ctx, prm = self.ctx, self.params
        cam = ctx.camera
        cfg = replace(CalibrationConfig(), min_points_per_view=prm.min_points, seed=ctx.seed, fit_rms_m=prm.max_rms)
        cal = calibrate_camera(views, cam.T_world_camera, cfg)
        problems = self._problems(cal)
        E_total = cam.correction @ cal.T_camera_correction
        apply = prm.apply and not problems
        if apply:
            cam.set_correction(E_total)
        entry = self._entry(cal, used, E_total, apply, "; ".join(problems))
        entry["wall_s"] = time.perf_counter() - wall0
        self.bb.set(keys.CALIBRATION, entry)
        ctx.log_event("camera_calibration", views=len(views), offset_mm=round(entry["offset_mm_norm"], 3),
                      rotation_deg=round(entry["rotation_deg_norm"], 4),
                      rms_after_mm=[round(v, 3) for v in entry["rms_after_mm"]], applied=apply)
        if problems:
            raise PerceptionError(f"camera calibration not trustworthy ({'; '.join(problems)})")
        self.feedback_message = ("" if apply else "not applied: ") + (
            f"camera corrected by {entry['offset_mm_norm']:.2f} mm, {entry['rotation_deg_norm']:.3f} deg "
            f"({len(views)} views, residual {max(entry['rms_after_mm']):.2f} mm)")

    def _problems(self, cal: CameraCalibration) -> list[str]:
        prm = self.params
        problems = []
        if cal.offset_m > prm.max_offset:
            problems.append(f"offset {cal.offset_m * 1e3:.1f} mm > {prm.max_offset * 1e3:.1f} mm")
        if cal.rotation_rad > prm.max_rotation:
            problems.append(f"rotation {np.degrees(cal.rotation_rad):.2f} deg > "
                            f"{np.degrees(prm.max_rotation):.2f} deg")
        for k, v in enumerate(cal.views):
            if v.rms_after_m > prm.max_rms:
                problems.append(f"view {k} residual {v.rms_after_m * 1e3:.2f} mm > {prm.max_rms * 1e3:.2f} mm")
        return problems

    def _entry(self, cal: CameraCalibration, used: list[int], E_total: Pose, applied: bool,
               reason: str) -> dict[str, Any]:
        E = cal.T_camera_correction
        return {
            "T_camera_correction": pose_list(E),
            "T_camera_correction_total": pose_list(E_total),
            "T_world_camera": pose_list(cal.T_world_camera),
            "offset_mm": (E.position * 1e3).tolist(),
            "rotation_deg": np.degrees(E.rotation.as_rotvec()).tolist(),
            "offset_mm_norm": cal.offset_m * 1e3,
            "rotation_deg_norm": float(np.degrees(cal.rotation_rad)),
            "views": len(cal.views),
            "poses": used,
            "points": [v.points for v in cal.views],
            "rms_before_mm": [v.rms_before_m * 1e3 for v in cal.views],
            "rms_after_mm": [v.rms_after_m * 1e3 for v in cal.views],
            "inliers_after": [v.inliers_after for v in cal.views],
            "sigma_mm": cal.sigma_translation_m * 1e3,
            "sigma_deg": float(np.degrees(cal.sigma_rotation_rad)),
            "iterations": cal.iterations,
            "time_s": cal.time_s,
            "applied": applied,
            "reason": reason,
            "sim_time": self.ctx.robot.sim_time,
        }
