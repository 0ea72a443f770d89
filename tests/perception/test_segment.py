"""Scene segmentation on synthetic clouds: plane removal, DBSCAN clusters, bad input, empty areas."""

from __future__ import annotations

import numpy as np
import pytest

from drawbot.config.scene import PenSpec
from drawbot.errors import PerceptionError
from drawbot.geometry.pose import Pose
from drawbot.perception.cloud import PointCloud
from drawbot.perception.rack import RackLayout, detect_rack_pens
from drawbot.perception.segment import clusters, fit_plane, valid_points
from drawbot.perception.target import TargetArea, in_image, target_segment


def _scene(seed: int = 0) -> tuple[PointCloud, list[np.ndarray]]:
    """A 1 m table at z = 0 (1 mm grid, 0.5 mm noise) with three boxes standing on it."""
    rng = np.random.default_rng(seed)
    g = np.arange(0.0, 1.0, 0.002)
    x, y = np.meshgrid(g, g)
    table = np.column_stack([x.ravel(), y.ravel(), rng.normal(0, 0.0005, x.size)])
    centres = [np.array([0.2, 0.2]), np.array([0.5, 0.7]), np.array([0.8, 0.3])]
    boxes = []
    for c in centres:
        top = np.column_stack([rng.uniform(-0.02, 0.02, (3000, 2)) + c, np.full(3000, 0.05)])
        boxes.append(top)
    pts = np.vstack([table] + boxes)
    return PointCloud(pts, np.full_like(pts, 0.5), Pose((0.5, 0.5, 1.0))), centres


def test_the_table_plane_is_found_and_the_objects_come_out_as_clusters() -> None:
    cloud, centres = _scene()
    plane = fit_plane(cloud.points)
    assert abs(plane.normal[2]) > 0.9999 and abs(plane.d) < 2e-4
    above = cloud.select(plane.height(cloud.points) > 0.005)
    segs = clusters(above)
    assert len(segs) == 3
    found = sorted(tuple(np.round(s.centroid[:2], 2)) for s in segs)
    assert found == sorted(tuple(np.round(c, 2)) for c in centres)


def test_empty_or_nan_clouds_raise_naming_the_area() -> None:
    with pytest.raises(PerceptionError, match="scene: the point cloud is empty"):
        valid_points(PointCloud(np.zeros((0, 3))))
    with pytest.raises(PerceptionError, match="all 10 points .* NaN"):
        valid_points(PointCloud(np.full((10, 3), np.nan)))
    cloud, _ = _scene()
    mixed = PointCloud(np.vstack([cloud.points, np.full((5, 3), np.nan)]))
    assert len(valid_points(mixed)) == len(cloud)
    with pytest.raises(PerceptionError, match="table: no dominant plane"):
        fit_plane(np.random.default_rng(0).uniform(-1, 1, (2000, 3)))


def test_an_empty_rack_reports_every_pen_missing_and_an_empty_area_no_target() -> None:
    cloud, _ = _scene()
    plane = fit_plane(cloud.points)
    pens = (
        PenSpec(name="red", colour=(0.9, 0.1, 0.1, 1.0)),
        PenSpec(name="blue", colour=(0.1, 0.1, 0.9, 1.0)),
    )
    slots = (Pose((0.35, 0.45, 0.01)), Pose((0.41, 0.45, 0.01)))
    layout = RackLayout(Pose((0.38, 0.45, 0.0)), (0.06, 0.02), 0.07, 0.06, slots, pens)
    det = detect_rack_pens(cloud, plane, layout)
    assert det.pens == {}
    assert det.failures["red"].startswith("pen 'red' in slot 0: missing")
    assert det.failures["blue"].startswith("pen 'blue' in slot 1: missing")
    with pytest.raises(
        PerceptionError, match=r"target area \(within 50 mm of \(0.350, 0.450\) m\): no object"
    ):
        target_segment(cloud, plane, TargetArea((0.35, 0.45), radius_m=0.05), layout)


def test_in_image_tells_points_in_and_out_of_view() -> None:
    T = Pose((0.0, 0.0, 1.0), (1.0, 0.0, 0.0, 0.0))  # looking straight down
    assert in_image((0.0, 0.0, 0.0), T, 500, 500, 320, 240, 640, 480)
    assert not in_image((2.0, 0.0, 0.0), T, 500, 500, 320, 240, 640, 480)
    assert not in_image((0.0, 0.0, 2.0), T, 500, 500, 320, 240, 640, 480)  # behind the camera
