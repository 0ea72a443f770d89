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


def look_at_matrix(position: tuple[float, float, float], look_at: tuple[float, float, float],
                   up: tuple[float, float, float]) -> np.ndarray:
    """T_world_camera (4, 4), optical frame (x right, y down, z along the view), looking from
    ``position`` at ``look_at`` [m] with ``up`` (world) as the camera spec gives them; ConfigError
    when the view direction is undefined or parallel to ``up``."""
    eye = np.asarray(position, dtype=float)
    z = np.asarray(look_at, dtype=float) - eye
    if np.linalg.norm(z) < 1e-9:
        raise ConfigError("camera position and look_at must differ")
    z /= np.linalg.norm(z)
    x = np.cross(z, np.asarray(up, dtype=float))
    if np.linalg.norm(x) < 1e-9:
        raise ConfigError("camera up must not be parallel to the viewing direction")
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    T[:3, 3] = eye
    return T


def unseen(spec: CameraSpec, point: tuple[float, float, float]) -> str:
    """Why ``spec``'s camera cannot see the world ``point`` [m] ("" when it projects into the
    image between the near and far planes)."""
    T = look_at_matrix(spec.position, spec.look_at, spec.up)
    p = T[:3, :3].T @ (np.asarray(point, dtype=float) - T[:3, 3])
    if p[2] <= 0.0:
        return "it is behind the camera"
    if not spec.near <= p[2] <= spec.far:
        return f"it is {p[2]:.2f} m from the camera, outside near..far ({spec.near:g}..{spec.far:g} m)"
    k = Intrinsics.from_spec(spec)
    u, v = k.fx * p[0] / p[2] + k.cx, k.fy * p[1] / p[2] + k.cy
    if not (-0.5 <= u <= k.width - 0.5 and -0.5 <= v <= k.height - 0.5):
        return f"it projects to pixel ({u:.0f}, {v:.0f}), outside the {k.width} x {k.height} image"
    return ""
