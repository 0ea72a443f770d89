"""Whether a target can hold an artwork: a geometric bound checked before anything runs."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from drawbot.errors import DrawbotError
from drawbot.strokes.model import Drawing


def artwork_fit_problem(drawing: Drawing, target: Any, height: float, azimuth: float | None,
                        bunny_file: Path | None = None) -> str:
    """Why the target cannot hold ``drawing`` anchored ``height`` above the table facing the
    robot (or ``azimuth``), or "".

    The bound is geometric and generous: the drawing's width must not exceed half the
    target's girth at the anchor height (the side facing the robot), and its height the
    length of the target's vertical section on that side (up the side and over the top,
    never on the face standing on the table)."""
    import trimesh

    from drawbot.surfaces.targets import target_mesh

    lo, hi = drawing.bounds_m()
    width, tall = float(hi[0] - lo[0]), float(hi[1] - lo[1])
    try:
        mesh = target_mesh(target, bunny_file)
    except DrawbotError:
        return ""  # the scene reports its own mesh problems
    tm = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    top = float(mesh.vertices[:, 2].max())
    if not 0.0 < height < top:
        return f"anchor height {height * 1e3:.0f} mm is outside the target ({top * 1e3:.0f} mm tall)"
    yaw = azimuth if azimuth is not None else float(np.arctan2(-target.position[1], -target.position[0]))
    facing = np.array([np.cos(yaw - target.yaw), np.sin(yaw - target.yaw), 0.0])
    girth = _section_length(tm, [0.0, 0.0, height], [0.0, 0.0, 1.0], None)
    if girth == 0.0:
        return f"the {target.shape} has no surface at the anchor height {height * 1e3:.0f} mm"
    upright = _section_length(tm, [0.0, 0.0, 0.5 * top], np.cross(facing, [0.0, 0.0, 1.0]), facing)
    across, up = 0.5 * girth, upright
    if width <= across + 1e-6 and tall <= up + 1e-6:
        return ""
    return (f"the artwork is {width * 1e3:.0f} x {tall * 1e3:.0f} mm (size is its larger side) but the "
            f"side of the {target.shape} facing the robot holds at most {across * 1e3:.0f} mm across (half "
            f"its girth at {height * 1e3:.0f} mm) and {up * 1e3:.0f} mm up and over it")


def _section_length(mesh: Any, origin: Any, normal: Any, side: np.ndarray | None) -> float:
    """Length [m] of the mesh's section by a plane; with ``side``, only the part on that side
    of the vertical axis, above the table face (z > 1 mm)."""
    from trimesh.intersections import mesh_plane

    segments = np.asarray(mesh_plane(mesh, plane_normal=normal, plane_origin=origin), dtype=float)
    if len(segments) == 0:
        return 0.0
    lengths = np.linalg.norm(segments[:, 1] - segments[:, 0], axis=1)
    if side is not None:
        mid = segments.mean(axis=1)
        lengths = lengths[(mid[:, :2] @ side[:2] > 0.0) & (mid[:, 2] > 1e-3)]
    return float(lengths.sum())


#: Lateral offsets tried on each side of the target's vertical axis, for an anchor ray.
ANCHOR_OFFSETS = 64


def facing_anchor(surface: Any, centre_m: np.ndarray, toward: np.ndarray, reach_m: float) -> np.ndarray | None:
    """Where the artwork is anchored: the first point of ``surface`` hit by a horizontal ray
    coming from ``toward`` (a unit horizontal direction, the robot's side) at the height of
    ``centre_m`` (on the target's vertical axis, object frame [m]), or None if no ray hits.

    The ray through the vertical axis is taken when it hits. A target that has nothing on its
    axis at that height (an L-shaped part, a body between two legs) is anchored on the hit
    nearest the axis of parallel rays across its width (``reach_m``, its diagonal, each side)."""
    side = np.cross([0.0, 0.0, 1.0], toward)
    side /= max(float(np.linalg.norm(side)), 1e-12)
    offsets = np.linspace(-reach_m, reach_m, 2 * ANCHOR_OFFSETS + 1)
    offsets = offsets[np.argsort(np.abs(offsets), kind="stable")]
    # Each ray starts outside the target's box (0.5 m out, farther for a target that large).
    origins = centre_m + max(0.5, reach_m) * toward + offsets[:, None] * side
    hits = surface.cast_rays(origins, np.broadcast_to(-toward, origins.shape).copy())
    seen = np.flatnonzero(np.isfinite(hits))
    if len(seen) == 0:
        return None
    k = int(seen[0])
    result: np.ndarray = origins[k] - hits[k] * toward
    return result
