"""Joint-space transfers: the straight segment when it is free, else RRT-Connect (OMPL) with
shortcutting; every corner of the path is a ruckig rest-to-rest move (jerk-limited, phase
synchronised, so each piece stays on the segment that was collision-checked)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from drawbot.errors import PlanningFailed
from drawbot.trajectory.limits import JointLimits
from drawbot.trajectory.moves import PlannedMotion
from drawbot.trajectory.rrt import FirstInvalid, plan_rrt_connect
from drawbot.trajectory.timing import time_point_to_point, time_polyline

SegmentCheck = Callable[[np.ndarray, np.ndarray], "str | None"]


def plan_transfer(q_start: npt.ArrayLike, q_goal: npt.ArrayLike, limits: JointLimits,
                  first_collision: SegmentCheck, is_valid: Callable[[np.ndarray], bool],
                  lower: npt.ArrayLike, upper: npt.ArrayLike, *, seed: int = 0, timeout_s: float = 1.0,
                  simplify_s: float = 0.05, resolution_rad: float = 0.02,
                  first_invalid: FirstInvalid | None = None) -> PlannedMotion:
    """A timed collision-free transfer from ``q_start`` to ``q_goal`` (both (dof,) [rad]).

    ``first_invalid`` (optional): ``is_valid`` for a batch of configurations, the first invalid
    row's index or -1; the planner then checks its motions as batches (the same paths).

    Raises PlanningFailed naming the blocked straight move and the planner's reason, or
    saying which end is in collision.
    """
    q0 = np.asarray(q_start, dtype=float)
    q1 = np.asarray(q_goal, dtype=float)
    if not is_valid(q0):
        raise PlanningFailed("the start configuration is in collision")
    if not is_valid(q1):
        raise PlanningFailed("the goal configuration is in collision")
    reason = first_collision(q0, q1)
    if reason is None:
        return PlannedMotion(time_point_to_point(q0, q1, limits), np.stack([q0, q1]), "straight")
    try:
        W = plan_rrt_connect(q0, q1, is_valid, lower, upper, timeout_s=timeout_s, seed=seed,
                             simplify_s=simplify_s, resolution_rad=resolution_rad, first_invalid=first_invalid)
    except PlanningFailed as exc:
        raise PlanningFailed(f"straight move blocked ({reason}); {exc.reason}") from exc
    return PlannedMotion(time_polyline(W, limits), W, "rrt_connect")
