"""Where the pen touches a target before drawing on it (drawbot.planning.probes), without a simulator."""

from __future__ import annotations

import math

import numpy as np

from drawbot.planning.probes import PROBE_FLAT_SPAN_M, probe_points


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
