"""RRT-Connect in joint space through OMPL's Python bindings (OMPL 2)."""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

from drawbot.errors import PlanningFailed

_SEEDED = False

#: ``first_invalid(Q)``: the index of the first row of Q (B, n) in collision, in order, or -1.
FirstInvalid = Callable[[np.ndarray], int]

#: Validity checks per second of budget: ``timeout_s`` and ``simplify_s`` are spent as this
#: many collision checks per second, so the planner and the shortcutting stop on a count,
#: never on the wall clock. Timed, the shortcutting (which stops only between its steps)
#: ran 0.5-2.3 s against its 0.5 s on pick_place's transfers, and where it stopped followed the
#: machine's load: at seed 0 that tree placed its last pen at 92.47 s on a quiet machine and
#: at 92.51 and 92.52 s in two runs side by side. The belief checks 7-9k configurations per
#: second on a loaded 2-core machine.
CHECKS_PER_S = 10_000


def seed_ompl(seed: int) -> None:
    """Restart OMPL's process-global seed generator at ``seed``: call it when a run starts.

    OMPL seeds every RNG it creates (a planner's state sampler, the path simplifier)
    from one process-global seed generator, and ``RNG.setSeed`` restarts that
    generator. A second ``setSeed`` logs "Random number generation already started"
    (silenced here) and restarts it all the same: measured with OMPL 2.0.1, the RNGs
    created after ``setSeed(s)`` get the same local seeds however often it was called
    before. Every query builds its planner afresh (:func:`plan_rrt_connect`), so a run
    that begins with ``seed_ompl(seed)`` plans the same paths as the first run of a
    process with that seed did, whatever ran before it in the process.
    """
    global _SEEDED
    from ompl import util as ou

    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    ou.RNG.setSeed(int(seed) & 0x7FFFFFFF or 1)
    ou.setLogLevel(ou.LogLevel.LOG_WARN)
    _SEEDED = True


def _seed_once(seed: int) -> None:
    """Seed OMPL unless a run (or an earlier query) already did."""
    if not _SEEDED:
        seed_ompl(seed)


def bisection_order(nd: int) -> np.ndarray:
    """The order in which OMPL's ``DiscreteMotionValidator`` checks the interior states
    ``1 .. nd-1`` of a motion cut into ``nd`` segments: the middle first, then the middles of
    the halves, breadth first (its queue of index ranges)."""
    out: list[int] = []
    queue: deque[tuple[int, int]] = deque([(1, nd - 1)] if nd >= 2 else [])
    while queue:
        a, b = queue.popleft()
        mid = (a + b) // 2
        out.append(mid)
        if a < mid:
            queue.append((a, mid - 1))
        if b > mid:
            queue.append((mid + 1, b))
    return np.array(out, dtype=int)


def _batch_motion_validator(ob: Any, si: Any, space: Any, n: int, first_invalid: FirstInvalid,
                            count: Callable[[int], None]) -> Any:
    """An OMPL motion validator that checks a motion's states as one batch
    (``first_invalid``), in the order and with the answer and count of checks of OMPL's
    ``DiscreteMotionValidator``: the end state first, then the interior by bisection."""

    class BatchMotionValidator(ob.MotionValidator):
        def checkMotion(self, s1: Any, s2: Any, *last_valid: Any) -> bool:  # noqa: N802 (OMPL's name)
            if last_valid:
                raise NotImplementedError("checkMotion with a last valid state is not provided")
            a = np.array([s1[i] for i in range(n)])
            b = np.array([s2[i] for i in range(n)])
            nd = int(space.validSegmentCount(s1, s2))
            t = bisection_order(nd) / float(nd)
            Q = np.vstack([b[None], a + (b - a) * t[:, None]])
            k = first_invalid(Q)
            count(len(Q) if k < 0 else k + 1)
            return k < 0

    return BatchMotionValidator(si)


def plan_rrt_connect(q_start: npt.ArrayLike, q_goal: npt.ArrayLike, is_valid: Callable[[np.ndarray], bool],
                     lower: npt.ArrayLike, upper: npt.ArrayLike, *, timeout_s: float = 2.0,
                     resolution_rad: float = 0.01, simplify_s: float = 0.5, seed: int = 0,
                     first_invalid: FirstInvalid | None = None) -> np.ndarray:
    """A collision-free joint path (K, dof) from ``q_start`` to ``q_goal``.

    ``is_valid(q)`` is the belief's collision check. Edges are checked every
    ``resolution_rad`` of joint-space distance. The solution is simplified
    (shortcutting) before it is returned. Raises PlanningFailed when OMPL finds
    no exact solution within ``timeout_s``. Both budgets are counted in validity
    checks (:data:`CHECKS_PER_S`), so the path is the same on a busy machine.
    ``first_invalid(Q)``, when given, answers a whole motion's states (B, n) at once with the
    index of the first in collision (or -1), the same as ``is_valid`` row by row: motions are
    then checked as batches, with the same paths and counts as state by state. OMPL's
    RNGs come from the seed generator of :func:`seed_ompl` (a run's seed); ``seed``
    seeds it only when nothing has yet.
    """
    from ompl import base as ob
    from ompl import geometric as og

    _seed_once(seed)
    q0 = np.asarray(q_start, dtype=float)
    q1 = np.asarray(q_goal, dtype=float)
    lo, hi = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    # Encoders may read a hair outside the limits; OMPL rejects such a start outright.
    q0, q1 = np.clip(q0, lo, hi), np.clip(q1, lo, hi)
    n = len(q0)
    if not is_valid(q0):
        raise PlanningFailed("RRT-Connect: the start configuration is in collision")
    if not is_valid(q1):
        raise PlanningFailed("RRT-Connect: the goal configuration is in collision")
    space = ob.RealVectorStateSpace(n)
    bounds = ob.RealVectorBounds(n)
    for i in range(n):
        bounds.setLow(i, float(lo[i]))
        bounds.setHigh(i, float(hi[i]))
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    checks = 0

    def check(state: object) -> bool:
        nonlocal checks
        checks += 1
        q = np.array([state[i] for i in range(n)])  # type: ignore[index]
        return bool(is_valid(q))

    def budget(seconds: float) -> object:
        """A termination condition that holds once ``seconds`` worth of checks are spent."""
        stop = checks + int(seconds * CHECKS_PER_S)
        return ob.PlannerTerminationCondition(lambda: checks >= stop)

    def count(k: int) -> None:
        nonlocal checks
        checks += k

    ss.setStateValidityChecker(check)
    extent = float(np.linalg.norm(hi - lo))
    si = ss.getSpaceInformation()
    si.setStateValidityCheckingResolution(resolution_rad / extent)
    if first_invalid is not None:
        validator = _batch_motion_validator(ob, si, space, n, first_invalid, count)
        si.setMotionValidator(validator)
    start, goal = space.allocState(), space.allocState()
    for i in range(n):
        start[i] = float(q0[i])
        goal[i] = float(q1[i])
    ss.setStartAndGoalStates(start, goal)
    ss.setPlanner(og.RRTConnect(ss.getSpaceInformation()))
    solved = ss.solve(budget(timeout_s))
    if not solved or not ss.haveExactSolutionPath():
        raise PlanningFailed(f"RRT-Connect found no path in {int(timeout_s * CHECKS_PER_S)} "
                             f"collision checks ({timeout_s:.1f} s)")
    ss.simplifySolution(budget(simplify_s))
    path = ss.getSolutionPath()
    W = np.array([[path.getState(k)[i] for i in range(n)] for k in range(path.getStateCount())])
    W[0], W[-1] = q0, q1
    return W
