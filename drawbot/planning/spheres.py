"""Spheres that enclose convex bodies: the geometry of a conservative collision broad phase.

A convex polytope (a link's collision hull, a pen's convex parts) is split into
the cells of a Voronoi partition of a few centres; each cell is a convex
polytope whose vertices are computed exactly (half-space intersection), and
its sphere encloses every vertex, hence the whole cell. The union of the
spheres therefore contains the whole body, not only its vertices; ``margin_m``
inflates every radius further (Bullet inflates hulls by a collision margin).
Lengths in m, in the body's own frame.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.optimize import linprog
from scipy.spatial import ConvexHull, HalfspaceIntersection

from drawbot.pen_model import CollisionPart

#: Sides of the prism that stands in for a cylinder part (it circumscribes the cylinder).
CYLINDER_SIDES = 24


@dataclass(frozen=True, eq=False)
class SphereSet:
    """Spheres fixed in one frame: ``centres`` (K, 3) [m], ``radii`` (K,) [m]."""

    centres: np.ndarray
    radii: np.ndarray

    def __post_init__(self) -> None:
        if self.centres.ndim != 2 or self.centres.shape[1] != 3 or self.radii.shape != (len(self.centres),):
            raise ValueError(f"centres must be (K, 3) and radii (K,), got {self.centres.shape}, "
                             f"{self.radii.shape}")

    def __len__(self) -> int:
        return len(self.radii)

    def transformed(self, T: npt.ArrayLike) -> SphereSet:
        """The spheres in another frame: ``T`` (4, 4) maps this frame to it."""
        M = np.asarray(T, dtype=float)
        return SphereSet(self.centres @ M[:3, :3].T + M[:3, 3], self.radii.copy())

    def contains(self, points: npt.ArrayLike) -> np.ndarray:
        """(N,) whether each of ``points`` (N, 3) lies in some sphere."""
        P = np.asarray(points, dtype=float)
        d = np.linalg.norm(P[:, None, :] - self.centres[None], axis=2)
        return np.asarray(np.any(d <= self.radii[None], axis=1))

    @staticmethod
    def concat(sets: Sequence[SphereSet]) -> SphereSet:
        if not sets:
            return SphereSet(np.zeros((0, 3)), np.zeros(0))
        return SphereSet(np.vstack([s.centres for s in sets]), np.concatenate([s.radii for s in sets]))


def _halfspaces(vertices: np.ndarray) -> np.ndarray:
    """(F, 4) rows [n, d] with n·x + d <= 0 inside the convex hull of ``vertices`` (N, 3)."""
    return np.asarray(ConvexHull(vertices).equations)


def _cell_vertices(halfspaces: np.ndarray) -> np.ndarray:
    """Vertices (M, 3) of the polytope {x: n·x + d <= 0}, empty (0, 3) when it has no interior."""
    A, b = halfspaces[:, :3], halfspaces[:, 3]
    norms = np.linalg.norm(A, axis=1)
    # Chebyshev centre: the deepest interior point, found by a small LP (maximise the depth t).
    res = linprog(c=[0.0, 0.0, 0.0, -1.0], A_ub=np.hstack([A, norms[:, None]]), b_ub=-b,
                  bounds=[(None, None)] * 3 + [(0.0, None)], method="highs")
    if not res.success or res.x[3] < 1e-7:
        return np.zeros((0, 3))
    return np.asarray(HalfspaceIntersection(halfspaces, res.x[:3]).intersections)


def _enclosing_centre(points: np.ndarray, iterations: int = 200) -> np.ndarray:
    """A near-minimal enclosing ball centre of ``points`` (Badoiu-Clarkson iterations)."""
    c = points.mean(axis=0)
    for t in range(1, iterations + 1):
        far = points[np.argmax(np.einsum("ij,ij->i", points - c, points - c))]
        c = c + (far - c) / (t + 1)
    return c


def cover_polytopes(parts: Sequence[npt.ArrayLike], seeds: npt.ArrayLike, margin_m: float) -> SphereSet:
    """Spheres, one per seed, whose union contains the union of the convex ``parts``.

    parts: vertex arrays (N_j, 3), each a convex polytope (its hull); seeds: (K, 3) the
    Voronoi sites that split them into cells. A seed whose cell misses every part gets
    no sphere. Every radius is the farthest cell vertex from the sphere's centre plus
    ``margin_m``.
    """
    S = np.asarray(seeds, dtype=float)
    hulls = [_halfspaces(np.asarray(v, dtype=float)) for v in parts]
    centres, radii = [], []
    for i in range(len(S)):
        others = np.delete(S, i, axis=0)
        # Closer to seed i than to seed j: 2 (s_j - s_i)·x + |s_i|² - |s_j|² <= 0.
        bis = np.hstack([2.0 * (others - S[i]), (S[i] @ S[i] - np.sum(others**2, axis=1))[:, None]])
        pts = [_cell_vertices(np.vstack([h, bis])) for h in hulls]
        cell = np.vstack(pts)
        if len(cell) == 0:
            continue
        c = _enclosing_centre(cell)
        centres.append(c)
        radii.append(float(np.max(np.linalg.norm(cell - c, axis=1))) + margin_m)
    return SphereSet(np.array(centres).reshape(-1, 3), np.array(radii))


def _lloyd_sites(vertices: np.ndarray, k: int, seed: int, n_samples: int = 3000,
                 iterations: int = 15) -> np.ndarray:
    """``k`` sites spreading over the hull of ``vertices`` (k-means of uniform samples inside)."""
    H = _halfspaces(vertices)
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    rng = np.random.default_rng(seed)
    pts = rng.uniform(lo, hi, (n_samples, 3))
    pts = pts[np.all(pts @ H[:, :3].T + H[:, 3] <= 0.0, axis=1)]
    centred = pts - pts.mean(axis=0)
    axis = np.linalg.svd(centred, full_matrices=False)[2][0]
    t = centred @ axis
    sites = np.array([pts[np.argmin(np.abs(t - x))] for x in np.quantile(t, (np.arange(k) + 0.5) / k)])
    for _ in range(iterations):
        label = np.argmin(np.sum((pts[:, None] - sites[None]) ** 2, axis=2), axis=1)
        sites = np.array([pts[label == j].mean(axis=0) if np.any(label == j) else sites[j] for j in range(k)])
    return sites


def cover_convex(vertices: npt.ArrayLike, k: int, margin_m: float, seed: int = 0) -> SphereSet:
    """``k`` spheres covering the convex hull of ``vertices`` (N, 3), inflated by ``margin_m``."""
    V = np.asarray(vertices, dtype=float)
    if V.ndim != 2 or V.shape[1] != 3 or len(V) < 4:
        raise ValueError(f"vertices must be (N >= 4, 3), got {V.shape}")
    return cover_polytopes([V], _lloyd_sites(V, k, seed), margin_m)


def part_vertices(part: CollisionPart) -> np.ndarray:
    """Vertices (N, 3), pen frame, of a convex polytope containing the collision ``part``
    (a cylinder becomes its circumscribed prism)."""
    if part.kind == "hull":
        local = np.asarray(part.vertices, dtype=float)
    elif part.kind == "box":
        signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
        local = signs * np.asarray(part.half_extents)
    else:
        a = 2.0 * np.pi * np.arange(CYLINDER_SIDES) / CYLINDER_SIDES
        r = part.radius / np.cos(np.pi / CYLINDER_SIDES)
        ring = np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
        h = 0.5 * part.length
        local = np.vstack([np.hstack([ring, np.full((len(a), 1), z)]) for z in (-h, h)])
    return np.asarray(part.T_pen_part.apply(local))


def cover_along_axis(parts: Sequence[CollisionPart], spacing_m: float, margin_m: float) -> SphereSet:
    """Spheres on the pen axis (the pen frame's z) every ``spacing_m``, covering every part."""
    verts = [part_vertices(p) for p in parts]
    allv = np.vstack(verts)
    z0, z1 = float(allv[:, 2].min()), float(allv[:, 2].max())
    n = max(1, int(np.ceil((z1 - z0) / spacing_m)))
    z = z0 + (np.arange(n) + 0.5) * (z1 - z0) / n
    return cover_polytopes(verts, np.stack([np.zeros(n), np.zeros(n), z], axis=1), margin_m)


def radial_extent(parts: Sequence[CollisionPart]) -> tuple[float, float, float]:
    """(radius about the pen axis, z min, z max) [m] of a cylinder containing every part."""
    allv = np.vstack([part_vertices(p) for p in parts])
    return (float(np.max(np.linalg.norm(allv[:, :2], axis=1))), float(allv[:, 2].min()),
            float(allv[:, 2].max()))
