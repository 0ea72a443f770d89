"""SI: the paper's single-point parameterisation method (nearest unfolded vertex)."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from drawbot.mapping.base import Mapper, TangentFrame, concat_pages, split
from drawbot.mapping.unfold import surface_mesh, unfold
from drawbot.strokes.model import Stroke
from drawbot.surfaces.base import Surface


def reach_m(page_m: np.ndarray, margin_m: float = 3e-3) -> float:
    """Radius [m] of the patch to cut: the drawing's farthest point, plus 15% and a margin."""
    return float(np.linalg.norm(page_m, axis=1).max()) * 1.15 + margin_m


class SinglePoint(Mapper):
    """Unfold a patch with LSCM; each page point takes the 3D vertex whose unfolded
    position is nearest. Points farther than two edge lengths from every unfolded
    vertex are off the patch."""

    name = "si"

    def prepare(self, surface: Surface) -> None:
        surface_mesh(surface).prepare()

    def map_strokes(self, strokes: list[Stroke], surface: Surface, frame: TangentFrame
                    ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        page, offsets = concat_pages(strokes)
        mesh = surface_mesh(surface)
        patch = unfold(mesh, frame, reach_m(page))
        dist, idx = cKDTree(patch.uv_m).query(page, k=1)
        ok = dist <= 2.0 * mesh.spacing_m
        pts, nrm = patch.vertices_m[idx], patch.vertex_normals[idx]
        return list(zip(split(pts, offsets), split(nrm, offsets), split(ok, offsets),
                        strict=True))
