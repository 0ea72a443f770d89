"""Whether a pen can reach an artwork's footprint on the side of a target facing the robot.

The pen's cap must stay above its tip's surface plane by no more than the lean cone allows
(:mod:`drawbot.planning.lean`): a surface whose normal points more than ``max_lean`` below
horizontal can only be drawn with the pen coming from below, the hand under the tip, in the
table. And the pen's body must fit over each point, along the normal or leaned within the
cone: not in a notch narrower than the pen, not under an overhang (:func:`pen_blocked`).

The footprint: the anchor is where :func:`drawbot.drawing.fit.facing_anchor` puts it (the
ray from the robot's side); the artwork's points, laid on the anchor's tangent plane as
MapStrokes lays the page, are cast as rays against the anchor's normal, each hit's normal
turned to face the rays (an open shell is drawn on the side the robot sees).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from drawbot.drawing.fit import facing_anchor
from drawbot.grasping.gripper import PANDA_GRIPPER, GripperBoxes
from drawbot.strokes.model import Drawing

#: The footprint's rays start this far [m] off the anchor's tangent plane (outside a convex
#: surface, and inside a notch the anchor is in, not beyond its far wall).
RAY_START_M = 0.005
#: Points of the artwork whose rays sample its footprint.
FOOTPRINT_POINTS = 64
#: How far [rad] below horizontal a leaned pen's axis may still point where the tip stands
#: high enough above the table: a check refuses a footprint only past the cone by this much
#: (a star whose lowest normal faced 32 deg down drew at 100 % leaning 25 deg, the pen's axis
#: 7 deg below horizontal).
BELOW_HORIZONTAL_RAD = np.radians(10.0)


@dataclass(frozen=True)
class FootprintNormals:
    """The surface under an artwork's footprint, seen from the robot's side (object frame, z up
    from the table [m]): ``heights`` (K,) of the rays that hit, their hits' ``elevation_rad``
    (K,) (the normal's angle above horizontal, negative facing down), ``rays`` (the number
    cast) and the hits themselves."""

    heights: np.ndarray
    elevation_rad: np.ndarray
    rays: int
    points_m: np.ndarray | None = None  # (K, 3) the hits, object frame
    normals: np.ndarray | None = None  # (K, 3) their normals, facing the rays
    incidence_rad: float = 0.0  # the anchor ray's angle to the anchor's normal

    @property
    def complete(self) -> bool:
        """Whether every ray hit: the footprint lies on the surface the anchor is on."""
        return len(self.elevation_rad) == self.rays

    @property
    def lowest(self) -> tuple[float, float]:
        """(elevation [rad], height [m]) of the most down-facing hit (0, 0 without a hit)."""
        if len(self.elevation_rad) == 0:
            return 0.0, 0.0
        k = int(np.argmin(self.elevation_rad))
        return float(self.elevation_rad[k]), float(self.heights[k])


def footprint_normals(surface: Any, height_m: float, toward: np.ndarray, page_points_m: np.ndarray,
                      reach_m: float) -> FootprintNormals | None:
    """The normals under an artwork's points ``page_points_m`` (K, 2) [m] (page x across, y up,
    centred on the anchor) anchored ``height_m`` up the target's vertical axis (the origin's,
    object frame) on the side ``toward`` (unit, horizontal) the robot; None when no anchor ray
    hits the target at that height. Each point is a ray against the anchor's normal, from
    :data:`RAY_START_M` off the page laid on the anchor's tangent plane as MapStrokes lays it
    (x along up x normal), not wrapped on the surface.

    surface: anything with ``cast_rays`` and ``project`` (a :class:`drawbot.surfaces.MeshSurface`
    of the target, its lowest point at z = 0); reach_m: the target's diagonal."""
    toward = np.asarray(toward, dtype=float)
    anchor = facing_anchor(surface, np.array([0.0, 0.0, height_m]), toward, reach_m)
    if anchor is None:
        return None
    n0 = surface.project(anchor[None]).normals[0]
    n0 = n0 if float(n0 @ toward) >= 0.0 else -n0  # the side the robot sees
    incidence = float(np.arccos(np.clip(n0 @ toward, -1.0, 1.0)))
    page_x = np.cross([0.0, 0.0, 1.0], n0)
    if np.linalg.norm(page_x) < 1e-6:  # a horizontal face: page x across the view
        page_x = np.cross([0.0, 0.0, 1.0], toward)
    page_x /= np.linalg.norm(page_x)
    page_y = np.cross(n0, page_x)
    page = np.asarray(page_points_m, dtype=float).reshape(-1, 2)
    origins = anchor + RAY_START_M * n0 + page[:, :1] * page_x + page[:, 1:] * page_y
    toward = n0
    hits = surface.cast_rays(origins, np.broadcast_to(-toward, origins.shape).copy())
    seen = np.isfinite(hits)
    points = origins[seen] - hits[seen, None] * toward
    if len(points) == 0:
        return FootprintNormals(np.zeros(0), np.zeros(0), len(origins), incidence_rad=incidence)
    normals = surface.project(points).normals
    normals = normals * np.where(normals @ toward < 0.0, -1.0, 1.0)[:, None]  # facing the rays
    elevation = np.arcsin(np.clip(normals[:, 2], -1.0, 1.0))
    return FootprintNormals(points[:, 2], elevation, len(origins), points, normals, incidence)


#: The pen's body round its axis [m] checked clear of the target beyond the tip's cone: the
#: barrel's radius plus this clearance.
PEN_CLEARANCE_M = 0.002
PEN_RING_RAYS = 8  # rays round the barrel
FIT_POINTS = 16  # footprint hits checked for the pen's body
LEAN_LADDER_RAD = np.radians([0.0, 10.0, 20.0, 30.0])  # leans tried (toward up), within the cone


def pen_blocked(surface: Any, points_m: np.ndarray, normals: np.ndarray, spec: Any,
                max_lean_rad: float, grasp_heights_m: tuple[float, ...] = ()) -> np.ndarray:
    """(K,) bool: where no pen of ``spec`` (a PenSpec) stands on ``points_m`` (K, 3) with its
    axis along ``normals`` (K, 3) or leaned toward up by up to ``max_lean_rad`` (steps of
    :data:`LEAN_LADDER_RAD`) without its body meeting the target: rays along the axis, one
    from the apex and a ring of the barrel's radius (plus :data:`PEN_CLEARANCE_M`) from where
    the tip's cone ends, each the pen's length long. A point in a notch narrower than the pen,
    or under an overhang, is blocked. With ``grasp_heights_m`` [m] a pose also needs a hand
    holding the pen at one of those heights clear of the table and the target
    (:func:`hand_clear`; the table at z = 0 of ``points_m``'s frame)."""
    up = np.array([0.0, 0.0, 1.0])
    blocked = np.ones(len(points_m), dtype=bool)
    radius = float(spec.barrel_radius) + PEN_CLEARANCE_M
    angles = np.linspace(0.0, 2.0 * np.pi, PEN_RING_RAYS, endpoint=False)
    for k, (p, n) in enumerate(zip(points_m, normals, strict=True)):
        tilt = up - n * float(up @ n)
        tilt = tilt / max(float(np.linalg.norm(tilt)), 1e-9)
        for lean in LEAN_LADDER_RAD[LEAN_LADDER_RAD <= max_lean_rad + 1e-9]:
            a = np.cos(lean) * n + np.sin(lean) * tilt
            u = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
            u /= np.linalg.norm(u)
            v = np.cross(a, u)
            ring = p + spec.tip_length * a + radius * (np.cos(angles)[:, None] * u + np.sin(angles)[:, None] * v)
            origins = np.vstack([p + 5e-4 * a, ring])
            hits = surface.cast_rays(origins, np.broadcast_to(a, origins.shape).copy())
            if np.any(hits < spec.length):
                continue
            if grasp_heights_m and not any(hand_clear(surface, p, a, h) for h in grasp_heights_m):
                continue
            blocked[k] = False
            break
    return blocked


#: The hand's and fingers' lowest point keeps this far [m] above the table (the plant tracks
#: the plan to about a millimetre; the exact check counts any contact).
HAND_TABLE_CLEARANCE_M = 0.003
HAND_ROLLS = 24  # rolls of the hand about the pen's axis tried
HAND_GRID_M = 0.005  # spacing of the rays across each box's section


def hand_boxes(a: np.ndarray, palm: np.ndarray, height_m: float, gripper: GripperBoxes = PANDA_GRIPPER
               ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """The finger and palm boxes of ``gripper`` (closed on the barrel: open by its 6 mm) for a
    pen of axis ``a`` (unit, apex to cap) held ``height_m`` above the apex with the palm toward
    ``palm`` (unit, normal to ``a``): per box (lower (3,), upper (3,)) in the TCP frame of
    :mod:`drawbot.grasping.grasp` (x along the axis, z toward it: ``-palm``), the TCP's
    origin relative to the apex (3,) and its axes as columns (3, 3)."""
    R = np.stack([a, np.cross(-palm, a), -palm], axis=1)
    return [(lo, hi, height_m * a, R) for _, lo, hi in gripper.boxes(0.006)]


def hand_clear(surface: Any, p: np.ndarray, a: np.ndarray, height_m: float) -> bool:
    """Whether some roll of a hand holding the pen ``height_m`` above its apex (on ``p``, the
    object frame with the table at z = 0 [m], axis ``a``) keeps the fingers and palm
    :data:`HAND_TABLE_CLEARANCE_M` above the table and out of the target: rays along ``a``
    through a :data:`HAND_GRID_M` grid of each box's section, from its near end, none meeting
    the target before its far end. A conservative model of the draw poses' exact check (the
    boxes bound the Panda's collision meshes; the arm beyond the hand is not modelled)."""
    u = np.cross(a, [0.0, 0.0, 1.0])
    if np.linalg.norm(u) < 1e-6:
        u = np.cross(a, [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(a, u)
    for phi in sorted(np.linspace(0.0, 2.0 * np.pi, HAND_ROLLS, endpoint=False),
                      key=lambda f: -float((np.cos(f) * u + np.sin(f) * v)[2])):  # palm up first
        boxes = hand_boxes(a, np.cos(phi) * u + np.sin(phi) * v, height_m)
        low = min(float(o[2] + np.sum(np.abs(R[2]) * np.where(R[2] >= 0.0, lo, -hi))) for lo, hi, o, R in boxes)
        if p[2] + low < HAND_TABLE_CLEARANCE_M:
            continue
        origins, lengths = [], []
        for lo, hi, o, R in boxes:
            ys = np.linspace(lo[1], hi[1], max(2, int(np.ceil((hi[1] - lo[1]) / HAND_GRID_M)) + 1))
            zs = np.linspace(lo[2], hi[2], max(2, int(np.ceil((hi[2] - lo[2]) / HAND_GRID_M)) + 1))
            Y, Z = (g.ravel() for g in np.meshgrid(ys, zs))
            origins.append(p + o + lo[0] * a + Y[:, None] * R[:, 1] + Z[:, None] * R[:, 2])
            lengths.append(np.full(len(Y), hi[0] - lo[0]))
        starts = np.vstack(origins)
        hits = surface.cast_rays(starts, np.broadcast_to(a, starts.shape).copy())
        if not np.any(hits < np.concatenate(lengths)):
            return True
    return False


def page_points(drawing: Drawing, n: int = FOOTPRINT_POINTS) -> np.ndarray:
    """(≤ n, 2) [m] points of ``drawing`` (page frame, centred on its bounds' middle), evenly
    taken from all its strokes."""
    pts = np.vstack([np.asarray(s.points_m, dtype=float) for layer in drawing.layers for s in layer.strokes])
    lo, hi = drawing.bounds_m()
    pts = pts - 0.5 * (np.asarray(lo) + np.asarray(hi))
    return pts[np.linspace(0, len(pts) - 1, min(n, len(pts))).astype(int)]


def down_facing_problem(normals: FootprintNormals, max_lean_rad: float) -> str:
    """Why no pen within the lean cone reaches the footprint (a normal pointing more than
    ``max_lean_rad`` plus :data:`BELOW_HORIZONTAL_RAD` below horizontal), or ""."""
    elevation, at = normals.lowest
    if elevation >= -(max_lean_rad + BELOW_HORIZONTAL_RAD):
        return ""
    return (f"pen cannot reach: normal elevation {np.degrees(elevation):.0f} deg at height "
            f"{at * 1e3:.0f} mm (the surface facing the robot points down more than "
            f"{np.degrees(max_lean_rad + BELOW_HORIZONTAL_RAD):.0f} deg: no pen within the "
            f"{np.degrees(max_lean_rad):.0f} deg lean cone reaches it from above)")


def reach_problem(drawing: Drawing, target: Any, height: float, azimuth: float | None, max_lean_rad: float,
                  bunny_file: Path | None = None, pens: tuple[Any, ...] = ()) -> str:
    """Why no pen within ``max_lean_rad`` of the normal reaches ``drawing`` anchored ``height``
    [m] above the table on ``target`` (a scene TargetSpec) facing the robot (or ``azimuth``,
    world yaw [rad]), or "" (also when the target's mesh cannot be read or the anchor misses
    it: other checks name those): the footprint faces down too far
    (:func:`down_facing_problem`), or the body of one of ``pens`` (PenSpecs) meets the target
    at a footprint point at every lean (:func:`pen_blocked`)."""
    from drawbot.errors import DrawbotError
    from drawbot.surfaces import MeshSurface
    from drawbot.surfaces.targets import target_mesh

    try:
        mesh = target_mesh(target, bunny_file)
    except DrawbotError:
        return ""
    lo, hi = mesh.bounds
    yaw = azimuth if azimuth is not None else float(np.arctan2(-target.position[1], -target.position[0]))
    toward = np.array([np.cos(yaw - target.yaw), np.sin(yaw - target.yaw), 0.0])
    surface = MeshSurface(np.asarray(mesh.vertices) - [0.0, 0.0, lo[2]], mesh.faces, name="target")
    normals = footprint_normals(surface, height, toward, page_points(drawing),
                                float(np.linalg.norm(np.asarray(hi) - lo)))
    if normals is None:
        return ""
    problem = down_facing_problem(normals, max_lean_rad)
    if problem or normals.points_m is None or normals.normals is None:
        return problem
    pick = np.linspace(0, len(normals.points_m) - 1, min(FIT_POINTS, len(normals.points_m))).astype(int)
    for pen in pens:
        blocked = pen_blocked(surface, normals.points_m[pick], normals.normals[pick], pen, max_lean_rad)
        if blocked.any():
            at = float(normals.points_m[pick][int(np.argmax(blocked))][2])
            return (f"pen cannot reach: pen '{pen.name}' meets the target at height {at * 1e3:.0f} mm with "
                    f"its axis along the normal and leaned up to {np.degrees(max_lean_rad):.0f} deg (the "
                    f"artwork is in a notch or under an overhang)")
    return ""
