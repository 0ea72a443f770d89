"""RRT-Connect in joint space through OMPL's Python bindings (OMPL 2)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from drawbot.errors import PlanningFailed

_SEEDED = False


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


def plan_rrt_connect(q_start: npt.ArrayLike, q_goal: npt.ArrayLike, is_valid: Callable[[np.ndarray], bool],
                     lower: npt.ArrayLike, upper: npt.ArrayLike, *, timeout_s: float = 2.0,
                     resolution_rad: float = 0.01, simplify_s: float = 0.5, seed: int = 0) -> np.ndarray:
    """A collision-free joint path (K, dof) from ``q_start`` to ``q_goal``.

    ``is_valid(q)`` is the belief's collision check. Edges are checked every
    ``resolution_rad`` of joint-space distance. The solution is simplified
    (shortcutting) before it is returned. Raises PlanningFailed when OMPL finds
    no exact solution within ``timeout_s``. OMPL's RNGs come from the seed generator
    of :func:`seed_ompl` (a run's seed); ``seed`` seeds it only when nothing has yet.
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

    def check(state: object) -> bool:
        q = np.array([state[i] for i in range(n)])  # type: ignore[index]
        return bool(is_valid(q))

    ss.setStateValidityChecker(check)
    extent = float(np.linalg.norm(hi - lo))
    ss.getSpaceInformation().setStateValidityCheckingResolution(resolution_rad / extent)
    start, goal = space.allocState(), space.allocState()
    for i in range(n):
        start[i] = float(q0[i])
        goal[i] = float(q1[i])
    ss.setStartAndGoalStates(start, goal)
    ss.setPlanner(og.RRTConnect(ss.getSpaceInformation()))
    solved = ss.solve(timeout_s)
    if not solved or not ss.haveExactSolutionPath():
        raise PlanningFailed(f"RRT-Connect found no path in {timeout_s:.1f} s")
    ss.simplifySolution(simplify_s)
    path = ss.getSolutionPath()
    W = np.array([[path.getState(k)[i] for i in range(n)] for k in range(path.getStateCount())])
    W[0], W[-1] = q0, q1
    return W
