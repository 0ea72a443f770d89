"""Finding the drawing target: the target area's cloud and, for mesh targets, its pose.

The target area is the table outside the rack's footprint, near where the
scene says the target stands. Its DBSCAN clusters (table plane and robot
removed) give the target's cloud; a mesh target is registered with its z axis
up, resting on the table (a prior on its height), turned by hypotheses about
z. A target that is a body of revolution about z has an unobservable yaw:
the estimate keeps the prior's yaw and says so. A target that is nearly one
(a blob, a ball of shallow facets) has a barely observable yaw: turning it
moves its surface along the normals by little, so a model error the size of
the camera's own (:data:`YAW_MODEL_ERROR_M`) turns the estimate by degrees.
A measured yaw within that bound of the prior's cannot be told from it: the
estimate keeps the prior's; one beyond it is reported as measured. The yaw
counts as observable when the bound slides the surface by at most
:data:`YAW_SLIDE_MAX_M`.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt

from drawbot.errors import PerceptionError
from drawbot.geometry.pose import Pose
from drawbot.pen_model import TriangleMesh
from drawbot.perception.cloud import PointCloud
from drawbot.perception.inhand import distance_to_meshes
from drawbot.perception.pens import RegistrationConfig, register_model
from drawbot.perception.rack import RackLayout
from drawbot.perception.register import (
    ModelCloud,
    PositionPrior,
    Registration,
    roll_about_z,
    with_roll_of,
)
from drawbot.perception.segment import Plane, Segment, clusters

#: Registration settings for a target: wide first ICP stage (the cloud centroid is a rough start);
#: the target rests on the table as the scene stands it, so only x, y and its yaw are free.
TARGET_REGISTRATION = RegistrationConfig(
    roll_hypotheses=8,
    global_search=False,
    inlier_m=0.002,
    template_points=4000,
    min_points=200,
    coarse_schedule_m=(0.03, 0.015, 0.006),
    fine_schedule_m=(0.003, 0.0015),
    upright=True,
)

#: What a perfect depth camera's cloud of a mesh differs from the mesh by [m]: the simulated
#: camera's noise-free cloud lay 0.12-0.16 mm (median, point-to-plane) off the mesh it renders,
#: more on the sides it sees at a slant, while its EGL images were resampled from 1024 x 768;
#: rendered in tiles (sim/camera.py), depth on a box at a slant is within 0.014 mm (p95).
YAW_MODEL_ERROR_M = 1e-4
#: Largest sideways slide [m] of the surface (RMS over the seen points) that the yaw bound
#: (YAW_MODEL_ERROR_M / yaw sensitivity) may cause for the yaw to count as observable.
YAW_SLIDE_MAX_M = 1e-3


@dataclass(frozen=True)
class YawInformation:
    """How well a registered pose's turn about world z is fixed by the seen points.

    ``sensitivity_m_per_rad``: RMS displacement of the points along the model's normals per
    radian of turn, after the best x, y re-fit (0 for a body of revolution);
    ``radius_m``: RMS distance of the points from the turn's axis (their slide per radian);
    ``bound_rad`` = YAW_MODEL_ERROR_M / sensitivity, how far a model error of the camera's
    size could turn the estimate, and ``slide_m`` = radius × bound, how far along the surface
    that moves the seen points (both inf when the turn is free).
    """

    sensitivity_m_per_rad: float
    radius_m: float

    @property
    def bound_rad(self) -> float:
        s = self.sensitivity_m_per_rad
        return YAW_MODEL_ERROR_M / s if s > 0 else float("inf")

    @property
    def slide_m(self) -> float:
        return self.radius_m * self.bound_rad

    @property
    def observable(self) -> bool:
        return self.slide_m <= YAW_SLIDE_MAX_M


def yaw_information(points: npt.ArrayLike, model: ModelCloud, T_world_obj: Pose) -> YawInformation:
    """The yaw information of ``points`` (N, 3) [m, world] seen on ``model`` at ``T_world_obj``.

    Each point's normal is that of its nearest model sample; the turn is about world z through
    the points' centroid, x and y profiled out (the Schur complement of the point-to-plane
    information matrix).
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    local = T_world_obj.inverse().apply(pts)
    _, idx = model.tree.query(local)
    normals = model.normals[idx] @ T_world_obj.R.T
    arm = pts - pts.mean(axis=0)
    J = np.column_stack([np.cross(arm, normals)[:, 2], normals[:, 0], normals[:, 1]])
    H = J.T @ J
    schur = float(H[0, 0] - H[0, 1:] @ np.linalg.lstsq(H[1:, 1:], H[1:, 0], rcond=None)[0])
    sensitivity = float(np.sqrt(max(schur, 0.0) / max(len(pts), 1)))
    radius = float(np.sqrt(np.mean(np.sum(arm[:, :2] ** 2, axis=1))))
    return YawInformation(sensitivity, radius)


@dataclass(frozen=True)
class TargetArea:
    """Where to look: within ``radius_m`` (xy) of ``centre_xy_m``, ``min_height_m``–``max_height_m``
    above the table, at least ``rack_margin_m`` outside the rack's footprint."""

    centre_xy_m: tuple[float, float]
    radius_m: float = 0.25
    min_height_m: float = 0.003
    max_height_m: float = 0.4
    rack_margin_m: float = 0.02


def target_segment(
    cloud: PointCloud,
    plane: Plane,
    area: TargetArea,
    layout: RackLayout | None = None,
    robot_meshes: Sequence[TriangleMesh] = (),
    robot_margin_m: float = 0.005,
    min_points: int = 200,
) -> Segment:
    """The largest cluster of the target area; PerceptionError naming the area when empty."""
    h = plane.height(cloud.points)
    keep = (h > area.min_height_m) & (h < area.max_height_m)
    keep &= (
        np.linalg.norm(cloud.points[:, :2] - np.asarray(area.centre_xy_m), axis=1) < area.radius_m
    )
    if layout is not None:
        keep &= ~layout.in_footprint(cloud.points, area.rack_margin_m)
    sub = cloud.select(keep)
    if len(sub) and robot_meshes:
        sub = sub.select(distance_to_meshes(sub.points, robot_meshes) >= robot_margin_m)
    where = (
        f"target area (within {area.radius_m * 1e3:.0f} mm of "
        f"({area.centre_xy_m[0]:.3f}, {area.centre_xy_m[1]:.3f}) m)"
    )
    segs = clusters(sub, min_size=min_points) if len(sub) >= min_points else []
    if not segs:
        raise PerceptionError(
            f"{where}: no object seen ({len(sub)} points above the table) — "
            "is the target outside the camera's view?"
        )
    return segs[0]


@functools.lru_cache(maxsize=4)
def _model(mesh: TriangleMesh, seed: int) -> ModelCloud:
    return ModelCloud.from_mesh(mesh, n=40000, seed=seed)


def register_target(
    segment: Segment,
    mesh: TriangleMesh,
    eye_world: npt.ArrayLike,
    T_nominal: Pose,
    plane: Plane,
    config: RegistrationConfig = TARGET_REGISTRATION,
) -> Registration:
    """The pose T_world_object of ``mesh`` (object frame: footprint centre, z up) in ``segment``.

    Starts at the nominal orientation over the segment's centroid, on the table
    (height prior, 1 mm); yaw hypotheses about z. A measured yaw within the bound of
    :func:`yaw_information` of ``T_nominal``'s is replaced by ``T_nominal``'s; the yaw is
    reported not observable (``roll_observable`` False) when the registration finds it free
    or the bound slides the surface by more than YAW_SLIDE_MAX_M.
    """
    c = segment.centroid
    z0 = float(plane.d / plane.normal[2])
    start = Pose((c[0], c[1], z0), T_nominal.quaternion)
    prior = PositionPrior((float(c[0]), float(c[1]), z0), (1.0, 1.0, 0.001))
    model = _model(mesh, config.seed)
    reg = register_model(
        segment.points, mesh, model, eye_world, start, config, prior, None, "target"
    )
    info = yaw_information(segment.points, model, reg.T_world_obj)
    T = reg.T_world_obj
    if abs(roll_about_z(T, T_nominal)) <= info.bound_rad:
        T = with_roll_of(T, T_nominal)
    return replace(reg, T_world_obj=T, roll_observable=reg.roll_observable and info.observable)


def target_yaw_information(
    segment: Segment, mesh: TriangleMesh, T_world_obj: Pose, config: RegistrationConfig = TARGET_REGISTRATION
) -> YawInformation:
    """:func:`yaw_information` of ``segment`` on ``mesh`` at a pose :func:`register_target` found
    (the same dense model samples, drawn with ``config.seed``)."""
    return yaw_information(segment.points, _model(mesh, config.seed), T_world_obj)


def in_image(
    point_world: npt.ArrayLike,
    T_world_camera: Pose,
    fx: float,
    fy: float,
    cx: float,
    cy: float,
    width: int,
    height: int,
) -> bool:
    """Whether a world point projects inside the image (and lies in front of the camera)."""
    pc = T_world_camera.inverse().apply(np.asarray(point_world, dtype=float).reshape(3))
    if pc[2] <= 0:
        return False
    u, v = fx * pc[0] / pc[2] + cx, fy * pc[1] / pc[2] + cy
    return bool(0 <= u < width and 0 <= v < height)
