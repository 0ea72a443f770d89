"""Pen-pose sequences from mapped strokes: tip on the stroke, axis along the surface normal.

A pen pose is T_world_pen (pen frame: origin at the tip apex, +z toward the
cap). Along a stroke the pen's +z is the outward surface normal, tilted by
``tilt_rad`` about the pen's x; the roll about the axis is left free: the
sequence fixes a reference roll by parallel transport (the pen's x follows the
stroke with the least rotation), and :meth:`PenPoseSequence.rolled` turns
every pose by a roll angle. Where consecutive orientations differ by more
than ``max_step_rad`` poses are inserted, SLERPed in orientation and linear in
position, so the angular step stays bounded.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.spatial.transform import Rotation, Slerp

from drawbot.errors import PlanningFailed
from drawbot.geometry import Pose
from drawbot.mapping.base import SurfacePath


@dataclass(frozen=True, eq=False)
class PenPoseSequence:
    """Pen poses along one stroke.

    T_world_pen: (N, 4, 4) at the reference roll; source_index: (N,) index of the
    stroke point each pose sits on or after; slerped: (N,) True for inserted poses.
    """

    T_world_pen: np.ndarray
    source_index: np.ndarray
    slerped: np.ndarray

    def __len__(self) -> int:
        return len(self.T_world_pen)

    @property
    def tips_m(self) -> np.ndarray:
        """(N, 3) tip positions [m], world frame."""
        return self.T_world_pen[:, :3, 3]

    @property
    def axes(self) -> np.ndarray:
        """(N, 3) unit pen axes (+z, tip to cap), world frame."""
        return self.T_world_pen[:, :3, 2]

    def rolled(self, roll_rad: npt.ArrayLike) -> np.ndarray:
        """(N, 4, 4) poses turned about their own axis by ``roll_rad`` (scalar or (N,))."""
        r = np.broadcast_to(np.asarray(roll_rad, dtype=float), (len(self),))
        Rz = np.zeros((len(self), 4, 4))
        c, s = np.cos(r), np.sin(r)
        Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1] = c, -s, s, c
        Rz[:, 2, 2] = Rz[:, 3, 3] = 1.0
        return self.T_world_pen @ Rz

    def max_angular_step_rad(self) -> float:
        if len(self) < 2:
            return 0.0
        R = Rotation.from_matrix(self.T_world_pen[:, :3, :3])
        return float(np.max((R[:-1].inv() * R[1:]).magnitude()))


def pen_pose_sequence(path: SurfacePath, T_world_surface: Pose = Pose(), *, tilt_rad: float = 0.0,
                      max_step_rad: float = np.radians(2.0),
                      reference_m: npt.ArrayLike = (0.0, 0.0, 0.0)) -> PenPoseSequence:
    """The pen poses of one mapped stroke (see the module docstring).

    ``path`` is in the surface frame, placed in the world by ``T_world_surface``.
    The reference roll puts the pen's x toward ``reference_m`` (the robot base by
    default) at the first point. Raises PlanningFailed for an empty path or
    non-finite points or normals.
    """
    if len(path) == 0:
        raise PlanningFailed("the stroke has no points")
    pts = T_world_surface.apply(path.points_m).reshape(-1, 3)
    nrm = T_world_surface.rotation.apply(np.array(path.normals)).reshape(-1, 3)
    if not (np.all(np.isfinite(pts)) and np.all(np.isfinite(nrm))):
        raise PlanningFailed("the stroke has non-finite points or normals")
    norms = np.linalg.norm(nrm, axis=1)
    if np.any(norms < 1e-9):
        raise PlanningFailed(f"the stroke has a zero normal at point {int(np.argmax(norms < 1e-9))}")
    nrm = nrm / norms[:, None]
    frames = _transported_frames(nrm, pts[0], np.asarray(reference_m, dtype=float))
    if tilt_rad:
        frames = frames @ Rotation.from_rotvec([tilt_rad, 0.0, 0.0]).as_matrix()
    return _slerp_fill(pts, frames, max_step_rad)


def _transported_frames(normals: np.ndarray, first_m: np.ndarray, reference_m: np.ndarray) -> np.ndarray:
    """(N, 3, 3) frames with z = normal and x parallel-transported from the first point."""
    x = reference_m - first_m
    frames = np.empty((len(normals), 3, 3))
    for k, z in enumerate(normals):
        x = x - z * float(x @ z)
        if np.linalg.norm(x) < 1e-9:
            x = np.eye(3)[int(np.argmin(np.abs(z)))]
            x = x - z * float(x @ z)
        x = x / np.linalg.norm(x)
        frames[k] = np.column_stack([x, np.cross(z, x), z])
    return frames


def _slerp_fill(pts: np.ndarray, frames: np.ndarray, max_step_rad: float) -> PenPoseSequence:
    if max_step_rad <= 0:
        raise ValueError(f"max_step_rad must be positive, got {max_step_rad}")
    R = Rotation.from_matrix(frames)
    Ts, src, ins = [], [], []
    for k in range(len(pts)):
        if k > 0:
            angle = float((R[k - 1].inv() * R[k]).magnitude())
            n = int(np.ceil(angle / max_step_rad))
            if n > 1:
                slerp = Slerp([0.0, 1.0], Rotation.concatenate([R[k - 1], R[k]]))
                for s in np.arange(1, n) / n:
                    Ts.append(_matrix(slerp([s]).as_matrix()[0], (1 - s) * pts[k - 1] + s * pts[k]))
                    src.append(k - 1)
                    ins.append(True)
        Ts.append(_matrix(frames[k], pts[k]))
        src.append(k)
        ins.append(False)
    return PenPoseSequence(np.array(Ts), np.array(src), np.array(ins))


def _matrix(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = t
    return T


def offset_along_axis(T_world_pen: np.ndarray, distance_m: float) -> np.ndarray:
    """The pose moved ``distance_m`` along its own +z (away from the surface for a drawing pose)."""
    T = np.array(T_world_pen, dtype=float, copy=True)
    T[:3, 3] += distance_m * T[:3, 2]
    return T


@dataclass(frozen=True, eq=False)
class PenUpTransition:
    """Between two strokes: lift off the end along its axis, move above the next start, approach.

    T_lift: (4, 4) the end pose lifted; T_above: (4, 4) above the next start. The move
    between them is a joint-space transfer, lift and approach are straight lines.
    """

    T_end: np.ndarray
    T_lift: np.ndarray
    T_above: np.ndarray
    T_start: np.ndarray


def pen_up_transition(T_end: np.ndarray, T_start: np.ndarray, lift_m: float = 0.02) -> PenUpTransition:
    """The pen-up move from ``T_end`` (last pose of a stroke) to ``T_start`` (first of the next)."""
    if lift_m <= 0:
        raise ValueError(f"lift_m must be positive, got {lift_m}")
    return PenUpTransition(np.asarray(T_end, float), offset_along_axis(T_end, lift_m),
                           offset_along_axis(T_start, lift_m), np.asarray(T_start, float))


def facing_angle_rad(seq: PenPoseSequence, base_m: npt.ArrayLike = (0.0, 0.0, 0.0)) -> float:
    """Angle [rad] between the mean pen axis and the horizontal direction to the robot base,
    counting an axis pointing up as facing the robot (0 for a top surface)."""
    axis = seq.axes.mean(axis=0)
    axis /= max(np.linalg.norm(axis), 1e-12)
    if axis[2] > 0.5:
        return 0.0
    to_base = np.asarray(base_m, dtype=float) - seq.tips_m.mean(axis=0)
    to_base[2] = 0.0
    to_base /= max(np.linalg.norm(to_base), 1e-12)
    horiz = axis.copy()
    horiz[2] = 0.0
    if np.linalg.norm(horiz) < 1e-9:
        return 0.0
    horiz /= np.linalg.norm(horiz)
    return float(np.arccos(np.clip(horiz @ to_base, -1.0, 1.0)))
