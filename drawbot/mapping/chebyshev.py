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
query. Page points between nodes are interpolated bilinearly in their cell
and snapped to the surface.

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
from drawbot.surfaces.vec import cross, dot, norm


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


@lru_cache(maxsize=32)
def _levels(i_lo: int, i_hi: int, j_lo: int, j_hi: int) -> list[tuple[np.ndarray, ...]]:
    """Per level L >= 1: (i, j, si, sj) arrays of the nodes with |i| + |j| = L."""
    ii, jj = np.meshgrid(np.arange(i_lo, i_hi + 1), np.arange(j_lo, j_hi + 1), indexing="ij")
    ii, jj = ii.ravel(), jj.ravel()
    level = np.abs(ii) + np.abs(jj)
    out = []
    for lv in range(1, int(level.max()) + 1 if len(level) else 1):
        sel = level == lv
        i, j = ii[sel], jj[sel]
        out.append((i, j, np.sign(i), np.sign(j)))
    return out


def _solve(n1: np.ndarray, p1: np.ndarray, m: np.ndarray, p2: np.ndarray, centre: np.ndarray,
           radius: float, ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Points on the planes (n1, p1) and (m, p2) at ``radius`` from ``centre``, the root
    nearer ``ref``; returns (points (K, 3), solvable (K,))."""
    w = cross(n1, m)
    wn = norm(w)
    w = w / np.maximum(wn, 1e-300)[:, None]
    c = dot(n1, m)
    d1 = dot(n1, p1)
    d2 = dot(m, p2)
    det = np.maximum(1.0 - c * c, 1e-300)
    x0 = ((d1 - c * d2) / det)[:, None] * n1 + ((d2 - c * d1) / det)[:, None] * m
    r = x0 - centre
    wr = dot(w, r)
    disc = wr * wr - dot(r, r) + radius * radius
    root = np.sqrt(np.maximum(disc, 0.0))
    xa = x0 + (-wr + root)[:, None] * w
    xb = x0 + (-wr - root)[:, None] * w
    pick_a = norm(xa - ref) <= norm(xb - ref)
    return np.where(pick_a[:, None], xa, xb), (disc >= 0) & (wn > 1e-9)


def build_net(surface: Surface, frame: TangentFrame, spacing_m: float, i_range: tuple[int, int],
              j_range: tuple[int, int], refinements: int = 1) -> Net:
    """Compass-construct the Chebyshev net over node indices i_range x j_range (both
    including 0, the anchor)."""
    (i_lo, i_hi), (j_lo, j_hi) = i_range, j_range
    shape = (i_hi - i_lo + 1, j_hi - j_lo + 1)
    x = np.zeros(shape + (3,))
    nrm = np.zeros(shape + (3,))
    ok = np.zeros(shape, dtype=bool)
    x[-i_lo, -j_lo], nrm[-i_lo, -j_lo], ok[-i_lo, -j_lo] = frame.origin_m, frame.normal, True
    h = spacing_m
    for i, j, si, sj in _levels(i_lo, i_hi, j_lo, j_hi):
        gi, gj = i - i_lo, j - j_lo
        axis = (si == 0) | (sj == 0)
        # predecessor A along i (or along j on the j axis), B along j, C diagonal
        ai, aj = gi - si, gj - np.where(si == 0, sj, 0)
        bi, bj = gi - np.where(sj == 0, si, 0), gj - sj
        a, na, oka = x[ai, aj], nrm[ai, aj], ok[ai, aj]
        b, nb, okb = x[bi, bj], nrm[bi, bj], ok[bi, bj]
        c_, nc = x[gi - si, gj - sj], nrm[gi - si, gj - sj]
        # axis nodes: previous chord direction (the frame axis at the anchor)
        step_dir = si[:, None] * frame.x + sj[:, None] * frame.y
        far = (np.abs(i) + np.abs(j)) >= 2
        pi_, pj_ = ai - si, aj - np.where(si == 0, sj, 0)
        pi_, pj_ = np.clip(pi_, 0, shape[0] - 1), np.clip(pj_, 0, shape[1] - 1)
        chord = np.where(far[:, None], a - x[pi_, pj_], step_dir * h)
        chord /= norm(chord)[:, None]
        m_axis = cross(chord, na)
        m_axis /= np.maximum(norm(m_axis)[:, None], 1e-300)
        e = b - a
        m_int = e / np.maximum(norm(e)[:, None], 1e-300)
        m = np.where(axis[:, None], m_axis, m_int)
        p2 = np.where(axis[:, None], a, 0.5 * (a + b))
        guess = np.where(axis[:, None], a + h * chord, a + b - c_)
        n_guess = np.where(axis[:, None], na, na + nb - nc)
        n_guess /= norm(n_guess)[:, None]
        pts, solvable = _solve(n_guess, guess, m, p2, a, h, guess)
        for _ in range(refinements):
            proj = surface.project(pts)
            pts, solvable2 = _solve(proj.normals, proj.points_m, m, p2, a, h, pts)
            solvable = solvable & solvable2 & proj.on_surface
        x[gi, gj], nrm[gi, gj] = pts, proj.normals
        ok[gi, gj] = oka & okb & solvable
    return Net(x, nrm, ok, i_lo, j_lo, h)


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
