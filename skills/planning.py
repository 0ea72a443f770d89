"""Planning against the belief world: the callables drawbot's planners take."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from drawbot.errors import PlanningFailed
from drawbot.geometry import Pose
from drawbot.trajectory.limits import JointLimits
from drawbot.trajectory.moves import PlannedMotion, plan_cartesian_motion, plan_joint_motion
from skills.context import SkillContext

if TYPE_CHECKING:
    from sim.belief import Belief


def ik_checked(ctx: SkillContext, T_world_tcp: Pose, seed: np.ndarray, what: str,
               ignore_pens: tuple[str, ...] = ()) -> np.ndarray:
    """A collision-free IK solution for ``T_world_tcp`` or PlanningFailed naming ``what``."""
    belief = ctx.belief
    try:
        q = belief.ik(T_world_tcp, seed)
    except PlanningFailed as exc:
        raise PlanningFailed(f"{what}: {exc.reason}") from exc
    hits = belief.collisions(q, ignore_pens=ignore_pens)
    if hits:
        raise PlanningFailed(f"{what}: in collision ({hits[0]})")
    return q


def joint_motion(ctx: SkillContext, q_start: np.ndarray, q_goal: np.ndarray,
                 ignore_pens: tuple[str, ...] = (), limits: JointLimits | None = None) -> PlannedMotion:
    """Straight joint move if collision-free, else RRT-Connect; timed with ruckig/toppra."""
    belief = ctx.belief

    def first_collision(a: np.ndarray, b: np.ndarray) -> str | None:
        return belief.first_collision_on_segment(a, b, ignore_pens=ignore_pens)

    def is_valid(q: np.ndarray) -> bool:
        return not belief.collisions(q, ignore_pens=ignore_pens)

    def first_invalid(Q: np.ndarray) -> int:
        return belief.first_invalid(Q, ignore_pens=ignore_pens)

    return plan_joint_motion(q_start, q_goal, limits or ctx.limits, first_collision, is_valid,
                             belief.panda.lower, belief.panda.upper, seed=ctx.seed,
                             first_invalid=first_invalid)


def line_motion(ctx: SkillContext, q_start: np.ndarray, T_goal: Pose,
                ignore_pens: tuple[str, ...] = (), limits: JointLimits | None = None,
                escape: bool = False) -> PlannedMotion:
    """A straight TCP line to ``T_goal``, IK-tracked and collision-checked in the belief.

    With ``escape``, a line that starts in collision may keep the contacts it starts with (and
    gain none) until it is free of them, and must be free at its end: a pen backing off a
    contact (:func:`escaping_check`)."""
    belief = ctx.belief

    def first_collision(a: np.ndarray, b: np.ndarray) -> str | None:
        return belief.first_collision_on_segment(a, b, ignore_pens=ignore_pens)

    check = escaping_check(belief, q_start, ignore_pens, first_collision) if escape else first_collision
    motion = plan_cartesian_motion(q_start, T_goal, limits or ctx.limits.scaled(0.5, 0.5, 0.5),
                                   lambda T, seed: _track(belief, T, seed), belief.fk, check)
    if escape:
        left = belief.collisions(motion.waypoints[-1], ignore_pens=ignore_pens)
        if left:
            raise PlanningFailed(f"Cartesian move: still in collision at its end ({left[0]})")
    return motion


SegmentCheck = Callable[[np.ndarray, np.ndarray], "str | None"]


def escaping_check(belief: Belief, q_start: np.ndarray, ignore_pens: tuple[str, ...], check: SegmentCheck,
                   step_rad: float = 0.006) -> SegmentCheck:
    """``check`` (a joint segment's first collision, or None) for a motion from ``q_start`` that
    may start in collision: until the first configuration free of collisions, the segments'
    samples (every ``step_rad`` of the largest joint's travel) may touch what ``q_start``
    touches, nothing else; from there on ``check`` decides."""
    start = set(belief.collisions(q_start, ignore_pens=ignore_pens))
    if not start:
        return check
    free = [False]

    def first_collision(a: np.ndarray, b: np.ndarray) -> str | None:
        if free[0]:
            return check(a, b)
        n = max(2, int(np.ceil(np.max(np.abs(b - a)) / step_rad)) + 1)
        for s in np.linspace(0.0, 1.0, n):
            q = a + s * (b - a)
            hits = set(belief.collisions(q, ignore_pens=ignore_pens))
            if not hits:
                free[0] = True
                return check(q, b)
            new = sorted(hits - start)
            if new:
                return f"at s={s:.2f}, backing off {sorted(start)[0]}: {new[0]}"
        return None

    return first_collision


def _track(belief: Belief, T: Pose, seed: np.ndarray) -> np.ndarray:
    """Path-tracking IK: the seed's branch first, a full solve from the seed if that stalls."""
    try:
        return belief.ik_local(T, seed)
    except PlanningFailed:
        return belief.ik(T, seed)
