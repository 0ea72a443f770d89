"""Scene segmentation: drop bad points, remove the table plane, voxel-downsample, DBSCAN.

DBSCAN on a raw tabletop scene finds one cluster (everything touches the
table) and is slow; after the plane is removed and the cloud is put on a
3 mm voxel grid it separates the objects in tens of milliseconds. Clusters
are found on the voxel grid and carried back to the full-resolution points.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from drawbot.errors import PerceptionError
from drawbot.perception.cloud import PointCloud


@dataclass(frozen=True, eq=False)
class Plane:
    """The plane n · x = d; ``normal`` (3,) unit, pointing toward the camera side."""

    normal: np.ndarray
    d: float

    def height(self, points: npt.ArrayLike) -> np.ndarray:
        """Signed distance (N,) [m] of world points above the plane."""
        return np.asarray(points, dtype=float) @ self.normal - self.d


@dataclass(frozen=True, eq=False)
class Segment:
    """One cluster: ``points`` (N, 3) [m] world frame, ``colours`` (N, 3) RGB in [0, 1]."""

    points: np.ndarray
    colours: np.ndarray

    def __len__(self) -> int:
        return len(self.points)

    @property
    def centroid(self) -> np.ndarray:
        return self.points.mean(axis=0)

    @property
    def mean_colour(self) -> np.ndarray:
        return self.colours.mean(axis=0)

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self.points.min(axis=0), self.points.max(axis=0)


def valid_points(cloud: PointCloud, what: str = "scene") -> PointCloud:
    """The cloud without NaN/inf points; PerceptionError naming ``what`` when nothing is left."""
    if len(cloud) == 0:
        raise PerceptionError(f"{what}: the point cloud is empty")
    ok = np.all(np.isfinite(cloud.points), axis=1)
    if not ok.any():
        raise PerceptionError(f"{what}: all {len(cloud)} points of the cloud are NaN or infinite")
    return cloud if ok.all() else cloud.select(ok)


def fit_plane(
    points: npt.ArrayLike,
    distance_m: float = 0.003,
    iterations: int = 300,
    sample: int = 30000,
    up: npt.ArrayLike = (0.0, 0.0, 1.0),
    max_tilt_rad: float = 0.35,
    seed: int = 0,
) -> Plane:
    """RANSAC plane of the dominant surface (the table) near-perpendicular to ``up``.

    Runs on a random subsample of ``sample`` points, then least-squares on the
    inliers. Raises PerceptionError when no such plane has 10% support.
    """
    pts = np.asarray(points, dtype=float)
    rng = np.random.default_rng(seed)
    sub = pts[rng.choice(len(pts), size=min(sample, len(pts)), replace=False)]
    if len(sub) < 3:
        raise PerceptionError(f"table: {len(sub)} points cannot define a plane")
    upv = np.asarray(up, dtype=float) / np.linalg.norm(up)
    best_n, best_d, best_count = None, 0.0, 0
    trios = rng.integers(0, len(sub), size=(iterations, 3))
    for i, j, k in trios:
        n = np.cross(sub[j] - sub[i], sub[k] - sub[i])
        norm = np.linalg.norm(n)
        if norm < 1e-12:
            continue
        n /= norm
        if n @ upv < 0:
            n = -n
        if np.arccos(min(1.0, n @ upv)) > max_tilt_rad:
            continue
        d = float(n @ sub[i])
        count = int(np.count_nonzero(np.abs(sub @ n - d) < distance_m))
        if count > best_count:
            best_n, best_d, best_count = n, d, count
    if best_n is None or best_count < 0.1 * len(sub):
        raise PerceptionError("table: no dominant plane found in the cloud")
    inl = sub[np.abs(sub @ best_n - best_d) < distance_m]
    c = inl.mean(axis=0)
    n = np.linalg.svd(inl - c, full_matrices=False)[2][2]
    if n @ upv < 0:
        n = -n
    return Plane(n, float(n @ c))


def dbscan(
    points: npt.ArrayLike, voxel_m: float = 0.003, eps_m: float = 0.0075, min_points: int = 4
) -> np.ndarray:
    """Cluster labels (N,) of ``points`` (-1 = noise), DBSCAN on a ``voxel_m`` grid (Open3D)."""
    import open3d as o3d

    pts = np.asarray(points, dtype=float)
    if len(pts) == 0:
        return np.zeros(0, dtype=int)
    keys = np.floor(pts / voxel_m).astype(np.int64)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    centres = np.zeros((len(first), 3))
    np.add.at(centres, inverse.reshape(-1), pts)
    centres /= np.bincount(inverse.reshape(-1))[:, None]
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(centres))
    labels = np.asarray(pc.cluster_dbscan(eps=eps_m, min_points=min_points, print_progress=False))
    return labels[inverse.reshape(-1)]


def clusters(
    cloud: PointCloud,
    voxel_m: float = 0.003,
    eps_m: float = 0.0075,
    min_points: int = 4,
    min_size: int = 20,
) -> list[Segment]:
    """The DBSCAN clusters of ``cloud`` with at least ``min_size`` points, largest first."""
    labels = dbscan(cloud.points, voxel_m, eps_m, min_points)
    out = []
    for lab in np.unique(labels):
        if lab < 0:
            continue
        m = labels == lab
        if m.sum() >= min_size:
            out.append(Segment(cloud.points[m], cloud.colours[m]))
    return sorted(out, key=len, reverse=True)
