"""Leaning the pen off the normal: the direction field, the leaned poses, the smoothed profile,
and a stroke next to the table that no roll draws upright (no simulator: the TCP for an arm
and a hand of points)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from drawbot.errors import PlanningFailed
from drawbot.geometry import Pose
from drawbot.mapping.base import SurfacePath
from drawbot.planning.lean import (
    LEAN_RATE_RAD_PER_M,
    choose_leaned_roll,
    lean_directions,
    lean_poses,
    smooth_lean,
)
from drawbot.planning.penposes import pen_pose_sequence
from drawbot.planning.rolls import choose_roll

WALL_X_M = 0.55  # a wall facing the robot (normal -x), standing on the table


def test_smooth_lean_covers_the_need_within_the_cone_at_a_bounded_rate() -> None:
    arc = np.linspace(0.0, 0.08, 161)  # 0.5 mm apart
    need = np.where((arc > 0.02) & (arc < 0.025), np.radians(15.0), 0.0)
    need[100] = np.radians(50.0)  # beyond the cone: held at its edge
    lean = smooth_lean(need, arc, np.radians(30.0))
    assert np.all(lean >= np.minimum(need, np.radians(30.0)) - 1e-12)
    assert lean.max() == pytest.approx(np.radians(30.0))
    rate = np.abs(np.diff(lean)) / np.diff(arc)
    assert rate.max() <= LEAN_RATE_RAD_PER_M * (1 + 1e-9)
    # zero beyond the dilation and the ramp (15 deg at 2 deg/mm: 7.5 mm, plus 3 mm)
    assert np.all(lean[arc < 0.02 - 0.0106] == 0.0)
    assert np.all(lean[(arc > 0.025 + 0.0106) & (arc < 0.05 - 0.0181)] == 0.0)
    assert np.all(lean[arc > 0.05 + 0.0181] == 0.0)
    assert np.all(smooth_lean(np.zeros_like(arc), arc, np.radians(30.0)) == 0.0)


def test_lean_directions_rise_off_a_wall_and_face_the_base_on_a_top() -> None:
    normals = np.array([[-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -0.6, -0.8]])
    tips = np.array([[0.5, 0.0, 0.05], [0.5, 0.2, 0.1], [0.4, 0.1, 0.02]])
    d = lean_directions(normals, tips)
    assert np.allclose(np.linalg.norm(d, axis=1), 1.0)
    assert np.allclose(np.sum(d * normals, axis=1), 0.0, atol=1e-12)
    assert d[0] @ [0.0, 0.0, 1.0] > 0.97  # a wall: the cap goes up (a little toward the base)
    to_base = -tips[1, :2] / np.linalg.norm(tips[1, :2])
    assert np.allclose(d[1, :2], to_base) and abs(d[1, 2]) < 1e-12  # a top: toward the base
    assert d[2, 2] > 0.5  # an underside: still up, away from the table


def test_lean_poses_lean_by_the_angle_keep_the_roll_and_put_the_rim_on_the_point() -> None:
    path = SurfacePath(np.array([[0.0, y, 0.05] for y in np.linspace(0, 0.02, 5)]),
                       np.tile([-1.0, 0.0, 0.0], (5, 1)))
    seq = pen_pose_sequence(path, Pose([WALL_X_M, 0.0, 0.0]))
    T = seq.T_world_pen
    d = lean_directions(seq.axes, seq.tips_m)
    lean = np.radians([0.0, 1.0, 10.0, 20.0, 30.0])
    flat, rho = 0.0001, 0.001
    L = lean_poses(T, lean, d, (flat, rho))
    assert np.array_equal(L[0], T[0])  # no lean: the very pose
    cos = np.clip(np.sum(L[:, :3, 2] * T[:, :3, 2], axis=1), -1, 1)
    assert np.allclose(np.arccos(cos), lean, atol=1e-9)
    # the roll is kept: the leaned x stays the upright x turned about n x d
    for k in range(1, 5):
        assert np.degrees(np.arccos(np.clip(L[k, :3, 0] @ T[k, :3, 0], -1, 1))) <= np.degrees(lean[k]) + 1e-6
    # past the rim ramp the apex's lowest point (the flat's rim, rho up the axis, less rho
    # along the normal) is the stroke point, and the lowest of the rounded flat's points
    for k in (2, 3, 4):
        a, n = L[k, :3, 2], T[k, :3, 2]
        down = -n + (n @ a) * a  # the disc's direction most against the normal
        low = L[k, :3, 3] + rho * a + flat * down / np.linalg.norm(down) - rho * n
        assert np.linalg.norm(low - T[k, :3, 3]) < 1e-9
        u, v = np.cross(a, [0.0, 1.0, 0.0]), [0.0, 1.0, 0.0]
        ring = [L[k, :3, 3] + rho * a + flat * (np.cos(t) * u + np.sin(t) * np.asarray(v)) - rho * n
                for t in np.linspace(0, 2 * np.pi, 73)]
        assert min(float(p @ n) for p in ring) >= float(low @ n) - 1e-12


# ---- a stroke next to the table ------------------------------------------------------------
# The "arm" is the TCP pose itself (q = position and rotation vector, a 7th joint idle): IK
# always answers, a joint jump is a jump of the TCP pose; the hand is points about the TCP.

PEN_TCP_M = 0.09  # the TCP this far up the pen from its tip
HAND = np.array([[x, y, z] for x in (-0.10, 0.0, 0.10) for y in (-0.035, 0.0, 0.035)
                 for z in (-0.06, -0.03, 0.0)])  # hand points, TCP frame (z toward the pen tip)
LIMITS = (np.full(7, -10.0), np.full(7, 10.0))


def _grip() -> Pose:
    """T_pen_tcp: the TCP up the pen, its z along the pen toward the tip."""
    return Pose.from_matrix(np.array([[1.0, 0, 0, 0], [0, -1.0, 0, 0], [0, 0, -1.0, PEN_TCP_M], [0, 0, 0, 1]]))


def _ik(T: Pose, seed: np.ndarray) -> np.ndarray:
    return np.concatenate([T.position, T.rotation.as_rotvec(), [0.0]])


def _collisions(q: np.ndarray) -> list[str]:
    R = Rotation.from_rotvec(q[3:6]).as_matrix()
    z = (R @ HAND.T).T[:, 2] + q[2]
    return ["panda_hand vs table"] if z.min() < 0.0 else []


def test_a_stroke_by_the_table_no_roll_draws_upright_is_drawn_leaning() -> None:
    z = np.linspace(0.012, 0.09, 40)  # up a wall facing the robot, from 12 mm above the table
    path = SurfacePath(np.column_stack([np.zeros_like(z), np.zeros_like(z), z]), np.tile([-1.0, 0.0, 0.0], (40, 1)))
    seq = pen_pose_sequence(path, Pose([0.6, 0.0, 0.0]))
    args = (seq, 0, _grip(), np.zeros(7), _ik, _ik, _collisions, *LIMITS, "black")
    with pytest.raises(PlanningFailed, match="hand vs table"):
        choose_roll(*args)
    with pytest.raises(PlanningFailed, match="hand vs table"):
        choose_leaned_roll(*args, max_lean_rad=0.0)
    with pytest.raises(PlanningFailed, match="leaning up to 5 deg"):
        choose_leaned_roll(*args, max_lean_rad=np.radians(5.0))
    poses = choose_leaned_roll(*args, max_lean_rad=np.radians(30.0), tip_radii_m=(0.0001, 0.001))
    lean_deg = np.degrees(poses.lean_rad)
    # the hand is 35 mm across its thinner side: 12 mm above the table it needs the TCP
    # raised by 23 mm, 90 mm up the pen: asin(23 / 90) = 14.8 deg, so the ladder's 15 deg
    assert lean_deg.max() == pytest.approx(15.0, abs=1e-6)
    assert lean_deg[-1] == pytest.approx(0.0, abs=1e-6)  # 78 mm up the wall the pen stands upright
    assert np.allclose(poses.normals, [-1.0, 0.0, 0.0])
    for T in poses.T_world_pen:  # every pose, not only the checked samples: the hand above the table
        assert not _collisions(_ik(Pose.from_matrix(T) @ _grip(), np.zeros(7)))
