"""EI: the paper's estimated implementation (snap onto a plane fitted to k nearest samples).

The samples are the surface's vertices plus ``n_samples`` area-uniform points
of its mesh; for a point cloud, of its ball-pivoting mesh moved onto the
smoothed scan (``PointCloudSurface.samples``). Planes through 10 raw scan
points tilt with the 0.1 mm scanner noise (local error 1e-3 on the Table I
cylinder cloud); through 48 raw points the local error is 1e-4, through 10
samples of the smoothed mesh 9e-5, at a tenth of the off-surface distance
(the plane of a wide neighbourhood lies inside a convex surface).
"""

from __future__ import annotations

import numpy as np

from drawbot.mapping.base import Mapper, TangentFrame
from drawbot.mapping.di import _step
from drawbot.mapping.walk import lateral_ok, walk
from drawbot.strokes.model import Stroke
from drawbot.surfaces.base import Surface, fit_planes
from drawbot.surfaces.vec import dot


class EstimatedWalk(Mapper):
    """Each walk step projects onto the least-squares plane of the k nearest samples."""

    def __init__(self, n_samples: int = 100_000, k: int = 10, seed: int = 0,
                 name: str = "ei") -> None:
        self.n_samples, self.k, self.seed, self.name = n_samples, k, seed, name

    def prepare(self, surface: Surface) -> None:
        surface.sample_tree(self.n_samples, self.seed)

    def map_strokes(self, strokes: list[Stroke], surface: Surface, frame: TangentFrame
                    ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        tree = surface.sample_tree(self.n_samples, self.seed)
        limit = max(0.75 * _step(strokes), 3.0 * tree.median_spacing_m)

        def snap(pred: np.ndarray, prev: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            centroid, normal = fit_planes(tree.samples_m, tree.normals, tree.query(pred, self.k))
            pts = pred - dot(pred - centroid, normal)[:, None] * normal
            return pts, normal, lateral_ok(pred, centroid, normal, limit)

        return walk(strokes, frame, snap)
