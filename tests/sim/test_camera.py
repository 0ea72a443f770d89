"""The depth camera measures a known box to 2 mm, seeds its noise, and both renderers agree."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path

import numpy as np
import pybullet as p
import pytest
from matplotlib import pyplot as plt
from scipy.spatial.transform import Rotation

from drawbot.config.scene import CameraSpec, TargetSpec
from drawbot.errors import ConfigError
from drawbot.geometry import Pose
from drawbot.interfaces import Camera
from drawbot.perception.cloud import PointCloud
from sim.bodies import spawn_table, spawn_target
from sim.camera import (
    CameraView,
    DepthCamera,
    Intrinsics,
    egl_available,
    egl_loaded,
    load_egl_renderer,
)
from sim.render import render_image

BOX = TargetSpec(shape="box", size=(0.10, 0.06, 0.04), position=(0.48, 0.08), yaw=0.3)
# A smaller image than the 1032 x 772 default keeps the tests quick; same field of view.
CAMERA = CameraSpec(width=640, height=480)


def build(egl: bool) -> int:
    c = p.connect(p.DIRECT)
    if egl:
        assert load_egl_renderer(c)
    spawn_table(c)
    spawn_target(c, BOX)
    return c


@pytest.fixture(scope="module")
def worlds() -> Iterator[dict[str, int]]:
    """One client per renderer in the same process, as the plant and belief worlds run."""
    clients = {"tiny": build(egl=False)}
    if egl_available():
        clients["egl"] = build(egl=True)
    yield clients
    for c in clients.values():
        p.disconnect(c)


def box_measurements(cloud: PointCloud) -> tuple[np.ndarray, float]:
    """Robust (length, width) in the box frame and the top face height, from points above it."""
    pts = cloud.crop([0.3, -0.15, 0.005], [0.7, 0.3, 0.3]).points
    c, s = np.cos(BOX.yaw), np.sin(BOX.yaw)
    xy = (pts[:, :2] - BOX.position) @ np.array([[c, -s], [s, c]])
    extent = np.percentile(xy, 99.5, axis=0) - np.percentile(xy, 0.5, axis=0)
    top = pts[:, 2][pts[:, 2] > 0.5 * BOX.size[2]]
    return extent, float(np.median(top))


@pytest.mark.parametrize("renderer", ["tiny", "egl"])
def test_a_known_box_is_measured_within_2mm(worlds: dict[str, int], renderer: str) -> None:
    if renderer not in worlds:
        pytest.skip("EGL renderer plugin not installed")
    cam = DepthCamera(worlds[renderer], CAMERA, np.random.default_rng(0))
    assert cam.renderer_name == renderer
    extent, top = box_measurements(cam.capture())
    np.testing.assert_allclose(extent, BOX.size[:2], atol=0.002)
    assert top == pytest.approx(BOX.size[2], abs=0.002)


def test_table_points_lie_on_z_zero_with_the_configured_noise(worlds: dict[str, int]) -> None:
    spec = replace(CAMERA, depth_noise_sigma=0.001)
    cloud = DepthCamera(worlds["tiny"], spec, np.random.default_rng(1)).capture()
    table = cloud.crop([0.1, -0.3, -0.02], [0.3, -0.1, 0.02]).points[:, 2]
    assert abs(table.mean()) < 1e-4
    # Vertical noise is the ray noise times cos(ray angle): between 0.8 and 1 sigma here.
    assert 0.0008 < table.std() < 0.00105


def test_noise_is_seeded(worlds: dict[str, int]) -> None:
    client = worlds["tiny"]
    a = DepthCamera(client, CAMERA, np.random.default_rng(7)).capture()
    b = DepthCamera(client, CAMERA, np.random.default_rng(7)).capture()
    c = DepthCamera(client, CAMERA, np.random.default_rng(8)).capture()
    np.testing.assert_array_equal(a.points, b.points)
    assert not np.array_equal(a.points, c.points)
    exact = DepthCamera(client, replace(CAMERA, depth_noise_sigma=0.0), np.random.default_rng(0))
    np.testing.assert_array_equal(exact.capture().points, exact.capture().points)


def test_egl_and_tiny_renderer_agree(worlds: dict[str, int]) -> None:
    if "egl" not in worlds:
        pytest.skip("EGL renderer plugin not installed")
    spec = replace(CAMERA, depth_noise_sigma=0.0)
    _, z_egl, _ = DepthCamera(worlds["egl"], spec, np.random.default_rng(0)).render()
    _, z_tiny, _ = DepthCamera(worlds["tiny"], spec, np.random.default_rng(0)).render()
    # Only silhouette pixels (the table's far edge, the box outline) may differ.
    assert np.mean(np.isfinite(z_egl) != np.isfinite(z_tiny)) < 0.002
    both = np.isfinite(z_egl) & np.isfinite(z_tiny)
    assert np.mean(np.abs(z_egl[both] - z_tiny[both]) > 1e-3) < 0.002
    assert np.median(np.abs(z_egl[both] - z_tiny[both])) < 1e-5


def test_off_centre_intrinsics_back_project_consistently(worlds: dict[str, int]) -> None:
    spec = replace(CAMERA, fx=560.0, fy=540.0, cx=300.0, cy=260.0)
    cam = DepthCamera(worlds["tiny"], spec, np.random.default_rng(0))
    assert cam.intrinsics == Intrinsics(560.0, 540.0, 300.0, 260.0, 640, 480)
    extent, top = box_measurements(cam.capture())
    np.testing.assert_allclose(extent, BOX.size[:2], atol=0.002)
    assert top == pytest.approx(BOX.size[2], abs=0.002)


def test_the_camera_view_gives_clouds_pose_and_intrinsics_only(worlds: dict[str, int]) -> None:
    cam = DepthCamera(worlds["tiny"], CAMERA, np.random.default_rng(3))
    view = CameraView(cam)
    assert isinstance(view, Camera)
    assert view.T_world_camera is cam.T_world_camera and view.intrinsics is cam.intrinsics
    for hidden in ("client", "render", "rng", "spec"):
        assert not hasattr(view, hidden), hidden
    seen = view.capture()
    again = DepthCamera(worlds["tiny"], CAMERA, np.random.default_rng(3)).capture()
    np.testing.assert_array_equal(seen.points, again.points)  # the camera's own capture


def test_a_correction_back_projects_later_captures_with_the_corrected_pose(worlds: dict[str, int]) -> None:
    E = Pose((0.003, -0.002, 0.001), Rotation.from_euler("xyz", (0.4, -0.3, 0.2), degrees=True).as_quat())
    wrong, fixed = (CameraView(DepthCamera(worlds["tiny"], CAMERA, np.random.default_rng(5), E))
                    for _ in range(2))
    installed = fixed.T_world_camera
    fixed.set_correction(E)
    assert fixed.correction is E and wrong.correction.angle_to(Pose()) == 0.0
    assert (installed @ E).distance_to(fixed.T_world_camera) < 1e-15
    a, b = wrong.capture(), fixed.capture()
    assert b.T_world_camera is fixed.T_world_camera
    W = fixed.T_world_camera @ wrong.T_world_camera.inverse()
    np.testing.assert_allclose(b.points, W.apply(a.points), atol=1e-9)  # the same pixels and noise
    # The table is back at z = 0 at both ends of the view (the error tilted it by 0.5 deg).

    def table_ends(cloud: PointCloud) -> float:
        table = cloud.points[np.abs(cloud.points[:, 2]) < 0.01]
        return max(abs(float(np.median(table[(table[:, 0] > x0) & (table[:, 0] < x0 + 0.1), 2])))
                   for x0 in (0.2, 0.7))

    assert table_ends(a) > 0.001 and table_ends(b) < 1e-4
    fixed.set_correction(Pose())
    assert fixed.T_world_camera.distance_to(installed) < 1e-15


def test_default_intrinsics_follow_the_field_of_view() -> None:
    k = Intrinsics.from_spec(CameraSpec())
    assert k.fy == pytest.approx(0.5 * 772 / np.tan(0.5 * 0.7854))
    assert (k.fx, k.cx, k.cy, k.width, k.height) == (k.fy, 515.5, 385.5, 1032, 772)


def test_the_camera_pose_looks_at_the_target(worlds: dict[str, int]) -> None:
    cam = DepthCamera(worlds["tiny"], CAMERA, np.random.default_rng(0))
    T = cam.T_world_camera
    np.testing.assert_allclose(T.position, CAMERA.position)
    view = np.subtract(CAMERA.look_at, CAMERA.position)
    np.testing.assert_allclose(T.R[:, 2], view / np.linalg.norm(view), atol=1e-12)
    assert T.R[:, 1] @ np.asarray(CAMERA.up) < 0  # image rows run against "up"


def test_renderer_conflicts_are_config_errors(worlds: dict[str, int]) -> None:
    if "egl" in worlds:
        with pytest.raises(ConfigError, match="EGL plugin is loaded"):
            DepthCamera(worlds["egl"], replace(CAMERA, renderer="tiny"), np.random.default_rng(0))
    with pytest.raises(ConfigError, match="renderer 'egl'"):
        DepthCamera(worlds["tiny"], replace(CAMERA, renderer="egl"), np.random.default_rng(0))
    with pytest.raises(ConfigError, match="before any body"):
        load_egl_renderer(worlds["tiny"])


def test_render_image_writes_a_png_of_the_scene(worlds: dict[str, int], tmp_path: Path) -> None:
    client = worlds.get("egl", worlds["tiny"])
    path = render_image(client, tmp_path / "sub" / "scene.png", eye=(0.9, -0.5, 0.6),
                        target=(0.48, 0.08, 0.02), width=320, height=240)
    image = plt.imread(path)
    assert image.shape[:2] == (240, 320)
    assert [f.name for f in path.parent.iterdir()] == ["scene.png"]
    # The box (near white) stands out from the wooden table around it.
    centre = image[110:130, 150:170, :3].mean(axis=(0, 1))
    corner = image[-20:, :20, :3].mean(axis=(0, 1))
    assert np.abs(centre - corner).max() > 0.05


def test_egl_state_follows_the_server_not_the_reused_client_id() -> None:
    if not egl_available():
        pytest.skip("EGL renderer plugin not installed")
    first = p.connect(p.DIRECT)
    assert load_egl_renderer(first) and egl_loaded(first)
    p.disconnect(first)
    second = p.connect(p.DIRECT)
    try:
        assert not egl_loaded(second)  # even when pybullet hands out the same id again
        spawn_table(second)
        cam = DepthCamera(second, CAMERA, np.random.default_rng(0))
        assert cam.renderer_name == "tiny"
        assert len(cam.capture()) > 0.5 * CAMERA.width * CAMERA.height
    finally:
        p.disconnect(second)


@pytest.mark.parametrize("renderer", ["egl", "tiny"])
def test_pixels_land_where_the_intrinsics_project(renderer: str) -> None:
    """No sub-pixel offset: a small sphere on the optical axis renders centred on its
    projection, and its cloud is centred on it (a half-pixel offset was 0.5 mm here)."""
    import pybullet as p

    from sim.camera import load_egl_renderer
    from sim.world import World

    with World("optics") as w:
        c = w.client
        if renderer == "egl" and not load_egl_renderer(c):
            pytest.skip("EGL renderer not available")
        cam = DepthCamera(c, CameraSpec(renderer=renderer, depth_noise_sigma=0.0), np.random.default_rng(0))
        centre = np.array([0.5, 0.05, 0.1])
        shape = p.createCollisionShape(p.GEOM_SPHERE, radius=0.02, physicsClientId=c)
        look = p.createVisualShape(p.GEOM_SPHERE, radius=0.02, physicsClientId=c)
        body = p.createMultiBody(0, shape, look, basePosition=centre.tolist(), physicsClientId=c)
        _, _, seg = cam.render()
        vs, us = np.nonzero(seg == body)
        X = cam.T_world_camera.inverse().apply(centre)
        k = cam.intrinsics
        assert abs(us.mean() - (k.fx * X[0] / X[2] + k.cx)) < 0.05
        assert abs(vs.mean() - (k.fy * X[1] / X[2] + k.cy)) < 0.05
        cloud = cam.capture()
        cap = cloud.points[np.linalg.norm(cloud.points - centre, axis=1) < 0.03]
        np.testing.assert_allclose(cap[:, :2].mean(axis=0), centre[:2], atol=5e-5)


@pytest.mark.parametrize("renderer", ["tiny", "egl"])
def test_capture_without_a_segmentation_pass_sees_what_render_sees(renderer: str) -> None:
    """The background a capture drops (depth at the far plane) is the render's (no body id)."""
    from sim.world import World

    with World("segmentation") as w:
        if renderer == "egl" and not load_egl_renderer(w.client):
            pytest.skip("EGL renderer not available")
        spawn_table(w.client)
        spawn_target(w.client, BOX)
        spec = replace(CAMERA, renderer=renderer, depth_noise_sigma=0.0)
        cam = DepthCamera(w.client, spec, np.random.default_rng(0))
        rgb, z, seg = cam.render()
        cloud = cam.capture()
    seen = np.isfinite(z)
    assert 0 < seen.sum() < z.size and np.array_equal(seen, seg >= 0)
    rays = cam._rays_world[seen.reshape(-1)]
    np.testing.assert_array_equal(cloud.points, rays * z[seen][:, None] + cam.T_world_camera.position)
    # EGL's colours change by a few levels on about 0.5 % of the pixels over its first renders
    # (with or without the segmentation pass); depth does not.
    assert np.mean(np.any(cloud.colours != rgb[seen] * (1.0 / 255.0), axis=1)) < 0.01
