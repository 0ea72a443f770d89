"""Where the corpus places each artwork: the drawn height, moved to the nearest height the pen reaches.

The rule (general: one for every object, no case of its own). The corpus draws an anchor
height (:func:`drawbot.bench.corpus._artwork`: a fraction of the object's height, at
least :data:`MIN_ANCHOR_M`). The artwork's footprint there is its box (width x height,
centred on the anchor) on the side facing the robot, seen as horizontal rays through its points
(:func:`drawbot.drawing.reach.footprint_normals`). A height is **reachable** when

- every hit normal of the footprint points no more than the lean cone
  (:data:`drawbot.planning.lean.MAX_LEAN_RAD`, 30 deg) below horizontal: the pen leaned to
  the cone's edge is then at worst horizontal, the hand not under the tip;
- the footprint's lowest edge is at least :data:`TABLE_CLEARANCE_M` above the table and its
  top edge no higher than the object's top;
- the footprint lies on the surface the anchor is on: every one of its rays hits (no part of
  the artwork beyond an edge, over a recess or under an overhang), and the anchor ray meets
  the surface no more than :data:`MAX_INCIDENCE_RAD` (60 deg) from its normal (not a face
  side-on to the robot, whose footprint wraps round toward the far side);
- the pen's body and the hand fit: at every one of a sample of the footprint's hits some pen
  pose along the normal or leaned toward up within the cone keeps the barrel clear of the
  object (:func:`drawbot.drawing.reach.pen_blocked`: not in a notch narrower than the pen, not
  under an overhang), and with it some roll of the hand, holding the pen at one of its grasp
  heights (:func:`drawbot.grasping.annotate.candidate_heights`), keeps the fingers and palm
  (:data:`drawbot.grasping.gripper.PANDA_GRIPPER`'s boxes) 3 mm above the table and out of the
  object (:func:`drawbot.drawing.reach.hand_clear`; the arm beyond the hand is not modelled).

The anchor goes to the reachable height nearest the drawn one, in 1 mm steps, going up
before going down at the same distance. With no reachable height on the side facing the
robot, the sides :data:`AZIMUTH_LADDER_RAD` off it are tried in turn (15, 30, 45 deg, each way;
the tree's ``azimuth``). With no reachable height on any, it stays where it was drawn,
facing the robot (the run then fails honestly, naming the cause).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from drawbot.config.scene import PenSpec
from drawbot.drawing.reach import (
    FIT_POINTS,
    FootprintNormals,
    footprint_normals,
    page_points,
    pen_blocked,
)
from drawbot.grasping.annotate import AnnotationPlan, candidate_heights
from drawbot.planning.lean import MAX_LEAN_RAD
from drawbot.strokes.model import Drawing

#: The lowest anchor [m] above the table: near it, but not on the face the object stands on.
MIN_ANCHOR_M = 0.012
#: The lowest a footprint's edge may come to the table [m]: a 12 mm circle whose lowest point
#: is 10 mm above the table, on a vertical face, draws leaning up to 10 deg (the lean's skill test).
TABLE_CLEARANCE_M = 0.010
#: The largest angle [rad] between the anchor ray and the anchor's normal: past it the face is
#: side-on to the robot (a ray grazing it), and the artwork laid there faces away.
MAX_INCIDENCE_RAD = np.radians(60.0)
STEP_M = 0.001  # the heights tried, this far apart
#: The sides tried, off the one facing the robot [rad] (about the vertical, in this order).
AZIMUTH_LADDER_RAD = tuple(np.radians([0.0, 15.0, -15.0, 30.0, -30.0, 45.0, -45.0]))


@dataclass(frozen=True)
class Placement:
    """The anchor height [m] drawn and the one placed (equal when the drawn one is reachable
    or no height is), and the footprint's most down-facing normal there
    (elevation [rad], its height [m])."""

    drawn_m: float
    placed_m: float
    lowest: tuple[float, float]
    reachable: bool
    azimuth_rad: float = 0.0  # the side drawn on, off the one facing the robot (about z)

    @property
    def moved(self) -> bool:
        return abs(self.placed_m - self.drawn_m) > 1e-9 or abs(self.azimuth_rad) > 1e-9

    def describe(self) -> str:
        """One line: where the anchor went, and why."""
        elevation, at = self.lowest
        where = f"normal {np.degrees(elevation):.0f} deg at {at * 1e3:.0f} mm"
        if abs(self.azimuth_rad) > 1e-9:
            where += f", the side {np.degrees(self.azimuth_rad):+.0f} deg off the robot's"
        if not self.reachable:
            return f"{self.drawn_m * 1e3:.1f} mm kept: no reachable height ({where})"
        if not self.moved:
            return f"{self.drawn_m * 1e3:.1f} mm reachable ({where})"
        return f"{self.drawn_m * 1e3:.1f} -> {self.placed_m * 1e3:.1f} mm ({where})"


def reachable(normals: FootprintNormals | None, height_m: float, tall_m: float, top_m: float,
              max_lean_rad: float = MAX_LEAN_RAD, surface: Any = None, pen: PenSpec | None = None) -> bool:
    """Whether a footprint ``tall_m`` high anchored ``height_m`` up an object ``top_m`` tall,
    with the ``normals`` under it, is reachable (module rule; the pen's body checked on
    ``surface`` when ``pen`` is given)."""
    if normals is None or len(normals.elevation_rad) == 0:
        return False
    if height_m - 0.5 * tall_m < TABLE_CLEARANCE_M - 1e-9 or height_m + 0.5 * tall_m > top_m + 1e-9:
        return False
    if normals.lowest[0] < -max_lean_rad:
        return False
    if not normals.complete or normals.incidence_rad > MAX_INCIDENCE_RAD:
        return False
    if pen is None or normals.points_m is None or normals.normals is None:
        return True
    pick = np.linspace(0, len(normals.points_m) - 1, min(FIT_POINTS, len(normals.points_m))).astype(int)
    heights = tuple(h for h, _ in candidate_heights(pen, AnnotationPlan()))
    return not pen_blocked(surface, normals.points_m[pick], normals.normals[pick], pen, max_lean_rad,
                           heights).any()


def place_anchor(surface: Any, drawn_m: float, toward: np.ndarray, drawing: Drawing,
                 max_lean_rad: float = MAX_LEAN_RAD, pen: PenSpec | None = None,
                 azimuths_rad: tuple[float, ...] = (0.0,)) -> Placement:
    """The anchor height for ``drawing`` (page frame [m], fitted to its size) drawn at ``drawn_m`` on
    ``surface`` (a :class:`drawbot.surfaces.MeshSurface`, object frame, lowest point at z = 0),
    seen from ``toward`` (unit, horizontal, object frame) turned by each of ``azimuths_rad``
    in turn (about z), for ``pen`` (its body and hand checked when given): the module's rule."""
    first: Placement | None = None
    for azimuth in azimuths_rad:
        c, s = np.cos(azimuth), np.sin(azimuth)
        side = np.array([c * toward[0] - s * toward[1], s * toward[0] + c * toward[1], 0.0])
        placed = _place_height(surface, drawn_m, side, drawing, max_lean_rad, pen)
        if placed.reachable:
            return Placement(placed.drawn_m, placed.placed_m, placed.lowest, True, float(azimuth))
        first = placed if first is None else first
    assert first is not None, "no azimuth to try"
    return first


def _place_height(surface: Any, drawn_m: float, toward: np.ndarray, drawing: Drawing,
                  max_lean_rad: float, pen: PenSpec | None) -> Placement:
    """The nearest reachable height on the side ``toward`` (arguments as :func:`place_anchor`)."""
    lo, hi = surface.vertices_m.min(axis=0), surface.vertices_m.max(axis=0)
    top, reach = float(hi[2]), float(np.linalg.norm(hi - lo))
    page = page_points(drawing)
    (_, y0), (_, y1) = drawing.bounds_m()
    tall_m = float(y1 - y0)

    def look(h: float) -> FootprintNormals | None:
        return footprint_normals(surface, h, toward, page, reach)

    first = look(drawn_m)
    if reachable(first, drawn_m, tall_m, top, max_lean_rad, surface, pen):
        assert first is not None
        return Placement(drawn_m, drawn_m, first.lowest, True)
    steps = int(np.ceil(top / STEP_M))
    for k in range(1, steps + 1):
        for h in (drawn_m + k * STEP_M, drawn_m - k * STEP_M):
            if h < MIN_ANCHOR_M or h - 0.5 * tall_m < TABLE_CLEARANCE_M or h + 0.5 * tall_m > top:
                continue  # the footprint off the object's side: no ray needed
            normals = look(h)
            if reachable(normals, h, tall_m, top, max_lean_rad, surface, pen):
                assert normals is not None
                return Placement(drawn_m, h, normals.lowest, True)
    return Placement(drawn_m, drawn_m, first.lowest if first is not None else (0.0, 0.0), False)
