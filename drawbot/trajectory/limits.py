"""Kinematic limits of a joint-space motion."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

# Franka Emika Panda datasheet limits (per joint).
PANDA_VEL_MAX = (2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61)
PANDA_ACC_MAX = (15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0)
PANDA_JERK_MAX = (7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0)


@dataclass(frozen=True)
class JointLimits:
    """Velocity [rad/s], acceleration [rad/s^2] and jerk [rad/s^3] bounds per joint."""

    velocity: tuple[float, ...]
    acceleration: tuple[float, ...]
    jerk: tuple[float, ...]

    def __post_init__(self) -> None:
        n = len(self.velocity)
        if len(self.acceleration) != n or len(self.jerk) != n:
            raise ValueError("velocity, acceleration and jerk limits must have the same length")
        for name, values in (("velocity", self.velocity), ("acceleration", self.acceleration),
                             ("jerk", self.jerk)):
            if any(not np.isfinite(v) or v <= 0 for v in values):
                raise ValueError(f"{name} limits must be positive and finite, got {values}")

    @property
    def dof(self) -> int:
        return len(self.velocity)

    def scaled(self, velocity: float = 1.0, acceleration: float = 1.0, jerk: float = 1.0) -> JointLimits:
        """Limits scaled by the given fractions."""
        return JointLimits(
            velocity=tuple(v * velocity for v in self.velocity),
            acceleration=tuple(a * acceleration for a in self.acceleration),
            jerk=tuple(j * jerk for j in self.jerk),
        )

    def as_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return np.array(self.velocity), np.array(self.acceleration), np.array(self.jerk)


def panda_limits(fraction: float = 0.3) -> JointLimits:
    """The Panda's datasheet limits scaled by ``fraction`` (jerk scaled by fraction too)."""
    full = JointLimits(PANDA_VEL_MAX, PANDA_ACC_MAX, PANDA_JERK_MAX)
    return full.scaled(fraction, fraction, fraction * 0.1)


def as_joint_vector(q: npt.ArrayLike, dof: int, what: str = "q") -> np.ndarray:
    """``q`` as a float array of shape (dof,), or ValueError naming the shape."""
    arr = np.asarray(q, dtype=float)
    if arr.shape != (dof,):
        raise ValueError(f"{what} must have shape ({dof},), got {arr.shape}")
    if not math.isfinite(sum(arr.tolist())):  # nan or inf anywhere makes the sum non-finite
        raise ValueError(f"{what} must be finite, got {arr}")
    return arr
