"""Batched FK, Jacobians and damped-least-squares IK of a SerialChain (no simulator)."""

from __future__ import annotations

import numpy as np
import pytest
from panda_dh import HOME, panda_dh_chain
from scipy.spatial.transform import Rotation

from drawbot.planning.kinematics import SerialChain, solve_ik

CHAIN = panda_dh_chain()


def test_jacobian_matches_finite_differences() -> None:
    rng = np.random.default_rng(0)
    q = rng.uniform(CHAIN.lower, CHAIN.upper, size=(5, 7))
    T, J = CHAIN.fk_jacobian(q)
    eps = 1e-7
    for i in range(7):
        dq = np.zeros(7)
        dq[i] = eps
        T2 = CHAIN.fk(q + dq)
        v = (T2[:, :3, 3] - T[:, :3, 3]) / eps
        w = Rotation.from_matrix(T2[:, :3, :3] @ np.transpose(T[:, :3, :3], (0, 2, 1))).as_rotvec() / eps
        np.testing.assert_allclose(J[:, :3, i], v, atol=1e-5)
        np.testing.assert_allclose(J[:, 3:, i], w, atol=1e-5)


def test_ik_reproduces_the_pose_within_0p1_mm_and_0p1_deg() -> None:
    rng = np.random.default_rng(1)
    q_true = np.clip(np.array(HOME) + rng.normal(0, 0.4, (64, 7)), CHAIN.lower, CHAIN.upper)
    goals = CHAIN.fk(q_true)
    seeds = np.clip(q_true + rng.normal(0, 0.15, (64, 7)), CHAIN.lower, CHAIN.upper)
    res = solve_ik(CHAIN, goals, seeds)
    assert res.converged.mean() > 0.9
    T = CHAIN.fk(res.q[res.converged])  # checked independently of the solver's own residual
    G = goals[res.converged]
    assert np.max(np.linalg.norm(T[:, :3, 3] - G[:, :3, 3], axis=1)) < 1e-4
    ang = Rotation.from_matrix(T[:, :3, :3] @ np.transpose(G[:, :3, :3], (0, 2, 1))).magnitude()
    assert np.degrees(ang.max()) < 0.1
    assert np.all(res.q >= CHAIN.lower) and np.all(res.q <= CHAIN.upper)


def test_an_unreachable_pose_reports_its_miss() -> None:
    goal = CHAIN.fk(np.array(HOME))
    goal[0, 3] += 2.0  # two metres out
    res = solve_ik(CHAIN, goal[None], np.array(HOME)[None])
    assert not res.converged[0] and res.err_m[0] > 1.0


def test_a_joint_axis_off_z_is_refused() -> None:
    with pytest.raises(ValueError, match=r"\+z or -z"):
        SerialChain(np.eye(4), CHAIN.origins, np.tile([1.0, 0.0, 0.0], (7, 1)), CHAIN.T_last_tool,
                    CHAIN.lower, CHAIN.upper)
