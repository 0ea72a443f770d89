"""Where to touch a target before drawing on it, to find where it really is.

A translation of the target shows across the surface only through contact normals
that differ (:mod:`drawbot.control.touch`), which the first millimetres of a stroke do
not have: the probes go to the drawing's points whose pen axes differ most from the
first point's, on flat patches (not at an edge or a fold, where a reading is no
plane's).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

PROBE_FLAT_SPAN_M = 0.005  # probes go where the normal is steady this far either way ...
PROBE_FLAT_TURN_RAD = math.radians(20.0)  # ... within this angle (not at an edge or a fold)
NEAR_BEST_RAD = math.radians(2.0)  # of the points this close to the widest angle, the one furthest from an edge


def pen_axes(T_world_pen: npt.ArrayLike) -> np.ndarray:
    """(N, 3) the pen's axis at each of a stroke's poses (N, 4, 4), world frame: the direction
    it presses along (at an edge the pen turns over many points where the surface normal
    jumps once)."""
    return np.asarray(T_world_pen)[:, :3, 2]


def flat_points(points_m: npt.ArrayLike, axes: np.ndarray) -> tuple[list[int], list[float]]:
    """Indices of a stroke's points (N, 3) [m] whose pen axis (``axes`` (N, 3), from
    :func:`pen_axes`) is within PROBE_FLAT_TURN_RAD of every axis within PROBE_FLAT_SPAN_M of
    arc length either way, and how far [m] each is from the nearest point that is not."""
    pts = np.asarray(points_m)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    lo = np.searchsorted(arc, arc - PROBE_FLAT_SPAN_M, side="left")
    hi = np.searchsorted(arc, arc + PROBE_FLAT_SPAN_M, side="right")
    cos_min = math.cos(PROBE_FLAT_TURN_RAD)
    flat = np.array([float(np.min(axes[lo[k]:hi[k]] @ axes[k])) >= cos_min for k in range(len(arc))])
    rough = arc[~flat]
    idx = np.flatnonzero(flat)
    margin = (np.min(np.abs(arc[idx][:, None] - rough[None, :]), axis=1) if len(rough)
              else np.minimum(arc[idx], arc[-1] - arc[idx]) + PROBE_FLAT_SPAN_M)
    return idx.tolist(), margin.tolist()


def probe_points(T_world_pen: Sequence[np.ndarray], points_m: Sequence[npt.ArrayLike], first_index: int,
                 count: int, min_angle_rad: float) -> list[tuple[int, int]]:
    """(stroke, index) of up to ``count`` points to probe, strokes numbered as given.

    ``T_world_pen``: each stroke's pen poses (N_i, 4, 4) [m]; ``points_m``: its points (N_i, 3)
    [m]; drawing starts at point ``first_index`` of the first. Greedily, the point whose pen
    axis makes the largest smallest angle with the first point's and those already chosen,
    while that angle is at least ``min_angle_rad``. Only flat points (:func:`flat_points`) are
    candidates, so a drawing over sharp edges or creases is probed on its faces, at least
    PROBE_FLAT_SPAN_M from where the pen turns: there a reading is a plane's, and on another
    face its normal differs most."""
    if not T_world_pen:
        return []
    stroke_axes = [pen_axes(T) for T in T_world_pen]
    chosen = [stroke_axes[0][min(first_index, len(stroke_axes[0]) - 1)]]
    cands: list[tuple[int, int]] = []
    margins: list[float] = []
    axes = []
    for si, (ax, pts) in enumerate(zip(stroke_axes, points_m, strict=True)):
        idx, margin = flat_points(pts, ax)
        cands += [(si, k) for k in idx]
        margins += margin
        axes.append(ax[idx])
    if not cands:
        return []
    normals = np.vstack(axes)
    out: list[tuple[int, int]] = []
    for _ in range(count):
        angle = np.arccos(np.clip(np.max(np.stack([normals @ n for n in chosen]), axis=0), -1.0, 1.0))
        if float(angle.max()) < min_angle_rad:
            break
        # Of the points within 2 degrees of the widest angle, the one furthest from an edge.
        near_best = np.flatnonzero(angle >= angle.max() - NEAR_BEST_RAD)
        best = int(near_best[np.argmax(np.asarray(margins)[near_best])])
        out.append(cands[best])
        chosen.append(normals[best])
    return out
