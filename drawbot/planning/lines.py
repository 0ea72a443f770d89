"""Straight TCP lines between two known configurations (approach, lift, pen down, pen up).

The TCP moves on the segment between the two configurations' TCP poses
(SLERPed orientation); all intermediate poses are solved in one IK batch, each
seeded by interpolating the two end configurations, then checked for joint
continuity and collisions, and the path is timed with toppra at rest at both ends.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from drawbot.errors import PlanningFailed
from drawbot.planning.kinematics import SerialChain, solve_ik
from drawbot.trajectory.limits import JointLimits
from drawbot.trajectory.moves import PlannedMotion
from drawbot.trajectory.timing import time_path

SegmentCheck = Callable[[np.ndarray, np.ndarray], "str | None"]


def plan_line(chain: SerialChain, q_start: np.ndarray, q_goal: np.ndarray, limits: JointLimits,
              first_collision: SegmentCheck, *, step_m: float = 0.005, step_rad: float = 0.05,
              max_joint_step_rad: float = 0.25) -> PlannedMotion:
    """The timed straight TCP line from ``q_start`` to ``q_goal`` (both (dof,) [rad]).

    Raises PlanningFailed naming the pose of the line where IK, continuity or a collision failed.
    """
    q0, q1 = np.asarray(q_start, dtype=float), np.asarray(q_goal, dtype=float)
    T0, T1 = chain.fk(q0), chain.fk(q1)
    dist = float(np.linalg.norm(T1[:3, 3] - T0[:3, 3]))
    R = Rotation.from_matrix(np.stack([T0[:3, :3], T1[:3, :3]]))
    angle = float((R[0].inv() * R[1]).magnitude())
    n = int(max(1, np.ceil(max(dist / step_m, angle / step_rad))))
    s = np.linspace(0.0, 1.0, n + 1)
    goals = np.repeat(np.eye(4)[None], n + 1, axis=0)
    goals[:, :3, :3] = Slerp([0.0, 1.0], R)(s).as_matrix()
    goals[:, :3, 3] = (1 - s)[:, None] * T0[:3, 3] + s[:, None] * T1[:3, 3]
    seeds = (1 - s)[:, None] * q0 + s[:, None] * q1
    res = solve_ik(chain, goals[1:-1], seeds[1:-1], iterations=40, max_step_rad=0.1) if n > 1 else None
    W = np.vstack([q0[None], res.q if res is not None else np.zeros((0, len(q0))), q1[None]])
    if res is not None and not res.converged.all():
        k = int(np.argmin(res.converged)) + 1
        raise PlanningFailed(f"line: no IK at pose {k} of {n} (miss {res.err_m[k - 1] * 1e3:.1f} mm)")
    jumps = np.max(np.abs(np.diff(W, axis=0)), axis=1)
    if jumps.max() > max_joint_step_rad:
        k = int(np.argmax(jumps > max_joint_step_rad)) + 1
        raise PlanningFailed(f"line: joint jump of {jumps[k - 1]:.2f} rad at pose {k} of {n} (IK branch flip)")
    for k in range(n):
        reason = first_collision(W[k], W[k + 1])
        if reason is not None:
            raise PlanningFailed(f"line: collision at pose {k + 1} of {n}: {reason}")
    return PlannedMotion(time_path(W, limits, grid_points=int(max(60, 3 * len(W)))), W, "cartesian")
