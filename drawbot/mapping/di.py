"""DI: the paper's direct implementation of the metrology walk (snap to the nearest sample)."""

from __future__ import annotations

import numpy as np

from drawbot.mapping.base import Mapper, TangentFrame
from drawbot.mapping.walk import lateral_ok, walk
from drawbot.strokes.model import Stroke
from drawbot.surfaces.base import Surface


class DirectWalk(Mapper):
    """Each walk step snaps to the nearest of ``n_samples`` surface samples (plus vertices)."""

    def __init__(self, n_samples: int = 1_000_000, seed: int = 0, name: str = "di") -> None:
        self.n_samples, self.seed, self.name = n_samples, seed, name

    def prepare(self, surface: Surface) -> None:
        surface.sample_tree(self.n_samples, self.seed)

    def map_strokes(self, strokes: list[Stroke], surface: Surface, frame: TangentFrame
                    ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        tree = surface.sample_tree(self.n_samples, self.seed)
        limit = _step(strokes) + 3.0 * tree.median_spacing_m

        def snap(pred: np.ndarray, prev: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            idx = tree.query(pred, 1)
            pts, nrm = tree.samples_m[idx], tree.normals[idx]
            return pts, nrm, lateral_ok(pred, pts, nrm, limit)

        return walk(strokes, frame, snap)


def _step(strokes: list[Stroke]) -> float:
    seg = np.concatenate([s.segment_lengths_m for s in strokes] + [np.zeros(1)])
    return float(np.median(seg[seg > 0])) if np.any(seg > 0) else 1e-3
