"""Per-pen drawing plans: mapped 3D strokes with their pen-pose sequences.

Frames: everything in the world frame of the belief (where the robot believes
the target is); ``T_world_surface`` keeps the believed object pose so metrics
can compare plans and ink in the object's own frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drawbot.errors import MappingError
from drawbot.geometry import Pose
from drawbot.mapping.base import MappedDrawing
from drawbot.planning.penposes import PenPoseSequence, pen_pose_sequence


@dataclass(frozen=True, eq=False)
class StrokePlan:
    """One stroke: points (N, 3) and outward normals (N, 3) [m], world frame, and its pen poses."""

    points_m: np.ndarray
    normals: np.ndarray
    poses: PenPoseSequence

    @property
    def length_m(self) -> float:
        return float(np.sum(np.linalg.norm(np.diff(self.points_m, axis=0), axis=1)))


@dataclass(frozen=True, eq=False)
class LayerPlan:
    """What one pen draws: its strokes in drawing order, and the believed T_world_surface."""

    pen: str
    colour: str
    strokes: tuple[StrokePlan, ...]
    T_world_surface: Pose

    @property
    def length_m(self) -> float:
        return float(sum(s.length_m for s in self.strokes))

    def points_surface(self) -> list[np.ndarray]:
        """The planned strokes in the surface (object) frame, for ground-truth metrics."""
        inv = self.T_world_surface.inverse()
        return [inv.apply(s.points_m) for s in self.strokes]


def layer_plans(mapped: MappedDrawing, pens: tuple[str, ...], T_world_surface: Pose,
                max_step_rad: float = np.radians(2.0)) -> dict[str, LayerPlan]:
    """Build each stroke's pen poses, grouped by pen: ``pens[i]`` draws layer i (several
    layers may share a pen; :mod:`drawbot.drawing.pens` chooses them).

    Raises MappingError when the pens are not one per layer or a pen gets no stroke.
    """
    if len(pens) != len(mapped.layers):
        raise MappingError(f"{len(mapped.layers)} layers but {len(pens)} pens ({', '.join(pens)}): "
                           "one pen per layer")
    plans: dict[str, list[StrokePlan]] = {}
    colours: dict[str, str] = {}
    for i, layer in enumerate(mapped.layers):
        pen = pens[i]
        strokes = plans.setdefault(pen, [])
        colours.setdefault(pen, layer.color)
        for path in layer.paths:
            if len(path) < 2:
                continue
            pts = T_world_surface.apply(np.asarray(path.points_m))
            nrm = T_world_surface.rotation.apply(np.array(path.normals))
            strokes.append(StrokePlan(pts, nrm, pen_pose_sequence(path, T_world_surface,
                                                                  max_step_rad=max_step_rad)))
    out = {}
    for pen, strokes in plans.items():
        if not strokes:
            raise MappingError(f"pen '{pen}' got no stroke to draw")
        out[pen] = LayerPlan(pen, colours[pen], tuple(strokes), T_world_surface)
    return out
