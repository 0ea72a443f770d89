"""Executing timed motions and gripper actions on the plant, one tick at a time."""

from __future__ import annotations

import math

import numpy as np

from drawbot.errors import ExecutionError
from drawbot.trajectory.timing import JointTrajectory
from skills.base import SkillRun
from skills.context import SkillContext

TRACKING_TOLERANCE_RAD = 0.01
SETTLE_TOLERANCE_RAD = 2e-3
SETTLE_MAX_S = 1.0


def follow(ctx: SkillContext, traj: JointTrajectory, what: str = "motion") -> SkillRun:
    """Stream ``traj`` as joint set-points at the control rate, then settle at its end.

    Yields after every ``ctx.steps_per_tick`` plant steps. Fails when the arm
    lags the set-point by more than 0.01 rad after settling (blocked motion).
    """
    robot = ctx.robot
    if ctx.on_motion is not None:
        ctx.on_motion(what, traj)
    dt = robot.dt
    n = int(math.ceil(traj.duration / dt))
    for k in range(1, n + 1):
        q, qd = traj.sample(k * dt)
        robot.command_joints(q, qd)
        robot.step(1)
        if k % ctx.steps_per_tick == 0:
            yield
    q_goal, _ = traj.sample(traj.duration)
    robot.command_joints(q_goal)
    steps = 0
    while True:
        err = float(np.max(np.abs(robot.joint_positions() - q_goal)))
        if err < SETTLE_TOLERANCE_RAD:
            break
        if steps * dt > SETTLE_MAX_S:
            if err > TRACKING_TOLERANCE_RAD:
                raise ExecutionError(f"{what}: the arm stopped {err:.3f} rad short of its goal (blocked?)")
            break
        robot.step(1)
        steps += 1
        if steps % ctx.steps_per_tick == 0:
            yield


def wait_gripper(ctx: SkillContext, max_s: float = 1.5, still_steps: int = 12) -> SkillRun:
    """Step until the fingers have stopped moving (``still_steps`` in a row) or ``max_s`` passed."""
    robot = ctx.robot
    still = 0
    for k in range(1, int(max_s / robot.dt) + 1):
        robot.step(1)
        still = still + 1 if robot.gripper_speed() < 1e-3 else 0
        if still >= still_steps and k > still_steps:
            return
        if k % ctx.steps_per_tick == 0:
            yield


def hold(ctx: SkillContext, seconds: float) -> SkillRun:
    """Keep the current set-point for ``seconds`` of sim time."""
    robot = ctx.robot
    for k in range(1, int(seconds / robot.dt) + 1):
        robot.step(1)
        if k % ctx.steps_per_tick == 0:
            yield
