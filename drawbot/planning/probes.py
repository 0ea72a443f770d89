"""Where to touch a target before drawing on it, to find where it really is.

A translation of the target shows across the surface only through contact normals
that differ (:mod:`drawbot.control.touch`), which the first millimetres of a stroke do
not have: the probes go to the drawing's points whose pen axes differ most from the
first point's, on flat patches (not at an edge or a fold, where a reading is no
plane's). Where those leave the offset in the table plane poorly known (a drawing
on one flat face pins it only along that face's normal; one on a cylinder, whose
normals differ by a few degrees, barely along the tangent), more probes go to
points near the drawing chosen by what their readings would add
(:func:`informative_probes`): the faces beside a flat one, points spread round a
cylinder; on a plane alone, none.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

PROBE_FLAT_SPAN_M = 0.005  # probes go where the normal is steady this far either way ...
PROBE_FLAT_TURN_RAD = math.radians(20.0)  # ... within this angle (not at an edge or a fold)
NEAR_BEST_RAD = math.radians(2.0)  # of the points this close to the widest angle, the one furthest from an edge
PROBE_NEAR_M = 0.03  # a probe off the drawing at most this far from it ...
PROBE_MAX_TURN_RAD = math.radians(70.0)  # ... turned at most this far from the first point's normal (reachable)
PROBE_SIGMA_M = 0.0005  # probes are added until the offset's sigma across the drawing is this small (2 sigma
# within the 1 mm the ink may miss its line by) ...
PROBE_MIN_GAIN = 0.1  # ... or no candidate lowers it by this share of itself
NEAR_BEST_GAIN = 0.05  # of the candidates whose gain is within this share of the best, the nearest the drawing
REACH_TRIES = 8  # candidates tried for reach per probe added, ...
TRIES_PER_NORMAL = 2  # ... at most this many of one normal (one face)
NORMAL_BIN = 0.01  # candidates whose normals agree this well (0.6 deg) add the same reading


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


def planar_sigma(cov: npt.ArrayLike, normal: npt.ArrayLike) -> float:
    """The largest standard deviation [m] in the table plane (world x, y), across the drawing's
    unit ``normal`` (3,), of an offset with covariance ``cov`` (3, 3) [m²]: of its part in the
    drawing's tangent plane, the square root of the x-y block's larger eigenvalue. Along the
    normal the force loop takes up what the offset leaves, and there a reading cannot tell the
    target's offset from the pen's seat in the hand (known to ``hand_sigma``): that part moves
    no ink across the surface."""
    n = np.asarray(normal, dtype=float)
    P = np.eye(3) - np.outer(n, n) / float(n @ n)
    across = P @ np.asarray(cov, dtype=float) @ P
    return float(math.sqrt(max(float(np.linalg.eigvalsh(across[:2, :2])[-1]), 0.0)))


def probe_candidates(first_normal: npt.ArrayLike, drawing_m: npt.ArrayLike, samples_m: npt.ArrayLike,
                     sample_normals: npt.ArrayLike, toward_m: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Indices (C,) of the samples (S, 3) [m] (outward unit normals (S, 3), world frame) a probe
    may go to, and each one's distance (C,) [m] from the drawing (M, 3) [m]: within PROBE_NEAR_M
    of it, turned at most PROBE_MAX_TURN_RAD from the drawing's first normal (3,), facing the
    point ``toward_m`` (3,) [m] (the robot's base: its normal points to the robot's side of the
    tangent plane) and flat (every sample within PROBE_FLAT_SPAN_M has its normal within
    PROBE_FLAT_TURN_RAD: not at an edge, where a reading is no plane's)."""
    pts, nrm = np.asarray(samples_m, dtype=float), np.asarray(sample_normals, dtype=float)
    drawing = np.asarray(drawing_m, dtype=float).reshape(-1, 3)
    gap = np.min(np.linalg.norm(pts[:, None, :] - drawing[None, ::max(1, len(drawing) // 200), :], axis=2), axis=1)
    facing = np.einsum("ij,ij->i", nrm, np.asarray(toward_m, dtype=float) - pts) > 0.0
    turn = nrm @ np.asarray(first_normal, dtype=float)
    cand = np.flatnonzero((gap <= PROBE_NEAR_M) & facing & (turn >= math.cos(PROBE_MAX_TURN_RAD)))
    near = cKDTree(pts).query_ball_point(pts[cand], PROBE_FLAT_SPAN_M)
    cos_min = math.cos(PROBE_FLAT_TURN_RAD)
    flat = np.array([int(i) for i, nb in zip(cand, near, strict=True) if np.all(nrm[nb] @ nrm[i] >= cos_min)],
                    dtype=int)
    return flat, gap[flat]


def informative_probes(sigma_after: Callable[[np.ndarray], float], normals: npt.ArrayLike, gaps_m: npt.ArrayLike,
                       count: int, reachable: Callable[[int], bool] = lambda i: True,
                       bound_m: float = PROBE_SIGMA_M) -> list[int]:
    """Indices into the candidates (unit normals (C, 3), distances from the drawing (C,) [m]) of
    up to ``count`` probes, chosen greedily by what their readings add.

    ``sigma_after(planned)`` is the offset's largest remaining standard deviation [m] in the
    table plane across the drawing (:func:`planar_sigma`) with contacts at the normals
    ``planned`` (K, 3) added to those already read (K = 0: none added). While it is above
    ``bound_m``, the candidate that lowers it most is added (of those within NEAR_BEST_GAIN of
    the best gain, the one nearest the drawing) if ``reachable(i)``, else the next in that
    order, up to REACH_TRIES of them and TRIES_PER_NORMAL of each normal; it stops when no
    candidate lowers it by PROBE_MIN_GAIN of itself. A reading adds only along its normal: on
    one plane nothing is added, beside a flat face the faces beside it are chosen, round a
    cylinder the probes spread over it."""
    nrm = np.asarray(normals, dtype=float).reshape(-1, 3)
    gaps = np.asarray(gaps_m, dtype=float)
    out: list[int] = []
    dead: set[int] = set()
    current = sigma_after(np.zeros((0, 3)))
    while len(out) < count and current > bound_m:
        live = [i for i in range(len(nrm)) if i not in dead and i not in out]
        if not live:
            break
        gain = current - _sigmas_with_each(sigma_after, nrm[out], nrm[live])
        if float(gain.max()) < PROBE_MIN_GAIN * current:
            break
        good = gain >= gain.max() - NEAR_BEST_GAIN * float(gain.max())
        order = sorted(range(len(live)), key=lambda j: (not good[j], gaps[live[j]] if good[j] else -gain[j]))
        pick = None
        tried: dict[tuple[float, ...], int] = {}
        for j in order:
            if gain[j] < PROBE_MIN_GAIN * current or sum(tried.values()) >= REACH_TRIES:
                break
            kind = tuple(np.round(nrm[live[j]] / NORMAL_BIN))
            if tried.get(kind, 0) >= TRIES_PER_NORMAL:  # a face the pen cannot reach: try others
                continue
            tried[kind] = tried.get(kind, 0) + 1
            if reachable(live[j]):
                pick = live[j]
                break
            dead.add(live[j])
        if pick is None:  # none of the best can be touched: the rest add less
            break
        out.append(pick)
        current = sigma_after(nrm[out])
    return out


def _sigmas_with_each(sigma_after: Callable[[np.ndarray], float], planned: np.ndarray, normals: np.ndarray
                      ) -> np.ndarray:
    """``sigma_after`` (:func:`informative_probes`) with the normals ``planned`` (K, 3) and each
    of ``normals`` (C, 3) added, (C,) [m]; candidates whose normals agree to NORMAL_BIN (most,
    on a face or round a cylinder at other heights) are evaluated once."""
    _, first, inverse = np.unique(np.round(normals / NORMAL_BIN), axis=0, return_index=True, return_inverse=True)
    sig = np.array([sigma_after(np.vstack([planned, normals[i]])) for i in first])
    return np.asarray(sig[np.ravel(inverse)])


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
