"""Where things stand on the table: the target and the pen rack on the tabletop, clear of the
robot's base and of each other (pure geometry on the table plane, metres, world frame).

The world's origin is the robot base's axis on the tabletop (z = 0); the table is
pybullet_data's ``table/table.urdf``, its top ``TABLE_SIZE_M`` centred at ``(TABLE_CENTRE_X_M, 0)``.
Each check takes a circle the object's footprint certainly covers, so it refuses only what
certainly overlaps or overhangs.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

#: The tabletop [m]: x by y, centred at (TABLE_CENTRE_X_M, 0).
TABLE_SIZE_M = (1.5, 1.0)
TABLE_CENTRE_X_M = 0.5
#: The robot base's footprint [m] on the table, (x, y) min and max: the bounding box of the
#: Panda's link0 in pybullet_data's franka_panda/panda.urdf (x -0.158..0.076, y +-0.099), rounded out.
ROBOT_BASE_BOX_M = ((-0.16, -0.10), (0.08, 0.10))


def box_gap(point: Sequence[float], centre: Sequence[float], half_extents: Sequence[float],
            yaw: float = 0.0) -> float:
    """Distance [m] from ``point`` (x, y) to a box on the table (``centre``, ``half_extents``,
    turned by ``yaw`` [rad] about z); 0 inside it."""
    c, s = np.cos(yaw), np.sin(yaw)
    d = np.subtract(point, centre)
    local = np.abs([c * d[0] + s * d[1], -s * d[0] + c * d[1]])
    return float(np.linalg.norm(np.maximum(local - np.asarray(half_extents), 0.0)))


def off_table(centre: Sequence[float], radius: float) -> str:
    """Why a footprint circle (``centre`` (x, y), ``radius`` [m]) does not lie on the tabletop
    ("" when it does): the side it overhangs and by how much."""
    half = 0.5 * np.asarray(TABLE_SIZE_M)
    lo = np.array([TABLE_CENTRE_X_M, 0.0]) - half
    hi = np.array([TABLE_CENTRE_X_M, 0.0]) + half
    over = {"-x": lo[0] - (centre[0] - radius), "+x": centre[0] + radius - hi[0],
            "-y": lo[1] - (centre[1] - radius), "+y": centre[1] + radius - hi[1]}
    side, by = max(over.items(), key=lambda kv: kv[1])
    if by <= 0.0:
        return ""
    return (f"overhangs the table's {side} edge by {by * 1e3:.0f} mm (the table spans x {lo[0]:g}..{hi[0]:g} m, "
            f"y {lo[1]:g}..{hi[1]:g} m)")


def on_robot_base(centre: Sequence[float], radius: float) -> bool:
    """Whether a footprint circle meets the robot base's footprint :data:`ROBOT_BASE_BOX_M`."""
    (x0, y0), (x1, y1) = ROBOT_BASE_BOX_M
    box_centre = (0.5 * (x0 + x1), 0.5 * (y0 + y1))
    return box_gap(centre, box_centre, (0.5 * (x1 - x0), 0.5 * (y1 - y0))) < radius


def box_corners(centre: Sequence[float], half_extents: Sequence[float], yaw: float) -> np.ndarray:
    """(4, 2) corners [m] of a box on the table turned by ``yaw`` [rad] about z."""
    c, s = np.cos(yaw), np.sin(yaw)
    hx, hy = half_extents
    local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
    return np.asarray(centre) + local @ np.array([[c, s], [-s, c]])
