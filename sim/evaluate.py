"""The evaluator: reads the plant's ground truth after (or during) a run.

Only metrics and tests use this module; skills never do.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sim.plant import Plant


def pen_placement(plant: Plant) -> list[dict[str, Any]]:
    """Per pen: its true pose against its slot — position error [mm] and tilt from upright [deg]."""
    rows = []
    for i, spec in enumerate(plant.scene.pens):
        T_true = plant.true_pen_pose(spec.name)
        T_slot = plant.rack.slot_poses[i]
        axis = T_true.R[:, 2]
        tilt = float(np.degrees(np.arccos(np.clip(axis[2], -1.0, 1.0))))
        rows.append({
            "pen": spec.name,
            "slot_pos_err_mm": round(T_true.distance_to(T_slot) * 1e3, 3),
            "tilt_deg": round(tilt, 3),
            "held": plant.true_held_pen() == spec.name,
        })
    return rows


def grip_log(plant: Plant) -> list[dict[str, Any]]:
    """Every grip the plant made, with the in-hand displacement it injected."""
    return [dict(entry) for entry in plant.grip_log]
