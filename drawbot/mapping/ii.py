"""II: the paper's interpolation parameterisation method.

Page points are located in the LSCM unfolding's triangles and interpolated
back to 3D with the same barycentric weights (an exact piecewise-linear
inverse of the unfolding, rather than a k-nearest blend).
"""

from __future__ import annotations

import numpy as np

from drawbot.mapping.base import Mapper, TangentFrame, concat_pages, split
from drawbot.mapping.si import reach_m
from drawbot.mapping.unfold import locate, surface_mesh, unfold
from drawbot.strokes.model import Stroke
from drawbot.surfaces.base import Surface
from drawbot.surfaces.vec import normalize


class Interpolated(Mapper):
    name = "ii"

    def prepare(self, surface: Surface) -> None:
        surface_mesh(surface).prepare()

    def map_strokes(self, strokes: list[Stroke], surface: Surface, frame: TangentFrame
                    ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        page, offsets = concat_pages(strokes)
        patch = unfold(surface_mesh(surface), frame, reach_m(page))
        face, bary, found = locate(patch, page)
        pts = np.einsum("pk,pki->pi", bary, patch.vertices_m[patch.faces[face]])
        nrm = normalize(np.einsum("pk,pki->pi", bary, patch.corner_normals[face]))
        return list(zip(split(pts, offsets), split(nrm, offsets), split(found, offsets),
                        strict=True))
