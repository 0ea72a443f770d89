"""Shared set-up of the grasp-skill tests: a session and a circle mapped on its cylinder."""

from __future__ import annotations

import numpy as np
import py_trees

from drawbot.drawing import LayerPlan, layer_plans
from drawbot.mapping import map_drawing
from drawbot.strokes.model import Drawing
from drawbot.strokes.shapes import circle
from drawbot.surfaces.mesh import MeshSurface
from sim.session import Session
from skills import keys


def circle_plan(session: Session, pen: str = "red", diameter_m: float = 0.04) -> dict[str, LayerPlan]:
    """A 72-point circle on the side of the target cylinder facing the robot, as /drawing holds it."""
    tgt = session.belief.target
    surface = MeshSurface(tgt.mesh.vertices, tgt.mesh.faces, name="cylinder")
    T = tgt.T_world_object
    to_base = T.rotation.inv().apply(-T.position * np.array([1.0, 1.0, 0.0]))
    to_base /= np.linalg.norm(to_base)
    r = session.scene.target.radius
    anchor = np.array([r * to_base[0], r * to_base[1], 0.055])
    mapped = map_drawing(Drawing.single([circle(diameter_m / 2, 72)], name="circle"), surface, anchor,
                         T.rotation.inv().apply([0.0, 0.0, 1.0]))
    return layer_plans(mapped, (pen,), T)


def put(key: str, value: object) -> None:
    """Write a blackboard key as a tree would have."""
    client = py_trees.blackboard.Client(name="test")
    client.register_key(key, access=py_trees.common.Access.WRITE)
    client.set(key, value)


__all__ = ["circle_plan", "keys", "put"]
