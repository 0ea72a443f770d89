"""PlacePen: put the held pen back into its rack slot."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import py_trees

from drawbot.bt.registry import pen_name, quantity, register_skill
from drawbot.errors import ExecutionError, PlanningFailed
from drawbot.geometry import Pose
from drawbot.trajectory.moves import PlannedMotion
from sim.panda import HOME_Q
from skills import keys
from skills.base import Skill, SkillRun, set_entry
from skills.execution import follow, hold, wait_gripper
from skills.planning import ik_checked, joint_motion, line_motion


@dataclass(frozen=True)
class PlacePenParams:
    pen: str = pen_name()
    above: float = quantity("length", 0.10)  # height of the pre-place pose above the release pose
    drop: float = quantity("length", 0.008)  # tip height above the slot floor at release
    retreat: float = quantity("length", 0.08)
    open_width: float = quantity("length", 0.04)


@register_skill("PlacePen", params=PlacePenParams)
class PlacePen(Skill):
    """Return the held ``pen`` to its slot: transfer above the slot, lower the pen (as the
    belief assumes it sits in the hand) into the sleeve, open, retreat along the TCP axis.

    Reads ``/held_pen``; writes ``/held_pen`` = None and ``/placed[pen]``; detaches the
    pen in the belief, which now has it standing in its slot. FAILURE when the robot does
    not hold ``pen`` or no collision-free placing motion exists.
    """

    def __init__(self, name: str, params: PlacePenParams) -> None:
        super().__init__(name, params)
        self._rng: np.random.Generator | None = None  # IK restarts, from the run's seed at first use
        self.bb = self.attach_blackboard_client(name=name)
        for key in (keys.HELD_PEN, keys.PLACED):
            self.bb.register_key(key, access=py_trees.common.Access.WRITE)

    def _plan(self, q0: np.ndarray, T_above: Pose, T_release: Pose) -> tuple[PlannedMotion, PlannedMotion]:
        """Transfer above the slot and the straight descent, trying a few IK branches above
        the slot until one descends without a branch flip."""
        ctx, prm = self.ctx, self.params
        if self._rng is None:
            self._rng = np.random.default_rng(ctx.seed)
        rng = self._rng
        reasons = []
        for seed in (q0, np.array(HOME_Q), *(None,) * 3):
            try:
                start = seed if seed is not None else ctx.belief.panda.clip(
                    np.array(HOME_Q) + rng.uniform(-0.6, 0.6, 7))
                q_above = ik_checked(ctx, T_above, start, "above the slot")
                lower = line_motion(ctx, q_above, T_release, ignore_pens=(prm.pen,))
                return joint_motion(ctx, q0, q_above), lower
            except PlanningFailed as exc:
                reasons.append(exc.reason)
        raise PlanningFailed(f"no way to lower '{prm.pen}' into its slot: " + "; ".join(reasons[:2]))

    def run(self) -> SkillRun:
        ctx, prm = self.ctx, self.params
        belief = ctx.belief
        att = belief.attachment
        if att is None or att.pen != prm.pen:
            held = "nothing" if att is None else f"'{att.pen}'"
            raise ExecutionError(f"cannot place '{prm.pen}': the robot holds {held}")
        T_slot = belief.slot_pose(prm.pen)
        T_release_pen = Pose(T_slot.position + (0.0, 0.0, prm.drop), T_slot.quaternion)
        T_release = T_release_pen @ att.T_tcp_pen.inverse()
        T_above = Pose(T_release.position + (0.0, 0.0, prm.above), T_release.quaternion)
        T_retreat = T_release @ Pose((0.0, 0.0, -prm.retreat))
        q0 = ctx.robot.joint_positions()
        transfer, lower = self._plan(q0, T_above, T_release)
        self.feedback_message = f"transfer above slot of '{prm.pen}'"
        yield from follow(ctx, transfer.trajectory, "transfer above the slot")
        self.feedback_message = "lowering into the slot"
        yield from follow(ctx, lower.trajectory, "lowering into the slot")
        ctx.robot.gripper_open(prm.open_width)
        yield from wait_gripper(ctx)
        belief.set_gripper(prm.open_width / 2)
        belief.set_q(lower.q_goal)
        belief.detach(T_slot)
        try:
            retreat = line_motion(ctx, lower.q_goal, T_retreat, ignore_pens=(prm.pen,))
        except PlanningFailed as exc:
            raise PlanningFailed(f"pen released, but no retreat: {exc.reason}") from exc
        self.feedback_message = "retreat"
        yield from follow(ctx, retreat.trajectory, "retreat")
        yield from hold(ctx, 0.3)
        belief.set_q(retreat.q_goal)
        set_entry(self.bb, keys.PLACED, prm.pen, {"sim_time": ctx.robot.sim_time})
        ctx.log_event("placed", pen=prm.pen)
        self.bb.set(keys.HELD_PEN, None)
        self.feedback_message = f"'{prm.pen}' back in its slot"
