"""In-hand pen pose estimation and the grasp correction of the paper's eq. 2.

The held pen is shown to the camera at an inspection pose. The cloud is cut
to a capsule around the pen's *assumed* axis (the TCP pose from the encoders
and forward kinematics, times the assumed grasp), the robot's own points are
removed with its known geometry (meshes within a margin), the pen is
registered around the assumed pose, and eq. 2 turns the measured pen pose
into the corrected grasp:

    T_pen_tcp(real) = T_world_pen(real)⁻¹ · T_world_pen(sim) · T_pen_tcp(sim)
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from drawbot.config.scene import PenSpec
from drawbot.errors import PerceptionError
from drawbot.geometry.pose import Pose
from drawbot.pen_model import TriangleMesh
from drawbot.perception.cloud import PointCloud
from drawbot.perception.pens import RegistrationConfig, register_pen
from drawbot.perception.register import Registration, axis_angle_between
from drawbot.perception.segment import valid_points

log = logging.getLogger(__name__)


def corrected_grasp(T_world_pen_real: Pose, T_world_pen_sim: Pose, T_pen_tcp_sim: Pose) -> Pose:
    """Eq. 2: the refined grasp T_pen_tcp(real) from the measured and the assumed pen poses."""
    return T_world_pen_real.inverse() @ T_world_pen_sim @ T_pen_tcp_sim


class RobotGeometry:
    """The robot's known surfaces (world-frame meshes) for distance and occlusion queries."""

    def __init__(self, meshes: Sequence[TriangleMesh]) -> None:
        import open3d as o3d

        self._o3d: Any = o3d
        self.empty = len(meshes) == 0
        #: Each mesh's world box (K, 2, 3) [m]: a point outside all of them is at least its
        #: distance outside from every surface.
        self._boxes = np.array([[m.vertices.min(axis=0), m.vertices.max(axis=0)] for m in meshes])
        self._scene = o3d.t.geometry.RaycastingScene()
        tensor = self._o3d.core.Tensor
        for m in meshes:
            self._scene.add_triangles(
                tensor(m.vertices.astype(np.float32)), tensor(m.faces.astype(np.uint32))
            )

    def distance(self, points: npt.ArrayLike) -> np.ndarray:
        """Unsigned distance (N,) [m] of each point to the nearest surface (inf if none)."""
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        if self.empty or len(pts) == 0:
            return np.full(len(pts), np.inf)
        t = self._o3d.core.Tensor(pts.astype(np.float32))
        return self._scene.compute_distance(t).numpy().astype(float)

    def within(self, points: npt.ArrayLike, margin_m: float) -> np.ndarray:
        """Mask (N,): the points closer than ``margin_m`` [m] to a surface, as
        ``distance(points) < margin_m``; only the points inside a mesh's box grown by the
        margin are measured (a camera crop has thousands, the hand's boxes hold a few)."""
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        out = np.zeros(len(pts), dtype=bool)
        if self.empty or len(pts) == 0:
            return out
        lo, hi = self._boxes[:, 0] - margin_m, self._boxes[:, 1] + margin_m
        near = np.flatnonzero(np.any(np.all((pts[:, None] > lo) & (pts[:, None] < hi), axis=2), axis=1))
        out[near] = self.distance(pts[near]) < margin_m
        return out

    def closest(self, points: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For each point (N, 3) [m]: the closest surface point (N, 3) [m], that triangle's unit
        normal (N, 3) and the index (N,) of its mesh in the order given. Needs a mesh."""
        if self.empty:
            raise ValueError("closest points need at least one mesh")
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        found = self._scene.compute_closest_points(self._o3d.core.Tensor(pts.astype(np.float32)))
        return (found["points"].numpy().astype(float), found["primitive_normals"].numpy().astype(float),
                found["geometry_ids"].numpy().astype(int))

    def unoccluded(
        self, points: npt.ArrayLike, eye_world: npt.ArrayLike, margin_m: float
    ) -> np.ndarray:
        """Mask (N,): points whose ray to the eye (from ``margin_m`` along it) misses the robot."""
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        if self.empty or len(pts) == 0:
            return np.ones(len(pts), dtype=bool)
        d = np.asarray(eye_world, dtype=float).reshape(1, 3) - pts
        length = np.linalg.norm(d, axis=1, keepdims=True)
        rays = np.hstack([pts + d / length * margin_m, d / length]).astype(np.float32)
        hit = self._scene.cast_rays(self._o3d.core.Tensor(rays))["t_hit"].numpy()
        return ~(hit < length[:, 0])


def distance_to_meshes(points: npt.ArrayLike, meshes: Sequence[TriangleMesh]) -> np.ndarray:
    """Unsigned distance (N,) [m] of each point to the nearest of ``meshes`` (inf if none)."""
    return RobotGeometry(meshes).distance(points)


@dataclass(frozen=True)
class InHandConfig:
    """Settings of :func:`estimate_in_hand`; lengths [m], angles [rad]."""

    #: Coarse ICP from the prior's roll at three axial offsets (a 500-point template against the
    #: 300-point coarse subsample), then 16 turns of each scored on that subsample; the fine ICP
    #: (4 steps per gate: later steps only wander 1-10 mrad about the axis) on 1500 scene points
    #: from the 3 best, the best of those polished on all points (2 steps); the roll profile on
    #: 500 points. Against 8 steps, polishing all three (4 steps), 1500-point coarse templates
    #: and a 1000-point profile, replayed on the perception bench's 50 in-hand captures x 2
    #: seeds: tip p95 0.35 -> 0.33 mm, roll p95 3.3 -> 3.0 deg, CPU p50 0.89 -> 0.53 s.
    registration: RegistrationConfig = field(
        default_factory=lambda: RegistrationConfig(
            roll_hypotheses=8,
            axial_offsets_m=(-0.004, 0.0, 0.004),
            global_search=False,
            roll_scan=16,
            coarse_template_points=500,
            fine_points=1500,
            fine_iterations=4,
            polish_iterations=2,
            polish_best=True,
            roll_points=500,
        )
    )
    crop_radius_m: float = 0.02
    crop_margin_m: float = 0.015
    robot_margin_m: float = 0.003
    min_points: int = 300
    min_score: float = 0.7
    max_rmse_m: float = 0.0012
    max_tip_correction_m: float = 0.015
    max_axis_correction_rad: float = float(np.radians(12.0))


@dataclass(frozen=True, eq=False)
class InHandEstimate:
    """A measured in-hand pose and the corrected grasp.

    ``T_world_pen`` is measured; ``T_tcp_pen_assumed`` was the belief's,
    ``T_tcp_pen`` is the eq. 2 correction. ``tip_correction_m`` /
    ``axis_correction_rad`` say how far the tip and the axis moved.
    """

    pen: str
    T_world_pen: Pose
    T_tcp_pen_assumed: Pose
    T_tcp_pen: Pose
    tip_correction_m: float
    axis_correction_rad: float
    registration: Registration
    n_points: int
    n_robot_points: int
    time_s: float


def crop_near_pen(
    cloud: PointCloud, spec: PenSpec, T_world_pen: Pose, radius_m: float, margin_m: float
) -> PointCloud:
    """The points within ``radius_m`` of the pen axis, from ``margin_m`` below the apex to above the cap.

    The exact test runs on the points inside the world box around that capsule only: a
    camera cloud has ~0.7 M points, a pen a few thousand (0.27 s -> 0.02 s per crop)."""
    ends = T_world_pen.apply([[0.0, 0.0, -margin_m], [0.0, 0.0, spec.length + margin_m]])
    lo, hi = ends.min(axis=0) - radius_m, ends.max(axis=0) + radius_m
    pts = cloud.points
    box = np.flatnonzero((pts[:, 0] > lo[0]) & (pts[:, 0] < hi[0]) & (pts[:, 1] > lo[1]) & (pts[:, 1] < hi[1])
                         & (pts[:, 2] > lo[2]) & (pts[:, 2] < hi[2]))
    local = T_world_pen.inverse().apply(pts[box])
    radial = np.linalg.norm(local[:, :2], axis=1)
    inside = (
        (radial < radius_m) & (local[:, 2] > -margin_m) & (local[:, 2] < spec.length + margin_m)
    )
    return cloud.select(box[inside])


def estimate_in_hand(
    cloud: PointCloud,
    spec: PenSpec,
    T_world_tcp: Pose,
    T_tcp_pen_assumed: Pose,
    robot_meshes: Sequence[TriangleMesh],
    config: InHandConfig = InHandConfig(),
) -> InHandEstimate:
    """Estimate the held pen's pose from ``cloud`` and correct the grasp (eq. 2).

    ``T_world_tcp`` comes from the encoders and forward kinematics;
    ``robot_meshes`` are the hand and fingers there (world frame). Raises
    PerceptionError naming the pen when it is not visible or the registration
    is not trustworthy (low score, high residual, implausibly large correction).
    """
    t0 = time.perf_counter()
    what = f"pen '{spec.name}' in the hand"
    cloud = valid_points(cloud, what)
    T_sim = T_world_tcp @ T_tcp_pen_assumed
    near = crop_near_pen(cloud, spec, T_sim, config.crop_radius_m, config.crop_margin_m)
    geometry = RobotGeometry(robot_meshes)
    robot = geometry.within(near.points, config.robot_margin_m)
    pts = near.points[~robot]
    n_robot = int(robot.sum())
    if len(pts) < config.min_points:
        raise PerceptionError(
            f"{what}: not visible — {len(pts)} points near its assumed pose after "
            f"removing {n_robot} of the gripper (need {config.min_points})"
        )
    eye = cloud.T_world_camera.position
    margin = config.robot_margin_m

    def visible(pw: np.ndarray) -> np.ndarray:
        return geometry.unoccluded(pw, eye, margin)

    reg_cfg = replace(config.registration, min_points=config.min_points)
    reg = register_pen(pts, spec, eye, T_sim, reg_cfg, None, visible, what)
    T_real = reg.T_world_obj
    tip_shift = float(np.linalg.norm(T_real.position - T_sim.position))
    axis_shift = axis_angle_between(T_real, T_sim)
    problems = []
    if reg.score < config.min_score:
        problems.append(f"score {reg.score:.2f} < {config.min_score}")
    if reg.rmse_m > config.max_rmse_m:
        problems.append(f"rmse {reg.rmse_m * 1e3:.2f} mm > {config.max_rmse_m * 1e3:.2f} mm")
    if tip_shift > config.max_tip_correction_m:
        problems.append(
            f"tip moved {tip_shift * 1e3:.1f} mm > {config.max_tip_correction_m * 1e3:.0f} mm"
        )
    if axis_shift > config.max_axis_correction_rad:
        problems.append(
            f"axis turned {np.degrees(axis_shift):.1f} deg > "
            f"{np.degrees(config.max_axis_correction_rad):.0f} deg"
        )
    if problems:
        raise PerceptionError(f"{what}: registration not trustworthy ({'; '.join(problems)})")
    T_pen_tcp = corrected_grasp(T_real, T_sim, T_tcp_pen_assumed.inverse())
    return InHandEstimate(
        spec.name,
        T_real,
        T_tcp_pen_assumed,
        T_pen_tcp.inverse(),
        tip_shift,
        axis_shift,
        reg,
        len(pts),
        n_robot,
        time.perf_counter() - t0,
    )


def inspection_poses(
    centre_world: npt.ArrayLike,
    eye_world: npt.ArrayLike,
    T_tcp_pen: Pose,
    pen_length_m: float,
    elevations_rad: Sequence[float] = tuple(np.radians([35.0, 15.0, 55.0])),
    azimuths_rad: Sequence[float] = tuple(np.radians([0.0, 30.0, -30.0])),
) -> list[Pose]:
    """Candidate T_world_tcp for showing the held pen to the camera, best first.

    The pen axis (TCP ±x) lies horizontal, turned by each azimuth about world
    z; the approach (TCP z) rises by each elevation, so the hand stays below
    the pen and out of the camera's way. Both pen directions are offered.
    Candidates are ranked by how squarely the clip (pen +x, through the
    assumed grasp ``T_tcp_pen``) faces the camera, so the roll is observable.
    Each places the pen's middle at ``centre_world``.
    """
    centre = np.asarray(centre_world, dtype=float).reshape(3)
    eye = np.asarray(eye_world, dtype=float).reshape(3)
    to_eye = (eye - centre) / np.linalg.norm(eye - centre)
    mid_in_tcp = T_tcp_pen.apply([0.0, 0.0, 0.5 * pen_length_m])
    ranked: list[tuple[float, Pose]] = []
    for az in azimuths_rad:
        for el in elevations_rad:
            for sign in (1.0, -1.0):
                x = sign * np.array([-np.sin(az), np.cos(az), 0.0])
                horiz = np.array([np.cos(az), np.sin(az), 0.0])
                z = np.cos(el) * horiz + np.sin(el) * np.array([0.0, 0.0, 1.0])
                y = np.cross(z, x)
                M = np.eye(4)
                M[:3, :3] = np.column_stack([x, y, z])
                M[:3, 3] = centre - M[:3, :3] @ mid_in_tcp
                T = Pose.from_matrix(M)
                clip = (T @ T_tcp_pen).R[:, 0]
                ranked.append((float(clip @ to_eye), T))
    ranked.sort(key=lambda r: -r[0])
    return [T for _, T in ranked]
