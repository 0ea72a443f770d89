"""Still images of a pybullet scene, for run folders and reports."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import numpy.typing as npt
import pybullet as p
from PIL import Image

InkLayer = tuple[np.ndarray, tuple[float, float, float]]  # (N, 3) world points [m], RGB in [0, 1]


def render_rgb(client: int, eye: npt.ArrayLike, target: npt.ArrayLike, width: int = 800,
               height: int = 600, fov_y_deg: float = 45.0,
               up: npt.ArrayLike = (0.0, 0.0, 1.0), ink: list[InkLayer] | None = None) -> np.ndarray:
    """An (height, width, 3) uint8 RGB image seen from ``eye`` [m] toward ``target`` [m].

    Uses the client's renderer: EGL when its plugin is loaded (see
    :func:`sim.camera.load_egl_renderer`), else the software TinyRenderer with
    a shadowed key light.
    """
    if width < 1 or height < 1:
        raise ValueError(f"image size must be positive, got {width}x{height}")
    eye_v = np.asarray(eye, dtype=float).reshape(3)
    target_v = np.asarray(target, dtype=float).reshape(3)
    up_v = np.asarray(up, dtype=float).reshape(3)
    distance = float(np.linalg.norm(target_v - eye_v))
    if distance < 1e-6:
        raise ValueError("eye and target must differ")
    view = p.computeViewMatrix(eye_v.tolist(), target_v.tolist(), up_v.tolist(),
                               physicsClientId=client)
    proj = p.computeProjectionMatrixFOV(fov_y_deg, width / height, 0.02 * distance,
                                        20.0 * distance, physicsClientId=client)
    from sim.world import quiet_native_output

    with quiet_native_output():
        _, _, rgba, depth, _ = p.getCameraImage(
            width, height, view, proj,
            lightDirection=[0.4, -0.6, 1.0], lightColor=[1.0, 1.0, 1.0], lightDistance=4.0,
            shadow=1, lightAmbientCoeff=0.45, lightDiffuseCoeff=0.6, lightSpecularCoeff=0.15,
            renderer=p.ER_BULLET_HARDWARE_OPENGL, flags=p.ER_NO_SEGMENTATION_MASK, physicsClientId=client)
    rgb = np.array(np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3])
    if ink:
        near, far = 0.02 * distance, 20.0 * distance
        z_buffer = np.asarray(depth, dtype=float).reshape(height, width)
        z_lin = far * near / (far - (far - near) * z_buffer)
        V = np.asarray(view, dtype=float).reshape(4, 4).T
        P = np.asarray(proj, dtype=float).reshape(4, 4).T
        for points, colour in ink:
            _draw_points(rgb, z_lin, P @ V, np.asarray(points, dtype=float), colour)
    return rgb


def _draw_points(rgb: np.ndarray, z_lin: np.ndarray, PV: np.ndarray, points: np.ndarray,
                 colour: tuple[float, float, float], radius_px: int = 1, tolerance_m: float = 0.002) -> None:
    """Paint world ``points`` into ``rgb`` where they are not hidden (depth test against ``z_lin``)."""
    if len(points) == 0:
        return
    H, W = z_lin.shape
    clip = np.c_[points, np.ones(len(points))] @ PV.T
    w = clip[:, 3]
    ok = w > 1e-6
    ndc = clip[ok, :3] / w[ok, None]
    u = np.round((ndc[:, 0] + 1.0) * 0.5 * W - 0.5).astype(int)
    v = np.round((1.0 - ndc[:, 1]) * 0.5 * H - 0.5).astype(int)
    inside = (u >= 0) & (u < W) & (v >= 0) & (v < H)
    u, v, depth = u[inside], v[inside], w[ok][inside]
    seen = depth <= z_lin[v, u] + tolerance_m
    u, v = u[seen], v[seen]
    value = (np.clip(np.asarray(colour[:3]), 0.0, 1.0) * 255).astype(np.uint8)
    for du in range(-radius_px, radius_px + 1):
        for dv in range(-radius_px, radius_px + 1):
            rgb[np.clip(v + dv, 0, H - 1), np.clip(u + du, 0, W - 1)] = value


def render_image(client: int, path: Path, eye: npt.ArrayLike, target: npt.ArrayLike,
                 width: int = 800, height: int = 600, ink: list[InkLayer] | None = None) -> Path:
    """Write a PNG of the scene seen from ``eye`` toward ``target`` (world frame, [m]).

    The parent folder is created; the file is written atomically (a partial
    image never carries the final name). Returns ``path``.
    """
    image = render_rgb(client, eye, target, width, height, ink=ink)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".partial.png")
    # zlib level 1: 0.05 s CPU per 800x600 image against 0.29 s for plt.imsave, 5 % larger
    Image.fromarray(image).save(tmp, format="PNG", compress_level=1)
    tmp.replace(path)
    return path
