"""Culling: arm links far from a mesh target have their collision pair with it off, and any
link that could touch it before the next check has it on. Ground truth from PyBullet's
closest points (which ignore the pair filter)."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pybullet as p
import pytest
import trimesh

from drawbot.config.scene import FaultsConfig, SceneConfig, TargetSpec
from sim.panda import HAND_LINK, TCP_LINK
from sim.plant import Plant


@pytest.fixture(scope="module")
def plant() -> Iterator[Plant]:
    pl = Plant(SceneConfig(target=TargetSpec(shape="bunny", position=(0.55, -0.12))), FaultsConfig())
    yield pl
    pl.close()


def _hand_over_target(pl: Plant, height_m: float) -> None:
    """Teleport the arm so that the gripper points down ``height_m`` above the bunny's top."""
    world = pl.T_world_target.apply(pl.target.mesh.vertices)
    top = world[np.argmax(world[:, 2])] + np.array([0.0, 0.0, height_m])
    down = p.getQuaternionFromEuler([np.pi, 0.0, 0.0])
    c, arm = pl.client, pl.panda.body
    for _ in range(3):  # IK from the last answer converges in a few rounds
        q = p.calculateInverseKinematics(arm, TCP_LINK, top.tolist(), down, maxNumIterations=200,
                                         physicsClientId=c)
        pl.panda.set_q(np.asarray(q[:7]))


def _true_gap(pl: Plant, link: int) -> float:
    pts = p.getClosestPoints(pl.panda.body, pl.target.body_id, 1.0, linkIndexA=link, physicsClientId=pl.client)
    return min((cp[8] for cp in pts), default=1.0)


def test_far_links_are_culled_and_a_link_at_the_target_is_not(plant: Plant) -> None:
    cull = plant.culling
    assert cull is not None
    _hand_over_target(plant, 0.25)
    cull.update()
    assert _true_gap(plant, HAND_LINK) > 0.1
    assert HAND_LINK in cull.culled()
    assert cull.next_step > plant.steps + 2  # nothing near: the next check can wait
    # The hand pressed into the bunny's top: its pair is on, and PyBullet sees the contact.
    _hand_over_target(plant, -0.05)  # the fingers reach 40 mm below the hand
    cull.update()
    assert _true_gap(plant, HAND_LINK) < 0.0
    assert cull.enabled[HAND_LINK]
    p.performCollisionDetection(physicsClientId=plant.client)
    assert p.getContactPoints(plant.panda.body, plant.target.body_id, linkIndexA=HAND_LINK,
                              physicsClientId=plant.client)


@pytest.mark.parametrize("height_m", [0.12, 0.06, 0.03, 0.015, 0.008, 0.004])
def test_every_link_that_is_off_is_clear_of_the_target(plant: Plant, height_m: float) -> None:
    """At rest, a link may be off only if its true gap exceeds what it could travel before
    the next check (with the speed bound at zero: MAX_ACCEL over the interval)."""
    from sim.culling import MAX_ACCEL

    cull = plant.culling
    assert cull is not None
    _hand_over_target(plant, height_m)
    cull.update()
    assert cull.next_step == min(cull.due(link) for link in cull.links)
    for link in cull.culled():
        t = (cull.due(link) - plant.steps) * plant.dt  # until this link is looked at again
        assert _true_gap(plant, link) > 0.5 * MAX_ACCEL * t * t, (link, height_m)
    # A link within 1 mm of the bunny is always on.
    for link in cull.links:
        if _true_gap(plant, link) < 0.001:
            assert cull.enabled[link], (link, height_m)


def test_the_distance_grid_never_overstates_a_distance(plant: Plant) -> None:
    """A cell's value, less half its diagonal, is at most the true distance from any point it
    stands for to the surface points; points off the grid read a lower bound too."""
    import trimesh
    from scipy.spatial import cKDTree

    from sim.culling import GRID_STEP_M, POINT_SPACING_M

    cull = plant.culling
    assert cull is not None
    assert (cull.grid_step_m, cull.point_spacing_m) == (GRID_STEP_M, POINT_SPACING_M)  # the bunny is small
    mesh = plant.target.mesh
    v, _ = trimesh.remesh.subdivide_to_size(mesh.vertices, mesh.faces, max_edge=POINT_SPACING_M)
    rng = np.random.default_rng(0)
    centre = 0.5 * (mesh.vertices.min(axis=0) + mesh.vertices.max(axis=0))
    pts = np.vstack([centre + rng.uniform(-0.6, 0.6, size=(5000, 3)),  # inside and beyond the grid
                     centre + rng.uniform(-0.12, 0.12, size=(2000, 3))])  # near the bunny
    true, _ = cKDTree(v).query(pts)
    bound = cull._distances(pts) - 0.5 * np.sqrt(3.0) * GRID_STEP_M
    assert np.all(bound <= true + 1e-9)
    near = true < 0.1
    assert near.sum() > 100 and np.all(true[near] - bound[near] < 0.02)  # tight where it matters


def test_a_link_moving_onto_the_target_is_switched_on_before_it_touches(plant: Plant) -> None:
    """The plant's own schedule (each link checked when it could have closed its distance, the
    links due soon with it): the hand driven from 30 mm above the bunny down into it at
    position control never touches it with its pair off, and what ends up touching has it on."""
    cull = plant.culling
    assert cull is not None
    _hand_over_target(plant, 0.03)
    q_above = plant.panda.q().copy()
    _hand_over_target(plant, -0.03)
    q_into = plant.panda.q().copy()
    plant.panda.set_q(q_above)
    plant.command_arm(q_into)
    cull.update()
    checked = set()
    for _ in range(240):
        plant.step(1)
        checked.add(cull.next_step)
        for link in cull.culled():
            assert _true_gap(plant, link) > 0.0, (link, plant.steps)
    touching = [link for link in cull.links if _true_gap(plant, link) < 0.001]
    assert touching and all(cull.enabled[link] for link in touching)
    assert len(checked) > 10  # the links near the bunny were looked at again and again


@pytest.mark.parametrize("side_m", [0.1, 100.0])
def test_the_distance_grid_of_a_target_of_any_size_is_a_lower_bound(side_m: float) -> None:
    """A cube of any size gets a grid (a 100 mm cube read as metres, 100 m, stopped subdivision
    with "max_iter exceeded"); a larger one coarser cells and points, within the caps. A cell's
    value less the spacing and half its diagonal never exceeds the exact distance to the cube."""
    import trimesh

    from drawbot.pen_model import TriangleMesh
    from sim.culling import GRID_STEP_M, MAX_GRID_CELLS, POINT_SPACING_M, distance_grid

    box = trimesh.creation.box(extents=(side_m,) * 3)
    grid = distance_grid(TriangleMesh(box.vertices, box.faces), reach=0.3)
    if side_m < 1.0:
        assert (grid.step_m, grid.spacing_m) == (GRID_STEP_M, POINT_SPACING_M)
    else:
        assert grid.step_m > GRID_STEP_M and grid.spacing_m > POINT_SPACING_M
    assert grid.values.size < 1.1 * MAX_GRID_CELLS
    rng = np.random.default_rng(1)
    idx = np.stack([rng.integers(0, n, 4000) for n in grid.values.shape], axis=1)
    centres = grid.lo_m + grid.step_m * idx
    h = 0.5 * side_m
    outside = np.linalg.norm(np.maximum(np.abs(centres) - h, 0.0), axis=1)
    inside = np.maximum(h - np.abs(centres).max(axis=1), 0.0)
    exact = np.where(outside > 0, outside, inside)
    bound = grid.values[tuple(idx.T)] - grid.spacing_m
    assert np.all(bound <= exact + 1e-9)


def _covered(points: np.ndarray, mesh: trimesh.Trimesh, spacing_m: float, n: int = 20000) -> float:
    """The largest distance from ``n`` random points of ``mesh``'s surface to ``points``, less ``spacing_m``."""
    from scipy.spatial import cKDTree

    samples, _ = trimesh.sample.sample_surface(mesh, n, seed=0)
    return float(cKDTree(points).query(samples)[0].max() - spacing_m)


def test_a_mesh_of_slivers_gets_a_bounded_cover_of_its_surface() -> None:
    """A CAD-style cylinder of 2000 sections, each side face split in four (16 k faces 25 mm by
    0.13 mm), would subdivide into millions of points: it gets at most the cap, and every point
    of its surface is within the spacing returned of one of them."""
    from sim.culling import bounded_surface_points

    cyl = trimesh.creation.cylinder(radius=0.04, height=0.1, sections=2000).subdivide()
    pts, spacing = bounded_surface_points(np.asarray(cyl.vertices), np.asarray(cyl.faces), 0.005, 20000)
    assert len(pts) <= 20000
    assert 0.005 < spacing < 0.012
    assert _covered(pts, cyl, spacing) <= 1e-9


def test_the_cover_of_fat_and_thin_faces_keeps_its_spacing() -> None:
    """Edge points alone serve a face thinner than the spacing; a wide face is subdivided: a box
    of 100 mm faces next to a 40 mm sliver fan, every surface point within the spacing."""
    from sim.culling import cover_points

    box = trimesh.creation.box(extents=(0.1, 0.1, 0.1))
    fan = trimesh.creation.cylinder(radius=0.02, height=0.04, sections=400)
    fan.apply_translation([0.2, 0.0, 0.0])
    both = trimesh.util.concatenate([box, fan])
    pts = cover_points(np.asarray(both.vertices), np.asarray(both.faces), 0.005)
    assert _covered(pts, both, 0.005) <= 1e-9


def test_grid_distances_are_exact_near_the_points_and_lower_bounds_beyond() -> None:
    """:func:`sim.culling.point_distances` against a k-d tree's exact distances: equal under
    NEAR_EXACT_M, never above them farther out, and within two half-diagonals of them."""
    from scipy.spatial import cKDTree

    from sim.culling import NEAR_EXACT_M, point_distances

    rng = np.random.default_rng(3)
    pts = rng.normal(size=(3000, 3)) * [0.05, 0.03, 0.02]
    lo, step, shape = np.array([-0.4, -0.35, -0.3]), 0.01, (81, 71, 61)
    d = point_distances(pts, lo, step, shape)
    ijk = np.stack(np.meshgrid(*[np.arange(n) for n in shape], indexing="ij"), axis=-1).reshape(-1, 3)
    exact = cKDTree(pts).query(lo + step * ijk)[0].reshape(shape)
    near = exact < NEAR_EXACT_M
    assert near.sum() > 1000 and (~near).sum() > 1000
    assert np.allclose(d[near], exact[near], atol=1e-12)
    assert np.all(d <= exact + 1e-12)
    assert np.all(exact - d <= np.sqrt(3.0) * step + 1e-12)
