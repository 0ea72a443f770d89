"""Where an artwork is anchored on a target, and the bound on what a target can hold."""

from __future__ import annotations

import numpy as np
import trimesh

from drawbot.drawing.fit import facing_anchor
from drawbot.surfaces import MeshSurface


def _surface(*boxes: trimesh.Trimesh) -> MeshSurface:
    m = trimesh.util.concatenate(list(boxes))
    return MeshSurface(m.vertices, m.faces, name="parts")


def _box(extents: tuple[float, float, float], centre: tuple[float, float, float]) -> trimesh.Trimesh:
    return trimesh.creation.box(extents=extents, transform=trimesh.transformations.translation_matrix(centre))


def test_an_anchor_on_the_axis_is_the_plain_ray_hit() -> None:
    surface = _surface(_box((0.06, 0.06, 0.1), (0.0, 0.0, 0.05)))
    anchor = facing_anchor(surface, np.array([0.0, 0.0, 0.03]), np.array([-1.0, 0.0, 0.0]), 0.13)
    assert anchor is not None
    np.testing.assert_allclose(anchor, [-0.03, 0.0, 0.03], atol=1e-6)


def test_a_target_with_nothing_on_its_axis_is_anchored_on_the_part_nearest_it() -> None:
    # Two legs, 25 and 40 mm off the axis, joined only above 60 mm: at 30 mm the axis is empty.
    near = _box((0.03, 0.02, 0.06), (0.0, 0.025, 0.03))
    far = _box((0.03, 0.02, 0.06), (0.0, -0.040, 0.03))
    top = _box((0.03, 0.09, 0.02), (0.0, -0.005, 0.07))
    surface = _surface(near, far, top)
    toward = np.array([-1.0, 0.0, 0.0])
    anchor = facing_anchor(surface, np.array([0.0, 0.0, 0.03]), toward, 0.12)
    assert anchor is not None
    assert abs(anchor[0] + 0.015) < 1e-6 and abs(anchor[2] - 0.03) < 1e-6  # on the near leg's face
    assert 0.015 - 1e-9 <= anchor[1] <= 0.019  # the ray nearest the axis that hits the near leg
    assert facing_anchor(surface, np.array([0.0, 0.0, 0.2]), toward, 0.12) is None  # above the target
