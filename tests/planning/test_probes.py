"""Where the pen touches a target before drawing on it (drawbot.planning.probes), without a simulator."""

from __future__ import annotations

import math

import numpy as np

from drawbot.planning.probes import (
    FACE_NEAR_M,
    PROBE_FLAT_SPAN_M,
    face_probes,
    face_samples,
    one_face,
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


def test_a_drawing_on_one_flat_face_is_probed_on_the_faces_beside_it() -> None:
    """Text on the face whose normal is at 30 deg: its normals all one, the probes go to the
    two faces beside it (normals 60 deg off), flat there (at least PROBE_FLAT_SPAN_M from
    their edges) and within FACE_NEAR_M of the drawing; a drawing whose normals differ
    already (a curved one) gets none."""
    v, f = _hex_prism()
    pts, nrm = face_samples(v, f, 4000)
    n0 = np.array([math.cos(math.radians(30.0)), math.sin(math.radians(30.0)), 0.0])
    centre = 0.045 * math.cos(math.radians(30.0)) * n0 + [0.0, 0.0, 0.045]
    along = np.array([-n0[1], n0[0], 0.0])
    drawing = centre + np.outer(np.linspace(-0.012, 0.012, 50), along)
    found = face_probes([n0], drawing, pts, nrm, 2, math.radians(8.0))
    assert len(found) == 2
    angles = sorted(math.degrees(math.atan2(n[1], n[0])) for _, n in found)
    assert np.allclose(angles, [-30.0, 90.0], atol=1e-6), angles
    for p, n in found:
        assert np.min(np.linalg.norm(drawing - p, axis=1)) <= FACE_NEAR_M
        # flat: the face's edges with its neighbours are at least PROBE_FLAT_SPAN_M away
        near = np.linalg.norm(pts - p, axis=1) <= PROBE_FLAT_SPAN_M
        assert np.all(nrm[near] @ n > 0.99)
    assert one_face([n0, n0]) and not one_face([n0, [0.0, 1.0, 0.0]])
    assert face_probes([n0, [0.0, 1.0, 0.0]], drawing, pts, nrm, 2, math.radians(8.0)) == []


def test_probe_path_lies_on_the_face() -> None:
    n = np.array([0.0, -1.0, 0.0])
    pts, nrm = probe_path([0.1, 0.2, 0.3], n)
    assert pts.shape == (3, 3) and np.allclose((pts - [0.1, 0.2, 0.3]) @ n, 0.0)
    assert np.allclose(nrm, n) and abs(np.linalg.norm(pts[2] - pts[0]) - 0.002) < 1e-12
