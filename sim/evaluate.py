"""The evaluator: reads the plant's ground truth after (or during) a run.

Only metrics and tests use this module; skills never do.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from drawbot.geometry import Pose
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


def camera_pose_error(plant: Plant, T_world_camera: Pose) -> dict[str, float]:
    """How far ``T_world_camera`` (a believed camera pose) is from the camera's true pose:
    the optical centre [mm] and the rotation [deg]."""
    T_true = plant.true_camera_pose()
    return {"error_mm": T_true.distance_to(T_world_camera) * 1e3,
            "error_deg": float(np.degrees(T_true.angle_to(T_world_camera)))}


def in_hand_error(plant: Plant, pen: str, T_tcp_pen: Pose) -> dict[str, float] | None:
    """How far ``T_tcp_pen`` (the belief's grasp of ``pen``) is from the pen's true pose in the
    hand: the tip apex [mm] (and its part along the pen axis), the axis [deg]; None when the
    plant does not hold ``pen``."""
    T_true = plant.true_T_tcp_pen()
    if T_true is None or plant.true_held_pen() != pen:
        return None
    d = np.asarray(T_tcp_pen.position) - np.asarray(T_true.position)
    z_true, z_est = T_true.rotation.apply([0.0, 0.0, 1.0]), T_tcp_pen.rotation.apply([0.0, 0.0, 1.0])
    return {"tip_mm": round(float(np.linalg.norm(d)) * 1e3, 3),
            "axial_mm": round(float(d @ z_true) * 1e3, 3),
            "axis_deg": round(float(np.degrees(np.arccos(np.clip(z_true @ z_est, -1.0, 1.0)))), 3)}


def grip_log(plant: Plant) -> list[dict[str, Any]]:
    """Every grip the plant made, with the in-hand displacement it injected."""
    return [dict(entry) for entry in plant.grip_log]


def landed_plan(plant: Plant, strokes_world: list[np.ndarray], normals_world: list[np.ndarray],
                reach_m: float = 0.02) -> list[np.ndarray]:
    """The planned strokes as they land on the *true* target along their (believed) normals,
    in the true target frame: what a perfect normal-force controller could ink when the
    target is not where the belief has it. Points whose ray misses the target are dropped
    (the polyline is split there)."""
    import pybullet as p

    inv = plant.T_world_target.inverse()
    out: list[np.ndarray] = []
    for pts, nrm in zip(strokes_world, normals_world, strict=True):
        start = pts + reach_m * nrm
        end = pts - reach_m * nrm
        hits = p.rayTestBatch(start.tolist(), end.tolist(), physicsClientId=plant.client)
        piece: list[np.ndarray] = []
        for hit in hits:
            if hit[0] == plant.target.body_id:
                piece.append(np.asarray(hit[3]))
            elif piece:
                out.append(inv.apply(np.array(piece)))
                piece = []
        if piece:
            out.append(inv.apply(np.array(piece)))
    return out
