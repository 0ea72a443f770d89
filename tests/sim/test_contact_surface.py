"""A pen tip sliding over a triangle-mesh target keeps its contact (sim/contact_surface.py).

No arm: a fixed constraint whose force is capped at 3 N per world axis presses the pen into
a 64-section cylinder mesh and drags it round the axis across ten facet edges at 20 mm/s
(the normal turns from -x toward -y, so the contact force reaches up to 3.7 N).
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pybullet as p
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from drawbot.config.scene import PenSpec, TargetSpec
from drawbot.geometry import Pose
from sim.bodies import pen_inertial_frame, spawn_pen, spawn_target
from sim.contact_surface import set_contact_breaking

RADIUS, CENTRE = 0.04, np.array([0.5, 0.0, 0.05])
PRESS_N = 3.0


@pytest.fixture
def world() -> Iterator[int]:
    c = p.connect(p.DIRECT)
    p.setTimeStep(1.0 / 240.0, physicsClientId=c)
    p.setPhysicsEngineParameter(numSolverIterations=50, physicsClientId=c)
    p.setGravity(0, 0, -9.81, physicsClientId=c)
    yield c
    set_contact_breaking(c, False)  # one value per process
    p.disconnect(c)


def _on_the_side(phi: float, depth_m: float) -> Pose:
    """The pen's apex frame ``depth_m`` inside the cylinder at azimuth ``phi``, axis along the normal."""
    n = np.array([np.cos(phi), np.sin(phi), 0.0])
    R = Rotation.align_vectors([n], [[0.0, 0.0, 1.0]])[0]
    return Pose(CENTRE + (RADIUS - depth_m) * n, R.as_quat())


def _slide(client: int, mesh_file: Path) -> np.ndarray:
    """The pen's contact force with the target [N] at each step of a 2 s slide (40 mm, ten facets)."""
    target = spawn_target(client, TargetSpec(shape="mesh", mesh=str(mesh_file), position=(0.5, 0.0)))
    p.changeDynamics(target.body_id, -1, lateralFriction=0.3, physicsClientId=client)
    spec = PenSpec(name="probe")
    T_pen_com, _ = pen_inertial_frame(spec)
    start = _on_the_side(np.pi, -0.0005) @ T_pen_com
    pen = spawn_pen(client, spec, start, allow_sleep=False)
    hold = p.createConstraint(pen, -1, -1, -1, p.JOINT_FIXED, [0, 0, 0], [0, 0, 0], start.position.tolist(),
                              [0, 0, 0, 1], start.quaternion.tolist(), physicsClientId=client)
    forces = []
    rate = 0.02 / RADIUS  # [rad/s]: 20 mm/s along the side
    for i in range(600):
        phi = np.pi - rate * max(0, i - 120) / 240.0
        goal = _on_the_side(phi, 0.001) @ T_pen_com  # 1 mm in: the capped constraint presses at 3 N
        p.changeConstraint(hold, goal.position.tolist(), goal.quaternion.tolist(), maxForce=PRESS_N,
                           physicsClientId=client)
        p.stepSimulation(physicsClientId=client)
        if i >= 120:
            forces.append(sum(cp[9] for cp in p.getContactPoints(pen, target.body_id, physicsClientId=client)))
    return np.array(forces)


@pytest.fixture(scope="module")
def mesh_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("meshes") / "cylinder64.ply"
    dented_cylinder(RADIUS, 64).export(path)
    return path


def dented_cylinder(radius: float, sections: int) -> trimesh.Trimesh:
    """A cylinder mesh with a 5 mm dent at the bottom of its +x side, away from where the tests
    touch it: not convex, so the plant collides with it as a triangle mesh, not as its hull."""
    mesh = trimesh.creation.cylinder(radius=radius, height=0.1, sections=sections)
    v = np.array(mesh.vertices)
    i = int(np.argmax(v[:, 0] - 10.0 * (v[:, 2] > 0)))  # the bottom ring's +x vertex
    v[i, 0] -= 0.005
    mesh.vertices = v
    assert not mesh.is_convex
    return mesh


def test_a_pen_slid_across_facet_edges_keeps_its_contact_force(world: int, mesh_file: Path) -> None:
    set_contact_breaking(world, triangle_mesh=True)
    forces = _slide(world, mesh_file)
    assert forces.min() >= 0.95 * PRESS_N and forces.max() <= 1.3 * PRESS_N, (forces.min(), forces.max())


def test_at_pybullets_default_threshold_the_contact_drops_out_at_facet_edges(world: int, mesh_file: Path) -> None:
    """Why the threshold is narrowed: at PyBullet's default the triangles beside the one under
    the tip overwrite its contact point, and the force falls to nothing (12 % of the steps)."""
    set_contact_breaking(world, triangle_mesh=False)
    forces = _slide(world, mesh_file)
    assert np.mean(forces < 0.5) > 0.03
