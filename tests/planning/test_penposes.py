"""Pen-pose sequences: the tip on the stroke, the axis along the normal, bounded SLERP steps."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from drawbot.errors import PlanningFailed
from drawbot.geometry import Pose
from drawbot.mapping.base import SurfacePath
from drawbot.planning.keyposes import inspection_pen_poses
from drawbot.planning.penposes import facing_angle_rad, pen_pose_sequence, pen_up_transition


def _arc(n: int = 40, radius: float = 0.04, span: float = np.radians(90.0)) -> SurfacePath:
    """An arc around a cylinder's axis (x): points on the surface, normals outward."""
    t = np.linspace(-span / 2, span / 2, n)
    normals = np.column_stack([np.zeros(n), np.sin(t), np.cos(t)])
    return SurfacePath(normals * radius, normals)


def test_tip_on_the_stroke_and_axis_along_the_normal() -> None:
    path = _arc()
    T_ws = Pose((0.5, -0.1, 0.05), Rotation.from_euler("z", 30, degrees=True).as_quat())
    seq = pen_pose_sequence(path, T_ws)
    src = ~seq.slerped
    np.testing.assert_allclose(seq.tips_m[src], T_ws.apply(path.points_m), atol=1e-12)
    n_world = T_ws.rotation.apply(np.array(path.normals))
    cos = np.einsum("ij,ij->i", seq.axes[src], n_world)
    assert np.degrees(np.arccos(np.clip(cos, -1, 1))).max() < 1e-6
    R = seq.T_world_pen[:, :3, :3]
    np.testing.assert_allclose(R @ np.transpose(R, (0, 2, 1)), np.broadcast_to(np.eye(3), R.shape), atol=1e-9)


def test_slerp_bounds_the_angular_step() -> None:
    path = _arc(n=10)  # 10 degrees between points
    seq = pen_pose_sequence(path, max_step_rad=np.radians(2.0))
    assert seq.max_angular_step_rad() <= np.radians(2.0) + 1e-9
    assert len(seq) > len(path) and seq.slerped.sum() == len(seq) - len(path)
    ins = seq.slerped
    assert np.all(np.linalg.norm(seq.axes[ins], axis=1) > 0.999)


def test_tilt_turns_the_axis_off_the_normal() -> None:
    seq = pen_pose_sequence(_arc(), tilt_rad=np.radians(15.0))
    path = _arc()
    cos = np.einsum("ij,ij->i", seq.axes[~seq.slerped], path.normals)
    np.testing.assert_allclose(np.degrees(np.arccos(cos)), 15.0, atol=1e-6)


def test_roll_turns_about_the_pen_axis_only() -> None:
    seq = pen_pose_sequence(_arc())
    T = seq.rolled(np.radians(25.0))
    np.testing.assert_allclose(T[:, :3, 2], seq.axes, atol=1e-12)
    np.testing.assert_allclose(T[:, :3, 3], seq.tips_m, atol=1e-12)
    cos = np.einsum("ij,ij->i", T[:, :3, 0], seq.T_world_pen[:, :3, 0])
    np.testing.assert_allclose(cos, np.cos(np.radians(25.0)), atol=1e-9)


def test_pen_up_lifts_along_the_axis() -> None:
    seq = pen_pose_sequence(_arc())
    tr = pen_up_transition(seq.T_world_pen[-1], seq.T_world_pen[0], lift_m=0.02)
    np.testing.assert_allclose(tr.T_lift[:3, 3] - tr.T_end[:3, 3], 0.02 * seq.axes[-1], atol=1e-12)
    np.testing.assert_allclose(tr.T_above[:3, 3] - tr.T_start[:3, 3], 0.02 * seq.axes[0], atol=1e-12)
    with pytest.raises(ValueError, match="lift_m"):
        pen_up_transition(tr.T_end, tr.T_start, lift_m=0.0)


def test_bad_strokes_fail_with_a_reason() -> None:
    with pytest.raises(PlanningFailed, match="no points"):
        pen_pose_sequence(SurfacePath(np.zeros((0, 3)), np.zeros((0, 3))))
    with pytest.raises(PlanningFailed, match="zero normal at point 1"):
        pen_pose_sequence(SurfacePath(np.zeros((3, 3)), np.array([[0, 0, 1.0], [0, 0, 0], [0, 0, 1]])))


def test_facing_angle_tells_a_surface_facing_away() -> None:
    side = SurfacePath(np.array([[0.5, 0.0, 0.05], [0.5, 0.01, 0.05]]), np.array([[-1.0, 0, 0], [-1.0, 0, 0]]))
    away = SurfacePath(side.points_m, -np.array(side.normals))
    assert facing_angle_rad(pen_pose_sequence(side)) < np.radians(1.0)
    assert facing_angle_rad(pen_pose_sequence(away)) > np.radians(179.0)


def test_inspection_poses_hold_the_pen_level_around_the_centre() -> None:
    poses = inspection_pen_poses((0.45, 0.05, 0.4), n=4, pen_length_m=0.14)
    for T in poses:
        assert abs(T.R[2, 2]) < 1e-12  # the axis is level
        np.testing.assert_allclose(T.apply([0.0, 0.0, 0.07]), (0.45, 0.05, 0.4), atol=1e-12)
