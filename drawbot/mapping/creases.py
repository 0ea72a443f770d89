"""Creases on a mapped stroke: where the surface's normal jumps between two of its points.

A mapping samples a stroke about every millimetre, so a crease of the surface (a bottle's
shoulder, a box's edge) falls somewhere between two samples, and the pen's turn from one
face's normal to the other is spread over that whole sample step. The pen then tilts while
the tip travels up to a millimetre on the wrong face, and the drawing lifts the pen over
the edge a sample step early (:mod:`drawbot.control.drawing`), leaving that much undrawn.
:func:`sharpen_creases` finds each crease along the step by bisection and puts a point on
each side of it, ``CREASE_SIDE_M`` apart: the turn happens at the crease.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from drawbot.mapping.base import MappedDrawing, MappedLayer, SurfacePath
from drawbot.surfaces.base import Projection, Surface

#: A step whose normals turn by more than this is searched for a crease [rad]. A smooth
#: surface turns this much within one 1 mm step only where its radius is under about 4 mm.
CREASE_TURN_RAD = np.radians(15.0)
#: The two points put at a crease lie this far apart along the step [m].
CREASE_SIDE_M = 1e-4
BISECTIONS = 14  # halvings of the step: a 1 mm step is searched to 0.06 um


def sharpen_creases(mapped: MappedDrawing, surface: Surface,
                    min_turn_rad: float = CREASE_TURN_RAD) -> MappedDrawing:
    """``mapped`` with a point on each side of every crease of ``surface`` its paths cross
    (a step whose normals turn by more than ``min_turn_rad``); paths without one are kept."""
    layers = tuple(MappedLayer(layer.name, layer.color,
                               tuple(sharpen_path(p, surface, min_turn_rad) for p in layer.paths))
                   for layer in mapped.layers)
    return replace(mapped, layers=layers)


def sharpen_path(path: SurfacePath, surface: Surface, min_turn_rad: float = CREASE_TURN_RAD) -> SurfacePath:
    """``path`` (surface frame [m]) with a point on each side of each crease (see the module)."""
    if len(path) < 2:
        return path
    pts, nrm = path.points_m, path.normals
    turn = np.arccos(np.clip(np.sum(nrm[:-1] * nrm[1:], axis=1), -1.0, 1.0))
    steps = np.flatnonzero((turn > min_turn_rad)
                           & (np.linalg.norm(np.diff(pts, axis=0), axis=1) > 2.0 * CREASE_SIDE_M))
    if len(steps) == 0:
        return path
    before, after = _crease_sides(pts[steps], pts[steps + 1], nrm[steps], nrm[steps + 1], surface)
    new_pts, new_nrm = list(pts), list(nrm)
    for j in range(len(steps) - 1, -1, -1):  # from the end, so the indices before stay valid
        k = int(steps[j]) + 1
        new_pts[k:k] = [before.points_m[j], after.points_m[j]]
        new_nrm[k:k] = [before.normals[j], after.normals[j]]
    return SurfacePath(np.array(new_pts), np.array(new_nrm))


def _crease_sides(a: np.ndarray, b: np.ndarray, n_a: np.ndarray, n_b: np.ndarray,
                  surface: Surface) -> tuple[Projection, Projection]:
    """The surface points ``CREASE_SIDE_M / 2`` before and after the crease on each chord
    a→b (M, 3) whose ends have normals ``n_a``, ``n_b``.

    Bisection finds where along the chord the surface's normal changes from nearer ``n_a``
    to nearer ``n_b``; the crease is the point nearest there on the line where the two
    faces' tangent planes meet (a chord cuts a convex corner: its own points project up to
    a few tenths of a millimetre away from it)."""
    lo, hi = np.zeros(len(a)), np.ones(len(a))
    for _ in range(BISECTIONS):
        mid = 0.5 * (lo + hi)
        n = surface.project(a + mid[:, None] * (b - a)).normals
        first_side = np.sum(n * n_a, axis=1) >= np.sum(n * n_b, axis=1)
        lo = np.where(first_side, mid, lo)
        hi = np.where(first_side, hi, mid)
    side_a = surface.project(a + lo[:, None] * (b - a))
    side_b = surface.project(a + hi[:, None] * (b - a))
    c = a + (0.5 * (lo + hi))[:, None] * (b - a)
    na, nb = side_a.normals, side_b.normals
    k = np.sum(na * nb, axis=1)
    ra = np.sum(na * (side_a.points_m - c), axis=1)
    rb = np.sum(nb * (side_b.points_m - c), axis=1)
    det = np.maximum(1.0 - k * k, 1e-12)  # the normals differ by more than the crease turn
    alpha, beta = (ra - k * rb) / det, (rb - k * ra) / det
    x = c + alpha[:, None] * na + beta[:, None] * nb
    far = np.linalg.norm(x - c, axis=1) > np.linalg.norm(b - a, axis=1)  # not a crease: a fold
    x[far] = c[far]
    d = (b - a) / np.linalg.norm(b - a, axis=1, keepdims=True)
    ua = d - np.sum(d * na, axis=1, keepdims=True) * na
    ub = d - np.sum(d * nb, axis=1, keepdims=True) * nb
    ua /= np.maximum(np.linalg.norm(ua, axis=1, keepdims=True), 1e-12)
    ub /= np.maximum(np.linalg.norm(ub, axis=1, keepdims=True), 1e-12)
    before = surface.project(x - 0.5 * CREASE_SIDE_M * ua)
    after = surface.project(x + 0.5 * CREASE_SIDE_M * ub)
    return before, after
