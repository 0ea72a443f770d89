"""Meshes of point clouds: ball pivoting made manifold, and its smoothed version."""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING

import numpy as np

from drawbot.errors import MappingError
from drawbot.surfaces.mesh import MeshSurface

if TYPE_CHECKING:
    from drawbot.surfaces.cloud import PointCloudSurface

_log = logging.getLogger(__name__)


def smooth_mesh(cloud: PointCloudSurface, max_fold_deg: float = 60.0) -> MeshSurface:
    """The ball-pivoting mesh with its vertices moved onto the moving-least-squares
    surface (cached on the cloud).

    Geodesic lengths and areas measured on the raw mesh include the scanner
    noise's wiggles; on this mesh they are those of the smooth surface. Faces
    that the move turned more than ``max_fold_deg`` from the surface normal
    (slivers folded over, which would make cone points that bend geodesics)
    have their longest edge flipped.
    """
    cached = cloud.__dict__.get("_smooth_mesh")
    if cached is not None:
        return cached
    raw = cloud.as_mesh()
    v = cloud.project(raw.vertices_m).points_m
    f = np.array(raw.faces)
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    fn /= np.maximum(np.linalg.norm(fn, axis=1, keepdims=True), 1e-300)
    ref = cloud.project(v[f].mean(axis=1)).normals
    folded = np.einsum("ni,ni->n", fn, ref) < np.cos(np.radians(max_fold_deg))
    f = _flip_longest_edges(v, f, np.flatnonzero(folded))
    f = f[~_non_manifold_faces(f, len(v))]
    v, f = _fill_small_holes(v, f, cloud)
    used, inverse = np.unique(f, return_inverse=True)
    mesh = MeshSurface(v[used], inverse.reshape(-1, 3), name=f"{cloud.name}_smooth")
    _log.info("smooth mesh %s: %d folded faces replaced", cloud.name, int(folded.sum()))
    cloud.__dict__["_smooth_mesh"] = mesh
    return mesh


def _flip_longest_edges(v: np.ndarray, f: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Flip the longest edge of each listed face with the face across it (a sliver and
    its neighbour ABC, ACD become ABD, BDC); faces on the boundary are left."""
    f = f.copy()
    owner = {}
    for k, tri in enumerate(f.tolist()):
        for e in range(3):
            owner[(tri[e], tri[(e + 1) % 3])] = k
    for k in faces.tolist():
        tri = f[k].tolist()
        lengths = [np.linalg.norm(v[tri[(e + 1) % 3]] - v[tri[e]]) for e in range(3)]
        e = int(np.argmax(lengths))
        a, c, b = tri[e], tri[(e + 1) % 3], tri[(e + 2) % 3]
        other = owner.get((c, a))
        if other is None:
            continue
        d = next(x for x in f[other].tolist() if x not in (a, c))
        if d == b or (b, d) in owner or (d, b) in owner:
            continue
        f[k], f[other] = (a, d, b), (d, c, b)
        for tri_k, new in ((k, (a, d, b)), (other, (d, c, b))):
            for i in range(3):
                owner[(new[i], new[(i + 1) % 3])] = tri_k
        owner.pop((a, c), None)
        owner.pop((c, a), None)
    return f


def ball_pivot(cloud: PointCloudSurface, radii_factors: tuple[float, ...] = (1.5, 3.0)
               ) -> MeshSurface:
    """Ball-pivoting reconstruction (Open3D) with radii in multiples of the spacing.

    Faces are wound consistently (breadth-first over each connected piece) and
    each piece is turned to agree with the cloud's outward normals; folded
    faces (against the normals) and faces at non-manifold edges or vertices are
    removed and the small holes left by the noise are closed, so the result is
    an oriented 2-manifold with one boundary (what LSCM and geodesic tracing
    need). Raises
    MappingError when nothing could be built.
    """
    import open3d as o3d

    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(cloud.points_m))
    pcd.normals = o3d.utility.Vector3dVector(cloud.normals)
    radii = o3d.utility.DoubleVector([f * cloud.spacing_m for f in radii_factors])
    mesh = o3d.geometry.TriangleMesh.create_from_point_cloud_ball_pivoting(pcd, radii)
    mesh.remove_degenerate_triangles()
    mesh.remove_duplicated_triangles()
    mesh.remove_non_manifold_edges()
    mesh.remove_unreferenced_vertices()
    v = np.asarray(mesh.vertices)
    f = np.asarray(mesh.triangles).astype(np.int64)
    if len(f) == 0:
        raise MappingError(f"point cloud {cloud.name!r}: ball pivoting built no triangles")
    f = _oriented_manifold(v, f, cloud)
    if len(f) == 0:
        raise MappingError(f"point cloud {cloud.name!r}: ball pivoting built no manifold "
                           "triangles")
    v, f = _fill_small_holes(v, f, cloud)
    used, inverse = np.unique(f, return_inverse=True)
    v, f = v[used], inverse.reshape(-1, 3).astype(np.int64)
    _log.info("ball pivoting %s: %d points -> %d vertices, %d faces", cloud.name,
              len(cloud.points_m), len(v), len(f))
    return MeshSurface(v, f, name=f"{cloud.name}_bpa")


def _oriented_manifold(v: np.ndarray, f: np.ndarray, cloud: PointCloudSurface,
                       max_rounds: int = 10) -> np.ndarray:
    """Consistently wound faces, outward per piece, without non-manifold edges/vertices."""
    import igl

    for _ in range(max_rounds):
        if len(f) == 0:
            return f
        f, piece = (np.asarray(a) for a in igl.bfs_orient(f))
        f = np.ascontiguousarray(f, dtype=np.int64)
        fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
        _, nearest = cloud.tree.query(v[f].mean(axis=1), k=1)
        agree = np.einsum("ni,ni->n", fn, cloud.normals[nearest])
        votes = np.bincount(piece.ravel(), weights=np.sign(agree))
        flip = votes[piece.ravel()] < 0
        f[flip] = f[flip][:, ::-1]
        agree[flip] = -agree[flip]
        # folds: faces turned against the scan's normals (their hole is filled later)
        bad = _non_manifold_faces(f, len(v)) | (agree < 0)
        if not bad.any():
            return f
        f = f[~bad]
    return f


def _fill_small_holes(v: np.ndarray, f: np.ndarray, cloud: PointCloudSurface,
                      max_edges: int = 40) -> tuple[np.ndarray, np.ndarray]:
    """Close every boundary loop of at most ``max_edges`` edges (ball pivoting leaves
    small holes where the noise defeats the ball) with a fan around a new vertex on
    the cloud's surface. The longest loop (the scan's rim) is kept."""
    import igl

    loops = sorted((np.asarray(lp, dtype=np.int64) for lp in igl.boundary_loop_all(f)),
                   key=len)
    holes = [lp for lp in loops[:-1] if 3 <= len(lp) <= max_edges]
    if not holes:
        return v, f
    directed = (set(zip(f[:, 0].tolist(), f[:, 1].tolist(), strict=True))
                | set(zip(f[:, 1].tolist(), f[:, 2].tolist(), strict=True))
                | set(zip(f[:, 2].tolist(), f[:, 0].tolist(), strict=True)))
    centres = cloud.project(np.array([v[lp].mean(axis=0) for lp in holes])).points_m
    new_faces = []
    for k, lp in enumerate(holes):
        a, b = lp, np.roll(lp, -1)
        if (int(a[0]), int(b[0])) in directed:  # the faces own a -> b: the fill takes b -> a
            a, b = b, a
        new_faces.append(np.column_stack([a, b, np.full(len(lp), len(v) + k)]))
    f = np.vstack([f] + new_faces)
    v = np.vstack([v, centres])
    bad = _non_manifold_faces(f, len(v))
    _log.debug("filled %d holes of %s (%d faces dropped)", len(holes), cloud.name, int(bad.sum()))
    return v, f[~bad]


def _non_manifold_faces(f: np.ndarray, n_vertices: int) -> np.ndarray:
    """(F,) bool: faces on a directed edge used twice, or at a vertex whose faces do not
    form a single fan (a vertex shared by two surface sheets)."""
    directed = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    _, inverse, counts = np.unique(directed[:, 0] * n_vertices + directed[:, 1],
                                   return_inverse=True, return_counts=True)
    bad = (counts[inverse] > 1).reshape(3, -1).any(axis=0)
    # at a manifold vertex, faces - interior edges = 1 (a fan), 0 for a closed fan
    undirected = np.sort(directed, axis=1)
    key, counts = np.unique(undirected[:, 0] * n_vertices + undirected[:, 1],
                            return_counts=True)
    interior = key[counts == 2]
    n_faces = np.bincount(f.ravel(), minlength=n_vertices)
    n_interior = (np.bincount(interior // n_vertices, minlength=n_vertices)
                  + np.bincount(interior % n_vertices, minlength=n_vertices))
    fans = n_faces - n_interior
    return bad | (fans[f] > 1).any(axis=1)
