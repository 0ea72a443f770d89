"""Motion and gripper skills: MoveToJoints, MoveToPose, Gripper."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.spatial.transform import Rotation

from drawbot.bt.registry import quantity, register_skill
from drawbot.errors import PlanningFailed
from drawbot.geometry import Pose
from sim.panda import HOME_Q
from skills.base import Skill, SkillRun
from skills.execution import follow, wait_gripper
from skills.planning import ik_checked, joint_motion, line_motion
from skills.progress import back_off


@dataclass(frozen=True)
class MoveToJointsParams:
    q: tuple[float, float, float, float, float, float, float] = quantity("angle", HOME_Q)
    speed: float = 0.3  # fraction of the Panda's joint limits


@register_skill("MoveToJoints", params=MoveToJointsParams)
class MoveToJoints(Skill):
    """Move the arm to joint configuration ``q`` (collision-checked in the belief; straight
    or RRT-Connect; ruckig/toppra-timed). A held pen that starts in contact (a drawing error
    left it pressed on the target, or the hand on the table) is backed off it first
    (:func:`skills.progress.back_off`). RUNNING while moving; FAILURE with the planner's
    reason when no collision-free motion exists; SUCCESS at the goal. Blackboard: none."""

    def run(self) -> SkillRun:
        ctx = self.ctx
        q1 = np.array(self.params.q)
        panda = ctx.belief.panda
        outside = [i + 1 for i in range(7) if not panda.lower[i] <= q1[i] <= panda.upper[i]]
        if outside:
            i = outside[0] - 1
            raise PlanningFailed(f"goal outside the joint limits: joint {i + 1} = {q1[i]:.3f} rad, "
                                 f"range [{panda.lower[i]:.3f}, {panda.upper[i]:.3f}]")
        yield from back_off(ctx)
        q0 = ctx.robot.joint_positions()
        plan = joint_motion(ctx, q0, q1, limits=ctx.limits.scaled(self.params.speed / 0.3,
                                                                    self.params.speed / 0.3, 1.0))
        self.feedback_message = f"{plan.method} move, {plan.trajectory.duration:.2f} s"
        yield from follow(ctx, plan.trajectory, self.name)
        ctx.belief.set_q(q1)


@dataclass(frozen=True)
class MoveToPoseParams:
    position: tuple[float, float, float] = quantity("length")
    rpy: tuple[float, float, float] = quantity("angle", (3.14159265, 0.0, 0.0))
    cartesian: bool = False
    speed: float = 0.3


@register_skill("MoveToPose", params=MoveToPoseParams)
class MoveToPose(Skill):
    """Move the TCP to ``position`` with orientation ``rpy`` (world frame, extrinsic xyz).
    IK on the belief seeded from the encoders; ``cartesian`` follows a straight TCP line.
    FAILURE with the reason when IK or collision checks fail."""

    def run(self) -> SkillRun:
        ctx = self.ctx
        T = Pose(self.params.position, Rotation.from_euler("xyz", self.params.rpy).as_quat())
        q0 = ctx.robot.joint_positions()
        if self.params.cartesian:
            plan = line_motion(ctx, q0, T)
        else:
            q1 = ik_checked(ctx, T, q0, "target pose")
            plan = joint_motion(ctx, q0, q1)
        self.feedback_message = f"{plan.method} move, {plan.trajectory.duration:.2f} s"
        yield from follow(ctx, plan.trajectory, self.name)
        ctx.belief.set_q(plan.q_goal)


@dataclass(frozen=True)
class GripperParams:
    action: Literal["open", "close"] = "open"
    width: float = quantity("length", 0.08)
    force: float = quantity("force", 20.0)


@register_skill("Gripper", params=GripperParams)
class Gripper(Skill):
    """Open the gripper to ``width`` or close it with ``force`` per finger; SUCCESS once
    the fingers stop. FAILURE for an unknown action."""

    def run(self) -> SkillRun:
        from drawbot.errors import ExecutionError

        robot = self.ctx.robot
        if self.params.action == "open":
            robot.gripper_open(self.params.width)
        elif self.params.action == "close":
            robot.gripper_close(self.params.force)
        else:
            raise ExecutionError(f"unknown gripper action '{self.params.action}' (open, close)")
        yield from wait_gripper(self.ctx)
        self.feedback_message = f"width {robot.gripper_width() * 1e3:.1f} mm"
