"""Rotation helpers shared by every layer: quaternions (x, y, z, w) and rotation vectors.

Plain numpy and floats: scipy's ``Rotation`` costs tens of microseconds per call, and
single poses are composed, interpolated and compared in every control step. Batched
work (many poses at once) may use scipy where its speed allows.
"""

from __future__ import annotations

import math

import numpy as np


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of a unit quaternion (4,)."""
    x, y, z, w = q.tolist()
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` (rotate by b, then by a)."""
    ax, ay, az, aw = a.tolist()
    bx, by, bz, bw = b.tolist()
    return np.array([aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw,
                     aw * bw - ax * bx - ay * by - az * bz])


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    """Quaternion (4,) of a rotation matrix (3, 3) (Shepperd's method); the nearest rotation for
    a slightly non-orthogonal one is left to the normalisation in ``Pose``. In plain floats:
    a numpy scalar costs several times as much per operation, and this runs for every pose
    made from a matrix and every held-pen check of the planners."""
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = np.asarray(R, dtype=float).tolist()
    tr = m00 + m11 + m22
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = [(m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s, 0.25 * s]
    elif m00 > m11 and m00 > m22:
        s = 2.0 * math.sqrt(1.0 + m00 - m11 - m22)
        q = [0.25 * s, (m01 + m10) / s, (m02 + m20) / s, (m21 - m12) / s]
    elif m11 > m22:
        s = 2.0 * math.sqrt(1.0 + m11 - m00 - m22)
        q = [(m01 + m10) / s, 0.25 * s, (m12 + m21) / s, (m02 - m20) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + m22 - m00 - m11)
        q = [(m02 + m20) / s, (m12 + m21) / s, 0.25 * s, (m10 - m01) / s]
    return np.array(q)


def slerp(a: np.ndarray, b: np.ndarray, u: float) -> np.ndarray:
    """Spherical interpolation between unit quaternions in one hemisphere."""
    d = min(1.0, float(a @ b))
    theta = math.acos(d)
    if theta < 1e-6:
        return (1 - u) * a + u * b
    sin = math.sin(theta)
    return (math.sin((1 - u) * theta) / sin) * a + (math.sin(u * theta) / sin) * b


def quat_about_z(angle_rad: float) -> np.ndarray:
    """Unit quaternion (4,) of a turn by ``angle_rad`` about z."""
    return np.array([0.0, 0.0, np.sin(0.5 * angle_rad), np.cos(0.5 * angle_rad)])


def rolls_about_z(roll_rad: np.ndarray) -> np.ndarray:
    """(N, 4, 4) homogeneous turns about z by each of ``roll_rad`` (N,): a pen's rolls about
    its axis, right-multiplied onto pen poses."""
    c, s = np.cos(roll_rad), np.sin(roll_rad)
    R = np.zeros((len(roll_rad), 4, 4))
    R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1] = c, -s, s, c
    R[:, 2, 2] = R[:, 3, 3] = 1.0
    return R


def rotvec_between(q_from: np.ndarray, q_to: np.ndarray) -> np.ndarray:
    """Rotation vector (world frame) of q_to * q_from^-1, quaternions xyzw (no scipy: this
    runs in every control step)."""
    ax, ay, az, aw = q_to.tolist()
    bx, by, bz, bw = (-q_from).tolist()[:3] + [float(q_from[3])]
    x = aw * bx + ax * bw + ay * bz - az * by
    y = aw * by - ax * bz + ay * bw + az * bx
    z = aw * bz + ax * by - ay * bx + az * bw
    w = aw * bw - ax * bx - ay * by - az * bz
    if w < 0.0:
        x, y, z, w = -x, -y, -z, -w
    s = math.sqrt(x * x + y * y + z * z)
    if s < 1e-12:
        return np.array([2.0 * x, 2.0 * y, 2.0 * z])
    angle = 2.0 * math.atan2(s, w)
    return np.array([x, y, z]) * (angle / s)


def log_so3(R: np.ndarray) -> np.ndarray:
    """Rotation vectors (B, 3) of rotation matrices (B, 3, 3)."""
    v = np.stack([R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0], R[:, 1, 0] - R[:, 0, 1]], axis=1)
    cos = np.clip((R[:, 0, 0] + R[:, 1, 1] + R[:, 2, 2] - 1.0) / 2.0, -1.0, 1.0)
    if np.all(cos > 0.9999):  # small angles: sin(angle) ~ angle to 2e-5 relative
        return 0.5 * v
    angle = np.arccos(cos)
    s = np.sin(angle)
    small = s < 1e-6
    scale = np.where(small, 0.5, angle / (2.0 * np.where(small, 1.0, s)))
    out = v * scale[:, None]
    near_pi = small & (cos < 0)
    for b in np.flatnonzero(near_pi):  # angle ~ pi: the axis from the diagonal
        M = (R[b] + np.eye(3)) / 2.0
        k = int(np.argmax(np.diag(M)))
        out[b] = M[:, k] / np.sqrt(max(M[k, k], 1e-12)) * angle[b]
    return out
