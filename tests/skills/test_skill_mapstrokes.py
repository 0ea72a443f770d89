"""MapStrokes on an open mesh: it maps on the side of the surface facing the robot."""

from __future__ import annotations

import numpy as np
import trimesh

from drawbot.surfaces import MeshSurface
from skills.mapstrokes import surface_facing


def test_an_open_mesh_is_drawn_on_the_side_facing_the_robot() -> None:
    """A trough (half a cylinder shell) open toward the robot: MapStrokes' ray meets its inside,
    whose loaded normals face away; the surface it maps on is turned to face the robot."""
    tube = trimesh.creation.cylinder(radius=0.05, height=0.1, sections=64)
    keep = (np.abs(tube.face_normals[:, 2]) < 0.5) & (tube.triangles_center[:, 0] > 0)
    trough = trimesh.Trimesh(tube.vertices, tube.faces[keep])
    trough.remove_unreferenced_vertices()
    surface = MeshSurface(trough.vertices, trough.faces)
    toward = np.array([-1.0, 0.0, 0.0])  # the robot looks into the trough along +x
    anchor = np.array([0.05, 0.0, 0.0])
    assert surface.project(anchor[None]).normals[0] @ toward < 0
    facing = surface_facing(surface, anchor, toward)
    assert facing.project(anchor[None]).normals[0] @ toward > 0.99
    closed = MeshSurface(tube.vertices, tube.faces)
    assert surface_facing(closed, np.array([-0.05, 0.0, 0.0]), toward) is closed
