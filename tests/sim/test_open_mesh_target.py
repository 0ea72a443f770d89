"""Open mesh targets in a DIRECT world, a bowl (a hemisphere shell) and a tray (a box without
its lid): the depth camera sees into them from above (PyBullet draws a face from its front
only, and the loader turns a shell's normals out, away from the camera), perception segments
and registers them as DetectScene does, and they collide from inside."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pybullet as p
import pytest
import trimesh

from drawbot.config.scene import CameraSpec, TargetSpec
from drawbot.geometry.pose import Pose
from drawbot.pen_model import TriangleMesh
from drawbot.perception.segment import fit_plane
from drawbot.perception.target import TargetArea, register_target, target_segment
from sim.bodies import Target, spawn_table, spawn_target
from sim.camera import DepthCamera, load_egl_renderer

BOWL_R = 0.06
BOWL_AT = (0.50, 0.12)
TRAY = (0.10, 0.08, 0.04)  # a tray's outer size [m]
TRAY_AT = (0.48, -0.12)
# A smaller image than the 1032 x 772 default keeps the test quick; same field of view.
CAMERA = CameraSpec(width=640, height=480)


def _shell(mesh: trimesh.Trimesh, keep: np.ndarray, path: Path) -> str:
    shell = trimesh.Trimesh(mesh.vertices, mesh.faces[keep])
    shell.remove_unreferenced_vertices()
    shell.export(path)
    return str(path)


@pytest.fixture(scope="module")
def world(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[int, Target, Target]]:
    """The bowl and the tray on the table, each an open mesh file as a user's scan would be."""
    folder = tmp_path_factory.mktemp("open")
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=BOWL_R)
    bowl = _shell(sphere, sphere.triangles_center[:, 2] < 0, folder / "bowl.ply")
    box = trimesh.creation.box(extents=TRAY)
    tray = _shell(box, box.face_normals[:, 2] < 0.5, folder / "tray.obj")
    c = p.connect(p.DIRECT)
    load_egl_renderer(c)  # where the plugin is installed; TinyRenderer draws one side as well
    p.setGravity(0, 0, -9.81, physicsClientId=c)
    spawn_table(c)
    targets = [spawn_target(c, TargetSpec(shape="mesh", mesh=f, position=at))
               for f, at in ((bowl, BOWL_AT), (tray, TRAY_AT))]
    yield c, targets[0], targets[1]
    p.disconnect(c)


def test_the_loaded_bowl_is_open_with_its_normals_facing_out(world: tuple[int, Target, Target]) -> None:
    _, bowl, tray = world
    assert not bowl.mesh.is_closed and not tray.mesh.is_closed and bowl.mesh_collision
    centre = np.array([0.0, 0.0, BOWL_R])  # the sphere's centre in the object frame (rim at the top)
    tri = bowl.mesh.vertices[bowl.mesh.faces]
    away = np.einsum("ij,ij->i", bowl.mesh.face_normals, tri.mean(axis=1) - centre)
    assert np.all(away > 0)  # every face's front is the outside: the camera above sees backs


def test_the_camera_sees_into_open_meshes_and_perception_finds_and_registers_them(
        world: tuple[int, Target, Target]) -> None:
    c, bowl, tray = world
    cam = DepthCamera(c, CAMERA, np.random.default_rng(0))
    cloud = cam.capture()
    plane = fit_plane(cloud.points)
    seg = target_segment(cloud, plane, TargetArea(BOWL_AT, radius_m=0.1))
    assert len(seg) > 1000  # it was 0: "no object seen (0 points above the table)"
    # The points lie on the inside of the bowl, down to near its bottom.
    local = bowl.T_world_object.inverse().apply(seg.points)
    radius = np.linalg.norm(local - [0.0, 0.0, BOWL_R], axis=1)
    assert np.percentile(np.abs(radius - BOWL_R), 95) < 0.002
    assert local[:, 2].min() < 0.01 and local[:, 2].max() > BOWL_R - 0.004
    # The tray (a sphere's inside slides along itself: from 8 mm off, the bowl's registration
    # slid 9 mm and tilted 7 deg): DetectScene's registration from a start 8 mm off, within 2 mm.
    seg = target_segment(cloud, plane, TargetArea(TRAY_AT, radius_m=0.1))
    local = tray.T_world_object.inverse().apply(seg.points)
    # the inside of the wall away from the camera (its back: the camera stands on the +y side)
    assert np.count_nonzero(np.abs(local[:, 1] + 0.5 * TRAY[1]) < 0.002) > 100
    T_nominal = Pose((TRAY_AT[0] + 0.006, TRAY_AT[1] - 0.005, 0.0))
    reg = register_target(seg, TriangleMesh(tray.mesh.vertices, tray.mesh.faces),
                          cam.T_world_camera.position, T_nominal, plane)
    assert reg.T_world_obj.distance_to(tray.T_world_object) < 0.002
    # Its score (0.52) is lower than a closed object's: the template also samples the floor,
    # which the segment drops with the table, and the walls' sides the walls hide.
    assert reg.score > 0.45


def test_a_ball_dropped_into_the_bowl_rests_on_its_inside(world: tuple[int, Target, Target]) -> None:
    c = world[0]
    radius = 0.01
    col = p.createCollisionShape(p.GEOM_SPHERE, radius=radius, physicsClientId=c)
    ball = p.createMultiBody(0.02, col, -1, [BOWL_AT[0] + 0.03, BOWL_AT[1], 0.09], physicsClientId=c)
    try:
        for _ in range(480):
            p.stepSimulation(physicsClientId=c)
        pos = np.asarray(p.getBasePositionAndOrientation(ball, physicsClientId=c)[0])
        # at rest inside the shell: its centre a ball radius in from the sphere of the bowl,
        # held above the table (where it would rest at z = radius)
        centre = np.array([BOWL_AT[0], BOWL_AT[1], BOWL_R])
        assert np.linalg.norm(pos - centre) == pytest.approx(BOWL_R - radius, abs=1e-3)
        assert radius + 1e-4 < pos[2] < 0.02
    finally:
        p.removeBody(ball, physicsClientId=c)
