"""Where the pen touches a target before drawing on it (drawbot.planning.probes), without a simulator."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import trimesh

from drawbot.control.touch import TouchEstimate
from drawbot.planning.probes import (
    PROBE_FLAT_SPAN_M,
    PROBE_MAX_TURN_RAD,
    PROBE_NEAR_M,
    PROBE_SIGMA_M,
    face_samples,
    informative_probes,
    planar_sigma,
    probe_candidates,
    probe_path,
    probe_points,
)


def _over_a_crease(turn_deg: float, step_m: float = 1e-3, half: int = 30) -> tuple[np.ndarray, np.ndarray]:
    """A straight stroke of 2 * half + 1 points over a fold: the pen (its z) along +z on the
    first face, turned by ``turn_deg`` about y on the second from point ``half`` on."""
    t = math.radians(turn_deg)
    T = np.tile(np.eye(4), (2 * half + 1, 1, 1))
    R2 = np.array([[math.cos(t), 0.0, math.sin(t)], [0.0, 1.0, 0.0], [-math.sin(t), 0.0, math.cos(t)]])
    pts = np.zeros((2 * half + 1, 3))
    for k in range(2 * half + 1):
        if k <= half:
            pts[k] = [k * step_m, 0.0, 0.0]
        else:
            pts[k] = pts[half] + (k - half) * step_m * R2[:, 0]
            T[k, :3, :3] = R2
        T[k, :3, 3] = pts[k]
    return T, pts


def test_a_stroke_over_a_crease_is_probed_on_the_other_face_away_from_the_fold() -> None:
    """A 50 deg fold half-way along: the one probe goes to the second face (the widest normal
    from the first point's), at least PROBE_FLAT_SPAN_M past the fold, not on it."""
    T, pts = _over_a_crease(50.0)
    points = probe_points([T], [pts], 0, 2, math.radians(8.0))
    assert points, "no probe on a drawing with a crease"
    (si, k), = points  # the second face's normals are all one: nothing more to learn there
    assert si == 0 and k > 30
    assert np.linalg.norm(pts[k] - pts[30]) >= PROBE_FLAT_SPAN_M - 1e-9
    assert T[k, 2, 2] < math.cos(math.radians(45.0))  # a normal of the second face


def test_a_flat_stroke_gets_no_probe() -> None:
    """No normal differs from the first point's: nothing a probe could add."""
    T, pts = _over_a_crease(0.0)
    assert probe_points([T], [pts], 0, 2, math.radians(8.0)) == []


def _hex_prism(radius_m: float = 0.045, height_m: float = 0.09) -> tuple[np.ndarray, np.ndarray]:
    """A closed hexagonal prism (vertices (12, 3) [m], faces (20, 3), wound outward), standing
    on z = 0, its side faces' normals at 30 + 60 k deg about z."""
    ang = np.radians(np.arange(6) * 60.0)
    ring = np.stack([radius_m * np.cos(ang), radius_m * np.sin(ang), np.zeros(6)], axis=1)
    v = np.vstack([ring, ring + [0.0, 0.0, height_m]])
    faces = []
    for k in range(6):
        j = (k + 1) % 6
        faces += [[k, j, 6 + j], [k, 6 + j, 6 + k]]
    faces += [[0, k + 1, k] for k in range(1, 5)] + [[6, 6 + k, 6 + k + 1] for k in range(1, 5)]
    return v, np.array(faces)


def _chosen(vertices: np.ndarray, faces: np.ndarray, drawing: np.ndarray, n0: np.ndarray,
            reachable: Callable[[int], bool] = lambda i: True, own: tuple[np.ndarray, ...] = ()
            ) -> tuple[list[np.ndarray], float, float]:
    """The normals of the probes chosen off a drawing (M, 3) [m] whose first normal is ``n0``
    and whose own probes have the normals ``own``, the robot at the origin, and the offset's
    largest sigma in the table plane across n0 [m] before and after them (nothing read yet)."""
    pts, nrm = face_samples(vertices, faces, 4000)
    idx, gaps = probe_candidates(n0, drawing, pts, nrm, np.zeros(3))
    for i in idx:  # every candidate faces the robot, near the drawing and not at an edge
        assert float(nrm[i] @ -pts[i]) > 0.0 and float(nrm[i] @ n0) >= math.cos(PROBE_MAX_TURN_RAD)
        assert np.min(np.linalg.norm(drawing - pts[i], axis=1)) <= PROBE_NEAR_M
    touch = TouchEstimate()

    def sigma_after(planned: np.ndarray) -> float:
        return planar_sigma(touch.move_covariance("pen", np.vstack([*own, planned])), n0)

    chosen = informative_probes(sigma_after, nrm[idx], gaps, 4, reachable)
    normals = [nrm[idx[j]] for j in chosen]
    return normals, sigma_after(np.zeros((0, 3))), sigma_after(np.array(normals).reshape(-1, 3))


def _bearing_deg(n: np.ndarray, n0: np.ndarray) -> float:
    """How far [deg] the normal n is turned about +z from n0."""
    return math.degrees(math.atan2(float(np.cross(n0, n)[2]), float(n0 @ n)))


def test_round_a_cylinder_the_probes_spread_so_the_tangential_sigma_falls_below_the_bound() -> None:
    """A 40 mm cylinder where the scene has it, a 12 mm wide drawing turned 30 deg from the side
    facing the robot: its normals differ by 17 deg, which pins the tangent poorly (its first point
    and its own probe at the far end leave a sigma above 1 mm). The probes go round the cylinder
    so the contacts lie on both sides of the first normal and bring the largest sigma in the
    table plane below PROBE_SIGMA_M, with or without the drawing's own probe."""
    centre = np.array([0.55, -0.12, 0.0])
    mesh = trimesh.creation.cylinder(radius=0.04, height=0.1, sections=180)
    mesh.apply_translation(centre + [0.0, 0.0, 0.05])
    facing = math.atan2(-centre[1], -centre[0])
    phi = facing + math.radians(30.0) + np.linspace(-0.15, 0.15, 40)
    drawing = centre + np.column_stack([0.04 * np.cos(phi), 0.04 * np.sin(phi), np.full(40, 0.05)])
    n0 = np.array([math.cos(phi[0]), math.sin(phi[0]), 0.0])
    n_end = np.array([math.cos(phi[-1]), math.sin(phi[-1]), 0.0])  # the drawing's own probe
    for own in ((), (n_end,)):
        normals, before, after = _chosen(mesh.vertices, mesh.faces, drawing, n0, own=own)
        assert before > 2 * PROBE_SIGMA_M and after < PROBE_SIGMA_M, (own, before, after)
        bearings = [_bearing_deg(n, n0) for n in [*own, *normals]]
        assert 1 <= len(normals) <= 4 and min(bearings) < -10.0 and max(bearings) > 10.0, bearings
        assert max(bearings) - min(bearings) > 60.0, bearings  # spread round it
        assert all(abs(n[2]) < 0.05 for n in normals)  # on the side, not the top


def test_a_drawing_on_one_flat_face_is_probed_on_the_faces_beside_it() -> None:
    """Text on the hexagonal prism's face at 30 deg: its normals all one, so the tangent is not
    known at all; the probes go to the two faces beside it (normals 60 deg off, flat there),
    which pin it below PROBE_SIGMA_M."""
    v, f = _hex_prism()
    n0 = np.array([math.cos(math.radians(30.0)), math.sin(math.radians(30.0)), 0.0])
    v = v + 0.5 * n0  # the face toward the robot (at the origin)
    n0 = -n0
    centre = 0.5 * -n0 + 0.045 * math.cos(math.radians(30.0)) * n0 + [0.0, 0.0, 0.045]
    along = np.array([-n0[1], n0[0], 0.0])
    drawing = centre + np.outer(np.linspace(-0.012, 0.012, 50), along)
    normals, before, after = _chosen(v, f, drawing, n0)
    assert before > 0.004 and after < PROBE_SIGMA_M, (before, after)
    assert sorted(round(_bearing_deg(n, n0)) for n in normals) == [-60, 60]


def test_a_plane_alone_gets_no_probe() -> None:
    """A wall facing the robot: every point of it reads along the normal its drawing already
    reads, so no probe would lower the sigma along the wall, and none is added."""
    v = np.array([[0.5, -0.1, 0.0], [0.5, 0.1, 0.0], [0.5, 0.1, 0.1], [0.5, -0.1, 0.1]])
    f = np.array([[0, 2, 1], [0, 3, 2]])  # wound so its normal is -x, toward the robot
    drawing = np.column_stack([np.full(30, 0.5), np.linspace(-0.01, 0.01, 30), np.full(30, 0.05)])
    normals, before, after = _chosen(v, f, drawing, np.array([-1.0, 0.0, 0.0]))
    assert normals == [] and before == after and before > 0.004


def test_a_probe_the_pen_cannot_reach_gives_way_to_the_next_best() -> None:
    """The hex prism with every candidate on the face at -60 deg unreachable: after two of its
    points are asked for and refused, the probes go to the face at +60 deg and to the drawing's
    own face, which pin the tangent too."""
    v, f = _hex_prism()
    n0 = np.array([math.cos(math.radians(30.0)), math.sin(math.radians(30.0)), 0.0])
    v, n0 = v + 0.5 * n0, -n0
    centre = 0.5 * -n0 + 0.045 * math.cos(math.radians(30.0)) * n0 + [0.0, 0.0, 0.045]
    drawing = centre + np.outer(np.linspace(-0.012, 0.012, 50), [-n0[1], n0[0], 0.0])
    pts, nrm = face_samples(v, f, 4000)
    idx, _ = probe_candidates(n0, drawing, pts, nrm, np.zeros(3))
    asked: list[float] = []

    def reachable(j: int) -> bool:
        asked.append(_bearing_deg(nrm[idx[j]], n0))
        return asked[-1] > -30.0

    normals, _, after = _chosen(v, f, drawing, n0, reachable)
    assert [round(_bearing_deg(n, n0)) for n in normals] == [60, 0] and min(asked) < -50.0, asked
    assert after < PROBE_SIGMA_M  # the drawing's own face, with the one beside it


def test_probe_path_lies_on_the_face() -> None:
    n = np.array([0.0, -1.0, 0.0])
    pts, nrm = probe_path([0.1, 0.2, 0.3], n)
    assert pts.shape == (3, 3) and np.allclose((pts - [0.1, 0.2, 0.3]) @ n, 0.0)
    assert np.allclose(nrm, n) and abs(np.linalg.norm(pts[2] - pts[0]) - 0.002) < 1e-12
