"""A depth camera's pinhole intrinsics, as perception and the camera protocol carry them.

Frames: the optical frame has x right, y down, z along the view; pixel (u, v)
has its centre at column u, row v (row 0 at the top).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drawbot.config.scene import CameraSpec
from drawbot.errors import ConfigError


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics [px]: focal lengths, principal point, image size."""

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    @staticmethod
    def from_spec(spec: CameraSpec) -> Intrinsics:
        """From the spec; zero ``fx``/``fy`` derive from ``fov_y``, zero ``cx``/``cy`` centre."""
        if spec.width < 1 or spec.height < 1:
            raise ConfigError(f"camera image size must be positive, got {spec.width}x{spec.height}")
        fy = spec.fy or 0.5 * spec.height / np.tan(0.5 * spec.fov_y)
        fx = spec.fx or fy
        cx = spec.cx or 0.5 * (spec.width - 1)
        cy = spec.cy or 0.5 * (spec.height - 1)
        return Intrinsics(float(fx), float(fy), float(cx), float(cy), spec.width, spec.height)
