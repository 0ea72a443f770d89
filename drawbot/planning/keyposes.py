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
