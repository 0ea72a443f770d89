"""Key pen poses of a task besides the drawing: where the pen is shown to the camera."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from scipy.spatial.transform import Rotation

from drawbot.geometry import Pose

#: Where the pen's middle is shown to the camera by default (world, [m]).
INSPECTION_CENTRE_M = (0.45, 0.05, 0.40)


def inspection_pen_poses(centre_m: npt.ArrayLike = INSPECTION_CENTRE_M, n: int = 4,
                         pen_length_m: float = 0.14) -> tuple[Pose, ...]:
    """T_world_pen candidates for in-hand inspection: the pen level along world +y, its
    middle at ``centre_m`` [m], turned about its own axis in ``n`` equal steps."""
    if n < 1:
        raise ValueError(f"n must be at least 1, got {n}")
    base = Rotation.from_matrix(np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]]))
    out = []
    for k in range(n):
        R = base * Rotation.from_rotvec([0.0, 0.0, 2 * np.pi * k / n])
        tip = np.asarray(centre_m, dtype=float) - R.apply([0.0, 0.0, pen_length_m / 2])
        out.append(Pose.from_rotation(tip, R))
    return tuple(out)


#: Where the empty hand is shown to the camera for its calibration: TCP position [m], then
#: the approach's tilt from straight down [deg], the direction it tilts toward (azimuth
#: about world z) [deg] and the hand's turn about the approach [deg]. Spread over the
#: camera's image and over 0.22-0.45 m above the table (0.55-0.78 m from the default
#: camera), each tilted another way so every view shows other faces of the hand: the
#: depth spread tells a turn of the camera from a shift. Measured on the default scene,
#: camera errors of 2.2 mm and 0.42 deg: the first six recover the camera pose within
#: 0.05 mm and 0.01 deg (three seeds, five directions, and no error); at seed 0 any five
#: of the seven within 0.21 mm and 0.02 deg, any four within 0.28 mm and 0.03 deg.
CALIBRATION_HAND_POSES: tuple[tuple[tuple[float, float, float], float, float, float], ...] = (
    ((0.45, 0.05, 0.45), 0.0, 0.0, 45.0),
    ((0.40, -0.20, 0.30), 40.0, 90.0, 0.0),
    ((0.40, 0.28, 0.35), 40.0, -90.0, 0.0),
    ((0.60, 0.12, 0.30), 30.0, 0.0, 90.0),
    ((0.35, -0.02, 0.22), 20.0, 0.0, 0.0),
    ((0.60, -0.25, 0.40), 30.0, 45.0, 0.0),
    ((0.30, 0.15, 0.40), 30.0, 135.0, 0.0),
)


def calibration_hand_poses() -> tuple[Pose, ...]:
    """T_world_tcp candidates for showing the empty hand to the camera
    (:data:`CALIBRATION_HAND_POSES`), in the order a calibration visits them."""
    down = Rotation.from_euler("x", np.pi)
    out = []
    for position, tilt_deg, azimuth_deg, turn_deg in CALIBRATION_HAND_POSES:
        R = (Rotation.from_euler("z", azimuth_deg, degrees=True) * Rotation.from_euler("y", tilt_deg, degrees=True)
             * down * Rotation.from_euler("z", turn_deg, degrees=True))
        out.append(Pose.from_rotation(position, R))
    return tuple(out)
