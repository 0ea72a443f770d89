"""A coloured point cloud in the world frame, as a depth camera delivers it."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from drawbot.geometry.pose import Pose


@dataclass(frozen=True, eq=False)
class PointCloud:
    """``points`` (N, 3) [m] world frame, ``colours`` (N, 3) RGB in [0, 1].

    ``T_world_camera`` is the pose of the camera's optical frame (x right,
    y down, z along the viewing direction) that captured the cloud; colours
    default to grey and the pose to the identity.
    """

    points: np.ndarray
    colours: np.ndarray
    T_world_camera: Pose

    def __init__(self, points: npt.ArrayLike, colours: npt.ArrayLike | None = None,
                 T_world_camera: Pose | None = None) -> None:
        pts = np.array(points, dtype=float)
        if pts.size == 0:
            pts = pts.reshape(0, 3)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise ValueError(f"points must have shape (N, 3), got {np.shape(points)}")
        col = np.full_like(pts, 0.5) if colours is None else np.array(colours, dtype=float)
        col_shape = col.shape  # as given, before an empty array becomes (0, 3)
        if col.size == 0:
            col = col.reshape(0, 3)
        if col.shape != pts.shape:
            raise ValueError(f"colours must have shape {pts.shape}, got {col_shape}")
        pts.setflags(write=False)
        col.setflags(write=False)
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "colours", col)
        object.__setattr__(self, "T_world_camera", T_world_camera or Pose())

    def __len__(self) -> int:
        return len(self.points)

    def select(self, mask: npt.ArrayLike) -> PointCloud:
        """The points where ``mask`` (N,) bool is true, or at the given indices."""
        m = np.asarray(mask)
        return PointCloud(self.points[m], self.colours[m], self.T_world_camera)

    def crop(self, aabb_min: npt.ArrayLike, aabb_max: npt.ArrayLike) -> PointCloud:
        """The points inside the world-frame box [aabb_min, aabb_max] (each (3,), [m])."""
        lo = np.asarray(aabb_min, dtype=float).reshape(-1)
        hi = np.asarray(aabb_max, dtype=float).reshape(-1)
        if lo.shape != (3,) or hi.shape != (3,):
            raise ValueError(f"aabb bounds must have shape (3,), got {lo.shape} and {hi.shape}")
        inside = np.all((self.points >= lo) & (self.points <= hi), axis=1)
        return self.select(inside)

    def to_open3d(self) -> Any:
        """An ``open3d.geometry.PointCloud`` with the points and colours (imports open3d)."""
        import open3d as o3d

        pc = o3d.geometry.PointCloud()
        pc.points = o3d.utility.Vector3dVector(np.array(self.points))
        pc.colors = o3d.utility.Vector3dVector(np.array(self.colours))
        return pc
