"""Unfold a disc-like patch around the anchor with LSCM (libigl) for SI and II.

The patch is cut automatically (the paper did it by hand): the faces whose
centroid lies within the drawing's reach of the anchor and whose normal is
within ``max_normal_deg`` of the anchor normal, connected to the anchor's
face. LSCM's free similarity is then fixed: the anchor goes to the page
origin, the orientation to page +x, page +y to normal x orientation, and the
scale makes the unfolded area equal to the 3D area.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from drawbot.errors import MappingError
from drawbot.mapping.base import TangentFrame
from drawbot.surfaces.base import Surface
from drawbot.surfaces.cloud import PointCloudSurface
from drawbot.surfaces.mesh import MeshSurface
from drawbot.surfaces.reconstruct import smooth_mesh


@dataclass(frozen=True, eq=False)
class Unfolding:
    """A patch with page coordinates per vertex.

    vertices_m: (V, 3) [m]; faces: (F, 3); uv_m: (V, 2) [m], page frame;
    corner_normals: (F, 3, 3); vertex_normals: (V, 3).
    """

    vertices_m: np.ndarray
    faces: np.ndarray
    uv_m: np.ndarray
    corner_normals: np.ndarray
    vertex_normals: np.ndarray


def surface_mesh(surface: Surface) -> MeshSurface:
    """A mesh whose lengths are the surface's: the mesh itself, or for a point cloud the
    ball-pivoting mesh moved onto the cloud's smooth surface (``smooth_mesh``)."""
    if isinstance(surface, PointCloudSurface):
        return smooth_mesh(surface)
    return surface.as_mesh()


def cut_patch(mesh: MeshSurface, frame: TangentFrame, reach_m: float,
              max_normal_deg: float = 80.0) -> tuple[np.ndarray, int]:
    """Face ids of the patch and the index (into them) of the anchor's face."""
    centroids = mesh._triangles_m.mean(axis=1)
    near = np.linalg.norm(centroids - frame.origin_m, axis=1) <= reach_m
    facing = mesh.face_normals @ frame.normal >= np.cos(np.radians(max_normal_deg))
    anchor_face = int(mesh.closest_faces(frame.origin_m[None])[0][0])
    candidates = np.flatnonzero((near & facing) | (np.arange(len(mesh.faces)) == anchor_face))
    f = mesh.faces[candidates]
    rows = np.repeat(np.arange(len(f)), 3)
    inc = coo_matrix((np.ones(rows.size), (rows, f.ravel())),
                     shape=(len(f), len(mesh.vertices_m))).tocsr()
    _, labels = connected_components(inc @ inc.T, directed=False)
    k = int(np.flatnonzero(candidates == anchor_face)[0])
    keep = labels == labels[k]
    return candidates[keep], int(np.flatnonzero(np.flatnonzero(keep) == k)[0])


def unfold(mesh: MeshSurface, frame: TangentFrame, reach_m: float,
           max_normal_deg: float = 80.0) -> Unfolding:
    """Cut the patch around the anchor and unfold it with LSCM into page coordinates."""
    import igl

    face_ids, anchor_local = cut_patch(mesh, frame, reach_m, max_normal_deg)
    used, inverse = np.unique(mesh.faces[face_ids], return_inverse=True)
    v = mesh.vertices_m[used]
    f = inverse.reshape(-1, 3).astype(np.int64)
    if len(f) < 2:
        raise MappingError(f"surface {mesh.name!r}: the patch around the anchor has "
                           f"{len(f)} face(s); the mesh is too coarse to unfold")
    d = v - frame.origin_m
    b0 = int(np.argmin(np.linalg.norm(d, axis=1)))
    b1 = int(np.argmax(d @ frame.x))
    try:
        uv, _ = igl.lscm(v, f, np.array([b0, b1], dtype=np.int64),
                         np.array([[0.0, 0.0], [float(np.linalg.norm(v[b1] - v[b0])), 0.0]]))
    except RuntimeError as exc:
        raise MappingError(f"surface {mesh.name!r}: LSCM failed on the {len(f)}-face patch "
                           f"around the anchor ({exc})") from exc
    uv = _align(uv, v, f, anchor_local, frame)
    return Unfolding(v, f, uv, mesh.corner_normals[face_ids], mesh.vertex_normals[used])


def _align(uv: np.ndarray, v: np.ndarray, f: np.ndarray, anchor_face: int,
           frame: TangentFrame) -> np.ndarray:
    """Similarity (with reflection if needed) putting the anchor at 0, orientation on +x."""
    a3 = 0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1)
    e1, e2 = uv[f[:, 1]] - uv[f[:, 0]], uv[f[:, 2]] - uv[f[:, 0]]
    a2 = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    scale = np.sqrt(a3.sum() / a2.sum())
    tri3, tri2 = v[f[anchor_face]], uv[f[anchor_face]]
    # Jacobian of the face map 3D -> uv, through the face's own 2D basis
    t1 = tri3[1] - tri3[0]
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(frame.normal, t1)
    local = np.stack([(tri3[1:] - tri3[0]) @ t1, (tri3[1:] - tri3[0]) @ t2])
    jac = (tri2[1:] - tri2[0]).T @ np.linalg.inv(local)
    bary = _barycentric_3d(tri3, frame.origin_m)
    origin_uv = bary @ tri2
    dx = jac @ np.array([frame.x @ t1, frame.x @ t2])
    dy = jac @ np.array([frame.y @ t1, frame.y @ t2])
    ang = np.arctan2(dx[1], dx[0])
    c, s = np.cos(-ang), np.sin(-ang)
    rot = np.array([[c, -s], [s, c]])
    out = (uv - origin_uv) @ rot.T * scale
    if (rot @ dy)[1] < 0:
        out[:, 1] = -out[:, 1]
    return out


def _barycentric_3d(tri: np.ndarray, p: np.ndarray) -> np.ndarray:
    e1, e2, d = tri[1] - tri[0], tri[2] - tri[0], p - tri[0]
    g = np.array([[e1 @ e1, e1 @ e2], [e1 @ e2, e2 @ e2]])
    u, w = np.linalg.solve(g, np.array([d @ e1, d @ e2]))
    return np.array([1.0 - u - w, u, w])


def locate(unfolding: Unfolding, page_m: np.ndarray, k: int = 12, max_outside: float = 0.5
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Faces (P,) containing page points in the unfolding, barycentric weights (P, 3),
    found (P,) bool. A point in no triangle takes the nearest candidate, clamped,
    if its most negative barycentric weight is above ``-max_outside``."""
    tri = unfolding.uv_m[unfolding.faces]
    k = min(k, len(tri))
    _, cand = cKDTree(tri.mean(axis=1)).query(page_m, k=k)
    cand = np.asarray(cand).reshape(len(page_m), k)
    a, b, c = tri[cand, 0], tri[cand, 1], tri[cand, 2]
    v0, v1, v2 = b - a, c - a, page_m[:, None, :] - a
    den = v0[..., 0] * v1[..., 1] - v1[..., 0] * v0[..., 1]
    den = np.where(np.abs(den) > 1e-300, den, 1e-300)
    w1 = (v2[..., 0] * v1[..., 1] - v1[..., 0] * v2[..., 1]) / den
    w2 = (v0[..., 0] * v2[..., 1] - v2[..., 0] * v0[..., 1]) / den
    bary = np.stack([1.0 - w1 - w2, w1, w2], axis=-1)
    worst = bary.min(axis=-1)
    best = np.argmax(worst, axis=1)
    rows = np.arange(len(page_m))
    chosen = np.clip(bary[rows, best], 0.0, None)
    chosen /= chosen.sum(axis=1, keepdims=True)
    # inside a triangle, or within a small hole / sliver gap next to one
    found = worst[rows, best] >= -max_outside
    return cand[rows, best], chosen, found
