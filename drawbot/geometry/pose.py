"""Rigid transforms as a small frozen value type.

``Pose`` is ``T_parent_child``: it maps points in the child frame to the parent
frame. Quaternions are (x, y, z, w), the order pybullet and scipy use.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.spatial.transform import Rotation


def _vec(value: npt.ArrayLike, n: int, what: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.shape != (n,):
        raise ValueError(f"{what} must have shape ({n},), got {np.shape(value)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{what} must be finite, got {arr}")
    return arr


@dataclass(frozen=True, eq=False)
class Pose:
    """A rigid transform: ``position`` (3,) [m] and unit ``quaternion`` (4,) xyzw."""

    position: np.ndarray
    quaternion: np.ndarray

    def __init__(self, position: npt.ArrayLike = (0.0, 0.0, 0.0),
                 quaternion: npt.ArrayLike = (0.0, 0.0, 0.0, 1.0)) -> None:
        p = _vec(position, 3, "position")
        q = _vec(quaternion, 4, "quaternion")
        norm = float(np.linalg.norm(q))
        if norm < 1e-9:
            raise ValueError("quaternion must be non-zero")
        q = q / norm
        p.setflags(write=False)
        q.setflags(write=False)
        object.__setattr__(self, "position", p)
        object.__setattr__(self, "quaternion", q)

    @staticmethod
    def identity() -> Pose:
        return Pose()

    @staticmethod
    def from_matrix(T: npt.ArrayLike) -> Pose:
        """From a (4, 4) homogeneous matrix."""
        M = np.asarray(T, dtype=float)
        if M.shape != (4, 4):
            raise ValueError(f"T must have shape (4, 4), got {M.shape}")
        return Pose(M[:3, 3], Rotation.from_matrix(M[:3, :3]).as_quat())

    @staticmethod
    def from_rotation(position: npt.ArrayLike, rotation: Rotation) -> Pose:
        return Pose(position, rotation.as_quat())

    @property
    def rotation(self) -> Rotation:
        return Rotation.from_quat(self.quaternion)

    @property
    def R(self) -> np.ndarray:
        """(3, 3) rotation matrix."""
        return self.rotation.as_matrix()

    def matrix(self) -> np.ndarray:
        """(4, 4) homogeneous matrix."""
        T = np.eye(4)
        T[:3, :3] = self.R
        T[:3, 3] = self.position
        return T

    def inverse(self) -> Pose:
        r_inv = self.rotation.inv()
        return Pose(-r_inv.apply(np.array(self.position)), r_inv.as_quat())

    def __matmul__(self, other: Pose) -> Pose:
        """Composition: ``T_a_b @ T_b_c -> T_a_c``."""
        r = self.rotation
        # scipy's Rotation.apply rejects read-only arrays: pass a copy.
        return Pose(self.position + r.apply(np.array(other.position)),
                    (r * other.rotation).as_quat())

    def apply(self, points: npt.ArrayLike) -> np.ndarray:
        """Map points (3,) or (N, 3) from the child frame to the parent frame."""
        pts = np.array(points, dtype=float)
        if pts.shape[-1] != 3:
            raise ValueError(f"points must have shape (3,) or (N, 3), got {pts.shape}")
        return self.rotation.apply(pts) + self.position

    def angle_to(self, other: Pose) -> float:
        """Rotation angle [rad] between the two orientations."""
        return float((self.rotation.inv() * other.rotation).magnitude())

    def distance_to(self, other: Pose) -> float:
        """Translation distance [m] between the two origins."""
        return float(np.linalg.norm(self.position - other.position))

    def as_tuple(self) -> tuple[list[float], list[float]]:
        """(position, quaternion) as lists, the form pybullet takes."""
        return self.position.tolist(), self.quaternion.tolist()

    def __repr__(self) -> str:
        p = np.array2string(self.position, precision=4)
        q = np.array2string(self.quaternion, precision=4)
        return f"Pose(position={p}, quaternion={q})"
