"""crop_near_pen: the points near a pen's axis, from a cloud of the whole scene."""

from __future__ import annotations

import numpy as np

from drawbot.config.scene import PenSpec
from drawbot.geometry.pose import Pose
from drawbot.perception.cloud import PointCloud
from drawbot.perception.inhand import crop_near_pen


def test_crop_keeps_exactly_the_points_of_the_capsule_in_their_order() -> None:
    """Against the test written out on every point: a tilted pen in a cloud of 200k points."""
    rng = np.random.default_rng(3)
    spec = PenSpec("black")
    T = Pose((0.45, -0.1, 0.3), (0.2, -0.3, 0.1, 0.927))
    T = Pose(T.position, T.quaternion / np.linalg.norm(T.quaternion))
    scene = rng.uniform([0.2, -0.4, 0.0], [0.7, 0.2, 0.6], (200_000, 3))
    along = T.apply(np.c_[rng.normal(0, 0.01, (5000, 2)), rng.uniform(-0.02, spec.length + 0.02, 5000)])
    cloud = PointCloud(np.vstack([scene, along]), rng.random((205_000, 3)))
    radius, margin = 0.012, 0.006
    local = T.inverse().apply(cloud.points)
    want = (np.linalg.norm(local[:, :2], axis=1) < radius) & (local[:, 2] > -margin) \
        & (local[:, 2] < spec.length + margin)
    got = crop_near_pen(cloud, spec, T, radius, margin)
    assert 1000 < want.sum() < 5000
    assert np.array_equal(got.points, cloud.points[want]) and np.array_equal(got.colours, cloud.colours[want])
