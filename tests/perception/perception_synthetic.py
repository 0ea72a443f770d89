"""Synthetic depth views of a mesh: rays from a pinhole eye, Open3D ray casting, noise along rays."""

from __future__ import annotations

import numpy as np
import open3d as o3d

from drawbot.geometry.pose import Pose
from drawbot.pen_model import TriangleMesh


def depth_view(
    mesh: TriangleMesh,
    T_world_obj: Pose,
    eye: np.ndarray,
    spacing_m: float = 0.0006,
    noise_m: float = 0.0005,
    seed: int = 0,
    half_extent_m: float = 0.09,
) -> np.ndarray:
    """World points (N, 3) of ``mesh`` at ``T_world_obj`` seen from ``eye``: a square grid of rays
    through the object's centre with ``spacing_m`` at its distance, Gaussian depth noise."""
    scene = o3d.t.geometry.RaycastingScene()
    world = mesh.transformed(T_world_obj)
    scene.add_triangles(
        o3d.core.Tensor(world.vertices.astype(np.float32)),
        o3d.core.Tensor(world.faces.astype(np.uint32)),
    )
    lo, hi = world.bounds
    centre = 0.5 * (lo + hi)
    z = centre - eye
    dist = float(np.linalg.norm(z))
    z /= dist
    x = np.cross(z, [0.0, 1.0, 0.0] if abs(z[1]) < 0.9 else [1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    k = np.arange(-half_extent_m, half_extent_m, spacing_m)
    u, v = np.meshgrid(k, k)
    targets = centre + u.reshape(-1, 1) * x + v.reshape(-1, 1) * y
    d = targets - eye
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    rays = np.hstack([np.tile(eye, (len(d), 1)), d]).astype(np.float32)
    t = scene.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy().astype(float)
    ok = np.isfinite(t)
    t = t[ok] + np.random.default_rng(seed).normal(0.0, noise_m, ok.sum())
    return eye + d[ok] * t[:, None]
