"""ruckig and toppra timing: limits respected, rest at both ends, goals reached."""

import numpy as np
import pytest

from drawbot.errors import PlanningFailed
from drawbot.geometry import Pose
from drawbot.trajectory.limits import JointLimits, panda_limits
from drawbot.trajectory.moves import interpolate_poses, plan_joint_motion
from drawbot.trajectory.timing import check_trajectory, time_path, time_point_to_point

LIMITS = panda_limits(0.3)


def test_ruckig_point_to_point_respects_limits_and_rests() -> None:
    q0 = np.zeros(7)
    q1 = np.array([0.5, -0.3, 0.2, -0.8, 0.1, 0.6, -0.4])
    traj = time_point_to_point(q0, q1, LIMITS)
    stats = check_trajectory(traj, LIMITS)
    assert stats["v_ratio"] <= 1.0 + 1e-6
    assert stats["a_ratio"] <= 1.0 + 0.02
    assert stats["v_start"] < 1e-9 and stats["v_end"] < 1e-6
    np.testing.assert_allclose(traj.sample(traj.duration)[0], q1, atol=1e-9)


def test_ruckig_phase_sync_keeps_the_straight_joint_segment() -> None:
    q0 = np.zeros(7)
    q1 = np.array([0.5, -0.3, 0.2, -0.8, 0.1, 0.6, -0.4])
    traj = time_point_to_point(q0, q1, LIMITS)
    for t in np.linspace(0, traj.duration, 17):
        q = traj.sample(float(t))[0]
        s = np.dot(q - q0, q1 - q0) / np.dot(q1 - q0, q1 - q0)
        np.testing.assert_allclose(q, q0 + s * (q1 - q0), atol=1e-6)


def test_toppra_path_respects_limits_and_passes_waypoints() -> None:
    s = np.linspace(0, 1, 60)[:, None]
    W = 0.6 * s * np.ones((1, 7)) + 0.05 * np.sin(6 * s)
    traj = time_path(W, LIMITS)
    stats = check_trajectory(traj, LIMITS, dt=5e-4)
    assert stats["v_ratio"] <= 1.0 + 1e-3
    assert stats["a_ratio"] <= 1.0 + 0.02
    assert stats["v_start"] < 1e-6 and stats["v_end"] < 1e-6
    np.testing.assert_allclose(traj.sample(0.0)[0], W[0], atol=1e-6)
    np.testing.assert_allclose(traj.sample(traj.duration)[0], W[-1], atol=1e-6)


def test_toppra_and_ruckig_agree_on_a_straight_move() -> None:
    """Cross-check: the same straight move timed both ways takes a similar time (toppra has
    no jerk limit, so it may only be faster, and not absurdly so)."""
    q0, q1 = np.zeros(7), np.full(7, 0.4)
    t_ruckig = time_point_to_point(q0, q1, LIMITS).duration
    t_toppra = time_path(np.linspace(q0, q1, 30), LIMITS).duration
    assert 0.6 * t_ruckig <= t_toppra <= 1.15 * t_ruckig


def test_bad_shapes_raise_value_errors() -> None:
    with pytest.raises(ValueError, match=r"shape \(7,\)"):
        time_point_to_point(np.zeros(6), np.zeros(7), LIMITS)
    with pytest.raises(ValueError, match="shape"):
        time_path(np.zeros((5, 3)), LIMITS)
    with pytest.raises(ValueError, match="positive"):
        JointLimits((1.0,), (0.0,), (1.0,))


def test_joint_planner_prefers_the_straight_segment_and_falls_back_to_rrt() -> None:
    lo, hi = -np.ones(2) * 3, np.ones(2) * 3
    limits = JointLimits((1.0, 1.0), (2.0, 2.0), (20.0, 20.0))

    def valid(q: np.ndarray) -> bool:  # a wall at x = 0 except for y > 1.5
        return not (abs(q[0]) < 0.2 and q[1] < 1.5)

    def first_collision(a: np.ndarray, b: np.ndarray) -> str | None:
        for s in np.linspace(0, 1, 200):
            if not valid(a + s * (b - a)):
                return f"at s={s:.2f}"
        return None

    straight = plan_joint_motion(np.array([-1.0, 2.0]), np.array([1.0, 2.0]), limits, first_collision, valid, lo, hi)
    assert straight.method == "straight"
    around = plan_joint_motion(np.array([-1.0, 0.0]), np.array([1.0, 0.0]), limits, first_collision, valid, lo, hi)
    assert around.method == "rrt_connect"
    for t in np.linspace(0, around.trajectory.duration, 400):
        assert valid(around.trajectory.sample(float(t))[0])
    with pytest.raises(PlanningFailed, match="goal configuration is in collision"):
        plan_joint_motion(np.array([-1.0, 0.0]), np.array([0.0, 0.0]), limits, first_collision, valid, lo, hi)


def test_interpolated_poses_are_evenly_spaced() -> None:
    a = Pose((0, 0, 0))
    b = Pose((0.1, 0, 0), (0, 0, np.sin(0.25), np.cos(0.25)))
    poses = interpolate_poses(a, b, step_m=0.01)
    steps = [poses[i].distance_to(poses[i + 1]) for i in range(len(poses) - 1)]
    assert max(steps) <= 0.01 + 1e-12
    assert poses[-1].distance_to(b) < 1e-12 and poses[-1].angle_to(b) < 1e-9
