"""RRT-Connect plans are a function of the run's seed, however many runs the process made
and however busy the machine is.

OMPL's seed generator is process-global; :func:`seed_ompl` restarts it per run. The
plans after ``seed_ompl(s)`` are compared with those of a fresh process seeded with
``s`` (the first run of ``drawbot-exec``), and across seeds; a slow collision check
(a loaded machine) gives the same paths, as the budgets count checks, not seconds.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from collections.abc import Callable

import numpy as np

from drawbot.trajectory.rrt import plan_rrt_connect, seed_ompl

LO, HI = -np.full(4, 3.0), np.full(4, 3.0)


def _valid(q: np.ndarray) -> bool:
    """A wall across the first joint, open only where the second is above 1.5 rad."""
    return not (abs(q[0]) < 0.2 and q[1] < 1.5)


def plans(valid: Callable[[np.ndarray], bool] = _valid, simplify_s: float = 0.5
          ) -> list[list[list[float]]]:
    """Three queries around the wall, as one run would make them: (K, 4) waypoints each."""
    out = []
    for y in (0.0, -1.0, 0.5):
        q0, q1 = np.array([-1.0, y, 0.0, 0.0]), np.array([1.0, y, 0.3, -0.3])
        W = plan_rrt_connect(q0, q1, valid, LO, HI, timeout_s=2.0, resolution_rad=0.05,
                             simplify_s=simplify_s)
        out.append(W.tolist())
    return out


FRESH = r"""
import json, sys
sys.path.insert(0, {tests!r})
from trajectory.test_rrt import plans, seed_ompl
seed_ompl({seed})
print(json.dumps(plans()))
"""


def test_a_reseeded_run_plans_as_the_first_run_of_a_fresh_process() -> None:
    from pathlib import Path

    tests = str(Path(__file__).resolve().parents[1])
    fresh = subprocess.run([sys.executable, "-c", FRESH.format(tests=tests, seed=7)],
                           capture_output=True, text=True, timeout=120)
    assert fresh.returncode == 0, fresh.stderr
    first = json.loads(fresh.stdout.splitlines()[-1])
    seed_ompl(3)
    plans()  # an earlier run with another seed in this process
    seed_ompl(7)
    again = plans()
    seed_ompl(7)
    assert plans() == again == first
    for W in first:
        assert all(_valid(np.array(q)) for q in W)
    seed_ompl(8)
    assert plans() != first


def test_a_slow_collision_check_gives_the_same_paths() -> None:
    def slow(q: np.ndarray) -> bool:
        time.sleep(1e-4)
        return _valid(q)

    # 0.02 s of shortcutting is 200 checks: over 20 ms of this checker, under 1 ms of the fast one.
    seed_ompl(5)
    fast = plans(simplify_s=0.02)
    seed_ompl(5)
    assert plans(slow, simplify_s=0.02) == fast
    seed_ompl(5)
    assert plans(simplify_s=0.5) != fast  # the budget is what stops the shortcutting


def test_bisection_order_is_ompls_discrete_motion_validator_order() -> None:
    from drawbot.trajectory.rrt import bisection_order

    # nd = 8: the queue holds (1, 7); 4 first, then (1, 3) -> 2, (5, 7) -> 6, then 1, 3, 5, 7.
    assert bisection_order(8).tolist() == [4, 2, 6, 1, 3, 5, 7]
    assert bisection_order(1).tolist() == []
    for nd in (2, 3, 17, 240):
        assert sorted(bisection_order(nd).tolist()) == list(range(1, nd))


def test_motions_checked_in_batches_give_the_same_paths_and_checks() -> None:
    """A ``first_invalid`` batch check stands in for OMPL's state-by-state motion check: the
    same states are judged, in the same order, so the paths (shortcutting, which stops on a
    count of checks, included) are the same; the checker sees each motion once, as a batch."""
    batches: list[int] = []

    def first_invalid(Q: np.ndarray) -> int:
        batches.append(len(Q))
        bad = [k for k, q in enumerate(Q) if not _valid(q)]
        return bad[0] if bad else -1

    def batched(q0: np.ndarray, q1: np.ndarray, simplify_s: float) -> list[list[float]]:
        return plan_rrt_connect(q0, q1, _valid, LO, HI, timeout_s=2.0, resolution_rad=0.05,
                                simplify_s=simplify_s, first_invalid=first_invalid).tolist()

    for simplify_s in (0.02, 0.5):
        seed_ompl(5)
        single = plans(simplify_s=simplify_s)
        seed_ompl(5)
        together = [batched(np.array([-1.0, y, 0.0, 0.0]), np.array([1.0, y, 0.3, -0.3]), simplify_s)
                    for y in (0.0, -1.0, 0.5)]
        assert together == single
    assert batches and max(batches) > 1
