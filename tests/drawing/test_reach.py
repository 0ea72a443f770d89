"""Whether a pen reaches an artwork's footprint, and where the corpus places an artwork so it
does (no simulator: meshes and rays)."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from drawbot.bench.placement import TABLE_CLEARANCE_M, place_anchor
from drawbot.drawing.reach import (
    BELOW_HORIZONTAL_RAD,
    down_facing_problem,
    footprint_normals,
    page_points,
    pen_blocked,
)
from drawbot.strokes import ops, shapes
from drawbot.strokes.model import Drawing
from drawbot.surfaces import MeshSurface

TOWARD = np.array([-1.0, 0.0, 0.0])  # the robot's side: -x
CONE = np.radians(30.0)


def _circle(size_m: float) -> Drawing:
    return ops.fit(Drawing.single([shapes.circle(0.5 * size_m)], name="circle"), size_m)


def _lying_cylinder(radius: float = 0.02, length: float = 0.12) -> MeshSurface:
    """A cylinder lying along y on the table (its lowest line at z = 0)."""
    m = trimesh.creation.cylinder(radius=radius, height=length, sections=96)
    m.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1.0, 0.0, 0.0]))
    m.apply_translation([0.0, 0.0, radius])
    return MeshSurface(m.vertices, m.faces, name="lying")


def test_footprint_normals_see_the_underside_of_a_lying_cylinder() -> None:
    surface, r = _lying_cylinder(), 0.02
    drawing = _circle(0.02)
    low = footprint_normals(surface, 0.012, TOWARD, page_points(drawing), 0.15)
    assert low is not None and len(low.elevation_rad) == len(page_points(drawing))
    elevation, at = low.lowest
    assert 0.001 < at < 0.005  # near the circle's bottom, 2 mm above the table (the page laid on the tangent plane)
    assert np.degrees(elevation) == pytest.approx(np.degrees(np.arcsin((at - r) / r)), abs=2.0)
    problem = down_facing_problem(low, CONE)
    assert problem.startswith("pen cannot reach: normal elevation -") and f"at height {at * 1e3:.0f} mm" in problem
    high = footprint_normals(surface, 0.028, TOWARD, page_points(drawing), 0.15)
    assert high is not None and down_facing_problem(high, CONE) == ""
    # past the cone by less than BELOW_HORIZONTAL_RAD (the pen a little below horizontal) is not
    # refused, past it by more is
    dot = page_points(_circle(0.002))
    for past, refused in ((0.5, False), (1.5, True)):
        elevation = CONE + past * BELOW_HORIZONTAL_RAD
        seen = footprint_normals(surface, r * (1.0 - np.sin(elevation)) + 0.001, TOWARD, dot, 0.15)
        assert seen is not None and bool(down_facing_problem(seen, CONE)) is refused, past


def test_the_anchor_moves_up_to_the_nearest_reachable_height_and_stays_where_it_is_reachable() -> None:
    lying = _lying_cylinder()
    drawing = _circle(0.016)
    placed = place_anchor(lying, 0.012, TOWARD, drawing, CONE)
    assert placed.reachable and placed.moved and placed.placed_m > placed.drawn_m
    # the first height whose footprint faces no more than 30 deg down: its bottom where sin(e) = -1/2
    bottom = placed.placed_m - 0.008
    assert bottom >= TABLE_CLEARANCE_M - 1e-9 and bottom >= 0.02 * (1 - np.sin(CONE)) - 0.0015
    assert np.degrees(placed.lowest[0]) >= -30.0
    assert place_anchor(lying, placed.placed_m - 0.001, TOWARD, drawing, CONE).placed_m == placed.placed_m
    assert "->" in placed.describe()
    standing = trimesh.creation.cylinder(radius=0.04, height=0.1, sections=96)
    standing.apply_translation([0.0, 0.0, 0.05])
    wall = MeshSurface(standing.vertices, standing.faces, name="standing")
    kept = place_anchor(wall, 0.03, TOWARD, drawing, CONE)
    assert kept.reachable and not kept.moved and "reachable" in kept.describe()
    too_big = place_anchor(lying, 0.02, TOWARD, _circle(0.035), CONE)  # taller than the object
    assert not too_big.reachable and too_big.placed_m == 0.02 and "kept" in too_big.describe()


def test_a_pen_does_not_fit_in_a_notch_under_an_overhang() -> None:
    """A wall facing -x with a ledge 8 mm above a point and 40 mm out: no pen along the
    normal or leaned up to 30 deg stands there; below the ledge's reach, and on the open
    wall above it, one does."""
    from drawbot.config.scene import PenSpec

    wall = trimesh.creation.box(extents=(0.04, 0.1, 0.1), transform=trimesh.transformations.translation_matrix(
        (0.02, 0.0, 0.05)))
    ledge = trimesh.creation.box(extents=(0.04, 0.1, 0.01), transform=trimesh.transformations.translation_matrix(
        (-0.02, 0.0, 0.035)))
    m = trimesh.util.concatenate([wall, ledge])
    surface = MeshSurface(m.vertices, m.faces, name="ledge")
    pen = PenSpec(name="black")
    points = np.array([[0.0, 0.0, 0.022], [0.0, 0.0, 0.06], [0.0, 0.0, 0.005]])
    normals = np.tile([-1.0, 0.0, 0.0], (3, 1))
    blocked = pen_blocked(surface, points, normals, pen, CONE)
    assert blocked.tolist() == [True, False, False]
    # without the cone (the pen along the normal only), the point 25 mm under the ledge is blocked too
    assert pen_blocked(surface, points[2:], normals[2:], pen, 0.0).tolist() == [False]


def test_the_hand_holding_the_pen_keeps_clear_of_the_table_and_the_object() -> None:
    """A pen along the normal of a wall facing -x: a hand holding it 45 mm up (palm up, its
    fingers 7.2 mm under the axis) clears the table from a point 11 mm up, not from 8 mm; leaned
    30 deg up it clears from 8 mm too, held 80 mm up (held 45 mm up, the palm tilted toward
    the wall meets it). Under a ledge 40 mm out a hand holding the pen 45 mm up meets
    the ledge; one holding it at the cap (118 mm) reaches beyond it."""
    from drawbot.drawing.reach import HAND_TABLE_CLEARANCE_M, hand_clear

    wall = trimesh.creation.box(extents=(0.04, 0.1, 0.1), transform=trimesh.transformations.translation_matrix(
        (0.02, 0.0, 0.05)))
    surface = MeshSurface(wall.vertices, wall.faces, name="wall")
    a, up = np.array([-1.0, 0.0, 0.0]), np.radians(30.0)
    assert 0.0072 + HAND_TABLE_CLEARANCE_M < 0.011
    assert hand_clear(surface, np.array([0.0, 0.0, 0.011]), a, 0.045)
    assert not hand_clear(surface, np.array([0.0, 0.0, 0.008]), a, 0.045)
    leaned = np.array([-np.cos(up), 0.0, np.sin(up)])
    assert hand_clear(surface, np.array([0.0, 0.0, 0.008]), leaned, 0.08)
    assert not hand_clear(surface, np.array([0.0, 0.0, 0.008]), leaned, 0.045)  # palm up, it meets the wall
    ledge = trimesh.creation.box(extents=(0.04, 0.1, 0.01), transform=trimesh.transformations.translation_matrix(
        (-0.02, 0.0, 0.075)))
    m = trimesh.util.concatenate([wall, ledge])
    shelf = MeshSurface(m.vertices, m.faces, name="shelf")
    assert not hand_clear(shelf, np.array([0.0, 0.0, 0.055]), a, 0.045)  # the palm reaches 64 mm up
    assert hand_clear(shelf, np.array([0.0, 0.0, 0.055]), a, 0.118)  # held at the cap, beyond the ledge


def test_a_footprint_off_the_face_or_on_a_side_on_face_is_not_reachable() -> None:
    """A plate turned 20 deg off the anchor ray is met side-on (70 deg from its normal), and a
    circle wider than a face facing the robot runs off it: neither is reachable."""
    from drawbot.bench.placement import MAX_INCIDENCE_RAD, reachable

    block = trimesh.creation.box(extents=(0.04, 0.02, 0.1), transform=trimesh.transformations.translation_matrix(
        (0.0, 0.0, 0.05)))
    surface = MeshSurface(block.vertices, block.faces, name="block")
    small, wide = _circle(0.012), _circle(0.03)
    head_on = footprint_normals(surface, 0.05, TOWARD, page_points(small), 0.12)
    assert head_on is not None and head_on.complete and head_on.incidence_rad < 1e-6
    assert reachable(head_on, 0.05, 0.012, 0.1, CONE)
    off = footprint_normals(surface, 0.05, TOWARD, page_points(wide), 0.12)
    assert off is not None and not off.complete and not reachable(off, 0.05, 0.03, 0.1, CONE)
    slant = trimesh.creation.box(extents=(0.06, 0.004, 0.1))  # a plate 20 deg off the ray: hit side-on
    slant.apply_transform(trimesh.transformations.rotation_matrix(np.radians(20.0), [0.0, 0.0, 1.0]))
    slant.apply_translation([0.0, 0.0, 0.05])
    grazed = MeshSurface(slant.vertices, slant.faces, name="slant")
    side = footprint_normals(grazed, 0.05, TOWARD, page_points(small), 0.12)
    assert side is not None and side.incidence_rad > MAX_INCIDENCE_RAD
    assert not reachable(side, 0.05, 0.012, 0.1, CONE)


def test_an_anchor_with_no_reachable_height_facing_the_robot_turns_to_a_side_that_has_one() -> None:
    """The plate 20 deg off the anchor ray is side-on at every height from the robot's side;
    turned 15 deg the other way its face is met 55 deg from its normal: reachable there."""
    from drawbot.bench.placement import AZIMUTH_LADDER_RAD

    slant = trimesh.creation.box(extents=(0.06, 0.004, 0.1))
    slant.apply_transform(trimesh.transformations.rotation_matrix(np.radians(20.0), [0.0, 0.0, 1.0]))
    slant.apply_translation([0.0, 0.0, 0.05])
    plate, small = MeshSurface(slant.vertices, slant.faces, name="slant"), _circle(0.012)
    assert not place_anchor(plate, 0.05, TOWARD, small, CONE).reachable
    turned = place_anchor(plate, 0.05, TOWARD, small, CONE, azimuths_rad=AZIMUTH_LADDER_RAD)
    assert turned.reachable and np.degrees(turned.azimuth_rad) == pytest.approx(-15.0)
    assert turned.moved and "-15 deg off the robot's" in turned.describe()
