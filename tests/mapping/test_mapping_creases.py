"""A point on each side of a crease the mapped stroke crosses."""

from __future__ import annotations

import numpy as np
import trimesh

from drawbot.mapping.base import SurfacePath
from drawbot.mapping.creases import CREASE_SIDE_M, sharpen_path
from drawbot.surfaces import MeshSurface


def _box() -> MeshSurface:
    m = trimesh.creation.box(extents=(0.04, 0.04, 0.04))
    return MeshSurface(m.vertices, m.faces, name="box")


def test_a_stroke_over_a_box_edge_gets_a_point_each_side_of_it() -> None:
    surface = _box()
    # Over the top edge at x = 0.02: 1 mm steps, the edge 0.3 mm past the third point.
    s = np.arange(-3.7, 3.0, 1.0) * 1e-3
    pts = np.array([[0.02, 0.0, 0.02 + v] if v < 0 else [0.02 - v, 0.0, 0.02] for v in s])
    path = SurfacePath(pts, surface.project(pts).normals)
    out = sharpen_path(path, surface)
    assert len(out) == len(path) + 2
    k = 4  # the points inserted after the fourth
    np.testing.assert_allclose(out.normals[k], [1.0, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(out.normals[k + 1], [0.0, 0.0, 1.0], atol=1e-9)
    assert np.linalg.norm(out.points_m[k] - [0.02, 0.0, 0.02]) < 1.5 * CREASE_SIDE_M
    assert np.linalg.norm(out.points_m[k + 1] - [0.02, 0.0, 0.02]) < 1.5 * CREASE_SIDE_M
    assert abs(out.length_m - path.length_m) < 1e-3  # the corner is no longer cut: a little longer
    np.testing.assert_allclose(surface.project(out.points_m).distance_m, 0.0, atol=1e-9)


def test_a_path_on_one_face_is_kept() -> None:
    surface = _box()
    pts = np.array([[0.02, y, 0.0] for y in np.arange(-0.01, 0.01, 0.001)])
    path = SurfacePath(pts, surface.project(pts).normals)
    assert sharpen_path(path, surface) is path
