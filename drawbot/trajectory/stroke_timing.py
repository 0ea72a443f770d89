"""Timing a drawing segment: toppra under joint limits and a pen-tip speed limit.

The tip speed along the path is |dp/ds| ṡ, so a bound ``tip_speed_mps`` on it
is a bound on ṡ; toppra takes it as per-joint velocity limits varying along
the path: |q̇_i| = |q_i'(s)| ṡ <= tip_speed |q_i'(s)| / |p'(s)|.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from drawbot.errors import PlanningFailed
from drawbot.trajectory.limits import JointLimits
from drawbot.trajectory.timing import (
    ACCEL_PLANNING_MARGIN,
    JointTrajectory,
    StillTrajectory,
    ToppraTrajectory,
)

TipFn = Callable[[np.ndarray], np.ndarray]

#: toppra meets its constraints at grid points; between them the tip speed overshoots by a
#: few per cent, so the limit is planned at this fraction.
TIP_SPEED_MARGIN = 0.93


def time_drawing(waypoints: npt.ArrayLike, limits: JointLimits, tip_positions: TipFn,
                 tip_speed_mps: float) -> JointTrajectory:
    """Time the joint path ``waypoints`` (K, dof) through every drawing pose, at rest at both ends.

    ``tip_positions(Q)`` maps configurations (M, dof) to pen-tip positions (M, 3) [m].
    Raises PlanningFailed when toppra finds no parameterisation, ValueError for a bad shape
    or a non-positive speed.
    """
    import toppra
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    W = np.asarray(waypoints, dtype=float)
    if W.ndim != 2 or W.shape[1] != limits.dof:
        raise ValueError(f"waypoints must have shape (K, {limits.dof}), got {W.shape}")
    if not tip_speed_mps > 0:
        raise ValueError(f"tip_speed_mps must be positive, got {tip_speed_mps}")
    keep = np.concatenate([[True], np.linalg.norm(np.diff(W, axis=0), axis=1) > 1e-9])
    W = W[keep]
    if len(W) == 1:
        return StillTrajectory(W[0])
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(W, axis=0), axis=1))])
    s = s / s[-1]
    path = toppra.SplineInterpolator(s, W, bc_type="clamped")
    n_grid = int(min(1000, max(300, 3 * len(W))))
    grid = np.linspace(0.0, 1.0, n_grid)
    h = 0.5 / n_grid
    dp = (tip_positions(path(np.clip(grid + h, 0, 1))) - tip_positions(path(np.clip(grid - h, 0, 1))))
    dp_ds = np.linalg.norm(dp, axis=1) / (np.clip(grid + h, 0, 1) - np.clip(grid - h, 0, 1))
    dq_ds = np.abs(path(grid, 1))
    vel, acc, _ = limits.as_arrays()
    v_tip = TIP_SPEED_MARGIN * tip_speed_mps * dq_ds / np.maximum(dp_ds, 1e-9)[:, None]
    vmax_grid = np.maximum(np.minimum(vel[None, :], v_tip), 1e-6)

    def vlim(x: float) -> np.ndarray:
        v = np.array([np.interp(x, grid, vmax_grid[:, j]) for j in range(limits.dof)])
        return np.stack([-v, v], axis=1)

    pc_vel = constraint.JointVelocityConstraintVarying(vlim)
    a = ACCEL_PLANNING_MARGIN * acc
    pc_acc = constraint.JointAccelerationConstraint(np.stack([-a, a], axis=1))
    inst = algo.TOPPRA([pc_vel, pc_acc], path, gridpoints=grid, parametrizer="ParametrizeConstAccel")
    traj = inst.compute_trajectory(0.0, 0.0)
    if traj is None:
        raise PlanningFailed(f"toppra found no timing for a drawing path of {len(W)} poses")
    return ToppraTrajectory(W, traj)


def peak_tip_speed(traj: JointTrajectory, tip_positions: TipFn, dt: float = 2e-3) -> float:
    """The highest pen-tip speed [m/s] of a timed trajectory (finite differences at ``dt``)."""
    T = traj.duration
    if T <= 0:
        return 0.0
    ts = np.arange(0.0, T + dt, dt)
    P = tip_positions(np.array([traj.sample(float(t))[0] for t in ts]))
    return float(np.max(np.linalg.norm(np.diff(P, axis=0), axis=1) / dt))
