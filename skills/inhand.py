"""InHandEstimate: show the held pen to the camera, measure it, correct the assumed grasp."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
import py_trees

from drawbot.bt.registry import pen_name, quantity, register_skill
from drawbot.errors import ExecutionError, PlanningFailed
from drawbot.perception.inhand import InHandConfig, estimate_in_hand, inspection_poses
from drawbot.planning.keyposes import INSPECTION_CENTRE_M
from skills import keys
from skills.base import Skill, SkillRun, read_table
from skills.detect import pose_list
from skills.execution import follow, hold
from skills.planning import ik_checked, joint_motion


@dataclass(frozen=True)
class InHandEstimateParams:
    pen: str = pen_name()
    pose: int = 0  # which reachable inspection pose: 0 = the best ranked reachable one
    centre: tuple[float, float, float] = quantity("length", INSPECTION_CENTRE_M)
    template: Literal["uneven", "even"] = "uneven"
    min_score: float = 0.7
    max_tip_correction: float = quantity("length", 0.015)
    max_axis_correction: float = quantity("angle", 0.2094)  # 12 deg
    settle: float = quantity("time", 0.3)
    apply: bool = True  # False (an ablation): measure and report, but keep the assumed grasp


@register_skill("InHandEstimate", params=InHandEstimateParams)
class InHandEstimate(Skill):
    """Move the held pen to an inspection pose, capture the cloud near the gripper (its pose
    from the encoders and forward kinematics), remove the gripper's points, register the
    pen and correct the belief's in-hand pose with the paper's eq. 2.

    Candidate poses hold the pen axis level with the hand below it, ranked by how well
    the clip faces the camera; ``pose`` picks among those reachable with the current
    grasp (IK and collisions in the belief), so a fallback can try the next one.
    Writes ``/in_hand[pen]`` = {"T_tcp_pen", "T_tcp_pen_assumed", "tip_correction_mm",
    "axis_correction_deg", "fitness", "rmse_mm", "roll_observable", "pose", "points",
    "sim_time", "T_tcp_pen_measured", "applied"} and updates the belief's attachment (with
    ``apply: false``, an ablation, the assumed grasp stays). RUNNING while moving; FAILURE when
    ``pen`` is not held, no (or not enough) inspection poses are reachable, or the
    estimate is not trustworthy (pen not visible, low fitness, implausible correction).
    """

    def __init__(self, name: str, params: InHandEstimateParams) -> None:
        super().__init__(name, params)
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(keys.IN_HAND, access=py_trees.common.Access.WRITE)

    def run(self) -> SkillRun:
        ctx, prm = self.ctx, self.params
        belief = ctx.belief
        att = belief.attachment
        if att is None or att.pen != prm.pen:
            held = f"'{att.pen}'" if att is not None else "nothing"
            raise ExecutionError(f"cannot estimate '{prm.pen}' in the hand: the robot holds {held}")
        spec = belief.pen_specs[prm.pen]
        eye = ctx.camera.T_world_camera.position
        q0 = ctx.robot.joint_positions()
        candidates = inspection_poses(prm.centre, eye, att.T_tcp_pen, spec.length)
        reachable = 0
        q1 = None
        reasons: list[str] = []
        for i, T in enumerate(candidates):
            try:
                q = ik_checked(ctx, T, q0, f"inspection pose {i}")
            except PlanningFailed as exc:
                reasons.append(exc.reason)
                continue
            if reachable == prm.pose:
                q1 = q
                break
            reachable += 1
        if q1 is None:
            raise PlanningFailed(
                f"only {reachable} of {len(candidates)} inspection poses are reachable "
                f"with the current grasp (asked for pose {prm.pose}): " + "; ".join(reasons[:2])
            )
        plan = joint_motion(ctx, q0, q1)
        self.feedback_message = f"moving '{prm.pen}' to inspection pose {prm.pose}"
        yield from follow(ctx, plan.trajectory, "move to inspection")
        yield from hold(ctx, prm.settle)
        q = ctx.robot.joint_positions()
        T_world_tcp = belief.fk(q)
        belief.set_q(q)
        cloud = ctx.camera.capture()
        yield
        cfg = InHandConfig(min_score=prm.min_score, max_tip_correction_m=prm.max_tip_correction,
                           max_axis_correction_rad=prm.max_axis_correction)
        cfg = replace(
            cfg, registration=replace(cfg.registration, template=prm.template, seed=ctx.seed)
        )
        est = estimate_in_hand(cloud, spec, T_world_tcp, att.T_tcp_pen, belief.link_meshes(), cfg)
        if prm.apply:
            belief.update_attachment(est.T_tcp_pen)
        found = read_table(self.bb, keys.IN_HAND)
        found[prm.pen] = {
            "T_tcp_pen": pose_list(est.T_tcp_pen if prm.apply else est.T_tcp_pen_assumed),
            "T_tcp_pen_measured": pose_list(est.T_tcp_pen),
            "applied": prm.apply,
            "T_tcp_pen_assumed": pose_list(est.T_tcp_pen_assumed),
            "tip_correction_mm": est.tip_correction_m * 1e3,
            "axis_correction_deg": float(np.degrees(est.axis_correction_rad)),
            "fitness": est.registration.score,
            "rmse_mm": est.registration.rmse_m * 1e3,
            "roll_observable": est.registration.roll_observable,
            "pose": prm.pose,
            "points": est.n_points,
            "sim_time": ctx.robot.sim_time,
        }
        self.bb.set(keys.IN_HAND, found)
        ctx.log_event(
            "in_hand_estimate",
            pen=prm.pen,
            pose=prm.pose,
            tip_correction_mm=round(est.tip_correction_m * 1e3, 3),
            axis_correction_deg=round(float(np.degrees(est.axis_correction_rad)), 3),
            fitness=round(est.registration.score, 3),
            applied=prm.apply,
        )
        self.feedback_message = ("" if prm.apply else "not applied: ") + (
            f"'{prm.pen}': tip corrected by {est.tip_correction_m * 1e3:.1f} mm, "
            f"axis by {np.degrees(est.axis_correction_rad):.1f} deg"
        )
