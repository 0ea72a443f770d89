"""Triangle-mesh surfaces: exact closest points (Open3D), smooth normals, loading."""

from __future__ import annotations

import logging
import os
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from drawbot.errors import MappingError
from drawbot.pen_model import edge_keys, edge_use_counts
from drawbot.surfaces.base import Projection, Surface, as_points_3d
from drawbot.surfaces.vec import norm, normalize

if TYPE_CHECKING:
    import open3d as o3d

_log = logging.getLogger(__name__)

# A closest point this far outside a boundary edge is "off the surface".
DEFAULT_EDGE_TOLERANCE_M = 5e-5
# Open3D query threads: one, so that mapping runs on one core (the batches of a
# walk step are a few hundred points, too small to gain from threads).
QUERY_THREADS = 1


class MeshSurface(Surface):
    """A manifold triangle mesh with outward normals.

    vertices_m: (V, 3) [m], object frame; faces: (F, 3) vertex indices, counter-
    clockwise seen from outside. Normals at a point are interpolated from
    per-corner normals (faces meeting at more than ``crease_deg`` keep their
    own), so smooth surfaces get smooth normals and box edges stay sharp.
    Raises MappingError for an empty mesh, NaN vertices, bad indices or
    non-manifold edges.
    """

    def __init__(self, vertices_m: npt.ArrayLike, faces: npt.ArrayLike, name: str = "mesh",
                 crease_deg: float = 30.0,
                 edge_tolerance_m: float = DEFAULT_EDGE_TOLERANCE_M) -> None:
        v = np.ascontiguousarray(vertices_m, dtype=float)
        f = np.ascontiguousarray(faces, dtype=np.int64)
        self.name = name
        _validate(v, f, name)
        self.vertices_m = v
        self.faces = f
        self.crease_deg = crease_deg
        self.edge_tolerance_m = edge_tolerance_m
        self.vertices_m.setflags(write=False)
        self.faces.setflags(write=False)

    @classmethod
    def load(cls, path: str | os.PathLike[str], name: str | None = None,
             scale_to_m: float = 1.0) -> MeshSurface:
        """Load OBJ/STL/PLY/OFF with trimesh; ``scale_to_m`` converts file units (1e-3 for mm)."""
        import trimesh

        path = os.fspath(path)
        if not os.path.isfile(path):
            raise MappingError(f"{path}: mesh file not found")
        try:
            loaded = trimesh.load(path, force="mesh", process=True)
        except Exception as exc:  # trimesh raises many types for bad files
            raise MappingError(f"{path}: cannot read mesh: {exc}") from exc
        if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
            raise MappingError(f"{path}: the mesh is empty (no triangles)")
        if loaded.is_watertight:
            loaded.fix_normals()
        return cls(np.asarray(loaded.vertices) * scale_to_m, np.asarray(loaded.faces),
                   name=name or os.path.splitext(os.path.basename(path))[0])

    # ---- geometry caches -------------------------------------------------
    @cached_property
    def face_normals(self) -> np.ndarray:
        v, f = self.vertices_m, self.faces
        n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
        return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)

    @cached_property
    def face_areas_m2(self) -> np.ndarray:
        v, f = self.vertices_m, self.faces
        return 0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]),
                                    axis=1)

    @cached_property
    def corner_normals(self) -> np.ndarray:
        """(F, 3, 3) unit normals at each face corner."""
        import igl

        cn = igl.per_corner_normals(self.vertices_m, self.faces, self.crease_deg)
        return np.asarray(cn).reshape(-1, 3, 3)

    @cached_property
    def vertex_normals(self) -> np.ndarray:
        import igl

        return np.asarray(igl.per_vertex_normals(self.vertices_m, self.faces))

    @cached_property
    def boundary_edges(self) -> np.ndarray:
        """(F, 3) bool: edge k of a face (opposite corner k) lies on the mesh boundary."""
        f = self.faces
        edges = np.stack([f[:, [1, 2]], f[:, [2, 0]], f[:, [0, 1]]], axis=1).reshape(-1, 2)
        key = edge_keys(edges, len(self.vertices_m))
        _, inverse, counts = np.unique(key, return_inverse=True, return_counts=True)
        return (counts[inverse.ravel()] == 1).reshape(-1, 3)

    @cached_property
    def _scene(self) -> o3d.t.geometry.RaycastingScene:
        import open3d as o3d

        scene = o3d.t.geometry.RaycastingScene()
        mesh = o3d.t.geometry.TriangleMesh()
        # Open3D's stub makes Tensor's dtype and device required; they default to the array's
        # dtype and the CPU.
        mesh.vertex.positions = o3d.core.Tensor(self.vertices_m.astype(np.float32))  # type: ignore[call-overload]
        mesh.triangle.indices = o3d.core.Tensor(self.faces.astype(np.uint32))  # type: ignore[call-overload]
        scene.add_triangles(mesh)
        return scene

    @property
    def bounds_m(self) -> tuple[np.ndarray, np.ndarray]:
        return self.vertices_m.min(axis=0), self.vertices_m.max(axis=0)

    @cached_property
    def spacing_m(self) -> float:
        f, v = self.faces, self.vertices_m
        return float(np.median(np.linalg.norm(v[f[:, 0]] - v[f[:, 1]], axis=1)))

    def prepare(self) -> None:
        """Build the closest-point structure and normals now (set-up cost)."""
        _ = self._scene, self.corner_normals, self.boundary_edges, self.face_normals
        _ = self._triangles_m, self._first_corners_m

    # ---- queries ---------------------------------------------------------
    @cached_property
    def _triangles_m(self) -> np.ndarray:
        return self.vertices_m[self.faces]

    @cached_property
    def _first_corners_m(self) -> np.ndarray:
        """(F, 3) [m] the first vertex of every face."""
        return np.ascontiguousarray(self._triangles_m[:, 0])

    def closest_faces(self, points_m: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray,
                                                               np.ndarray]:
        """(face ids (N,), barycentric weights (N, 3), closest points (N, 3) [m]).

        Open3D answers in float32; points inside a face are recomputed in
        float64 as the exact projection onto the face plane.
        """
        import open3d as o3d

        q = as_points_3d(points_m)
        res = self._scene.compute_closest_points(
            o3d.core.Tensor.from_numpy(q.astype(np.float32)), nthreads=QUERY_THREADS)
        fid = res["primitive_ids"].numpy().astype(np.int64)
        uv = res["primitive_uvs"].numpy().astype(float)
        bary = np.empty((len(q), 3))
        bary[:, 1:] = uv
        u, v = bary[:, 1], bary[:, 2]
        bary[:, 0] = 1.0 - u - v
        pts = res["points"].numpy().astype(float)
        interior = np.minimum(np.minimum(bary[:, 0], u), v) > 1e-5
        if interior.any():
            # every row at once (cheaper than selecting), kept where interior
            n = self.face_normals.take(fid, axis=0, mode="clip")
            a = self._first_corners_m.take(fid, axis=0, mode="clip")
            on_plane = q - ((q - a) * n).sum(axis=1)[:, None] * n
            pts = np.where(interior[:, None], on_plane, pts)
        return fid, bary, pts

    def project(self, points_m: npt.ArrayLike) -> Projection:
        q = as_points_3d(points_m)
        pts, nrm, on = self.project_points(q)
        return Projection(pts, nrm, norm(q - pts), on)

    def project_points(self, points_m: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray,
                                                             np.ndarray]:
        q = as_points_3d(points_m)
        if len(q) == 0:
            return np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, dtype=bool)
        fid, bary, pts = self.closest_faces(q)
        nrm = normalize(np.einsum("nk,nki->ni", bary, self.corner_normals.take(fid, axis=0)))
        on_edge = (bary < 1e-6) & self.boundary_edges.take(fid, axis=0)
        on = ~(on_edge[:, 0] | on_edge[:, 1] | on_edge[:, 2])
        if not on.all():  # at a boundary edge: off the surface if farther than the tolerance
            edge = ~on
            on[edge] = ~(norm(q[edge] - pts[edge]) > self.edge_tolerance_m)
        return pts, nrm, on

    def samples(self, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """The vertices plus ``n`` area-uniform random points, with interpolated normals."""
        rng = np.random.default_rng(seed)
        fid = rng.choice(len(self.faces), size=n, p=self.face_areas_m2 / self.face_areas_m2.sum())
        r1, r2 = rng.random(n), rng.random(n)
        s = np.sqrt(r1)
        bary = np.column_stack([1.0 - s, s * (1.0 - r2), s * r2])
        pts = np.einsum("nk,nki->ni", bary, self.vertices_m[self.faces[fid]])
        nrm = np.einsum("nk,nki->ni", bary, self.corner_normals[fid])
        nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
        return (np.vstack([self.vertices_m, pts]), np.vstack([self.vertex_normals, nrm]))

    def as_mesh(self) -> MeshSurface:
        return self

    def cast_rays(self, origins_m: np.ndarray, directions: np.ndarray) -> np.ndarray:
        """Distance [m] along each unit ray to the first hit (inf where it misses)."""
        import open3d as o3d

        rays = np.hstack([origins_m, directions]).astype(np.float32)
        # Open3D's stub makes Tensor's dtype and device required (see _scene).
        res = self._scene.cast_rays(o3d.core.Tensor(rays),  # type: ignore[call-overload]
                                    nthreads=QUERY_THREADS)
        return res["t_hit"].numpy().astype(float)


def _validate(v: np.ndarray, f: np.ndarray, name: str) -> None:
    if v.ndim != 2 or v.shape[1] != 3:
        raise MappingError(f"mesh {name!r}: vertices must have shape (V, 3), got {v.shape}")
    if f.ndim != 2 or f.shape[1] != 3:
        raise MappingError(f"mesh {name!r}: faces must have shape (F, 3), got {f.shape}")
    if len(v) == 0 or len(f) == 0:
        raise MappingError(f"mesh {name!r} is empty ({len(v)} vertices, {len(f)} faces)")
    if not np.all(np.isfinite(v)):
        raise MappingError(f"mesh {name!r}: {int((~np.isfinite(v)).any(axis=1).sum())} vertices "
                           "are NaN or infinite")
    if f.min() < 0 or f.max() >= len(v):
        raise MappingError(f"mesh {name!r}: face indices outside 0..{len(v) - 1}")
    counts = edge_use_counts(f, len(v))
    bad = int((counts > 2).sum())
    if bad:
        raise MappingError(f"mesh {name!r} is non-manifold: {bad} edges are shared by more "
                           "than two faces")
