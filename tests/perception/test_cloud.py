"""PointCloud: validated shapes, cropping, and the Open3D hand-off."""

from __future__ import annotations

import numpy as np
import pytest

from drawbot.geometry.pose import Pose
from drawbot.perception.cloud import PointCloud


def test_crop_keeps_the_points_inside_the_box_with_their_colours() -> None:
    rng = np.random.default_rng(0)
    pts = rng.uniform(-1, 1, (1000, 3))
    cloud = PointCloud(pts, rng.uniform(0, 1, (1000, 3)), Pose((0, 0, 1)))
    inside = cloud.crop([-0.5, -0.5, 0.0], [0.5, 0.5, 1.0])
    mask = np.all((pts >= [-0.5, -0.5, 0.0]) & (pts <= [0.5, 0.5, 1.0]), axis=1)
    np.testing.assert_array_equal(inside.points, pts[mask])
    np.testing.assert_array_equal(inside.colours, cloud.colours[mask])
    assert inside.T_world_camera is cloud.T_world_camera
    assert len(cloud.crop([2, 2, 2], [3, 3, 3])) == 0


def test_bad_shapes_are_rejected_and_arrays_are_read_only() -> None:
    with pytest.raises(ValueError, match=r"points must have shape \(N, 3\)"):
        PointCloud(np.zeros((5, 2)))
    with pytest.raises(ValueError, match="colours must have shape"):
        PointCloud(np.zeros((5, 3)), np.zeros((4, 3)))
    cloud = PointCloud(np.zeros((2, 3)))
    assert not cloud.points.flags.writeable
    assert len(PointCloud([])) == 0


def test_to_open3d_carries_points_and_colours() -> None:
    pts = np.arange(12, dtype=float).reshape(4, 3)
    o3d_cloud = PointCloud(pts, np.full((4, 3), 0.25)).to_open3d()
    np.testing.assert_array_equal(np.asarray(o3d_cloud.points), pts)
    np.testing.assert_array_equal(np.asarray(o3d_cloud.colors), 0.25)
