"""Ink: where a pen's tip touches the target hard enough, it leaves a trace.

The recorder runs inside the plant's step loop. A contact counts as ink when
it lies on the tip (within ``TIP_ZONE_M`` of the apex along the pen axis) and
its normal force exceeds the threshold. Points are kept in the target's own
frame, so a target that moved still carries its ink. It also logs, for the held
pen, the true tip contact force at every step (for the force-in-band metric).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pybullet as p

from sim import bodies

if TYPE_CHECKING:
    from sim.plant import Plant

TIP_ZONE_M = 0.006
#: PyBullet reports contacts with a mesh target (concave triangle mesh or convex hull) on a
#: shell about 1 mm outside the mesh (its collision margin; measured here: a cone comes to
#: rest with the contact point 1.0 mm above a trimesh plate and above a convex-hull plate,
#: 0.0 mm above a box primitive). Ink lands on the surface itself, so such contact points are
#: moved back along the contact normal by this much.
MESH_MARGIN_M = 0.001


@dataclass
class InkTrace:
    """One pen's ink: points in the target frame [m], normal force [N] and sim time [s] each."""

    pen: str
    colour: tuple[float, float, float, float]
    points_obj: list[tuple[float, float, float]] = field(default_factory=list)
    force: list[float] = field(default_factory=list)
    time: list[float] = field(default_factory=list)

    def array(self) -> np.ndarray:
        return np.asarray(self.points_obj, dtype=float).reshape(-1, 3)


class InkRecorder:
    """Records ink and tip forces for every pen against the plant's target."""

    def __init__(self, plant: Plant, threshold_n: float) -> None:
        self.plant = plant
        self.threshold_n = threshold_n
        self.traces = {s.name: InkTrace(s.name, s.colour) for s in plant.scene.pens}
        self.force_log: list[tuple[float, str, float]] = []  # (sim time, held pen, tip force)
        self.surface_offset_m = MESH_MARGIN_M if plant.target.mesh_collision else 0.0

    def update(self) -> None:
        plant = self.plant
        c, target = plant.client, plant.target.body_id
        held = plant.true_held_pen()
        held_force = 0.0
        T_obj_world: Any = None
        for name, body in plant.pens.items():
            contacts = p.getContactPoints(bodyA=body, bodyB=target, physicsClientId=c)
            if not contacts:
                continue
            T_pen = bodies.pen_pose(c, body, plant.pen_specs[name]).inverse()
            for cp in contacts:
                on_pen = T_pen.apply(cp[5])
                if on_pen[2] > TIP_ZONE_M:
                    continue
                force = float(cp[9])
                if name == held:
                    held_force += force
                if force >= self.threshold_n:
                    if T_obj_world is None:
                        T_obj_world = plant.T_world_target.inverse()
                    trace = self.traces[name]
                    on_target = np.asarray(cp[6]) - self.surface_offset_m * np.asarray(cp[7])
                    trace.points_obj.append(tuple(T_obj_world.apply(on_target).tolist()))
                    trace.force.append(force)
                    trace.time.append(plant.sim_time)
        if held is not None:
            self.force_log.append((plant.sim_time, held, held_force))

    def world_points(self, pen: str) -> np.ndarray:
        """The pen's ink in the world frame, on the target where it is now."""
        pts = self.traces[pen].array()
        return self.plant.T_world_target.apply(pts) if len(pts) else pts

    def export(self, out: Path) -> list[Path]:
        """Write ``ink.json`` (all traces) and ``ink.ply`` (coloured points, target frame)."""
        data = {name: {"colour": list(t.colour), "points_obj_m": t.points_obj, "force_n": t.force,
                       "time_s": t.time} for name, t in self.traces.items()}
        json_path = out / "ink.json"
        json_path.write_text(json.dumps({"frame": "target", "threshold_n": self.threshold_n,
                                         "pens": data}))
        rows = [(pt, t.colour) for t in self.traces.values() for pt in t.points_obj]
        ply_path = out / "ink.ply"
        with ply_path.open("w") as fh:
            fh.write("ply\nformat ascii 1.0\n")
            fh.write(f"element vertex {len(rows)}\n")
            fh.write("property float x\nproperty float y\nproperty float z\n")
            fh.write("property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n")
            for (x, y, z), col in rows:
                r, g, b = (int(255 * v) for v in col[:3])
                fh.write(f"{x:.6f} {y:.6f} {z:.6f} {r} {g} {b}\n")
        return [json_path, ply_path]
