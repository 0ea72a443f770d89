"""Chebyshev-net decal: drape the page on the surface like woven cloth.

A Chebyshev net is a map of the page grid onto the surface in which every
grid edge keeps its length: the threads of a fabric do not stretch, they
shear. Built here with the discrete compass construction on a grid of
``spacing_m`` (the stroke point spacing, 1 mm by default):

* the two generators through the anchor (page x and y axes) are discrete
  geodesics: each node lies on the surface, one spacing from the previous
  node, in the plane of the previous chord and the surface normal;
* every other node X[i, j] is the point of the surface one spacing away from
  both X[i-1, j] and X[i, j-1] (signs toward the anchor), on the far side of
  X[i-1, j-1] - the intersection of two spheres with the surface.

The nodes of one anti-diagonal |i| + |j| = L depend only on level L - 1, so a
level is solved for all four quadrants at once with one batched closest-point
query (``Surface.project_points``) and a fixed number of small array operations
on precomputed index arrays; each node is solved relative to its predecessor,
which keeps the edge lengths at the spacing to ~1e-15 relative. Page points
between nodes are interpolated bilinearly in their cell and snapped to the
surface.

Properties: on a developable surface (cylinder, box face) the net is the
isometric unrolling. On any surface the lengths along page x and page y lines
are kept exactly at the grid spacing (local error ~0 for axis-aligned
strokes and for lattices), and the map is one function of the page, so
crossing strokes meet (global error ~0). Strokes at an angle to the axes see
the net's shear: on doubly curved surfaces their lengths change, less than
with a conformal or exponential map near the axes and more near the corners.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from drawbot.mapping.base import Mapper, TangentFrame, concat_pages, split
from drawbot.strokes.model import Stroke
from drawbot.surfaces.base import Surface


@dataclass(frozen=True, eq=False)
class Net:
    """Nodes (I, J, 3) [m], normals (I, J, 3), ok (I, J); node (i, j) is page
    point ((i + i0) * spacing, (j + j0) * spacing)."""

    nodes_m: np.ndarray
    normals: np.ndarray
    ok: np.ndarray
    i0: int
    j0: int
    spacing_m: float


@dataclass(frozen=True, eq=False)
class _Level:
    """The nodes of one level |i| + |j| = L of a net, as flat indices into its (I * J) nodes:
    ``nodes`` (K,) with the ``n_axis`` generator nodes first; ``pred`` their predecessors
    A (along i, or along j on the j axis), B (along j) and C (diagonal) (3K; all A on the
    axes), then from level 2 on the node before A of each axis node (n_axis); ``steps``
    (n_axis, 2) the signs (si, sj) of the axis nodes."""

    level: int
    nodes: np.ndarray
    pred: np.ndarray
    n_axis: int
    steps: np.ndarray


@lru_cache(maxsize=32)
def _levels(i_lo: int, i_hi: int, j_lo: int, j_hi: int) -> tuple[_Level, ...]:
    """The levels L >= 1 of the net over i_lo..i_hi x j_lo..j_hi (flat index (i - i_lo) * J
    + (j - j_lo)), in order."""
    n_j = j_hi - j_lo + 1
    ii, jj = (g.ravel() for g in np.meshgrid(np.arange(i_lo, i_hi + 1),
                                             np.arange(j_lo, j_hi + 1), indexing="ij"))
    si, sj = np.sign(ii), np.sign(jj)
    level = np.abs(ii) + np.abs(jj)
    interior = (si != 0) & (sj != 0)
    order = np.lexsort((interior, level))
    order = order[level[order] > 0]
    ii, jj, si, sj, level, interior = (v[order] for v in (ii, jj, si, sj, level, interior))

    def flat(i: np.ndarray, j: np.ndarray) -> np.ndarray:
        return (i - i_lo) * n_j + (j - j_lo)

    # on the axes A = B = C is the previous axis node
    a = flat(ii - si, jj - np.where(si == 0, sj, 0))
    b = np.where(interior, flat(ii, jj - sj), a)
    c = np.where(interior, flat(ii - si, jj - sj), a)
    behind = flat(ii - 2 * si, jj - 2 * np.where(si == 0, sj, 0))
    ends = np.searchsorted(level, np.arange(1, int(level[-1]) + 2 if len(level) else 1))
    out = []
    for lv, (start, stop) in enumerate(zip(ends[:-1], ends[1:], strict=True), start=1):
        sel = slice(start, stop)
        n_axis = int(np.count_nonzero(~interior[sel]))
        ax = slice(start, start + n_axis)
        pred = [a[sel], b[sel], c[sel]] + ([behind[ax]] if lv > 1 else [])
        out.append(_Level(lv, flat(ii[sel], jj[sel]), np.concatenate(pred), n_axis,
                          np.column_stack([si[ax], sj[ax]]).astype(float)))
    return tuple(out)


# dot products come out repeated in all three columns, so that "scalars" combine with
# vectors element by element (cheaper than broadcasting a column on small arrays)
_ONES = np.ones((3, 3))
_NEXT = np.array([1, 2, 0])
_PREV = np.array([2, 0, 1])


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot products of (K, 3) arrays, each repeated across its row (K, 3)."""
    return (a * b) @ _ONES


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross products (K, 3)."""
    return (a.take(_NEXT, axis=1) * b.take(_PREV, axis=1)
            - a.take(_PREV, axis=1) * b.take(_NEXT, axis=1))


def _solve(n1: np.ndarray, p1: np.ndarray, m: np.ndarray, m_rolled: tuple[np.ndarray, np.ndarray],
           d2: np.ndarray, ref: np.ndarray, radius2: float
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points on the planes n1 . x = n1 . p1 and m . x = d2 at distance sqrt(radius2) from
    the origin, the root on the side of ``ref`` (all relative to the sphere's centre; n1
    and m unit, d2 (K, 3) repeated, ``m_rolled`` the columns of m rolled by one and two).

    Returns (points (K, 3), disc (K, 3), w2 (K, 3)), the last two repeated across their
    rows: the line meets the sphere where disc >= 0; the planes meet at an angle (their
    normals' cross product is longer than 1e-9) where w2 > 1e-18."""
    w = n1.take(_NEXT, axis=1) * m_rolled[1] - n1.take(_PREV, axis=1) * m_rolled[0]  # n1 x m
    w2 = np.maximum(_dot(w, w), 1e-300)  # = 1 - (n1 . m)^2, the Gram determinant
    d1 = _dot(n1, p1)
    c = _dot(n1, m)
    x0 = ((d1 - c * d2) / w2) * n1 + ((d2 - c * d1) / w2) * m  # the line's point nearest 0
    disc = radius2 - _dot(x0, x0)
    # along the line w to the sphere, on the side of ref (+ on a tie)
    t = np.copysign(np.sqrt(np.maximum(disc, 0.0) / w2), _dot(w, ref) + 0.0)
    return x0 + t * w, disc, w2


def build_net(surface: Surface, frame: TangentFrame, spacing_m: float, i_range: tuple[int, int],
              j_range: tuple[int, int], refinements: int = 1) -> Net:
    """Compass-construct the Chebyshev net over node indices i_range x j_range (both
    including 0, the anchor).

    Per level, every node is solved relative to its predecessor A: the point on the
    plane of the surface (tangent at the guess, then at its closest surface point -
    ``refinements`` times) and on the plane m . (x - A) = d2 at one spacing from A. Off the
    axes m is along A -> B and d2 = |AB| / 2 (the bisector plane of A and B, so the node is
    one spacing from both); the guess is the parallelogram A + B - C with the blended normal
    of A, B, C. On an axis m is normal to the previous chord and to the surface at A
    (d2 = 0) and the guess one chord further.
    """
    (i_lo, i_hi), (j_lo, j_hi) = i_range, j_range
    shape = (i_hi - i_lo + 1, j_hi - j_lo + 1)
    h = spacing_m
    h2 = h * h
    n_nodes = shape[0] * shape[1]
    x = np.zeros((n_nodes, 3))
    nrm = np.zeros((n_nodes, 3))
    # per node: disc and w2 of the first solve (see _solve), then per refinement whether
    # the surface point is on the surface (1.0 or 0.0) and disc and w2 of its solve
    flags = np.zeros((n_nodes, 3 * refinements + 2))
    anchor = -i_lo * shape[1] - j_lo
    x[anchor], nrm[anchor], flags[anchor] = frame.origin_m, frame.normal, 1.0
    page_axes = np.array([frame.x, frame.y])
    for lv in _levels(i_lo, i_hi, j_lo, j_hi):
        k, n_axis = len(lv.nodes), lv.n_axis
        pos = x.take(lv.pred, axis=0)
        a, b, c = pos[:k], pos[k:2 * k], pos[2 * k:3 * k]
        nor = nrm.take(lv.pred[:3 * k], axis=0)
        na, nb, nc = nor[:k], nor[k:2 * k], nor[2 * k:]
        e = b - a
        en = np.sqrt(_dot(e, e))
        m = e / np.maximum(en, 1e-300)
        d2 = 0.5 * en
        guess = b - c  # A + B - C, relative to A
        n_guess = na + nb - nc
        n_guess /= np.sqrt(_dot(n_guess, n_guess))
        if n_axis:
            # on the axes A = B = C: d2 = 0 and n_guess = the normal at A are right already
            chord = lv.steps @ page_axes if lv.level == 1 else a[:n_axis] - pos[3 * k:]
            m_axis = _cross(chord, na[:n_axis])
            m[:n_axis] = m_axis / np.maximum(np.sqrt(_dot(m_axis, m_axis)), 1e-300)
            guess[:n_axis] = chord * (h / np.sqrt(_dot(chord, chord)))
        m_rolled = (m.take(_NEXT, axis=1), m.take(_PREV, axis=1))
        rel, disc, w2 = _solve(n_guess, guess, m, m_rolled, d2, guess, h2)
        normals, checks = n_guess, [disc[:, :1], w2[:, :1]]
        for _ in range(refinements):
            points, normals, on_surface = surface.project_points(a + rel)
            rel, disc, w2 = _solve(normals, points - a, m, m_rolled, d2, rel, h2)
            checks += [on_surface[:, None], disc[:, :1], w2[:, :1]]
        x[lv.nodes] = a + rel
        nrm[lv.nodes] = normals
        flags[lv.nodes] = np.concatenate(checks, axis=1)
    good = np.all(flags[:, 0::3] >= 0, axis=1) & np.all(flags[:, 1::3] > 1e-18, axis=1)
    good &= np.all(flags[:, 2::3] > 0.5, axis=1)
    return Net(x.reshape(shape + (3,)), nrm.reshape(shape + (3,)),
               _cone_and(good.reshape(shape), -i_lo, -j_lo), i_lo, j_lo, h)


def _cone_and(good: np.ndarray, i0: int, j0: int) -> np.ndarray:
    """ok (I, J): a node is good and so are both its predecessors (toward the anchor at
    (i0, j0)) - i.e. every node of the rectangle between it and the anchor is good."""
    ok = np.empty_like(good)
    for rows in (slice(i0, None), slice(i0, None, -1)):
        for cols in (slice(j0, None), slice(j0, None, -1)):
            quadrant = np.logical_and.accumulate(good[rows, cols], axis=0)
            ok[rows, cols] = np.logical_and.accumulate(quadrant, axis=1)
    return ok


class ChebyshevNet(Mapper):
    """Map strokes through a Chebyshev net built around the anchor (see module docstring)."""

    name = "chebyshev"

    def __init__(self, spacing_m: float = 1e-3, refinements: int = 1) -> None:
        self.spacing_m, self.refinements = spacing_m, refinements

    def prepare(self, surface: Surface) -> None:
        surface.prepare()

    def map_strokes(self, strokes: list[Stroke], surface: Surface, frame: TangentFrame
                    ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        page, offsets = concat_pages(strokes)
        h = self.spacing_m
        u = page / h
        lo = np.minimum(np.floor(u.min(axis=0) + 1e-9), 0).astype(int)
        hi = np.maximum(np.ceil(u.max(axis=0) - 1e-9), 0).astype(int)
        hi = np.maximum(hi, lo + 1)
        net = build_net(surface, frame, h, (int(lo[0]), int(hi[0])), (int(lo[1]), int(hi[1])),
                        self.refinements)
        pts, nrm, ok = sample_net(net, page, surface)
        return list(zip(split(pts, offsets), split(nrm, offsets), split(ok, offsets),
                        strict=True))


def sample_net(net: Net, page_m: np.ndarray, surface: Surface
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Map page points (P, 2) [m] through the net: exact at nodes, bilinear + snap between."""
    g = page_m / net.spacing_m - np.array([net.i0, net.j0])
    nearest = np.rint(g)
    at_node = np.all(np.abs(g - nearest) < 1e-7, axis=1)
    size = np.array(net.ok.shape)
    cell = np.clip(np.floor(g), 0, size - 2).astype(int)
    f = g - cell
    ci, cj = cell[:, 0], cell[:, 1]
    corners = [(ci, cj), (ci + 1, cj), (ci, cj + 1), (ci + 1, cj + 1)]
    wts = [(1 - f[:, 0]) * (1 - f[:, 1]), f[:, 0] * (1 - f[:, 1]), (1 - f[:, 0]) * f[:, 1],
           f[:, 0] * f[:, 1]]
    blend = sum(w[:, None] * net.nodes_m[a, b] for w, (a, b) in zip(wts, corners, strict=True))
    corner_ok = np.all([net.ok[a, b] for a, b in corners], axis=0)
    inside = np.all((f >= -1e-7) & (f <= 1 + 1e-7), axis=1)
    pts = np.asarray(blend, dtype=float).copy()
    nrm = np.zeros_like(pts)
    ok = corner_ok & inside
    node = np.clip(nearest.astype(int), 0, size - 1)
    pts[at_node] = net.nodes_m[node[at_node, 0], node[at_node, 1]]
    nrm[at_node] = net.normals[node[at_node, 0], node[at_node, 1]]
    ok[at_node] = net.ok[node[at_node, 0], node[at_node, 1]]
    between = ~at_node
    if between.any():
        proj = surface.project(pts[between])
        pts[between], nrm[between] = proj.points_m, proj.normals
        ok[between] &= proj.on_surface
    return pts, nrm, ok
