"""A simulated depth camera: pybullet renders, numpy back-projects to a world point cloud.

Renderers. pybullet's EGL plugin (Mesa llvmpipe, no display needed) is about
3× faster than the software TinyRenderer, but has two quirks:

* it only draws bodies created *after* it was loaded on that client, so call
  :func:`load_egl_renderer` right after connecting, before spawning anything;
* once loaded on a client it serves every ``getCameraImage`` call there, so a
  client has one renderer: EGL or TinyRenderer, never both;
* it draws at most :data:`EGL_MAX_IMAGE` and resamples a larger request, so a larger
  image is rendered as tiles (:func:`image_tiles`), each through its own pixel window.

The plugin is per client: loading it on the plant client leaves a second
(belief) client in the same process untouched, and loading it again on a new
client after an earlier one disconnected works.

Frames: ``T_world_camera`` is the optical frame (x right, y down, z along the
view). Pixel (u, v) has its centre at column u, row v (row 0 at the top).

Skills get a :class:`CameraView` of the plant's camera (the
:class:`drawbot.interfaces.Camera` protocol): clouds, pose and intrinsics only.
"""

from __future__ import annotations

import logging
import pkgutil
import time
from collections.abc import Callable

import numpy as np
import pybullet as p

from drawbot.config.scene import CameraSpec
from drawbot.errors import ConfigError
from drawbot.geometry.pose import Pose
from drawbot.perception.camera import Intrinsics, look_at_matrix
from drawbot.perception.cloud import PointCloud

log = logging.getLogger(__name__)

#: User-data key of the marker body that records, inside the physics server itself, that
#: the EGL plugin is loaded there (client ids are reused after a disconnect, so a table in
#: this process could not tell a new server from an old one).
_EGL_MARKER_KEY = "drawbot.egl_renderer"


def egl_available() -> bool:
    """Whether pybullet's EGL renderer plugin is installed."""
    return pkgutil.get_loader("eglRenderer") is not None


def load_egl_renderer(client: int) -> bool:
    """Load the EGL renderer plugin on ``client``; True when it is (or already was) loaded.

    Must be called before any body is created on the client (the plugin does
    not see earlier bodies); raises :class:`ConfigError` otherwise. Adds one
    marker body (no shape, no mass) that records the plugin in the server.
    """
    if egl_loaded(client):
        return True
    loader = pkgutil.get_loader("eglRenderer")
    if loader is None:
        return False
    n_bodies = p.getNumBodies(physicsClientId=client)
    if n_bodies > 0:
        raise ConfigError("the EGL renderer must be loaded before any body is created "
                          f"(client {client} already has {n_bodies})")
    from sim.world import quiet_native_output

    with quiet_native_output():
        plugin = p.loadPlugin(loader.get_filename(), "_eglRendererPlugin",  # type: ignore[attr-defined]
                              physicsClientId=client)
    if plugin < 0:
        log.warning("loading the EGL renderer plugin failed on client %d", client)
        return False
    marker = p.createMultiBody(0.0, -1, -1, physicsClientId=client)
    p.addUserData(marker, _EGL_MARKER_KEY, str(plugin), physicsClientId=client)
    return True


def egl_loaded(client: int) -> bool:
    """Whether :func:`load_egl_renderer` loaded the plugin on this client's server."""
    if not p.isConnected(physicsClientId=client) or p.getNumBodies(physicsClientId=client) == 0:
        return False
    marker = p.getBodyUniqueId(0, physicsClientId=client)
    return p.getUserDataId(marker, _EGL_MARKER_KEY, physicsClientId=client) >= 0


#: The largest image [px] pybullet's EGL renderer draws at its own size: a larger request is drawn
#: at this size and resampled to the requested one by nearest neighbour (a 1032 x 772 image repeats
#: columns 387, 516, 645 and rows 191, 384), which moves depth on a slanted face by up to a pixel.
EGL_MAX_IMAGE = (1024, 768)


def gl_projection(k: Intrinsics, near: float, far: float, renderer: str = "tiny") -> np.ndarray:
    """The OpenGL projection (4, 4) that maps pixel centres as the intrinsics ``k`` do on
    ``renderer`` ("tiny", "egl" or "gui_opengl"); ``near`` and ``far`` are the clip distances [m].

    EGL samples pixel (u, v) at NDC ((2u + 1) / W - 1, 1 - (2v + 1) / H), as OpenGL does.
    TinyRenderer (and so the GUI, never measured) samples it half a pixel toward -u/+v of that,
    and its terms shift the image back by as much. Measured on boxes at a slant, as rendered depth
    against exact ray-box intersections through the pixel centres: TinyRenderer 0.0001 mm p50 with
    its terms; EGL at 1024 x 768 or smaller 0.007 mm with the OpenGL terms, 0.40-0.45 mm (half a
    pixel, +u/-v) with TinyRenderer's.
    """
    W, H = k.width, k.height
    P = np.zeros((4, 4))
    P[0, 0] = 2 * k.fx / W
    P[1, 1] = 2 * k.fy / H
    if renderer == "egl":
        P[0, 2] = 1 - (2 * k.cx + 1) / W
        P[1, 2] = (2 * k.cy + 1) / H - 1
    else:
        P[0, 2] = 1 - 2 * k.cx / W
        P[1, 2] = (2 * k.cy + 2) / H - 1
    P[2, 2] = -(far + near) / (far - near)
    P[2, 3] = -2 * far * near / (far - near)
    P[3, 2] = -1.0
    return P


def image_tiles(width: int, height: int, max_size: tuple[int, int]) -> list[tuple[int, int, int, int]]:
    """Pixel windows (u0, v0, w, h) of at most ``max_size`` (w, h) that cover a ``width`` x
    ``height`` image, as few and as equal as can be, row by row."""
    us = np.linspace(0, width, -(-width // max_size[0]) + 1).round().astype(int)
    vs = np.linspace(0, height, -(-height // max_size[1]) + 1).round().astype(int)
    return [(int(u0), int(v0), int(u1 - u0), int(v1 - v0))
            for v0, v1 in zip(vs[:-1], vs[1:], strict=True) for u0, u1 in zip(us[:-1], us[1:], strict=True)]


def camera_pose(spec: CameraSpec) -> Pose:
    """T_world_camera (optical frame) looking from ``position`` at ``look_at`` with ``up``."""
    return Pose.from_matrix(look_at_matrix(spec.position, spec.look_at, spec.up))


class DepthCamera:
    """A fixed depth camera on ``client`` that captures noisy world-frame point clouds.

    ``renderer`` in the spec: ``"egl"`` requires the EGL plugin (loaded here if
    the client has no bodies yet), ``"tiny"`` requires it absent, ``"auto"``
    takes EGL when loaded or loadable, else TinyRenderer. ``renderer_name``
    says which one is in use: ``"egl"``, ``"tiny"`` or, on a GUI client,
    ``"gui_opengl"``. Noise: Gaussian along each ray, sigma
    ``spec.depth_noise_sigma`` [m], drawn from ``rng``.
    """

    def __init__(self, client: int, spec: CameraSpec, rng: np.random.Generator,
                 calibration_error: Pose | None = None) -> None:
        """``calibration_error`` is T_calibrated_true: the camera renders from its true pose
        ``T_world_camera @ calibration_error`` but back-projects with the calibrated
        ``T_world_camera`` (the paper's error source (2)); None means perfect calibration."""
        if not spec.near > 0 or not spec.far > spec.near:
            raise ConfigError(f"camera needs 0 < near < far, got near={spec.near} far={spec.far}")
        self.client = client
        self.spec = spec
        self.rng = rng
        self.intrinsics = Intrinsics.from_spec(spec)
        self.T_world_camera = camera_pose(spec)
        self._T_world_true = self.T_world_camera @ (calibration_error or Pose())
        self.renderer_name = self._choose_renderer(spec.renderer)
        gl_from_cv = np.diag([1.0, -1.0, -1.0, 1.0])
        view = gl_from_cv @ self._T_world_true.inverse().matrix()
        self._view = view.T.reshape(-1).tolist()  # pybullet takes column-major matrices
        k = self.intrinsics
        # Each tile is rendered on its own with the projection of its pixel window (the same
        # pixel centres as the whole image's), so no renderer draws beyond its own image size.
        windows = (image_tiles(spec.width, spec.height, EGL_MAX_IMAGE) if self.renderer_name == "egl"
                   else [(0, 0, spec.width, spec.height)])
        self._tiles = [(window, gl_projection(Intrinsics(k.fx, k.fy, k.cx - window[0], k.cy - window[1],
                                                          window[2], window[3]),
                                               spec.near, spec.far, self.renderer_name).T.reshape(-1).tolist())
                       for window in windows]
        u, v = np.meshgrid(np.arange(spec.width), np.arange(spec.height))
        self._rays_cam = np.stack([(u - k.cx) / k.fx, (v - k.cy) / k.fy, np.ones(u.shape)], -1).reshape(-1, 3)
        # Per pixel: the world-frame ray scaled to unit camera z, and 1 / its length.
        self._rays_world = self._rays_cam @ self.T_world_camera.R.T
        self._inv_ray_len = 1.0 / np.linalg.norm(self._rays_cam, axis=1)
        self.last_capture_s = 0.0
        #: Called with each capture's depth image (H, W) [m] (the noisy z of the cloud's
        #: points, inf where nothing was seen) and the cloud, when set (a recording keeps them).
        self.capture_observer: Callable[[np.ndarray, PointCloud], None] | None = None

    def set_back_projection(self, T_world_camera: Pose) -> None:
        """Back-project every later capture with ``T_world_camera`` (a corrected calibration);
        the camera still renders from where it truly is."""
        self.T_world_camera = T_world_camera
        self._rays_world = self._rays_cam @ T_world_camera.R.T

    @property
    def true_pose(self) -> Pose:
        """Where the optical frame truly is (ground truth: the evaluator's, never a skill's)."""
        return self._T_world_true

    def _choose_renderer(self, wanted: str) -> str:
        if wanted not in ("auto", "egl", "tiny"):
            raise ConfigError(f"camera.renderer must be auto, egl or tiny, got {wanted!r}")
        if p.getConnectionInfo(physicsClientId=self.client).get("connectionMethod") == p.GUI:
            if wanted == "tiny":
                return "tiny"
            return "gui_opengl"  # the GUI's own OpenGL context renders camera images
        if egl_loaded(self.client):
            if wanted == "tiny":
                raise ConfigError("camera.renderer 'tiny': the EGL plugin is loaded on this "
                                  "client and serves every image")
            return "egl"
        if wanted == "tiny":
            return "tiny"
        if (egl_available() and p.getNumBodies(physicsClientId=self.client) == 0
                and load_egl_renderer(self.client)):
            return "egl"
        if wanted == "egl":
            raise ConfigError("camera.renderer 'egl': the EGL plugin is not available or was "
                              "not loaded before the scene was built (see load_egl_renderer)")
        log.warning("depth camera on client %d uses the slower TinyRenderer: call "
                    "sim.camera.load_egl_renderer(client) before building the scene for EGL",
                    self.client)
        return "tiny"

    def _images(self, segmentation: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """pybullet's raw images, flat: RGBA (H*W, 4) uint8, the depth buffer (H*W,) in [0, 1]
        as float64, and the body ids (H, W) when ``segmentation`` (None otherwise: the
        renderer then skips the segmentation pass, which cost about a fifth of the render).
        Drawn tile by tile (see :func:`image_tiles`)."""
        W, H = self.spec.width, self.spec.height
        tiny = self.renderer_name == "tiny"
        renderer = p.ER_TINY_RENDERER if tiny else p.ER_BULLET_HARDWARE_OPENGL
        flags = 0 if segmentation else p.ER_NO_SEGMENTATION_MASK
        rgba = np.empty((H, W, 4), dtype=np.uint8)
        d = np.empty((H, W))
        seg_img = np.empty((H, W), dtype=np.int32) if segmentation else None
        from sim.world import quiet_native_output

        for (u0, v0, w, h), proj in self._tiles:
            with quiet_native_output():
                _, _, rgba_t, depth_t, seg_t = p.getCameraImage(
                    w, h, self._view, proj, renderer=renderer, shadow=0, flags=flags,
                    physicsClientId=self.client)
            rgba[v0:v0 + h, u0:u0 + w] = np.asarray(rgba_t, dtype=np.uint8).reshape(h, w, 4)
            d[v0:v0 + h, u0:u0 + w] = np.asarray(depth_t, dtype=np.float64).reshape(h, w)
            if seg_img is not None:
                seg_img[v0:v0 + h, u0:u0 + w] = np.asarray(seg_t).reshape(h, w)
        return rgba.reshape(H * W, 4), d.reshape(H * W), seg_img

    def _metric_z(self, d: np.ndarray) -> np.ndarray:
        """Metric depth z [m] of depth-buffer values ``d`` (any shape, float64)."""
        n, f = self.spec.near, self.spec.far
        return f * n / (f - (f - n) * d)

    def render(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Raw images: RGB (H, W, 3) uint8, metric depth z (H, W) [m] (inf = background), seg."""
        W, H = self.spec.width, self.spec.height
        rgba, d, seg_img = self._images(segmentation=True)
        assert seg_img is not None
        rgb = rgba[:, :3].reshape(H, W, 3)
        z = self._metric_z(d).reshape(H, W)
        z[(d.reshape(H, W) >= 1.0 - 1e-6) | (seg_img < 0)] = np.inf
        return rgb, z, seg_img

    def capture(self) -> PointCloud:
        """One noisy point cloud of everything in view, world frame (background dropped).

        Background is where the depth buffer stays at the far plane (no body drew there: the
        same pixels as a negative segmentation id), so no segmentation pass is rendered, and
        depth, noise and points are computed for the seen pixels only."""
        t0 = time.perf_counter()
        rgba, d, _ = self._images(segmentation=False)
        valid = np.flatnonzero(d < 1.0 - 1e-6)
        z = self._metric_z(d[valid])
        if self.spec.depth_noise_sigma > 0:
            noise = self.rng.standard_normal(len(z)) * self.spec.depth_noise_sigma
            z = z + noise * self._inv_ray_len[valid]
        points = np.take(self._rays_world, valid, axis=0)  # 2.4x faster than [valid], same rows
        points *= z[:, None]
        points += self.T_world_camera.position
        colours = np.take(rgba, valid, axis=0)[:, :3] * (1.0 / 255.0)
        self.last_capture_s = time.perf_counter() - t0
        cloud = PointCloud(points, colours, self.T_world_camera)
        if self.capture_observer is not None:
            depth = np.full(d.size, np.inf)
            depth[valid] = z
            self.capture_observer(depth.reshape(self.spec.height, self.spec.width), cloud)
        return cloud


class CameraView:
    """What a skill may use of a :class:`DepthCamera`: :meth:`capture`, the calibrated pose,
    its correction and the intrinsics (it satisfies :class:`drawbot.interfaces.Camera`).
    The renderer, the client, the true pose and the raw images with their body-id
    segmentation stay behind it."""

    def __init__(self, camera: DepthCamera) -> None:
        self._camera = camera
        self._installed = camera.T_world_camera
        self._correction = Pose()

    @property
    def T_world_camera(self) -> Pose:
        """The calibrated T_world_camera (optical frame), corrected by :attr:`correction`;
        clouds are back-projected with it."""
        return self._camera.T_world_camera

    @property
    def correction(self) -> Pose:
        """E: the pose in use is the installed calibration times E (identity until set)."""
        return self._correction

    def set_correction(self, T_installed_corrected: Pose) -> None:
        """Back-project from now on with the installed calibration times ``T_installed_corrected``
        (E, from a self-calibration); the identity restores the installed calibration."""
        self._correction = T_installed_corrected
        self._camera.set_back_projection(self._installed @ T_installed_corrected)

    @property
    def intrinsics(self) -> Intrinsics:
        return self._camera.intrinsics

    def capture(self) -> PointCloud:
        """One noisy world-frame point cloud of everything in view (see :meth:`DepthCamera.capture`)."""
        return self._camera.capture()
