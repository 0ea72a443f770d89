"""Sphere covers and the batched broad phase, without a simulator: covers contain their bodies,
and the two-level batch answers as a plain loop over every sphere pair."""

from __future__ import annotations

import numpy as np
import pytest

from drawbot.config.scene import PenSpec
from drawbot.pen_model import pen_parts
from drawbot.planning.broadphase import BroadPhase
from drawbot.planning.collision_model import ArmSpheres, Obstacles, PairTable
from drawbot.planning.kinematics import SerialChain
from drawbot.planning.spheres import cover_along_axis, cover_convex, part_vertices


def _box_corners(half: tuple[float, float, float]) -> np.ndarray:
    return np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float) * half


def test_a_cover_contains_the_whole_hull_not_only_its_vertices() -> None:
    rng = np.random.default_rng(0)
    V = _box_corners((0.15, 0.04, 0.03))
    cover = cover_convex(V, 4, margin_m=0.0)
    inside = rng.uniform(-1, 1, (20000, 3)) * (0.15, 0.04, 0.03)
    assert len(cover) == 4 and cover.contains(inside).all() and cover.contains(V).all()
    assert cover.radii.max() < np.linalg.norm((0.15, 0.04, 0.03))  # tighter than one ball
    inflated = cover_convex(V, 4, margin_m=0.002)
    assert np.allclose(inflated.radii - 0.002, cover.radii, atol=1e-9)


def test_pen_spheres_on_the_axis_cover_every_part() -> None:
    spec = PenSpec(name="p")
    cover = cover_along_axis(pen_parts(spec), 0.012, 0.0)
    pts = np.vstack([part_vertices(part) for part in pen_parts(spec)])
    assert cover.contains(pts).all()
    assert len(cover) == int(np.ceil(spec.length / 0.012)) and np.all(np.abs(cover.centres[:, :2]) < 0.002)


def _toy() -> tuple[SerialChain, ArmSpheres, Obstacles]:
    """A three-joint arm of three sphere groups above a floor, among a box, a cylinder, two balls."""
    origins = np.repeat(np.eye(4)[None], 3, axis=0)
    origins[1, :3, 3] = (0.3, 0.0, 0.0)
    origins[2, :3, 3] = (0.25, 0.0, 0.0)
    T_world_base = np.eye(4)
    T_world_base[2, 3] = 0.2
    chain = SerialChain(T_world_base=T_world_base, origins=origins, axes=np.array([[0, 0, 1.0]] * 3),
                        T_last_tool=np.eye(4), lower=np.full(3, -np.pi), upper=np.full(3, np.pi))
    c = [[0.05, 0, 0], [0.15, 0, 0], [0.25, 0, 0], [0.05, 0, 0], [0.18, 0, 0], [0.05, 0, 0], [0.12, 0, 0.02]]
    spheres = ArmSpheres(np.array(c, dtype=float), np.array([0.05, 0.05, 0.05, 0.04, 0.04, 0.03, 0.03]),
                         np.array([0, 0, 0, 1, 1, 2, 2]), np.array([0, 0, 0, 1, 1, 2, 2]), ("a", "b", "c"))
    T_box = np.eye(4)
    T_box[:3, :3] = np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])
    T_box[:3, 3] = (0.4, 0.3, 0.2)
    T_cyl = np.eye(4)
    T_cyl[:3, 3] = (-0.35, 0.2, 0.25)
    obstacles = Obstacles(floor_z=0.05, floor_tag="table", box_T=T_box[None], box_half=np.array([[0.05, 0.1, 0.2]]),
                          box_tags=("box",), cyl_T=T_cyl[None], cyl_radius=np.array([0.04]),
                          cyl_half=np.array([0.1]), cyl_tags=("cyl",),
                          ball_centres=np.array([[0.0, -0.45, 0.2], [0.5, -0.2, 0.22]]),
                          ball_radii=np.array([0.06, 0.03]), ball_tags=("ball", "ball"))
    return chain, spheres, obstacles


def _brute_force(chain: SerialChain, sp: ArmSpheres, o: Obstacles, q: np.ndarray, clear_to: dict[str, float],
                 pairs: set[frozenset[str]]) -> bool:
    """Every sphere against every obstacle and wanted sphere, one by one, with plain geometry."""
    F = chain.link_frames(q[None])[0]
    W = [F[f, :3, :3] @ c + F[f, :3, 3] for f, c in zip(sp.frame, sp.centres, strict=True)]
    for s, (x, r) in enumerate(zip(W, sp.radii, strict=True)):
        extra = clear_to.get(sp.groups[sp.group[s]], 0.0)
        if x[2] - r <= o.floor_z:
            return False
        for T, h in zip(o.box_T, o.box_half, strict=True):
            local = T[:3, :3].T @ (x - T[:3, 3])
            if np.linalg.norm(np.maximum(np.abs(local) - h, 0.0)) <= r + extra:
                return False
        for T, rad, hl in zip(o.cyl_T, o.cyl_radius, o.cyl_half, strict=True):
            local = T[:3, :3].T @ (x - T[:3, 3])
            d = np.hypot(max(np.hypot(local[0], local[1]) - rad, 0.0), max(abs(local[2]) - hl, 0.0))
            if d <= r + extra:
                return False
        for cb, rb in zip(o.ball_centres, o.ball_radii, strict=True):
            if np.linalg.norm(x - cb) <= r + rb + extra:
                return False
        for t in range(s + 1, len(W)):
            if frozenset((sp.groups[sp.group[s]], sp.groups[sp.group[t]])) in pairs and \
                    np.linalg.norm(x - W[t]) <= r + sp.radii[t]:
                return False
    return True


@pytest.mark.parametrize("extra_c", [0.0, 0.02])
def test_the_two_level_batch_equals_a_loop_over_every_pair(extra_c: float) -> None:
    chain, sp, o = _toy()
    pairs = {frozenset(("a", "c"))}
    bp = BroadPhase(chain, sp, o, [("a", "c")], lambda g, tag: extra_c if g == "c" else 0.0)
    rng = np.random.default_rng(3)
    Q = rng.uniform(-np.pi, np.pi, (3000, 3))
    got = bp.clear(Q)
    want = np.array([_brute_force(chain, sp, o, q, {"c": extra_c}, pairs) for q in Q])
    assert np.array_equal(got, want)
    assert 0.1 < want.mean() < 0.9


def test_a_pair_table_claims_nothing_outside_its_grid_and_rounds_to_the_nearest_node() -> None:
    t = PairTable(("a", "c"), (1, 2), np.array([-1.0, -1.0]), np.array([0.5, 0.5]),
                  np.array([[1.0, -1.0, 1.0, 1.0, 1.0]] * 5))
    Q = np.array([[0.0, -1.0, -1.0], [0.0, -1.0, -0.6], [0.0, -1.0, -0.4], [0.0, 1.3, 0.0], [0.0, 0.0, 2.0]])
    assert t.clear(Q).tolist() == [True, False, False, False, False]
    chain, sp, o = _toy()
    plain = BroadPhase(chain, sp, Obstacles(), [], lambda g, tag: 0.0)
    tabled = BroadPhase(chain, sp, Obstacles(), [], lambda g, tag: 0.0, tables=[t])
    assert np.array_equal(tabled.clear(Q), plain.clear(Q) & t.clear(Q))
