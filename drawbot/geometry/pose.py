"""Rigid transforms as a small frozen value type.

``Pose`` is ``T_parent_child``: it maps points in the child frame to the parent
frame. Quaternions are (x, y, z, w), the order pybullet and scipy use.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.spatial.transform import Rotation

from drawbot.geometry.rotation import matrix_to_quat, quat_mul, quat_to_matrix


def _vec(value: npt.ArrayLike, n: int, what: str) -> np.ndarray:
    arr = np.array(value, dtype=float)  # a copy: the pose's arrays are made read-only
    if arr.shape != (n,):
        arr = arr.reshape(-1)
        if arr.shape != (n,):
            raise ValueError(f"{what} must have shape ({n},), got {np.shape(value)}")
    if not math.isfinite(float(arr.sum())):  # nan or inf anywhere makes the sum non-finite
        raise ValueError(f"{what} must be finite, got {arr}")
    return arr


@dataclass(frozen=True, eq=False)
class Pose:
    """A rigid transform: ``position`` (3,) [m] and unit ``quaternion`` (4,) xyzw."""

    position: np.ndarray
    quaternion: np.ndarray

    def __init__(self, position: npt.ArrayLike = (0.0, 0.0, 0.0),
                 quaternion: npt.ArrayLike = (0.0, 0.0, 0.0, 1.0)) -> None:
        # Plain-float checks: this runs several times per control step, and numpy's
        # reductions on 3- and 4-vectors cost more than the arithmetic.
        p = np.array(position, dtype=float)  # a copy: the pose's arrays are made read-only
        q = np.array(quaternion, dtype=float)
        if p.shape != (3,):
            p = _vec(p, 3, "position")
        if q.shape != (4,):
            q = _vec(q, 4, "quaternion")
        x, y, z, w = q.tolist()
        n2 = x * x + y * y + z * z + w * w
        px, py, pz = p.tolist()
        if not math.isfinite(px + py + pz):
            raise ValueError(f"position must be finite, got {p}")
        if not math.isfinite(n2):
            raise ValueError(f"quaternion must be finite, got {q}")
        if n2 < 1e-18:
            raise ValueError("quaternion must be non-zero")
        if abs(n2 - 1.0) > 2e-15:
            q /= math.sqrt(n2)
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
        return Pose(M[:3, 3], matrix_to_quat(M[:3, :3]))

    @staticmethod
    def from_rotation(position: npt.ArrayLike, rotation: Rotation) -> Pose:
        return Pose(position, rotation.as_quat())

    @property
    def rotation(self) -> Rotation:
        return Rotation.from_quat(self.quaternion)

    @property
    def R(self) -> np.ndarray:
        """(3, 3) rotation matrix (computed once per pose, read-only)."""
        R = self.__dict__.get("_R")
        if R is None:
            R = quat_to_matrix(self.quaternion)
            R.setflags(write=False)
            object.__setattr__(self, "_R", R)
        return R

    def matrix(self) -> np.ndarray:
        """(4, 4) homogeneous matrix."""
        T = np.eye(4)
        T[:3, :3] = self.R
        T[:3, 3] = self.position
        return T

    def inverse(self) -> Pose:
        x, y, z, w = self.quaternion
        q_inv = np.array([-x, -y, -z, w])
        return Pose(-(self.position @ self.R), q_inv)  # -Rᵀp

    def __matmul__(self, other: Pose) -> Pose:
        """Composition: ``T_a_b @ T_b_c -> T_a_c``."""
        return Pose(self.position + self.R @ other.position, quat_mul(self.quaternion, other.quaternion))

    def apply(self, points: npt.ArrayLike) -> np.ndarray:
        """Map points (3,) or (N, 3) from the child frame to the parent frame."""
        pts = np.array(points, dtype=float)
        if pts.shape[-1] != 3:
            raise ValueError(f"points must have shape (3,) or (N, 3), got {pts.shape}")
        return pts @ self.R.T + self.position

    def angle_to(self, other: Pose) -> float:
        """Rotation angle [rad] between the two orientations."""
        x, y, z, w = self.quaternion.tolist()
        rx, ry, rz, rw = quat_mul(np.array([-x, -y, -z, w]), other.quaternion).tolist()
        return 2.0 * math.atan2(math.sqrt(rx * rx + ry * ry + rz * rz), abs(rw))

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
