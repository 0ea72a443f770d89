"""Camera self-calibration: the camera's extrinsic error, from the robot's own links.

The robot shows its hand to the depth camera at a few joint configurations. At
each, the encoders and forward kinematics say where its links are (the model:
their meshes in the world frame); the cloud, back-projected with the calibrated
camera pose, shows them displaced when that pose is wrong. The error is one
rigid transform of the camera,

    T_world_camera(true) = T_world_camera(calibrated) · E,

so every observed point p belongs at W · p with W = T_world_camera · E ·
T_world_camera⁻¹, the same W in every view. :func:`calibrate_camera` finds W by
one Gauss-Newton point-to-plane ICP over all views at once: each view's points
are matched to the closest surface of that view's model (exact closest points on
the link meshes, Open3D), and one twist moves all of them. A per-view fit would
let each view explain its own pixel and depth errors with its own transform;
the joint fit keeps only what all views agree on.

The segmentation of the robot's points (within ``segment_margin_m`` of the model at the
calibrated pose) bounds the error this fit captures: about 10 mm and 2 deg. When it leaves a
view's residual above ``fit_rms_m`` (or a view without points near the model), the fit
starts again wide: each of ``capture_margins_m`` segments the points near the model moved by
the estimate so far and refines it, and the last stage is the fit above, from that estimate.
Of the two, the one whose worst view fits better is returned.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from drawbot.errors import PerceptionError
from drawbot.geometry.pose import Pose
from drawbot.pen_model import TriangleMesh
from drawbot.perception.inhand import RobotGeometry
from drawbot.perception.register import skew


@dataclass(frozen=True)
class CalibrationConfig:
    """Settings of :func:`calibrate_camera`; lengths [m].

    ``segment_margin_m`` bounds how far a point may lie from the model to be the robot's
    (the calibration error it can recover: at 0.7 m, 0.3 deg and 2 mm displace points by
    about 6 mm); ``schedule_m`` are the ICP's pair-rejection distances, one stage each;
    ``fit_rms_m`` and ``capture_margins_m``: the wide search for larger errors (module text).
    """

    segment_margin_m: float = 0.012
    schedule_m: tuple[float, ...] = (0.008, 0.004, 0.002)
    iterations: int = 8
    #: A fit whose every view's RMS residual is within this [m] is not searched wider.
    fit_rms_m: float = 0.001
    #: The wide search's segmentation margins [m], one stage each (see the module's text).
    capture_margins_m: tuple[float, ...] = (0.12, 0.06, 0.03)
    max_points_per_view: int = 2000
    min_points_per_view: int = 400
    seed: int = 0


@dataclass(frozen=True, eq=False)
class CalibrationView:
    """One view of the robot: the cloud ``points`` (N, 3) [m], world frame as the calibrated
    camera back-projects it; ``model``: the robot's link meshes at the encoders' forward
    kinematics (world frame); ``exclude``: other known robot surfaces, whose points are
    not used (a base on the table, a held pen)."""

    points: np.ndarray
    model: Sequence[TriangleMesh]
    exclude: Sequence[TriangleMesh] = ()


@dataclass(frozen=True)
class ViewFit:
    """One view's points (those used) and their RMS point-to-plane residual [m] to the
    model, before (calibrated pose) and after the correction; ``inliers_after``: the
    fraction within the last ICP stage's distance after it."""

    points: int
    rms_before_m: float
    rms_after_m: float
    inliers_after: float


@dataclass(frozen=True, eq=False)
class CameraCalibration:
    """The estimate: ``T_camera_correction`` is E (T_world_camera(true) = T_world_camera · E),
    ``T_world_camera`` the corrected pose; per view the residuals; the formal 1-sigma of
    E's translation [m] and rotation [rad] from the residuals' scatter (systematic errors
    of the depth image not included); Gauss-Newton steps taken, wall time [s]."""

    T_camera_correction: Pose
    T_world_camera: Pose
    views: tuple[ViewFit, ...]
    sigma_translation_m: float
    sigma_rotation_rad: float
    iterations: int
    time_s: float

    @property
    def offset_m(self) -> float:
        """How far the correction moves the camera [m]."""
        return float(np.linalg.norm(self.T_camera_correction.position))

    @property
    def rotation_rad(self) -> float:
        """How far the correction turns the camera [rad]."""
        return self.T_camera_correction.angle_to(Pose())


@dataclass(frozen=True, eq=False)
class _Prepared:
    points: np.ndarray  # (K, 3) the view's robot points, as observed
    surfaces: RobotGeometry  # the model's meshes, then the excluded ones
    n_model: int


def robot_points(view: CalibrationView, surfaces: RobotGeometry, margin_m: float, max_points: int,
                 rng: np.random.Generator) -> np.ndarray:
    """The view's points within ``margin_m`` of its model and nearer to it than to the
    excluded surfaces (``surfaces``: the model's meshes, then the excluded ones), at most
    ``max_points`` of them (a seeded random subset)."""
    pts = np.asarray(view.points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must have shape (N, 3), got {pts.shape}")
    lo = np.min([m.vertices.min(axis=0) for m in view.model], axis=0) - margin_m
    hi = np.max([m.vertices.max(axis=0) for m in view.model], axis=0) + margin_m
    pts = pts[np.all((pts >= lo) & (pts <= hi), axis=1)]
    # Closest-point queries cost 5-10 us a point: thin the box's points before asking.
    if len(pts) > 3 * max_points:
        pts = pts[np.sort(rng.choice(len(pts), 3 * max_points, replace=False))]
    if len(pts) == 0:
        return pts
    nearest, _, mesh = surfaces.closest(pts)
    near = (np.linalg.norm(pts - nearest, axis=1) < margin_m) & (mesh < len(view.model))
    pts = pts[near]
    if len(pts) > max_points:
        pts = pts[np.sort(rng.choice(len(pts), max_points, replace=False))]
    return pts


def _residuals(prepared: _Prepared, R: np.ndarray, t: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The moved points x = R p + t, their point-to-plane residuals n · (x - m) to the closest
    surface points m and its normals n, and |x - m| — inf where that surface is an excluded
    one (the point is then not the model's)."""
    x = prepared.points @ R.T + t
    m, n, mesh = prepared.surfaces.closest(x)
    dist = np.where(mesh < prepared.n_model, np.linalg.norm(x - m, axis=1), np.inf)
    return x, np.einsum("ij,ij->i", n, x - m), n, dist


def _rms(r: np.ndarray) -> float:
    return float(np.sqrt(np.mean(r**2))) if len(r) else float("inf")


def _prepare(views: Sequence[CalibrationView], config: CalibrationConfig, margin_m: float | None = None,
             W: np.ndarray | None = None) -> list[_Prepared]:
    """Every view's robot points, moved by ``W`` (4, 4; default: not moved), within
    ``margin_m`` (default ``config.segment_margin_m``) of its model, with its surfaces;
    PerceptionError naming a view with too few."""
    rng = np.random.default_rng(config.seed)
    margin = config.segment_margin_m if margin_m is None else margin_m
    prepared = []
    for k, view in enumerate(views):
        if not view.model:
            raise ValueError(f"calibration view {k} has no model meshes")
        surfaces = RobotGeometry(list(view.model) + list(view.exclude))
        if W is not None:
            view = CalibrationView(np.asarray(view.points, dtype=float) @ W[:3, :3].T + W[:3, 3], view.model,
                                   view.exclude)
        pts = robot_points(view, surfaces, margin, config.max_points_per_view, rng)
        if len(pts) < config.min_points_per_view:
            raise PerceptionError(
                f"camera calibration: view {k} shows {len(pts)} points within "
                f"{margin * 1e3:.0f} mm of the robot's model "
                f"(need {config.min_points_per_view}): is the hand in the camera's view?")
        prepared.append(_Prepared(pts, surfaces, len(view.model)))
    return prepared


@dataclass(frozen=True, eq=False)
class _Solution:
    R: np.ndarray  # W's rotation (3, 3)
    t: np.ndarray  # W's translation (3,) [m]
    information: np.ndarray  # (6, 6) Gauss-Newton information of a twist about ``centre``
    variance_m2: float  # of one residual
    centre: np.ndarray
    steps: int


def _solve(prepared: list[_Prepared], config: CalibrationConfig, schedule_m: tuple[float, ...] | None = None
           ) -> _Solution:
    """W by Gauss-Newton over every view's point-to-plane pairs at once, one stage per
    rejection distance of ``schedule_m`` (default ``config.schedule_m``)."""
    # Twists turn about the points' centroid (well conditioned); W is mapped to E after.
    centre = np.concatenate([v.points for v in prepared]).mean(axis=0)
    R, t = np.eye(3), np.zeros(3)
    H, steps, variance = np.zeros((6, 6)), 0, 0.0
    for d_max in config.schedule_m if schedule_m is None else schedule_m:
        for _ in range(config.iterations):
            H, g = np.zeros((6, 6)), np.zeros(6)
            rss, n_pairs = 0.0, 0
            for prep in prepared:
                x, r, n, dist = _residuals(prep, R, t)
                ok = dist < d_max
                J = np.hstack([np.cross(x[ok] - centre, n[ok]), n[ok]])
                H += J.T @ J
                g += J.T @ r[ok]
                rss += float(r[ok] @ r[ok])
                n_pairs += int(ok.sum())
            if n_pairs < 6 or np.linalg.cond(H) > 1e12:
                raise PerceptionError("camera calibration: the views do not determine the camera's "
                                      "pose (the robot's points span too little)")
            variance = rss / (n_pairs - 6) if n_pairs > 6 else 0.0
            xi = -np.linalg.solve(H, g)
            dR = Rotation.from_rotvec(xi[:3]).as_matrix()
            R, t = dR @ R, dR @ (t - centre) + centre + xi[3:]
            steps += 1
            if np.linalg.norm(xi[:3]) < 1e-6 and np.linalg.norm(xi[3:]) < 1e-6:
                break
    return _Solution(R, t, H, variance, centre, steps)


def calibrate_camera(views: Sequence[CalibrationView], T_world_camera: Pose,
                     config: CalibrationConfig = CalibrationConfig()) -> CameraCalibration:
    """E, the camera's extrinsic error, from ``views`` of the robot taken with the camera at
    its calibrated pose ``T_world_camera``: one joint point-to-plane ICP over all views,
    searched wider when it does not fit (the module's text).

    A view's residuals (:class:`ViewFit`) are over its points nearest to the model.
    Raises PerceptionError naming the view when one holds fewer than
    ``config.min_points_per_view`` points near its model however wide the search, or when
    the views leave the transform undetermined.
    """
    t0 = time.perf_counter()
    if not views:
        raise PerceptionError("camera calibration: no views")
    narrow: CameraCalibration | None = None
    try:
        narrow = _fit(views, T_world_camera, config, np.eye(4), t0)
        if max(v.rms_after_m for v in narrow.views) <= config.fit_rms_m:
            return narrow
    except PerceptionError as exc:
        if not config.capture_margins_m:
            raise
        first = exc
    try:
        wide = _fit(views, T_world_camera, config, _wide_start(views, config), t0)
    except PerceptionError:
        if narrow is None:
            raise first from None
        return narrow
    if narrow is None or max(v.rms_after_m for v in wide.views) < max(v.rms_after_m for v in narrow.views):
        return wide
    return narrow


def _wide_start(views: Sequence[CalibrationView], config: CalibrationConfig) -> np.ndarray:
    """W (4, 4) from the wide search's stages: each segments the points near the model moved
    by the estimate so far, within its margin, and refines it with rejection distances of
    half and a quarter of that margin."""
    W = np.eye(4)
    for margin in config.capture_margins_m:
        sol = _solve(_prepare(views, config, margin, W), config, (0.5 * margin, 0.25 * margin))
        step = np.eye(4)
        step[:3, :3], step[:3, 3] = sol.R, sol.t
        W = step @ W
    return W


def _fit(views: Sequence[CalibrationView], T_world_camera: Pose, config: CalibrationConfig, W0: np.ndarray,
         t0: float) -> CameraCalibration:
    """The fit of the module's text from the views' points moved by ``W0`` (4, 4)."""
    prepared = _prepare(views, config, W=W0)
    inv = np.linalg.inv(W0)
    before = [_residuals(v, inv[:3, :3], inv[:3, 3]) for v in prepared]
    sol = _solve(prepared, config)
    W = np.eye(4)
    W[:3, :3], W[:3, 3] = sol.R, sol.t
    W = W @ W0
    E = Pose.from_matrix(T_world_camera.inverse().matrix() @ W @ T_world_camera.matrix())
    sigma_t, sigma_r = _formal_sigma(sol.information, sol.variance_m2, sol.centre, T_world_camera)
    fits = []
    for prep, (_, r0, _, d0) in zip(prepared, before, strict=True):
        _, r, _, dist = _residuals(prep, sol.R, sol.t)
        fits.append(ViewFit(len(prep.points), _rms(r0[np.isfinite(d0)]), _rms(r[np.isfinite(dist)]),
                            float(np.mean(dist < config.schedule_m[-1]))))
    return CameraCalibration(E, T_world_camera @ E, tuple(fits), sigma_t, sigma_r, sol.steps,
                             time.perf_counter() - t0)


def _formal_sigma(H: np.ndarray, variance: float, centre: np.ndarray, T_world_camera: Pose
                  ) -> tuple[float, float]:
    """1-sigma [m] of the camera position and [rad] of its rotation (the largest over the
    axes), from the Gauss-Newton information ``H`` of a twist about ``centre``."""
    cov = variance * np.linalg.inv(H)
    # The camera origin moves by v + w x (o - c) under a twist (w, v) about c.
    A = np.hstack([-skew(T_world_camera.position - centre), np.eye(3)])
    cov_t = A @ cov @ A.T
    return (float(np.sqrt(np.linalg.eigvalsh(cov_t).max())),
            float(np.sqrt(np.linalg.eigvalsh(cov[:3, :3]).max())))

