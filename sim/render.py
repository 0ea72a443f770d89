"""Still images of a pybullet scene, for run folders and reports."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import numpy.typing as npt
import pybullet as p
from matplotlib import pyplot as plt


def render_rgb(client: int, eye: npt.ArrayLike, target: npt.ArrayLike, width: int = 800,
               height: int = 600, fov_y_deg: float = 45.0,
               up: npt.ArrayLike = (0.0, 0.0, 1.0)) -> np.ndarray:
    """An (height, width, 3) uint8 RGB image seen from ``eye`` [m] toward ``target`` [m].

    Uses the client's renderer: EGL when its plugin is loaded (see
    :func:`sim.camera.load_egl_renderer`), else the software TinyRenderer with
    a shadowed key light.
    """
    if width < 1 or height < 1:
        raise ValueError(f"image size must be positive, got {width}x{height}")
    eye_v = np.asarray(eye, dtype=float).reshape(3)
    target_v = np.asarray(target, dtype=float).reshape(3)
    distance = float(np.linalg.norm(target_v - eye_v))
    if distance < 1e-6:
        raise ValueError("eye and target must differ")
    view = p.computeViewMatrix(eye_v.tolist(), target_v.tolist(), list(up),
                               physicsClientId=client)
    proj = p.computeProjectionMatrixFOV(fov_y_deg, width / height, 0.02 * distance,
                                        20.0 * distance, physicsClientId=client)
    from sim.world import quiet_native_output

    with quiet_native_output():
        _, _, rgba, _, _ = p.getCameraImage(
            width, height, view, proj,
            lightDirection=[0.4, -0.6, 1.0], lightColor=[1.0, 1.0, 1.0], lightDistance=4.0,
            shadow=1, lightAmbientCoeff=0.45, lightDiffuseCoeff=0.6, lightSpecularCoeff=0.15,
            renderer=p.ER_BULLET_HARDWARE_OPENGL, physicsClientId=client)
    return np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3]


def render_image(client: int, path: Path, eye: npt.ArrayLike, target: npt.ArrayLike,
                 width: int = 800, height: int = 600) -> Path:
    """Write a PNG of the scene seen from ``eye`` toward ``target`` (world frame, [m]).

    The parent folder is created; the file is written atomically (a partial
    image never carries the final name). Returns ``path``.
    """
    image = render_rgb(client, eye, target, width, height)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".partial.png")
    plt.imsave(tmp, image)
    tmp.replace(path)
    return path
