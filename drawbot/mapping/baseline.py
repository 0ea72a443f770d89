"""Baseline: the paper's orthogonal projection along the anchor normal."""

from __future__ import annotations

import numpy as np

from drawbot.mapping.base import Mapper, TangentFrame, concat_pages, split
from drawbot.strokes.model import Stroke
from drawbot.surfaces.base import Surface
from drawbot.surfaces.mesh import MeshSurface


class OrthogonalProjection(Mapper):
    """Place the page in the tangent plane at the anchor and drop every point onto the
    surface along the anchor normal (first hit from above). Points whose ray misses
    the surface are off it. On a mesh the rays are cast (Open3D); on a point cloud
    each point slides along its ray to the height of its projection onto the
    cloud's moving-least-squares surface until it stops moving."""

    name = "baseline"

    def __init__(self, march_iterations: int = 6) -> None:
        self.march_iterations = march_iterations

    def prepare(self, surface: Surface) -> None:
        surface.prepare()

    def map_strokes(self, strokes: list[Stroke], surface: Surface, frame: TangentFrame
                    ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        page, offsets = concat_pages(strokes)
        if not isinstance(surface, MeshSurface):
            x = frame.page_to_tangent(page)
            for _ in range(self.march_iterations):
                proj = surface.project(x)
                x = x + ((proj.points_m - x) @ frame.normal)[:, None] * frame.normal
            proj = surface.project(x)
            return list(zip(split(proj.points_m, offsets), split(proj.normals, offsets),
                            split(proj.on_surface, offsets), strict=True))
        lift = float(np.linalg.norm(surface.extent_m)) + 0.01
        origins = frame.page_to_tangent(page) + lift * frame.normal
        directions = np.repeat(-frame.normal[None], len(page), axis=0)
        t_hit = surface.cast_rays(origins, directions)
        hit = np.isfinite(t_hit)
        pts = origins + np.where(hit, t_hit, lift)[:, None] * directions
        proj = surface.project(pts)
        ok = hit & proj.on_surface
        return list(zip(split(proj.points_m, offsets), split(proj.normals, offsets),
                        split(ok, offsets), strict=True))
