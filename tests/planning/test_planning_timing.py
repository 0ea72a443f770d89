"""Drawing segments (toppra with a tip-speed limit) and transfers (RRT-Connect + ruckig), no simulator."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from panda_dh import HOME, panda_dh_chain

from drawbot.errors import PlanningFailed
from drawbot.planning.kinematics import solve_ik
from drawbot.planning.transfer import plan_transfer
from drawbot.trajectory.limits import panda_limits
from drawbot.trajectory.stroke_timing import peak_tip_speed, time_drawing
from drawbot.trajectory.timing import check_trajectory

CHAIN = panda_dh_chain()
LIMITS = panda_limits(0.3)


def _tips(Q: np.ndarray) -> np.ndarray:
    return CHAIN.fk(np.atleast_2d(Q))[:, :3, 3]


def _line_path(n: int = 60, length_m: float = 0.06) -> np.ndarray:
    T0 = CHAIN.fk(np.array(HOME))
    q = [np.array(HOME)]
    for s in np.linspace(0.0, 1.0, n)[1:]:
        T = T0.copy()
        T[1, 3] += s * length_m
        res = solve_ik(CHAIN, T[None], q[-1][None])
        assert res.converged[0]
        q.append(res.q[0])
    return np.array(q)


def test_drawing_respects_tip_speed_joint_limits_and_rest() -> None:
    W = _line_path()
    traj = time_drawing(W, LIMITS, _tips, tip_speed_mps=0.02)
    c = check_trajectory(traj, LIMITS, dt=1e-3)
    assert c["v_ratio"] <= 1.02 and c["a_ratio"] <= 1.05, c
    assert c["v_start"] < 1e-6 and c["v_end"] < 1e-6
    assert peak_tip_speed(traj, _tips) <= 0.02 * 1.03
    # At a constant speed limit the 6 cm line takes at least 3 s, and not much longer.
    assert 3.0 <= traj.duration < 4.5
    q_end, _ = traj.sample(traj.duration)
    np.testing.assert_allclose(q_end, W[-1], atol=1e-6)


def test_drawing_rejects_a_bad_speed() -> None:
    with pytest.raises(ValueError, match="tip_speed_mps"):
        time_drawing(_line_path(5), LIMITS, _tips, tip_speed_mps=0.0)


def _box_obstacle(q: np.ndarray) -> bool:
    """Valid unless joints 0 and 1 are both within 0.3 rad of 0."""
    return not (abs(q[0]) < 0.3 and abs(q[1]) < 0.3)


def _first_collision(a: np.ndarray, b: np.ndarray) -> str | None:
    for s in np.linspace(0.0, 1.0, int(np.ceil(np.max(np.abs(b - a)) / 0.01)) + 1):
        if not _box_obstacle(a + s * (b - a)):
            return f"at s={s:.2f}"
    return None


def test_transfer_around_an_obstacle_is_collision_free_when_densely_rechecked() -> None:
    q0 = np.array([-1.0, 0.0, 0.0, -2.0, 0.0, 1.5, 0.0])
    q1 = np.array([1.0, 0.0, 0.0, -2.0, 0.0, 1.5, 0.0])
    m = plan_transfer(q0, q1, LIMITS, _first_collision, _box_obstacle, CHAIN.lower, CHAIN.upper, seed=3)
    assert m.method == "rrt_connect"
    traj = m.trajectory
    for t in np.arange(0.0, traj.duration, 2e-3):
        assert _box_obstacle(traj.sample(float(t))[0])
    c = check_trajectory(traj, LIMITS, dt=1e-3)
    assert c["v_ratio"] <= 1.02 and c["a_ratio"] <= 1.05 and c["v_end"] < 1e-6 and c["v_start"] < 1e-6
    np.testing.assert_allclose(traj.sample(traj.duration)[0], q1, atol=1e-6)


def test_a_free_transfer_is_one_straight_ruckig_move() -> None:
    q0 = np.array(HOME)
    m = plan_transfer(q0, q0 + 0.3, LIMITS, lambda a, b: None, lambda q: True, CHAIN.lower, CHAIN.upper)
    assert m.method == "straight" and len(m.waypoints) == 2


def test_a_start_in_collision_is_refused() -> None:
    q0 = np.zeros(7)
    with pytest.raises(PlanningFailed, match="start configuration is in collision"):
        plan_transfer(q0, q0 + 1.0, LIMITS, _first_collision, _box_obstacle, CHAIN.lower, CHAIN.upper)


PROBE = r"""
import json, numpy as np, sys
sys.path.insert(0, "tests/planning")
from panda_dh import panda_dh_chain
from drawbot.trajectory.limits import panda_limits
from drawbot.trajectory.rrt import seed_ompl
from drawbot.planning.transfer import plan_transfer
import test_planning_timing as t
seed_ompl(11)
m = plan_transfer(np.array([-1.0, 0, 0, -2.0, 0, 1.5, 0]), np.array([1.0, 0, 0, -2.0, 0, 1.5, 0]), t.LIMITS,
                  t._first_collision, t._box_obstacle, t.CHAIN.lower, t.CHAIN.upper, seed=11)
print(json.dumps(np.round(m.waypoints, 9).tolist()))
"""


def test_the_same_seed_gives_the_same_transfer() -> None:
    runs = [subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, timeout=60)
            for _ in range(2)]
    for r in runs:
        assert r.returncode == 0, r.stderr
    first, second = (json.loads(r.stdout.strip().splitlines()[-1]) for r in runs)
    assert first == second and len(first) >= 3
