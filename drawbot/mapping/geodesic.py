"""Geodesic decal: place the page on the surface through the exponential map at the anchor.

A page point at polar coordinates (r, phi) goes to the end of the geodesic
that leaves the anchor in the tangent direction cos(phi) x + sin(phi) y and
runs for arc length r (geodesic polar coordinates, the "decal" of texture
mapping). The geodesics are traced exactly on the triangle mesh, as straightest
polylines unfolded face by face (potpourri3d's ``GeodesicTracer``), from the
anchor's own face and barycentric position - no vertex is needed at the
anchor. ``n_rays`` rays are traced, each only as far as the page points
around its direction reach; a page point is evaluated at its exact arc length
on the four rays around its direction, blended with cubic Lagrange weights in
phi, and snapped to the surface.

On a point cloud the rays are walked on its smooth moving-least-squares
surface instead (``walk_rays``): even moved onto that surface, the
ball-pivoting mesh keeps facet-scale wiggles that bend traced geodesics
(local error 2.5e-3 on the Table I cylinder cloud's lattice, against 7.9e-4
walked). Geodesics are
sensitive to the residual ripples of the smoothed scan all the same: on the
cylinder cloud the local error is ~5x that of the analytic unrolling
projected onto the same surface (1.2e-4).

Properties: distances from the anchor and angles at the anchor are exact;
the map is one function of the page, so crossings and closed strokes close
(global error 0). On a developable surface it is the isometric unrolling. On
a doubly curved surface, lengths across the radial direction change by
sin(r/R)/(r/R) on a sphere of radius R (-6% at r/R = 0.6); the change is
spread over all stroke directions instead of concentrated on the diagonals.

Set-up (per surface, cached): the tracer (0.1-0.4 s on the Table I meshes). The heat-
method log map (potpourri3d ``MeshVectorHeatSolver``, ``AffineLocal``) is
equally accurate but needs a mesh vertex at the anchor and 1.9-7.3 s of
per-mesh set-up on the Table I meshes, so it is not used.
"""

from __future__ import annotations

import logging

import numpy as np

from drawbot.mapping.base import Mapper, TangentFrame, concat_pages, split
from drawbot.mapping.unfold import surface_mesh
from drawbot.strokes.model import Stroke
from drawbot.surfaces.base import Surface
from drawbot.surfaces.cloud import PointCloudSurface
from drawbot.surfaces.mesh import MeshSurface
from drawbot.surfaces.vec import dot, norm

_log = logging.getLogger(__name__)

_CUBIC_OFFSETS = np.array([-1, 0, 1, 2])


def tracing_mesh(surface: Surface) -> tuple[MeshSurface, object | None]:
    """The mesh geodesics are traced on and its potpourri3d tracer (cached on the surface);
    None instead of the tracer when geometry-central rejects the mesh (it needs an
    oriented manifold without duplicate or unreferenced vertices)."""
    cached = surface.__dict__.get("_geodesic_tracer")
    if cached is not None:
        return cached
    import potpourri3d as pp3d

    mesh = surface_mesh(surface)
    mesh.prepare()
    try:
        tracer: object | None = pp3d.GeodesicTracer(mesh.vertices_m, mesh.faces)
    except (RuntimeError, ValueError) as exc:
        _log.warning("geodesic tracing unavailable on %s (%s); walking the rays instead",
                     mesh.name, str(exc).splitlines()[0])
        tracer = None
    cached = (mesh, tracer)
    surface.__dict__["_geodesic_tracer"] = cached
    return cached


def _cubic_weights(t: np.ndarray) -> np.ndarray:
    """Lagrange weights (P, 4) at t in [0, 1) for nodes at -1, 0, 1, 2."""
    return np.stack([-t * (t - 1) * (t - 2) / 6, (t + 1) * (t - 1) * (t - 2) / 2,
                     -(t + 1) * t * (t - 2) / 2, (t + 1) * t * (t - 1) / 6], axis=1)


class GeodesicDecal(Mapper):
    """Map strokes through the exponential map at the anchor (see module docstring)."""

    name = "geodesic"

    def __init__(self, n_rays: int = 360, margin_m: float = 1e-3,
                 cloud_step_m: float = 2e-3) -> None:
        self.n_rays, self.margin_m, self.cloud_step_m = n_rays, margin_m, cloud_step_m

    def prepare(self, surface: Surface) -> None:
        surface.prepare()
        if not isinstance(surface, PointCloudSurface):
            tracing_mesh(surface)

    def map_strokes(self, strokes: list[Stroke], surface: Surface, frame: TangentFrame
                    ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        page, offsets = concat_pages(strokes)
        pts, ok = self.exp_map(page, surface, frame)
        proj = surface.project(pts)
        ok &= proj.on_surface
        return list(zip(split(proj.points_m, offsets), split(proj.normals, offsets),
                        split(ok, offsets), strict=True))

    def exp_map(self, page_m: np.ndarray, surface: Surface, frame: TangentFrame
                ) -> tuple[np.ndarray, np.ndarray]:
        """Page points (P, 2) [m] -> (points (P, 3) [m] near the surface, reached (P,) bool)."""
        n_rays = self.n_rays
        r = np.hypot(page_m[:, 0], page_m[:, 1])
        if not np.any(r > 0):
            return np.repeat(frame.origin_m[None], len(page_m), axis=0), np.ones(len(r), bool)
        # ray k leaves at page angle (k + 1/2) 2 pi / K: no ray runs along the page axes or
        # diagonals, which on grid-like meshes follow edges through vertices
        phi = np.mod(np.arctan2(page_m[:, 1], page_m[:, 0]) * (n_rays / (2 * np.pi)) - 0.5,
                     n_rays)
        k0 = np.minimum(np.floor(phi).astype(np.int64), n_rays - 1)
        rays = np.mod(k0[:, None] + _CUBIC_OFFSETS, n_rays)  # (P, 4)
        reach = np.zeros(n_rays)
        np.maximum.at(reach, rays.ravel(), np.repeat(r, 4))
        lengths = np.where(reach > 0, reach + self.margin_m, 0.0)
        cum, flat, ray_of, total = self._trace(surface, frame, lengths)
        big = float(lengths.max()) * 4 + 1.0
        key = cum + ray_of * big
        query = (r[:, None] + rays * big).ravel()
        j = np.clip(np.searchsorted(key, query, side="right"), 1, len(key) - 1)
        seg = np.maximum(key[j] - key[j - 1], 1e-300)
        w = np.where(ray_of[j] == ray_of[j - 1], np.clip((query - key[j - 1]) / seg, 0.0, 1.0),
                     0.0)
        on_ray = (flat[j - 1] + w[:, None] * (flat[j] - flat[j - 1])).reshape(len(page_m), 4, 3)
        reached = total[rays] >= r[:, None] - 1e-9
        pts = np.einsum("pk,pki->pi", _cubic_weights(phi - k0), on_ray)
        at_anchor = r < 1e-12
        pts[at_anchor] = frame.origin_m
        return pts, reached.all(axis=1) | at_anchor

    def _trace(self, surface: Surface, frame: TangentFrame, lengths: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Trace ray k for lengths[k] [m]: (arc length from the anchor per polyline point
        (M,) [m], points (M, 3) [m], ray of each point (M,), traced length per ray (K,))."""
        if isinstance(surface, PointCloudSurface):
            return walk_rays(surface, frame, self._directions(frame, frame.normal), lengths,
                             self.cloud_step_m)
        mesh, tracer = tracing_mesh(surface)
        if tracer is None:
            return walk_rays(surface, frame, self._directions(frame, frame.normal), lengths,
                             0.5 * self.cloud_step_m)
        fid, bary, _ = mesh.closest_faces(frame.origin_m[None])
        face, b = int(fid[0]), bary[0]
        dirs = self._directions(frame, mesh.face_normals[face])
        trace = tracer.trace_geodesic_from_face  # type: ignore[attr-defined]
        polylines = [np.asarray(trace(face, b, d * length)) if length > 0 else
                     frame.origin_m[None] for d, length in zip(dirs, lengths, strict=True)]
        sizes = np.array([len(p) for p in polylines])
        flat = np.concatenate(polylines)
        starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
        step = np.linalg.norm(np.diff(flat, axis=0), axis=1)
        step[starts[1:] - 1] = 0.0
        cum = np.concatenate([[0.0], np.cumsum(step)])
        cum -= np.repeat(cum[starts], sizes)
        return cum, flat, np.repeat(np.arange(self.n_rays), sizes), cum[starts + sizes - 1]

    def _directions(self, frame: TangentFrame, normal: np.ndarray) -> np.ndarray:
        """Unit ray directions (K, 3), page angle (k + 1/2) 2 pi / K, in the plane normal to
        ``normal``."""
        angles = (np.arange(self.n_rays) + 0.5) * (2 * np.pi / self.n_rays)
        dirs = np.cos(angles)[:, None] * frame.x + np.sin(angles)[:, None] * frame.y
        dirs -= (dirs @ normal)[:, None] * normal
        return dirs / np.linalg.norm(dirs, axis=1, keepdims=True)


def walk_rays(surface: Surface, frame: TangentFrame, dirs: np.ndarray, lengths: np.ndarray,
              step_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Geodesic rays walked on the surface itself (for point clouds, whose mesh is
    rougher than their smooth surface); same outputs as ``GeodesicDecal._trace``.

    All rays advance together in S equal steps of arc length h = lengths[k] / S
    (about ``step_m``). A discrete geodesic turns only about the surface normal:
    each chord is the previous one reflected in the tangent plane at the
    current point (c' = c - 2 (c . n) n), which lands on the surface to third
    order; the landing is snapped to the surface and the chord kept at the
    chord length of an arc h of the local normal curvature kappa
    (h (1 - kappa^2 h^2 / 24)). The first chord is a snapped tangent step.
    """
    n_rays = len(dirs)
    n_steps = max(1, int(np.ceil(float(lengths.max()) / step_m)))
    h = lengths / n_steps
    nodes = np.empty((n_steps + 1, n_rays, 3))
    alive = np.ones((n_steps + 1, n_rays), dtype=bool)
    q = np.repeat(frame.origin_m[None], n_rays, axis=0)
    n = np.repeat(frame.normal[None], n_rays, axis=0)
    nodes[0] = q
    chord = h[:, None] * dirs
    for i in range(1, n_steps + 1):
        if i > 1:
            chord = chord - 2.0 * dot(chord, n)[:, None] * n
        proj = surface.project(q + chord)
        kappa = norm(proj.normals - n) / np.maximum(h, 1e-300)
        chord = proj.points_m - q
        target = h * (1.0 - (kappa * h) ** 2 / 24.0)
        chord *= (target / np.maximum(norm(chord), 1e-300))[:, None]
        q, n = q + chord, proj.normals
        nodes[i] = q
        alive[i] = alive[i - 1] & proj.on_surface
    reached = np.argmin(np.vstack([alive, np.zeros((1, n_rays), dtype=bool)]), axis=0) - 1
    flat = nodes.transpose(1, 0, 2).reshape(-1, 3)
    cum = (np.arange(n_steps + 1)[None, :] * h[:, None]).ravel()
    ray_of = np.repeat(np.arange(n_rays), n_steps + 1)
    return cum, flat, ray_of, reached * h
