"""Where to touch a target before drawing on it, to find where it really is.

A translation of the target shows across the surface only through contact normals
that differ (:mod:`drawbot.control.touch`), which the first millimetres of a stroke do
not have: the probes go to the drawing's points whose pen axes differ most from the
first point's, on flat patches (not at an edge or a fold, where a reading is no
plane's). A drawing on one flat face has no such points: its contacts pin the
target only along that face's normal, so where another face is near the drawing
the pen touches that (:func:`face_probes`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

PROBE_FLAT_SPAN_M = 0.005  # probes go where the normal is steady this far either way ...
PROBE_FLAT_TURN_RAD = math.radians(20.0)  # ... within this angle (not at an edge or a fold)
NEAR_BEST_RAD = math.radians(2.0)  # of the points this close to the widest angle, the one furthest from an edge
ONE_FACE_RAD = math.radians(3.0)  # probe normals this close to each other see one face
FACE_NEAR_M = 0.03  # another face's probe at most this far from the drawing ...
FACE_MAX_TURN_RAD = math.radians(70.0)  # ... turned at most this far from the first point's normal (reachable)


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


def one_face(normals: npt.ArrayLike) -> bool:
    """Whether unit normals (K, 3) all lie within ONE_FACE_RAD of the first (one flat face)."""
    nrm = np.asarray(normals, dtype=float).reshape(-1, 3)
    return bool(np.all(nrm @ nrm[0] >= math.cos(ONE_FACE_RAD)))


def face_probes(chosen_normals: npt.ArrayLike, drawing_m: npt.ArrayLike, samples_m: npt.ArrayLike,
                sample_normals: npt.ArrayLike, count: int, min_angle_rad: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """Up to ``count`` (point (3,) [m], unit normal (3,)) on faces other than the drawing's.

    ``chosen_normals`` (K, 3): the drawing's first point's normal and its probes' (world
    frame), ``drawing_m`` (M, 3) [m] its points, ``samples_m`` / ``sample_normals`` (S, 3)
    points and outward normals spread over the believed target. Only when the chosen normals
    see one face (:func:`one_face`): the candidates are samples within FACE_NEAR_M of the
    drawing whose normal makes at least ``min_angle_rad`` and at most FACE_MAX_TURN_RAD with
    the first normal and which are flat (every sample within PROBE_FLAT_SPAN_M has its normal
    within PROBE_FLAT_TURN_RAD: not at an edge). Greedily, the one nearest the drawing whose
    normal makes at least ``min_angle_rad`` with all chosen so far: another face each."""
    chosen = [n for n in np.asarray(chosen_normals, dtype=float).reshape(-1, 3)]
    if not chosen or not one_face(chosen):
        return []
    pts, nrm = np.asarray(samples_m, dtype=float), np.asarray(sample_normals, dtype=float)
    drawing = np.asarray(drawing_m, dtype=float).reshape(-1, 3)
    gap = np.min(np.linalg.norm(pts[:, None, :] - drawing[None, ::max(1, len(drawing) // 200), :], axis=2), axis=1)
    turn = nrm @ chosen[0]
    cand = np.flatnonzero((gap <= FACE_NEAR_M) & (turn <= math.cos(min_angle_rad))
                          & (turn >= math.cos(FACE_MAX_TURN_RAD)))
    flat = [int(i) for i in cand if _flat_around(pts, nrm, int(i))]
    out: list[tuple[np.ndarray, np.ndarray]] = []
    for i in sorted(flat, key=lambda j: gap[j]):
        if len(out) >= count:
            break
        if all(float(nrm[i] @ n) <= math.cos(min_angle_rad) for n in chosen):
            out.append((pts[i].copy(), nrm[i].copy()))
            chosen.append(nrm[i])
    return out


def _flat_around(pts: np.ndarray, nrm: np.ndarray, i: int) -> bool:
    """Whether every sample within PROBE_FLAT_SPAN_M of sample ``i`` has its normal within
    PROBE_FLAT_TURN_RAD of its normal."""
    near = np.linalg.norm(pts - pts[i], axis=1) <= PROBE_FLAT_SPAN_M
    return bool(np.all(nrm[near] @ nrm[i] >= math.cos(PROBE_FLAT_TURN_RAD)))


def probe_path(point_m: npt.ArrayLike, normal: npt.ArrayLike, half_m: float = 0.001) -> tuple[np.ndarray, np.ndarray]:
    """A probe's short path on a face: points (3, 3) [m] ``half_m`` either way of ``point_m``
    along the face's horizontal tangent (or any tangent, on a level face), and the normal at
    each (3, 3)."""
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    u = np.cross([0.0, 0.0, 1.0], n)
    if np.linalg.norm(u) < 1e-6:
        u = np.cross([1.0, 0.0, 0.0], n)
    u /= np.linalg.norm(u)
    p = np.asarray(point_m, dtype=float)
    return np.stack([p - half_m * u, p, p + half_m * u]), np.tile(n, (3, 1))


def face_samples(vertices_m: npt.ArrayLike, faces: npt.ArrayLike, n: int, seed: int = 0
                 ) -> tuple[np.ndarray, np.ndarray]:
    """``n`` area-uniform random points (n, 3) [m] on a triangle mesh (vertices (V, 3) [m],
    faces (F, 3)), each with its triangle's unit normal (n, 3): a sharp edge stays sharp, as
    it is for the pen (interpolated vertex normals would round it)."""
    v, f = np.asarray(vertices_m, dtype=float), np.asarray(faces, dtype=int)
    tri = v[f]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area = np.linalg.norm(cross, axis=1)
    keep = area > 0.0
    tri, cross, area = tri[keep], cross[keep], area[keep]
    rng = np.random.default_rng(seed)
    fid = rng.choice(len(tri), size=n, p=area / area.sum())
    r1, r2 = rng.random(n), rng.random(n)
    s = np.sqrt(r1)
    bary = np.column_stack([1.0 - s, s * (1.0 - r2), s * r2])
    return np.einsum("nk,nki->ni", bary, tri[fid]), cross[fid] / area[fid, None]
