"""Grasps of a pen by a two-finger gripper, expressed as T_pen_tcp.

TCP frame (the Panda's ``panda_grasptarget``): +z is the approach direction
(out of the palm, between the fingers), +y the direction the fingers open,
+x across the finger pads. A pen is held across the pads: its axis lies along
the TCP's ±x, the fingers close on the barrel at ``height_m`` above the tip.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drawbot.config.scene import PenSpec
from drawbot.geometry import Pose


@dataclass(frozen=True)
class Grasp:
    """One grasp: where the fingers close (``height_m`` above the tip, on the axis),
    from which side (``azimuth_rad``: the palm's direction about the pen axis, pen frame),
    and which way round (``flip``: TCP +x along pen -z instead of +z)."""

    index: int
    height_m: float
    azimuth_rad: float
    flip: bool
    T_pen_tcp: Pose

    def describe(self) -> str:
        return (f"grasp {self.index} (h={self.height_m * 1e3:.0f} mm, "
                f"azimuth={np.degrees(self.azimuth_rad):.0f} deg{', flipped' if self.flip else ''})")


def grasp_pose(height_m: float, azimuth_rad: float, flip: bool) -> Pose:
    """T_pen_tcp for a grasp at ``height_m`` with the palm toward ``azimuth_rad``."""
    side = np.array([np.cos(azimuth_rad), np.sin(azimuth_rad), 0.0])  # palm side
    z = -side  # approach toward the axis
    x = np.array([0.0, 0.0, -1.0 if flip else 1.0])
    y = np.cross(z, x)
    R = np.stack([x, y, z], axis=1)
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = [0.0, 0.0, height_m]
    return Pose.from_matrix(T)


def small_grasp_set(spec: PenSpec, n_azimuth: int = 12) -> tuple[Grasp, ...]:
    """A small grasp set for picking from the rack: two heights on the barrel below
    the cap, ``n_azimuth`` sides, both finger orientations."""
    barrel_top = spec.length - spec.cap_length
    heights = (barrel_top - 0.014, barrel_top - 0.026)
    grasps: list[Grasp] = []
    for h in heights:
        for k in range(n_azimuth):
            az = 2 * np.pi * k / n_azimuth
            for flip in (False, True):
                grasps.append(Grasp(len(grasps), float(h), float(az), flip, grasp_pose(h, az, flip)))
    return tuple(grasps)


def rank_grasps_for_pick(grasps: tuple[Grasp, ...], T_world_pen: Pose,
                         base_xy: tuple[float, float] = (0.0, 0.0)) -> list[Grasp]:
    """Grasps ordered for a pick: palm toward the robot base first, TCP x pointing down
    (so the wrist stays unrolled), highest grasp first."""
    to_base = np.array([base_xy[0], base_xy[1], 0.0]) - T_world_pen.position
    to_base[2] = 0.0
    to_base /= max(np.linalg.norm(to_base), 1e-9)

    def score(g: Grasp) -> float:
        T = T_world_pen @ g.T_pen_tcp
        palm = -T.R[:, 2]
        x_down = -T.R[2, 0]
        return float(np.dot(palm, to_base)) + 0.2 * x_down + 0.5 * g.height_m

    return sorted(grasps, key=score, reverse=True)
