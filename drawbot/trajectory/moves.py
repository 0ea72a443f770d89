"""Joint and Cartesian motions planned against callables of the belief world.

The planner never sees a simulator: it gets ``ik(T, seed)``, ``fk(q)`` and
``first_collision(q0, q1)`` (a reason string or None), the way
pybullet-planning's ``get_collision_fn`` hands a planner its world.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.spatial.transform import Rotation, Slerp

from drawbot.errors import PlanningFailed
from drawbot.geometry import Pose
from drawbot.trajectory.limits import JointLimits
from drawbot.trajectory.rrt import FirstInvalid, plan_rrt_connect
from drawbot.trajectory.timing import (
    JointTrajectory,
    densify,
    time_path,
    time_point_to_point,
    time_polyline,
)

IkFn = Callable[[Pose, np.ndarray], np.ndarray]
FkFn = Callable[[np.ndarray], Pose]
SegmentCheck = Callable[[np.ndarray, np.ndarray], "str | None"]


@dataclass(frozen=True)
class PlannedMotion:
    """A timed motion and how it was found (``method``: straight | rrt_connect | cartesian)."""

    trajectory: JointTrajectory
    waypoints: np.ndarray
    method: str

    @property
    def q_goal(self) -> np.ndarray:
        return self.waypoints[-1]


def plan_joint_motion(q_start: npt.ArrayLike, q_goal: npt.ArrayLike, limits: JointLimits,
                      first_collision: SegmentCheck, is_valid: Callable[[np.ndarray], bool],
                      lower: npt.ArrayLike, upper: npt.ArrayLike, *, seed: int = 0,
                      timeout_s: float = 2.0, first_invalid: FirstInvalid | None = None) -> PlannedMotion:
    """The straight joint segment when it is collision-free, else RRT-Connect; then timed.

    ``first_invalid(Q)`` (optional) answers many configurations (B, n) at once with the first
    invalid row's index or -1, as ``is_valid`` would row by row: the planner's motions and the
    timed path's samples are then checked in batches (see :func:`plan_rrt_connect`)."""
    q0 = np.asarray(q_start, dtype=float)
    q1 = np.asarray(q_goal, dtype=float)
    reason = first_collision(q0, q1)
    if reason is None:
        return PlannedMotion(time_point_to_point(q0, q1, limits), np.stack([q0, q1]), "straight")
    try:
        W = plan_rrt_connect(q0, q1, is_valid, lower, upper, timeout_s=timeout_s, seed=seed,
                             first_invalid=first_invalid)
    except PlanningFailed as exc:
        raise PlanningFailed(f"straight move blocked ({reason}); {exc.reason}") from exc
    # A spline through the dense polyline is smooth and fast; if it cuts a corner into an
    # obstacle, play the polyline exactly, segment by segment.
    dense = densify(W, 0.05)
    traj = time_path(dense, limits)
    ts = np.linspace(0.0, traj.duration, max(2, int(traj.duration * 100)))
    if first_invalid is not None:
        spline_ok = first_invalid(np.array([traj.sample(float(t))[0] for t in ts])) < 0
    else:
        spline_ok = all(is_valid(traj.sample(float(t))[0]) for t in ts)
    if not spline_ok:
        traj = time_polyline(W, limits)
    return PlannedMotion(traj, W, "rrt_connect")


def interpolate_poses(T_a: Pose, T_b: Pose, step_m: float = 0.004, step_rad: float = 0.03) -> list[Pose]:
    """Poses from ``T_a`` to ``T_b`` (both included): linear position, SLERP orientation."""
    n = int(max(1, np.ceil(max(T_a.distance_to(T_b) / step_m, T_a.angle_to(T_b) / step_rad))))
    slerp = Slerp([0.0, 1.0], Rotation.from_quat([T_a.quaternion, T_b.quaternion]))
    s = np.linspace(0.0, 1.0, n + 1)
    rots = slerp(s)
    return [Pose((1 - si) * T_a.position + si * T_b.position, rots[i].as_quat()) for i, si in enumerate(s)]


def plan_cartesian_motion(q_start: npt.ArrayLike, T_goal: Pose, limits: JointLimits, ik: IkFn, fk: FkFn,
                          first_collision: SegmentCheck, *, step_m: float = 0.004,
                          max_joint_step_rad: float = 0.25) -> PlannedMotion:
    """A straight-line TCP motion to ``T_goal``, IK-tracked and timed with toppra.

    Each IK is seeded with the previous solution; a joint jump above
    ``max_joint_step_rad`` between consecutive poses (an IK branch flip) or a
    collision fails the plan with the index where it happened.
    """
    q0 = np.asarray(q_start, dtype=float)
    poses = interpolate_poses(fk(q0), T_goal, step_m=step_m)
    qs = [q0]
    for k, T in enumerate(poses[1:], start=1):
        try:
            q = ik(T, qs[-1])
        except PlanningFailed as exc:
            raise PlanningFailed(f"Cartesian move: pose {k} of {len(poses) - 1}: {exc.reason}") from exc
        jump = float(np.max(np.abs(q - qs[-1])))
        if jump > max_joint_step_rad:
            raise PlanningFailed(
                f"Cartesian move: joint jump of {jump:.2f} rad at pose {k} of {len(poses) - 1} (IK branch flip)")
        reason = first_collision(qs[-1], q)
        if reason is not None:
            raise PlanningFailed(f"Cartesian move: collision at pose {k} of {len(poses) - 1}: {reason}")
        qs.append(q)
    W = np.array(qs)
    return PlannedMotion(time_path(W, limits), W, "cartesian")
