"""The surface interface shared by meshes and point clouds.

Every surface is in its own object frame, in metres, with outward normals.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from drawbot.surfaces.mesh import MeshSurface


def as_points_3d(points: npt.ArrayLike, what: str = "points") -> np.ndarray:
    """Convert once to a float (N, 3) array; ValueError naming the shape otherwise."""
    array = np.asarray(points, dtype=float)
    if array.ndim == 1 and array.shape == (3,):
        array = array[None, :]
    if array.ndim != 2 or array.shape[1] != 3:
        raise ValueError(f"{what}: expected shape (N, 3), got {array.shape}")
    return array


@dataclass(frozen=True, eq=False)
class Projection:
    """Closest points on a surface for a batch of query points.

    points_m: (N, 3) [m] points on the surface; normals: (N, 3) unit, outward;
    distance_m: (N,) [m] from each query to its surface point; on_surface: (N,)
    False where the query lies beyond the surface's edge (off the surface).
    """

    points_m: np.ndarray
    normals: np.ndarray
    distance_m: np.ndarray
    on_surface: np.ndarray


class Surface(ABC):
    """A drawable surface: closest-point and local-plane queries, samples, a mesh."""

    name: str

    def prepare(self) -> None:  # noqa: B027 (an optional hook, not abstract)
        """Build the query structures now, so later queries measure only query time; by
        default, nothing: a surface that builds nothing ahead need not override it."""

    @abstractmethod
    def project(self, points_m: npt.ArrayLike) -> Projection:
        """Closest surface points and normals of (N, 3) [m] query points (batched)."""

    def project_points(self, points_m: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray,
                                                             np.ndarray]:
        """``project`` without the distances: (points (N, 3) [m], normals (N, 3), on_surface
        (N,)). Equal to ``project`` to rounding; surfaces override it with a leaner path for
        loops that query many small batches."""
        proj = self.project(points_m)
        return proj.points_m, proj.normals, proj.on_surface

    @abstractmethod
    def samples(self, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Points (M, 3) [m] and normals (M, 3) spread over the surface (M >= n)."""

    @abstractmethod
    def as_mesh(self) -> MeshSurface:
        """A triangle mesh of the surface (reconstructed for point clouds)."""

    @property
    @abstractmethod
    def bounds_m(self) -> tuple[np.ndarray, np.ndarray]:
        """(min (3,), max (3,)) [m] of the axis-aligned bounding box."""

    @property
    @abstractmethod
    def spacing_m(self) -> float:
        """Typical distance between neighbouring vertices or points [m]."""

    @property
    def extent_m(self) -> np.ndarray:
        lo, hi = self.bounds_m
        return hi - lo

    def local_planes(self, points_m: npt.ArrayLike, k: int = 10, seed: int = 0,
                     n_samples: int = 100_000) -> tuple[np.ndarray, np.ndarray]:
        """Least-squares planes through the k nearest samples: (centroids, normals)."""
        tree = self.sample_tree(n_samples, seed)
        return fit_planes(tree.samples_m, tree.normals, tree.query(as_points_3d(points_m), k))

    def sample_tree(self, n: int, seed: int = 0) -> SampleTree:
        """A cached KD-tree over ``samples(n, seed)``."""
        cache: dict[tuple[int, int], SampleTree] = self.__dict__.setdefault("_sample_trees", {})
        key = (n, seed)
        if key not in cache:
            pts, nrm = self.samples(n, seed)
            cache[key] = SampleTree(pts, nrm)
        return cache[key]


class SampleTree:
    """A KD-tree over surface samples with their normals."""

    def __init__(self, samples_m: np.ndarray, normals: np.ndarray) -> None:
        from scipy.spatial import cKDTree

        self.samples_m = samples_m
        self.normals = normals
        self.tree = cKDTree(samples_m)

    def query(self, points_m: np.ndarray, k: int) -> np.ndarray:
        """Indices (N, k) of the k nearest samples (N,) for k == 1."""
        _, idx = self.tree.query(points_m, k=k)
        return np.asarray(idx)

    @cached_property
    def median_spacing_m(self) -> float:
        d, _ = self.tree.query(self.samples_m[:: max(1, len(self.samples_m) // 2000)], k=2)
        return float(np.median(d[:, 1]))


def fit_planes(samples_m: np.ndarray, normals: np.ndarray, idx: np.ndarray,
               weights: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Batched PCA planes of neighbourhoods ``samples_m[idx]`` (idx: (N, k)).

    Returns (centroids (N, 3) [m], unit normals (N, 3)) with each normal turned
    to agree with the mean of the neighbours' normals.
    """
    nb = np.take(samples_m, idx, axis=0)  # take: 3-4x faster than fancy indexing here
    if weights is None:
        centroid = nb.sum(axis=1) * (1.0 / idx.shape[1])
        d = nb - centroid[:, None, :]
        cov = d.transpose(0, 2, 1) @ d
    else:
        w = weights / weights.sum(axis=1, keepdims=True)
        centroid = np.einsum("nk,nki->ni", w, nb)
        d = nb - centroid[:, None, :]
        cov = (d * w[..., None]).transpose(0, 2, 1) @ d
    _, vecs = np.linalg.eigh(cov)
    normal = vecs[:, :, 0]
    ref = np.take(normals, idx, axis=0).sum(axis=1)
    normal *= np.sign((normal * ref).sum(axis=1) + 1e-300)[:, None]
    return centroid, normal
