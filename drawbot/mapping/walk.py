"""The metrology walk of the paper's Algorithm 1, batched over strokes.

Each stroke is walked from the anchor: first the pen-up move from the page
origin to the stroke's start (walked, not drawn), then the stroke. All strokes
advance one step together, so each step is one batched surface query. A step
turns the page displacement into the tangent plane at the current point by
the minimal rotation from the anchor normal to the current normal, then snaps
the end to the surface with a method-specific ``snap``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from drawbot.mapping.base import TangentFrame
from drawbot.strokes.model import Stroke
from drawbot.surfaces.vec import cross, dot, norm

# snap(predicted (S, 3), previous (S, 3)) -> (points (S, 3), normals (S, 3), on_surface (S,))
Snap = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]


def _pen_up(start_m: np.ndarray, step_m: float) -> np.ndarray:
    """Page points from the origin towards ``start_m`` (excluded), at most ``step_m`` apart."""
    n = int(np.ceil(np.linalg.norm(start_m) / step_m - 1e-9))
    t = np.arange(n)[:, None] / max(n, 1)
    return t * start_m[None, :]


def rotate_min(n_from: np.ndarray, n_to: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Apply to v (S, 3) the minimal rotations taking unit n_from (3,) to unit n_to (S, 3)."""
    w = cross(n_from, n_to)
    c = n_to @ n_from
    return c[:, None] * v + cross(w, v) + w * (dot(w, v) / np.maximum(1.0 + c, 1e-12))[:, None]


def walk(strokes: list[Stroke], frame: TangentFrame, snap: Snap, pen_up_step_m: float = 2e-3,
         arc_corrections: int = 0) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Walk every stroke; returns per stroke (points (N, 3), normals (N, 3), on_surface (N,)).

    arc_corrections: after each snap, rescale the chord from the previous point
    to the page step length and snap again this many times (0: the paper's walk).
    """
    paths = [np.vstack([_pen_up(s.start_m, pen_up_step_m), s.points_m]) for s in strokes]
    first = [len(p) - len(s) for p, s in zip(paths, strokes, strict=True)]
    length = max(len(p) for p in paths)
    page = np.stack([np.vstack([p, np.repeat(p[-1:], length - len(p), axis=0)]) for p in paths])
    n_strokes = len(strokes)
    # page steps turned into the tangent plane at the anchor, (T, S, 3), and their lengths
    d_page = np.diff(page, axis=1).transpose(1, 0, 2)
    steps_3d = d_page[..., :1] * frame.x + d_page[..., 1:] * frame.y
    step = np.sqrt((d_page * d_page).sum(axis=2))
    moving = step > 0
    q = np.repeat(frame.origin_m[None], n_strokes, axis=0)
    n = np.repeat(frame.normal[None], n_strokes, axis=0)
    out_q = np.empty((length, n_strokes, 3))
    out_n = np.empty((length, n_strokes, 3))
    out_ok = np.ones((length, n_strokes), dtype=bool)
    out_q[0], out_n[0] = q, n
    for t in range(1, length):
        v = rotate_min(frame.normal, n, steps_3d[t - 1])
        q_new, n_new, ok = snap(q + v, q)
        for _ in range(arc_corrections):
            chord = q_new - q
            scale = step[t - 1] / np.maximum(norm(chord), 1e-300)
            q_new, n_new, ok = snap(q + chord * scale[:, None], q)
        mv = moving[t - 1]
        if mv.all():
            q, n = q_new, n_new
        else:
            q = np.where(mv[:, None], q_new, q)
            n = np.where(mv[:, None], n_new, n)
        out_q[t], out_n[t] = q, n
        out_ok[t] = out_ok[t - 1] & (ok | ~mv)
    return [(out_q[f:f + len(s), i], out_n[f:f + len(s), i], out_ok[f:f + len(s), i])
            for i, (f, s) in enumerate(zip(first, strokes, strict=True))]


def lateral_ok(predicted: np.ndarray, snapped: np.ndarray, normals: np.ndarray,
               limit_m: float) -> np.ndarray:
    """True where the snap moved a point less than ``limit_m`` along the tangent plane."""
    d = predicted - snapped
    d_tangent = d - dot(d, normals)[:, None] * normals
    return dot(d_tangent, d_tangent) <= limit_m * limit_m
