"""Arc-length-corrected walk: exact closest points, each chord rescaled to the page step.

The paper's walk loses length at every step because the chord of a snapped
tangent step is shorter than the step (a local-error floor of ~1e-4 on a
50 mm sphere). Here each snapped point is pushed back along its chord to the
page step length and snapped again, twice, against the exact surface
(closest point on the mesh, or the moving-least-squares cloud surface).
"""

from __future__ import annotations

import numpy as np

from drawbot.mapping.base import Mapper, TangentFrame
from drawbot.mapping.walk import walk
from drawbot.strokes.model import Stroke
from drawbot.surfaces.base import Surface


class ArcLengthWalk(Mapper):
    def __init__(self, corrections: int = 2, name: str = "arcwalk") -> None:
        self.corrections, self.name = corrections, name

    def prepare(self, surface: Surface) -> None:
        surface.prepare()

    def map_strokes(self, strokes: list[Stroke], surface: Surface, frame: TangentFrame
                    ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        def snap(pred: np.ndarray, prev: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            proj = surface.project(pred)
            return proj.points_m, proj.normals, proj.on_surface

        return walk(strokes, frame, snap, arc_corrections=self.corrections)
