"""Point-cloud surfaces: moving-least-squares projection, outward normals, a mesh."""

from __future__ import annotations

import os
from functools import cached_property

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from drawbot.errors import MappingError
from drawbot.surfaces.base import Projection, Surface, as_points_3d, fit_planes
from drawbot.surfaces.mesh import MeshSurface
from drawbot.surfaces.reconstruct import ball_pivot, smooth_mesh

MIN_POINTS = 100


class PointCloudSurface(Surface):
    """A scanned surface given as points, queried through local weighted planes.

    points_m: (N, 3) [m], object frame, N >= 100, all finite. normals: (N, 3)
    or None to estimate them (Open3D, k nearest). Normals are turned outward:
    towards ``viewpoint_m`` when given (the camera), else away from the
    centroid. Around every point a quadric height field is fitted once to its
    ``k`` nearest neighbours, Gaussian-weighted with a width of
    ``smoothing_spacings`` point spacings; ``project`` blends the patches of
    the nearest points (a smooth moving-least-squares surface). At 0.1 mm
    depth noise and 0.9 mm spacing its normals are within 0.17 deg of the true
    ones (median; 0.4 deg with 3 spacings and 96 neighbours). A
    point farther than ``max_gap_factor`` spacings from every cloud point is
    off the surface.
    """

    def __init__(self, points_m: npt.ArrayLike, normals: npt.ArrayLike | None = None,
                 name: str = "cloud", viewpoint_m: npt.ArrayLike | None = None, k: int = 160,
                 max_gap_factor: float = 3.0, smoothing_spacings: float = 5.0) -> None:
        self.name = name
        pts = np.asarray(points_m, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise MappingError(f"point cloud {name!r}: expected shape (N, 3), got {pts.shape}")
        bad = ~np.isfinite(pts).all(axis=1)
        if bad.any():
            raise MappingError(f"point cloud {name!r}: {int(bad.sum())} of {len(pts)} points are "
                               "NaN or infinite; drop invalid depth pixels first")
        if len(pts) < MIN_POINTS:
            raise MappingError(f"point cloud {name!r} has {len(pts)} points; at least "
                               f"{MIN_POINTS} are needed to fit a surface")
        self.points_m = pts
        self.tree = cKDTree(pts)
        self.k = min(k, len(pts))
        self.max_gap_factor = max_gap_factor
        self.smoothing_spacings = smoothing_spacings
        nrm = _estimate_normals(pts) if normals is None else as_points_3d(normals, "normals")
        if nrm.shape != pts.shape:
            raise MappingError(f"point cloud {name!r}: normals {nrm.shape} do not match points "
                               f"{pts.shape}")
        nrm = nrm / np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-300)
        ref = pts.mean(axis=0) if viewpoint_m is None else np.asarray(viewpoint_m, dtype=float)
        sign = np.einsum("ni,ni->n", nrm, pts - ref)
        if viewpoint_m is not None:
            sign = -sign
        self.normals = nrm * np.where(sign < 0, -1.0, 1.0)[:, None]

    @classmethod
    def load(cls, path: str | os.PathLike[str], name: str | None = None,
             scale_to_m: float = 1.0, viewpoint_m: npt.ArrayLike | None = None
             ) -> PointCloudSurface:
        """Read PLY/PCD/XYZ with Open3D; ``scale_to_m`` converts file units (1e-3 for mm)."""
        import open3d as o3d

        path = os.fspath(path)
        if not os.path.isfile(path):
            raise MappingError(f"{path}: point cloud file not found")
        # The binding takes a filesystem path, a str included; Open3D's stub says os.PathLike.
        pcd = o3d.io.read_point_cloud(path, remove_nan_points=False)  # type: ignore[arg-type]
        pts = np.asarray(pcd.points) * scale_to_m
        nrm = np.asarray(pcd.normals) if pcd.has_normals() else None
        return cls(pts, nrm, name=name or os.path.splitext(os.path.basename(path))[0],
                   viewpoint_m=viewpoint_m)

    @property
    def bounds_m(self) -> tuple[np.ndarray, np.ndarray]:
        return self.points_m.min(axis=0), self.points_m.max(axis=0)

    @cached_property
    def spacing_m(self) -> float:
        d, _ = self.tree.query(self.points_m[:: max(1, len(self.points_m) // 5000)], k=2)
        return float(np.median(d[:, 1]))

    @cached_property
    def patches(self) -> QuadricPatches:
        """Quadric height fields fitted around every point (the set-up of ``project``)."""
        return QuadricPatches.fit(self.points_m, self.normals, self.tree, self.spacing_m,
                                  self.k, self.smoothing_spacings)

    def prepare(self) -> None:
        _ = self.patches, self.patches.affine_maps

    def project(self, points_m: npt.ArrayLike) -> Projection:
        q = as_points_3d(points_m)
        if len(q) == 0:
            empty = np.zeros((0, 3))
            return Projection(empty, empty, np.zeros(0), np.zeros(0, dtype=bool))
        p, n, gap = self.patches.project(q)
        on = gap <= self.max_gap_factor * self.spacing_m
        return Projection(p, n, np.linalg.norm(q - p, axis=1), on)

    def project_points(self, points_m: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray,
                                                             np.ndarray]:
        q = as_points_3d(points_m)
        if len(q) == 0:
            return np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, dtype=bool)
        p, n, gap = self.patches.project_affine(q)
        return p, n, gap <= self.max_gap_factor * self.spacing_m

    def samples(self, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """The vertices and ``n`` samples of ``smooth_mesh`` (the ball-pivoting mesh on the
        smooth surface), or for n <= 0 the raw cloud points. Neighbourhoods of raw
        points carry the scanner noise: a plane through 10 of them tilts by ~0.4 deg
        at 0.1 mm noise and 0.9 mm spacing."""
        if n <= 0:
            return self.points_m, self.normals
        return smooth_mesh(self).samples(n, seed)

    def as_mesh(self) -> MeshSurface:
        cached = self.__dict__.get("_mesh")
        if cached is None:
            cached = ball_pivot(self)
            self.__dict__["_mesh"] = cached
        return cached


def _estimate_normals(pts: np.ndarray, k: int = 20) -> np.ndarray:
    import open3d as o3d

    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    pcd.estimate_normals(o3d.geometry.KDTreeSearchParamKNN(knn=k))
    return np.asarray(pcd.normals).copy()


class QuadricPatches:
    """Per-point local frames and height fields w = c . [1, u, v, u^2, uv, v^2].

    origins_m: (M, 3) [m]; frames: (M, 3, 3) rows t1, t2, n; coeffs: (M, 6) in
    units of ``scale_m`` (u, v, w are divided by it).
    """

    BLEND = 4

    def __init__(self, origins_m: np.ndarray, frames: np.ndarray, coeffs: np.ndarray,
                 scale_m: float, tree: cKDTree) -> None:
        self.origins_m, self.frames, self.coeffs = origins_m, frames, coeffs
        self.scale_m, self.tree = scale_m, tree

    @classmethod
    def fit(cls, points_m: np.ndarray, normals: np.ndarray, tree: cKDTree, spacing_m: float,
            k: int, width_spacings: float = 5.0) -> QuadricPatches:
        frames = np.empty((len(points_m), 3, 3))
        coeffs = np.empty((len(points_m), 6))
        for start in range(0, len(points_m), 4096):
            chunk = slice(start, start + 4096)
            frames[chunk], coeffs[chunk] = _fit_chunk(points_m, normals, tree, points_m[chunk],
                                                      spacing_m, k, width_spacings)
        return cls(points_m, frames, coeffs, spacing_m, tree)

    def project(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(points (N, 3) [m], normals (N, 3), distance to the nearest cloud point (N,) [m])."""
        d, idx = self.tree.query(q, k=self.BLEND + 1)
        w = np.clip(1.0 - (d[:, :-1] / np.maximum(d[:, -1:], 1e-300)) ** 2, 0.0, None) ** 2
        w = (w + 1e-12) / (w + 1e-12).sum(axis=1, keepdims=True)
        idx = idx[:, :-1]
        fr, c, o = self.frames[idx], self.coeffs[idx], self.origins_m[idx]
        local = np.einsum("nbij,nbj->nbi", fr, q[:, None, :] - o) / self.scale_m
        u, v = local[..., 0], local[..., 1]
        h = c[..., 0] + c[..., 1] * u + c[..., 2] * v + c[..., 3] * u * u + c[..., 4] * u * v \
            + c[..., 5] * v * v
        hu = c[..., 1] + 2 * c[..., 3] * u + c[..., 4] * v
        hv = c[..., 2] + c[..., 4] * u + 2 * c[..., 5] * v
        pts = o + self.scale_m * (u[..., None] * fr[:, :, 0] + v[..., None] * fr[:, :, 1]
                                  + h[..., None] * fr[:, :, 2])
        nrm = fr[:, :, 2] - hu[..., None] * fr[:, :, 0] - hv[..., None] * fr[:, :, 1]
        nrm /= np.linalg.norm(nrm, axis=-1, keepdims=True)
        p = np.einsum("nb,nbi->ni", w, pts)
        n = np.einsum("nb,nbi->ni", w, nrm)
        return p, n / np.linalg.norm(n, axis=1, keepdims=True), d[:, 0]


    @cached_property
    def affine_maps(self) -> np.ndarray:
        """(M, 11, 4) per patch, rows of affine functions of [q, 1] (q a query point [m]):
        the local u, v of q (0-1), g = Q [1, u, v] - (0, 0, 0, w) (2-4) for the symmetric Q
        of the height field, with w the local height of q (so that the patch rises by
        [1, u, v] . g above q, and dh/du, dh/dv = 2 g[1], 2 g[2]), the patch's unnormalised
        normal n - dh/du t1 - dh/dv t2 at (u, v) (5-7), and n times the scale (8-10)."""
        fr, c, s = self.frames, self.coeffs, self.scale_m
        m = len(self.origins_m)
        local = np.zeros((m, 3, 4))
        local[:, :, :3] = fr / s
        local[:, :, 3] = -np.einsum("mij,mj->mi", fr, self.origins_m) / s
        zeta = np.zeros((m, 3, 4))
        zeta[:, 0, 3] = 1.0
        zeta[:, 1:] = local[:, :2]
        quad = np.empty((m, 3, 3))
        quad[:, 0, 0], quad[:, 1, 1], quad[:, 2, 2] = c[:, 0], c[:, 3], c[:, 5]
        quad[:, 0, 1] = quad[:, 1, 0] = 0.5 * c[:, 1]
        quad[:, 0, 2] = quad[:, 2, 0] = 0.5 * c[:, 2]
        quad[:, 1, 2] = quad[:, 2, 1] = 0.5 * c[:, 4]
        g = quad @ zeta
        out = np.zeros((m, 11, 4))
        out[:, :2], out[:, 2:5] = local[:, :2], g
        out[:, 2] -= local[:, 2]
        out[:, 5:8] = -2.0 * (fr[:, 0, :, None] * g[:, 1, None, :]
                              + fr[:, 1, :, None] * g[:, 2, None, :])
        out[:, 5:8, 3] += fr[:, 2]
        out[:, 8:11, 3] = fr[:, 2] * s
        return out

    def project_affine(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``project`` evaluated through ``affine_maps``: the same blend of the same patches,
        equal to rounding, in a handful of array operations (for many small batches)."""
        d, idx = self.tree.query(q, k=self.BLEND + 1)
        r = d[:, :-1] / np.maximum(d[:, -1:], 1e-300)
        w = np.maximum(1.0 - r * r, 0.0) ** 2 + 1e-12
        w /= w.sum(axis=1, keepdims=True)
        q1 = np.empty((len(q), 4, 1))
        q1[:, :3, 0], q1[:, 3] = q, 1.0
        maps = self.affine_maps.take(idx[:, :-1], axis=0)  # (N, B, 11, 4)
        val = (maps.reshape(len(q), -1, 4) @ q1).reshape(len(q), self.BLEND, 11)
        # the patch point above q: q + rise n
        rise = val[..., 2] + val[..., 0] * val[..., 3] + val[..., 1] * val[..., 4]
        p = q + np.einsum("nb,nbi->ni", w * rise, val[..., 8:])
        nrm = val[..., 5:8]
        n = np.einsum("nb,nbi->ni", w / np.sqrt(np.einsum("nbi,nbi->nb", nrm, nrm)), nrm)
        return p, n / np.sqrt(np.einsum("ni,ni->n", n, n))[:, None], d[:, 0]


def _fit_chunk(points_m: np.ndarray, normals: np.ndarray, tree: cKDTree, centres_m: np.ndarray,
               spacing_m: float, k: int, width_spacings: float) -> tuple[np.ndarray, np.ndarray]:
    d, idx = tree.query(centres_m, k=k)
    w = np.exp(-((d / (width_spacings * spacing_m)) ** 2))
    _, n = fit_planes(points_m, normals, idx, w)
    t1 = np.cross(n, np.where(np.abs(n[:, :1]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]]))
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    t2 = np.cross(n, t1)
    frames = np.stack([t1, t2, n], axis=1)
    local = np.einsum("mij,mkj->mki", frames, points_m[idx] - centres_m[:, None, :]) / spacing_m
    u, v, h = local[..., 0], local[..., 1], local[..., 2]
    a = np.stack([np.ones_like(u), u, v, u * u, u * v, v * v], axis=-1)
    aw = a * w[..., None]
    ata = np.transpose(aw, (0, 2, 1)) @ a + 1e-9 * np.eye(6)
    atb = np.einsum("mki,mk->mi", aw, h)
    return frames, np.linalg.solve(ata, atb[..., None])[..., 0]
