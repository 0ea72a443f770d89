"""Time-parameterisation of joint motions.

* point-to-point transfers: ruckig (jerk-limited, time-synchronised so the path
  is the straight line in joint space);
* paths through many waypoints (Cartesian approaches, drawing): toppra
  (velocity and acceleration limits), starting and ending at rest.

Both return a :class:`JointTrajectory` sampled by time.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import numpy.typing as npt

from drawbot.errors import PlanningFailed
from drawbot.trajectory.limits import JointLimits, as_joint_vector

ACCEL_PLANNING_MARGIN = 0.88


class JointTrajectory(Protocol):
    """A timed joint trajectory: ``sample(t)`` -> (q, qd), for t in [0, duration]."""

    @property
    def duration(self) -> float: ...

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray]: ...


class _RuckigPath(Protocol):
    """What :class:`RuckigTrajectory` uses of a ``ruckig.Trajectory`` (ruckig has no type
    stubs): the duration [s] and (q, qd, qdd) at a time [s]."""

    @property
    def duration(self) -> float: ...

    def at_time(self, time: float) -> tuple[list[float], list[float], list[float]]: ...


class _ToppraPath(Protocol):
    """What :class:`ToppraTrajectory` uses of the path toppra's ``compute_trajectory``
    returns (toppra has no type stubs): the duration [s] and ``path(t, order)``, the
    ``order``-th time derivative of q at ``t`` [s]."""

    @property
    def duration(self) -> float: ...

    def __call__(self, t: float, order: int = 0) -> np.ndarray: ...


@dataclass(frozen=True)
class RuckigTrajectory:
    """A point-to-point trajectory computed by ruckig."""

    q_start: np.ndarray
    q_goal: np.ndarray
    _trajectory: _RuckigPath = field(repr=False)

    @property
    def duration(self) -> float:
        return float(self._trajectory.duration)

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        t = min(max(t, 0.0), self.duration)
        q, qd, _ = self._trajectory.at_time(t)
        return np.asarray(q, dtype=float), np.asarray(qd, dtype=float)


@dataclass(frozen=True)
class StillTrajectory:
    """Holding one configuration (a zero-length move)."""

    q: np.ndarray

    @property
    def duration(self) -> float:
        return 0.0

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        return self.q.copy(), np.zeros_like(self.q)


def time_point_to_point(q_start: npt.ArrayLike, q_goal: npt.ArrayLike,
                        limits: JointLimits) -> JointTrajectory:
    """A jerk-limited rest-to-rest move from ``q_start`` to ``q_goal`` (ruckig, phase-synchronised).

    Phase synchronisation makes every joint follow the same normalised profile,
    so the joint-space path is the straight segment between the two
    configurations (the one collision checking looked at).
    """
    import ruckig

    n = limits.dof
    q0 = as_joint_vector(q_start, n, "q_start")
    q1 = as_joint_vector(q_goal, n, "q_goal")
    if np.max(np.abs(q1 - q0)) < 1e-9:
        return StillTrajectory(q1)
    inp = ruckig.InputParameter(n)
    inp.current_position = q0.tolist()
    inp.current_velocity = [0.0] * n
    inp.current_acceleration = [0.0] * n
    inp.target_position = q1.tolist()
    inp.target_velocity = [0.0] * n
    inp.target_acceleration = [0.0] * n
    vel, acc, jerk = limits.as_arrays()
    inp.max_velocity = vel.tolist()
    inp.max_acceleration = acc.tolist()
    inp.max_jerk = jerk.tolist()
    inp.synchronization = ruckig.Synchronization.Phase
    traj = ruckig.Trajectory(n)
    result = ruckig.Ruckig(n).calculate(inp, traj)
    if result not in (ruckig.Result.Working, ruckig.Result.Finished):
        # Phase synchronisation can be infeasible for some inputs; time sync still reaches the goal.
        inp.synchronization = ruckig.Synchronization.Time
        result = ruckig.Ruckig(n).calculate(inp, traj)
        if result not in (ruckig.Result.Working, ruckig.Result.Finished):
            raise PlanningFailed(f"ruckig could not time the move: {result}")
    return RuckigTrajectory(q0, q1, traj)


@dataclass(frozen=True)
class ToppraTrajectory:
    """A path through waypoints, time-optimal under velocity/acceleration limits (toppra)."""

    waypoints: np.ndarray
    _trajectory: _ToppraPath = field(repr=False)

    @property
    def duration(self) -> float:
        return float(self._trajectory.duration)

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        t = min(max(t, 0.0), self.duration)
        traj = self._trajectory
        q = np.asarray(traj(t), dtype=float)
        qd = np.asarray(traj(t, 1), dtype=float)
        return q, qd


def time_path(waypoints: npt.ArrayLike, limits: JointLimits, grid_points: int = 0) -> JointTrajectory:
    """Time a joint path through ``waypoints`` (K, dof) with toppra, at rest at both ends.

    The path is a cubic spline through the waypoints parameterised by the
    cumulative joint-space distance. Raises PlanningFailed when toppra finds no
    feasible parameterisation.
    """
    import toppra
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    W = np.asarray(waypoints, dtype=float)
    if W.ndim != 2 or W.shape[1] != limits.dof:
        raise ValueError(f"waypoints must have shape (K, {limits.dof}), got {W.shape}")
    keep = np.concatenate([[True], np.linalg.norm(np.diff(W, axis=0), axis=1) > 1e-9])
    W = W[keep]
    if len(W) == 1:
        return StillTrajectory(W[0])
    if len(W) == 2:
        return time_point_to_point(W[0], W[1], limits)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(W, axis=0), axis=1))])
    s = s / s[-1]
    path = toppra.SplineInterpolator(s, W, bc_type="clamped")
    vel, acc, _ = limits.as_arrays()
    pc_vel = constraint.JointVelocityConstraint(np.stack([-vel, vel], axis=1))
    # toppra meets the limits at grid points; between them the spline's curvature
    # overshoots by up to ~10 % at 400 points, so it plans against 88 % of the limit.
    acc_plan = ACCEL_PLANNING_MARGIN * acc
    pc_acc = constraint.JointAccelerationConstraint(np.stack([-acc_plan, acc_plan], axis=1))
    n_grid = grid_points or int(min(1000, max(400, 4 * len(W))))
    gridpoints = np.linspace(0.0, 1.0, n_grid)
    instance = algo.TOPPRA([pc_vel, pc_acc], path, gridpoints=gridpoints, parametrizer="ParametrizeConstAccel")
    traj = instance.compute_trajectory(0.0, 0.0)
    if traj is None:
        raise PlanningFailed(f"toppra found no feasible timing for a path of {len(W)} waypoints")
    return ToppraTrajectory(W, traj)


@dataclass(frozen=True)
class SequenceTrajectory:
    """Rest-to-rest pieces played one after another."""

    pieces: tuple[JointTrajectory, ...]

    @property
    def duration(self) -> float:
        return float(sum(p.duration for p in self.pieces))

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        for piece in self.pieces[:-1]:
            if t <= piece.duration:
                return piece.sample(t)
            t -= piece.duration
        return self.pieces[-1].sample(t)


def time_polyline(waypoints: npt.ArrayLike, limits: JointLimits) -> JointTrajectory:
    """Each segment of the polyline as its own ruckig move: exact path, stops at every corner."""
    W = np.asarray(waypoints, dtype=float)
    return SequenceTrajectory(tuple(time_point_to_point(W[i], W[i + 1], limits) for i in range(len(W) - 1)))


def densify(waypoints: npt.ArrayLike, max_step: float) -> np.ndarray:
    """Insert points so no joint moves more than ``max_step`` between consecutive waypoints."""
    W = np.asarray(waypoints, dtype=float)
    out = [W[0]]
    for a, b in zip(W[:-1], W[1:], strict=True):
        n = int(max(1, np.ceil(np.max(np.abs(b - a)) / max_step)))
        out.extend(a + (b - a) * k / n for k in range(1, n + 1))
    return np.array(out)


def check_trajectory(traj: JointTrajectory, limits: JointLimits, dt: float = 1e-3,
                     tolerance: float = 0.02) -> dict[str, float]:
    """Sample ``traj`` and return its peak |velocity| and |acceleration| as fractions of the limits.

    Used by tests and benchmarks: a valid trajectory has both ratios <= 1 + tolerance
    and starts and ends at rest (``v_start``, ``v_end`` ~ 0).
    """
    T = traj.duration
    ts = np.arange(0.0, T + dt, dt) if T > 0 else np.array([0.0])
    qds = np.array([traj.sample(float(t))[1] for t in ts])
    vel, acc, _ = limits.as_arrays()
    v_ratio = float(np.max(np.abs(qds) / vel)) if len(ts) else 0.0
    a_ratio = 0.0
    if len(ts) > 2:
        qdds = np.diff(qds, axis=0) / dt
        a_ratio = float(np.max(np.abs(qdds) / acc))
    return {
        "duration": T,
        "v_ratio": v_ratio,
        "a_ratio": a_ratio,
        "v_start": float(np.max(np.abs(qds[0]))),
        "v_end": float(np.max(np.abs(qds[-1]))),
    }
