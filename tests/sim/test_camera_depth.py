"""Rendered depth lies on the rendered surface: every pixel's depth against the exact
intersection of its ray with a box seen at a slant, on both renderers."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest
from scipy.spatial.transform import Rotation

from drawbot.config.scene import CameraSpec
from sim.camera import EGL_MAX_IMAGE, DepthCamera, image_tiles, load_egl_renderer
from sim.world import World

HALF = np.array([0.09, 0.08, 0.03])  # box half extents [m]
BOXES = (((0.45, 0.0, 0.15), (0.5, 0.3, 0.2)), ((0.60, 0.14, 0.15), (-0.6, 0.2, 0.9)))  # position, rpy


def ray_box_z(cam: DepthCamera, us: np.ndarray, vs: np.ndarray, position: np.ndarray,
              R_world_box: np.ndarray) -> np.ndarray:
    """Camera z [m] where the rays through pixels (us, vs) enter the box (nan where they miss)."""
    k = cam.intrinsics
    rays = np.stack([(us - k.cx) / k.fx, (vs - k.cy) / k.fy, np.ones(len(us))], 1) @ cam.T_world_camera.R.T
    origin = (cam.T_world_camera.position - position) @ R_world_box
    d = rays @ R_world_box  # box frame; the ray parameter is camera z
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (-HALF - origin) / d, (HALF - origin) / d
    t_in, t_out = np.max(np.minimum(t1, t2), axis=1), np.min(np.maximum(t1, t2), axis=1)
    return np.where(t_in <= t_out, t_in, np.nan)


def test_tiles_cover_the_image_once_within_the_size() -> None:
    tiles = image_tiles(1032, 772, EGL_MAX_IMAGE)
    assert tiles == [(0, 0, 516, 386), (516, 0, 516, 386), (0, 386, 516, 386), (516, 386, 516, 386)]
    assert image_tiles(1024, 768, EGL_MAX_IMAGE) == [(0, 0, 1024, 768)]
    cover = np.zeros((1500, 2100), dtype=int)
    for u0, v0, w, h in image_tiles(2100, 1500, (1024, 768)):
        assert w <= 1024 and h <= 768
        cover[v0:v0 + h, u0:u0 + w] += 1
    assert np.all(cover == 1)


@pytest.mark.parametrize("renderer", ["tiny", "egl"])
def test_depth_on_slanted_faces_is_where_the_pixel_rays_meet_them(renderer: str) -> None:
    with World("depth") as w:
        c = w.client
        if renderer == "egl" and not load_egl_renderer(c):
            pytest.skip("EGL renderer not available")
        boxes = {}
        for position, rpy in BOXES:
            R = Rotation.from_euler("xyz", rpy)
            col = p.createCollisionShape(p.GEOM_BOX, halfExtents=HALF.tolist(), physicsClientId=c)
            vis = p.createVisualShape(p.GEOM_BOX, halfExtents=HALF.tolist(), physicsClientId=c)
            body = p.createMultiBody(0, col, vis, basePosition=position, baseOrientation=R.as_quat().tolist(),
                                     physicsClientId=c)
            boxes[body] = (np.array(position), R.as_matrix())
        cam = DepthCamera(c, CameraSpec(renderer=renderer, depth_noise_sigma=0.0), np.random.default_rng(0))
        _, z, seg = cam.render()
    for body, (position, R) in boxes.items():
        inside = seg == body
        # pixels whose four neighbours show the same box: no silhouette, few face edges
        inside[1:-1, 1:-1] &= inside[:-2, 1:-1] & inside[2:, 1:-1] & inside[1:-1, :-2] & inside[1:-1, 2:]
        vs, us = np.nonzero(inside)
        exact = ray_box_z(cam, us.astype(float), vs.astype(float), position, R)
        error = np.abs(z[vs, us] - exact)
        assert len(us) > 20_000
        # a pixel's error at a slant of ~0.6 mm per pixel: 0.5 px is 0.3 mm
        assert np.nanmedian(error) < 2e-5, f"{renderer}: median depth error {np.nanmedian(error) * 1e3:.3f} mm"
        assert np.nanpercentile(error, 95) < 5e-5
