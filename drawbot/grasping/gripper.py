"""A box model of the Panda hand and fingers in the TCP frame, for grasp annotation.

TCP frame: +z approach, +y finger opening, +x across the pads (see
:mod:`drawbot.grasping.grasp`). Each finger is a box x ∈ ±``pad_half_width_m``,
|y| ∈ [opening, opening + ``finger_thickness_m``], z ∈ [``finger_z_min_m``,
``finger_z_max_m``]; the palm is a box behind the fingers. The numbers are the
bounds of the Panda's collision meshes (``finger.obj``, ``hand.obj``) placed
at ``panda_grasptarget``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class GripperBoxes:
    """Finger and palm boxes of a parallel gripper [m], TCP frame."""

    pad_half_width_m: float = 0.0105
    finger_thickness_m: float = 0.0265
    finger_z_min_m: float = -0.0465
    finger_z_max_m: float = 0.0072
    palm_half_x_m: float = 0.0316
    palm_half_y_m: float = 0.104
    palm_z_min_m: float = -0.131
    palm_z_max_m: float = -0.039
    max_opening_m: float = 0.04  # per finger

    def boxes(self, opening_m: float) -> list[tuple[str, np.ndarray, np.ndarray]]:
        """(name, lower (3,), upper (3,)) of the fingers open by ``opening_m`` each, and the palm."""
        w, t = self.pad_half_width_m, self.finger_thickness_m
        z0, z1 = self.finger_z_min_m, self.finger_z_max_m
        return [
            ("left finger", np.array([-w, opening_m, z0]), np.array([w, opening_m + t, z1])),
            ("right finger", np.array([-w, -opening_m - t, z0]), np.array([w, -opening_m, z1])),
            ("palm", np.array([-self.palm_half_x_m, -self.palm_half_y_m, self.palm_z_min_m]),
             np.array([self.palm_half_x_m, self.palm_half_y_m, self.palm_z_max_m])),
        ]


PANDA_GRIPPER = GripperBoxes()
