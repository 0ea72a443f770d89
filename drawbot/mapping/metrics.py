"""Mapping quality: the paper's local (eq. 3) and global (eq. 4) errors and more."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from drawbot.mapping.base import MappedDrawing
from drawbot.surfaces.base import Surface


@dataclass(frozen=True)
class MappingMetrics:
    """local_*: relative segment-length error (eq. 3), unitless; global_*: crossing
    distance error (eq. 4) [m]; off_surface_max_m [m]; turning_rms_rad: RMS of the
    difference between mapped (geodesic) and page turning angles [rad]."""

    local_mean: float
    local_max: float
    global_mean_m: float
    global_max_m: float
    n_crossings: int
    off_surface_max_m: float
    turning_rms_rad: float


def local_errors(mapped: MappedDrawing) -> np.ndarray:
    """Eq. 3 per segment, all strokes concatenated: (|q_i q_i+1| - |p_i p_i+1|) / |p_i p_i+1|.

    Zero-length page segments are skipped.
    """
    out = []
    for stroke, path in mapped.paths():
        p = stroke.segment_lengths_m
        q = np.linalg.norm(np.diff(path.points_m, axis=0), axis=1)
        keep = p > 0
        out.append((q[keep] - p[keep]) / p[keep])
    return np.concatenate(out) if out else np.zeros(0)


def crossing_pairs(mapped: MappedDrawing, tolerance_m: float = 1e-6
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closest point pairs of strokes that touch on the page (eq. 4's p_m, p_n).

    For every pair of strokes, the pair of points with the smallest page
    distance is kept when that distance is at most ``tolerance_m``. A stroke
    that touches itself (a closed circle or star: its last point on its first)
    counts as a pair with itself, through two non-neighbouring points, so its
    closing gap is a global error too.
    Returns (page distance (K,) [m], mapped 3D distance (K,) [m], stroke pairs (K, 2)).
    """
    pages, spaces, ids = [], [], []
    for k, (stroke, path) in enumerate(mapped.paths()):
        pages.append(stroke.points_m)
        spaces.append(path.points_m)
        ids.append(np.full(len(stroke), k))
    none = np.zeros(0), np.zeros(0), np.zeros((0, 2), dtype=int)
    if not pages:
        return none
    page, space, sid = np.concatenate(pages), np.concatenate(spaces), np.concatenate(ids)
    pairs = cKDTree(page).query_pairs(tolerance_m, output_type="ndarray")
    if len(pairs) == 0:
        return none
    pairs = pairs[(sid[pairs[:, 0]] != sid[pairs[:, 1]])
                  | (np.abs(pairs[:, 0] - pairs[:, 1]) > 1)]
    if len(pairs) == 0:
        return none
    d_page = np.linalg.norm(page[pairs[:, 0]] - page[pairs[:, 1]], axis=1)
    stroke_pair = np.sort(sid[pairs], axis=1)
    order = np.lexsort((d_page, stroke_pair[:, 1], stroke_pair[:, 0]))
    stroke_pair, pairs, d_page = stroke_pair[order], pairs[order], d_page[order]
    first = np.ones(len(order), dtype=bool)
    first[1:] = np.any(stroke_pair[1:] != stroke_pair[:-1], axis=1)
    pairs, d_page, stroke_pair = pairs[first], d_page[first], stroke_pair[first]
    d_space = np.linalg.norm(space[pairs[:, 0]] - space[pairs[:, 1]], axis=1)
    return d_page, d_space, stroke_pair


def global_errors_m(mapped: MappedDrawing, tolerance_m: float = 1e-6) -> np.ndarray:
    """Eq. 4 per touching stroke pair (and per closed stroke): |q_m q_n| - |p_m p_n| [m]."""
    d_page, d_space, _ = crossing_pairs(mapped, tolerance_m)
    return d_space - d_page


def turning_rms_rad(mapped: MappedDrawing) -> float:
    """RMS difference between the turning angles of mapped strokes (measured in the
    tangent plane, i.e. geodesic turning) and of the page strokes [rad]."""
    diffs = []
    for stroke, path in mapped.paths():
        if len(stroke) < 3:
            continue
        p = np.diff(stroke.points_m, axis=0)
        page_turn = np.arctan2(p[:-1, 0] * p[1:, 1] - p[:-1, 1] * p[1:, 0],
                               np.einsum("ki,ki->k", p[:-1], p[1:]))
        q = np.diff(path.points_m, axis=0)
        n = path.normals[1:-1]
        a = q[:-1] - np.einsum("ki,ki->k", q[:-1], n)[:, None] * n
        b = q[1:] - np.einsum("ki,ki->k", q[1:], n)[:, None] * n
        turn = np.arctan2(np.einsum("ki,ki->k", np.cross(a, b), n), np.einsum("ki,ki->k", a, b))
        keep = (np.linalg.norm(p[:-1], axis=1) > 0) & (np.linalg.norm(p[1:], axis=1) > 0)
        diffs.append(np.angle(np.exp(1j * (turn - page_turn)))[keep])
    if not diffs:
        return 0.0
    d = np.concatenate(diffs)
    return float(np.sqrt(np.mean(d * d))) if len(d) else 0.0


def off_surface_m(mapped: MappedDrawing, surface: Surface) -> np.ndarray:
    """Distance of every mapped point from the surface [m] (exact on meshes; on point
    clouds, from the moving-least-squares surface)."""
    pts = [path.points_m for _, path in mapped.paths()]
    return surface.project(np.concatenate(pts)).distance_m if pts else np.zeros(0)


def evaluate(mapped: MappedDrawing, surface: Surface, tolerance_m: float = 1e-6
             ) -> MappingMetrics:
    local = np.abs(local_errors(mapped))
    glob = np.abs(global_errors_m(mapped, tolerance_m))
    off = off_surface_m(mapped, surface)
    return MappingMetrics(
        local_mean=float(local.mean()) if len(local) else 0.0,
        local_max=float(local.max()) if len(local) else 0.0,
        global_mean_m=float(glob.mean()) if len(glob) else 0.0,
        global_max_m=float(glob.max()) if len(glob) else 0.0,
        n_crossings=len(glob),
        off_surface_max_m=float(off.max()) if len(off) else 0.0,
        turning_rms_rad=turning_rms_rad(mapped),
    )
