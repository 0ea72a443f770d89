"""The pen mesh is a closed, outward, spec-true surface; its clip breaks the symmetry."""

from __future__ import annotations

import collections

import numpy as np
import pytest
import trimesh

from drawbot.config.scene import PenSpec
from drawbot.pen_model import (
    CLIP_BRIDGE_HEIGHT,
    SHOULDER_LENGTH,
    TriangleMesh,
    pen_mesh,
    pen_parts,
)

TOL = 1e-4  # 0.1 mm
SPEC = PenSpec(name="test")


@pytest.fixture(scope="module")
def mesh() -> TriangleMesh:
    return pen_mesh(SPEC)


def test_every_edge_is_shared_by_two_faces_in_opposite_directions(mesh: TriangleMesh) -> None:
    f = mesh.faces
    edges = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    directed = collections.Counter(map(tuple, edges))
    assert all(count == 1 for count in directed.values())
    assert all(directed.get((b, a), 0) == 1 for a, b in directed)


def test_normals_point_outward(mesh: TriangleMesh) -> None:
    assert mesh.volume > 0
    # Face centres off the axis have normals with a non-negative radial component.
    centres = mesh.vertices[mesh.faces].mean(axis=1)
    normals = mesh.face_normals
    side = np.abs(normals[:, 2]) < 0.5
    radial = centres[side, :2] / np.linalg.norm(centres[side, :2], axis=1, keepdims=True)
    on_cap = centres[side, 0] <= SPEC.cap_radius + 1e-6  # the clip bar's inner face looks inward
    assert np.all(np.einsum("ij,ij->i", normals[side, :2], radial)[on_cap] > -1e-9)


def test_volume_matches_an_analytic_sum_of_frusta() -> None:
    s = SPEC
    fine = pen_mesh(s, segments=512)
    # Every ring has a flat chord of half-angle alpha where the clip joins the cap.
    alpha = np.arcsin(0.5 * s.clip_width / s.cap_radius)
    k = 1 - (2 * alpha - np.sin(2 * alpha)) / (2 * np.pi)

    def frustum(h: float, r0: float, r1: float) -> float:
        return k * np.pi * h * (r0 * r0 + r0 * r1 + r1 * r1) / 3

    barrel = s.length - s.cap_length - s.tip_length - SHOULDER_LENGTH
    x_chord = s.cap_radius * np.cos(alpha)
    expected = (frustum(s.tip_length, s.tip_apex_radius, s.tip_base_radius)
                + frustum(SHOULDER_LENGTH, s.tip_base_radius, s.barrel_radius)
                + frustum(barrel, s.barrel_radius, s.barrel_radius)
                + frustum(s.cap_length, s.cap_radius, s.cap_radius)
                + s.clip_width * s.clip_thickness * s.clip_length
                + s.clip_width * (s.cap_radius + s.clip_gap - x_chord) * CLIP_BRIDGE_HEIGHT)
    assert fine.volume == pytest.approx(expected, rel=1e-4)
    assert pen_mesh(s).volume == pytest.approx(expected, rel=0.02)


def test_length_and_radii_match_the_spec(mesh: TriangleMesh) -> None:
    s = SPEC
    lo, hi = mesh.bounds
    assert lo[2] == pytest.approx(0.0, abs=TOL)
    assert hi[2] == pytest.approx(s.length, abs=TOL)
    v = mesh.vertices
    body = v[v[:, 0] < s.cap_radius + 1e-6]
    r = np.linalg.norm(body[:, :2], axis=1)
    z_cap = s.length - s.cap_length
    for z, radius in [(0.0, s.tip_apex_radius), (s.tip_length, s.tip_base_radius),
                      (s.tip_length + SHOULDER_LENGTH, s.barrel_radius), (z_cap, s.barrel_radius),
                      (z_cap, s.cap_radius), (s.length, s.cap_radius)]:
        ring = r[(np.abs(body[:, 2] - z) < 1e-9) & (r > 1e-9)]
        assert np.any(np.abs(ring - radius) < TOL), (z, radius, np.unique(ring.round(6)))


def test_clip_stands_off_the_cap_on_plus_x(mesh: TriangleMesh) -> None:
    v = mesh.vertices
    clip = v[v[:, 0] > SPEC.cap_radius + 1e-6]
    assert clip[:, 0].min() == pytest.approx(SPEC.cap_radius + SPEC.clip_gap, abs=TOL)
    assert clip[:, 0].max() == pytest.approx(SPEC.cap_radius + SPEC.clip_gap + SPEC.clip_thickness,
                                             abs=TOL)
    assert clip[:, 2].min() == pytest.approx(SPEC.length - SPEC.clip_length, abs=TOL)
    assert np.ptp(clip[:, 1]) == pytest.approx(SPEC.clip_width, abs=TOL)


def test_clip_breaks_the_symmetry_about_the_axis(mesh: TriangleMesh) -> None:
    from scipy.spatial import cKDTree

    mirrored = mesh.vertices * [-1.0, 1.0, 1.0]
    gap, _ = cKDTree(mesh.vertices).query(mirrored)
    assert gap.max() > SPEC.clip_gap  # the clip has no mirror image
    lo, hi = mesh.bounds
    assert hi[0] - abs(lo[0]) > SPEC.clip_gap + SPEC.clip_thickness - TOL


def test_mass_properties_agree_with_trimesh(mesh: TriangleMesh) -> None:
    com, inertia = mesh.mass_properties(SPEC.mass)
    tm = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    assert tm.is_watertight
    np.testing.assert_allclose(com, tm.center_mass, atol=1e-9)
    np.testing.assert_allclose(inertia, tm.moment_inertia * SPEC.mass / tm.volume, atol=1e-12)
    assert com[0] > 0  # the clip pulls the centre of mass toward +x


def test_samples_are_seeded_and_area_weighted(mesh: TriangleMesh) -> None:
    a, na = mesh.sample(20000, np.random.default_rng(3))
    b, _ = mesh.sample(20000, np.random.default_rng(3))
    np.testing.assert_array_equal(a, b)
    np.testing.assert_allclose(np.linalg.norm(na, axis=1), 1.0, atol=1e-9)
    lo, hi = mesh.bounds
    assert np.all(a >= lo - 1e-12) and np.all(a <= hi + 1e-12)
    # The barrel's share of the samples matches its share of the area (within 3 sigma).
    z0, z1 = SPEC.tip_length + 0.004, SPEC.length - SPEC.cap_length - 0.001
    share = 2 * np.pi * SPEC.barrel_radius * (z1 - z0) / mesh.area
    got = np.mean((a[:, 2] > z0) & (a[:, 2] < z1))
    assert got == pytest.approx(share, abs=3 * np.sqrt(share * (1 - share) / len(a)))


def test_collision_parts_fit_inside_the_nominal_pen() -> None:
    margin = 0.001
    parts = pen_parts(SPEC, hull_margin=margin)
    hulls = [pt for pt in parts if pt.kind == "hull"]
    assert len(hulls) == 2
    tip, shoulder = (h.T_pen_part.apply(h.vertices) for h in hulls)
    # Hull + margin: the effective apex is the nominal apex, the widest point the nominal
    # radius (so the tip enters a slot as the spec says).
    assert tip[:, 2].min() - margin == pytest.approx(0.0, abs=1e-12)
    assert np.linalg.norm(tip[:, :2], axis=1).max() + margin == pytest.approx(
        SPEC.tip_base_radius, abs=1e-12)
    assert np.linalg.norm(shoulder[:, :2], axis=1).max() + margin == pytest.approx(
        SPEC.barrel_radius, abs=1e-12)
    cylinders = sorted(pt.radius for pt in parts if pt.kind == "cylinder")
    assert cylinders == [SPEC.barrel_radius, SPEC.cap_radius]
    top = max(pt.T_pen_part.position[2] + pt.length / 2 for pt in parts if pt.kind == "cylinder")
    assert top == pytest.approx(SPEC.length, abs=1e-12)


@pytest.mark.parametrize("change", [
    {"tip_apex_radius": 0.005}, {"clip_width": 0.02}, {"clip_length": 0.06},
    {"tip_length": 0.12}, {"cap_radius": 0.006},
])
def test_inconsistent_specs_are_rejected(change: dict) -> None:
    spec = PenSpec(name="bad", **change)
    with pytest.raises(ValueError, match="pen 'bad'"):
        pen_mesh(spec)


def test_triangle_mesh_rejects_bad_shapes() -> None:
    with pytest.raises(ValueError, match=r"vertices must have shape \(N, 3\)"):
        TriangleMesh(np.zeros((4, 2)), [[0, 1, 2]])
    with pytest.raises(ValueError, match="face indices"):
        TriangleMesh(np.zeros((3, 3)), [[0, 1, 3]])
