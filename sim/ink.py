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
from typing import Any, Protocol

import numpy as np
import pybullet as p

from drawbot.config.scene import PenSpec, SceneConfig
from drawbot.geometry import Pose
from sim import bodies


class InkWorld(Protocol):
    """What the recorder reads of the world it runs in (:class:`sim.plant.Plant`): its client,
    scene, pen bodies and specs, the target and its true pose, the sim time [s] and the pen
    truly in the hand."""

    client: int
    scene: SceneConfig
    pens: dict[str, int]
    pen_specs: dict[str, PenSpec]
    target: bodies.Target
    T_world_target: Pose
    sim_time: float

    def true_held_pen(self) -> str | None: ...

TIP_ZONE_M = 0.006
#: PyBullet reports contacts with a mesh target (concave triangle mesh or convex hull) on a
#: shell of its collision margin outside the mesh (measured here: a cone comes to rest with
#: the contact point 1.0 mm above a trimesh plate and above a convex-hull plate at the default
#: margin, 0.09 mm above the trimesh plate at a 0.1 mm margin, 0.0 mm above a box primitive).
#: Ink lands on the surface itself, so such contact points are moved back along the contact
#: normal by the target's margin (``Target.margin_m``).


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

    def __init__(self, plant: InkWorld, threshold_n: float) -> None:
        self.plant = plant
        self.threshold_n = threshold_n
        self.traces = {s.name: InkTrace(s.name, s.colour) for s in plant.scene.pens}
        self.force_log: list[tuple[float, str, float]] = []  # (sim time, held pen, tip force)
        self.surface_offset_m = plant.target.margin_m if plant.target.mesh_collision else 0.0
        self._pen_of = {body: name for name, body in plant.pens.items()}
        # Each pen's apex and axis in its centre-of-mass frame (constant for a rigid body).
        self._apex_in_com: dict[int, tuple[tuple[float, ...], tuple[float, ...]]] = {}
        for name, body in plant.pens.items():
            T_com_pen = bodies.pen_inertial_frame(plant.pen_specs[name])[0].inverse()
            self._apex_in_com[body] = (tuple(T_com_pen.position.tolist()), tuple(T_com_pen.R[:, 2].tolist()))
        self._T_cached: Any = None
        self._R_ow: list[float] = []
        self._p_ow: list[float] = []

    def update(self) -> None:
        # Plain floats throughout: this runs at the plant rate, and numpy's per-call overhead
        # on 3-vectors is several times the arithmetic.
        plant = self.plant
        c, target = plant.client, plant.target.body_id
        contacts = p.getContactPoints(bodyA=target, physicsClientId=c)  # one query for every pen
        held = plant.true_held_pen()
        held_force = 0.0
        if contacts:
            tips: dict[int, tuple[float, ...]] = {}
            offset = self.surface_offset_m
            for cp in contacts:
                body = cp[2]
                name = self._pen_of.get(body)
                if name is None:
                    continue
                tip = tips.get(body)
                if tip is None:
                    tip = tips[body] = self._tip_frame(body)
                ax, ay, az, ux, uy, uz = tip
                x, y, z = cp[6]  # the point on the pen: its height above the apex along the axis
                if (x - ax) * ux + (y - ay) * uy + (z - az) * uz > TIP_ZONE_M:
                    continue
                force = float(cp[9])
                if name == held:
                    held_force += force
                if force >= self.threshold_n:
                    # cp[5] is on the target; the normal cp[7] points from the pen into the target
                    (x, y, z), (nx, ny, nz) = cp[5], cp[7]
                    trace = self.traces[name]
                    trace.points_obj.append(self._to_object(x + offset * nx, y + offset * ny, z + offset * nz))
                    trace.force.append(force)
                    trace.time.append(plant.sim_time)
        if held is not None:
            self.force_log.append((plant.sim_time, held, held_force))

    def _tip_frame(self, body: int) -> tuple[float, ...]:
        """The pen's apex and axis in the world (from its centre-of-mass pose), as six floats."""
        pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=self.plant.client)
        r = p.getMatrixFromQuaternion(orn)  # row-major 3x3
        (cx, cy, cz), (zx, zy, zz) = self._apex_in_com[body]
        return (pos[0] + r[0] * cx + r[1] * cy + r[2] * cz,
                pos[1] + r[3] * cx + r[4] * cy + r[5] * cz,
                pos[2] + r[6] * cx + r[7] * cy + r[8] * cz,
                r[0] * zx + r[1] * zy + r[2] * zz,
                r[3] * zx + r[4] * zy + r[5] * zz,
                r[6] * zx + r[7] * zy + r[8] * zz)

    def _to_object(self, x: float, y: float, z: float) -> tuple[float, float, float]:
        """A world point in the target's frame, for the target where it is now."""
        T = self.plant.T_world_target
        if self._T_cached is not T:
            inv = T.inverse()
            self._T_cached, self._R_ow, self._p_ow = T, inv.R.ravel().tolist(), inv.position.tolist()
        r, t = self._R_ow, self._p_ow
        return (r[0] * x + r[1] * y + r[2] * z + t[0],
                r[3] * x + r[4] * y + r[5] * z + t[1],
                r[6] * x + r[7] * y + r[8] * z + t[2])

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
