"""PlacePen: put the held pen back into its rack slot."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import py_trees
from scipy.spatial.transform import Rotation

from drawbot.bt.registry import pen_name, quantity, register_skill
from drawbot.errors import ExecutionError, PlanningFailed
from drawbot.geometry import Pose
from drawbot.trajectory.moves import PlannedMotion
from sim.panda import HOME_Q
from skills import keys
from skills.base import Skill, SkillRun, set_entry
from skills.execution import follow, hold, wait_gripper
from skills.planning import ik_checked, joint_motion, line_motion

#: Rolls [rad] of the pen about its own axis that PlacePen tries, in order (0: as it stands).
ROLLS = tuple(np.radians([0.0, 30.0, -30.0, 60.0, -60.0, 90.0, -90.0, 180.0]))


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

    def _plan(self, q0: np.ndarray, T_above: Pose, T_release: Pose
              ) -> tuple[PlannedMotion, PlannedMotion, PlannedMotion]:
        """Transfer above the slot, the straight descent and the retreat with the fingers open,
        trying a few IK branches above the slot until one descends without a branch flip."""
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
                retreat = self._retreat(lower.q_goal, T_release)
                return joint_motion(ctx, q0, q_above), lower, retreat
            except PlanningFailed as exc:
                reasons.append(exc.reason)
        raise PlanningFailed("; ".join(reasons[:2]))

    def _retreat(self, q_release: np.ndarray, T_release: Pose) -> PlannedMotion:
        """The straight retreat along the TCP axis from the release, the fingers open."""
        ctx, prm = self.ctx, self.params
        belief = ctx.belief
        fingers = float(np.mean(belief.panda.finger_positions()))
        belief.set_gripper(prm.open_width / 2)
        try:
            return line_motion(ctx, q_release, T_release @ Pose((0.0, 0.0, -prm.retreat)), ignore_pens=(prm.pen,))
        except PlanningFailed as exc:
            raise PlanningFailed(f"no retreat once released: {exc.reason}") from exc
        finally:
            belief.set_gripper(fingers)

    def _plan_rolled(self, q0: np.ndarray, T_slot: Pose, T_tcp_pen: Pose
                     ) -> tuple[Pose, PlannedMotion, PlannedMotion, PlannedMotion]:
        """(the pen's pose in the slot, the transfer, the descent, the retreat): the pen
        as it is first, then turned about its own axis by :data:`ROLLS` (a round pen sits in its
        sleeve at any roll; a turned pen puts the arm on another branch, where the descent may
        need no flip)."""
        prm = self.params
        reasons = []
        for roll in ROLLS:
            T_slot_pen = T_slot if roll == 0.0 else T_slot @ Pose.from_rotation((0.0, 0.0, 0.0),
                                                                           Rotation.from_rotvec((0.0, 0.0, roll)))
            T_release = Pose(T_slot_pen.position + (0.0, 0.0, prm.drop), T_slot_pen.quaternion) @ T_tcp_pen.inverse()
            T_above = Pose(T_release.position + (0.0, 0.0, prm.above), T_release.quaternion)
            try:
                return (T_slot_pen, *self._plan(q0, T_above, T_release))
            except PlanningFailed as exc:
                reasons.append(exc.reason if roll == 0.0 else f"turned {np.degrees(roll):.0f} deg: {exc.reason}")
        raise PlanningFailed(f"no way to lower '{prm.pen}' into its slot: " + "; ".join(reasons[:3]))

    def run(self) -> SkillRun:
        ctx, prm = self.ctx, self.params
        belief = ctx.belief
        att = belief.attachment
        if att is None or att.pen != prm.pen:
            held = "nothing" if att is None else f"'{att.pen}'"
            raise ExecutionError(f"cannot place '{prm.pen}': the robot holds {held}")
        q0 = ctx.robot.joint_positions()
        T_slot, transfer, lower, retreat = self._plan_rolled(q0, belief.slot_pose(prm.pen), att.T_tcp_pen)
        self.feedback_message = f"transfer above slot of '{prm.pen}'"
        yield from follow(ctx, transfer.trajectory, "transfer above the slot")
        self.feedback_message = "lowering into the slot"
        yield from follow(ctx, lower.trajectory, "lowering into the slot")
        ctx.robot.gripper_open(prm.open_width)
        yield from wait_gripper(ctx)
        belief.set_gripper(prm.open_width / 2)
        belief.set_q(lower.q_goal)
        belief.detach(T_slot)
        self.feedback_message = "retreat"
        yield from follow(ctx, retreat.trajectory, "retreat")
        yield from hold(ctx, 0.3)
        belief.set_q(retreat.q_goal)
        set_entry(self.bb, keys.PLACED, prm.pen, {"sim_time": ctx.robot.sim_time})
        ctx.log_event("placed", pen=prm.pen)
        self.bb.set(keys.HELD_PEN, None)
        self.feedback_message = f"'{prm.pen}' back in its slot"
