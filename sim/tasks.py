"""The four drawing tasks of the paper's Table III, built on a belief world.

Each task is a circle of 72 points mapped onto a surface standing on the
table in front of the robot: (a) the cylinder target's mesh, (b) the bunny's
mesh, (c) a depth-camera capture of the cylinder target, (d) a helmet-like
point cloud (reconstructed into a mesh for the belief's collision checks).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drawbot.config.scene import SceneConfig, TargetSpec
from drawbot.errors import PlanningFailed
from drawbot.geometry import Pose
from drawbot.mapping import DEFAULT_METHOD, map_drawing
from drawbot.planning.penposes import PenPoseSequence, pen_pose_sequence
from drawbot.strokes.model import Drawing
from drawbot.strokes.shapes import circle
from drawbot.surfaces.base import Surface
from drawbot.surfaces.cloud import PointCloudSurface
from drawbot.surfaces.mesh import MeshSurface
from sim.belief import Belief
from sim.bodies import scratch_dir

TASKS = ("a", "b", "c", "d")
TASK_NAMES = {"a": "cylinder mesh", "b": "bunny mesh", "c": "cylinder cloud", "d": "helmet cloud"}
TASK_DIAMETER_M = {"a": 0.040, "b": 0.025, "c": 0.040, "d": 0.040}
HELMET_COLLISION_FACES = 3000


@dataclass
class DrawingTask:
    """A belief world holding the task's target, the surface and the mapped pen poses."""

    name: str
    belief: Belief
    surface: Surface
    T_world_surface: Pose
    strokes: tuple[PenPoseSequence, ...]
    diameter_m: float


def _scene_with(target: TargetSpec) -> SceneConfig:
    return dataclasses.replace(SceneConfig(), target=target)


def _circle_poses(surface: Surface, T_world_surface: Pose, anchor_obj: np.ndarray, diameter_m: float,
                  tilt_rad: float, method: str) -> tuple[PenPoseSequence, ...]:
    drawing = Drawing.single([circle(diameter_m / 2, 72)], name="circle")
    up_obj = T_world_surface.rotation.inv().apply([0.0, 0.0, 1.0])
    mapped = map_drawing(drawing, surface, anchor_obj, up_obj, method=method)
    return tuple(pen_pose_sequence(path, T_world_surface, tilt_rad=tilt_rad) for _, path in mapped.paths())


def build_task(name: str, *, tilt_rad: float = 0.0, method: str = DEFAULT_METHOD, seed: int = 0) -> DrawingTask:
    """One of the tasks a-d (see the module docstring)."""
    if name not in TASKS:
        raise PlanningFailed(f"unknown task {name!r}; known: {', '.join(TASKS)}")
    d = TASK_DIAMETER_M[name]
    if name == "a":
        belief = Belief(_scene_with(TargetSpec()))
        tgt = belief.target
        surface: Surface = MeshSurface(tgt.mesh.vertices, tgt.mesh.faces, name="cylinder_mesh")
        r = belief.scene.target.radius
        anchor = _facing_point(tgt.T_world_object, r, 0.055)
    elif name == "b":
        belief = Belief(_scene_with(TargetSpec(shape="bunny", scale=1.0, position=(0.50, -0.10), yaw=np.pi)))
        tgt = belief.target
        surface = MeshSurface(tgt.mesh.vertices, tgt.mesh.faces, name="bunny_mesh")
        anchor = _bunny_anchor(surface, tgt.T_world_object)
    elif name == "c":
        belief = Belief(_scene_with(TargetSpec()))
        tgt = belief.target
        surface = _captured_top(belief, seed)
        h = belief.scene.target.height
        anchor = np.array([0.0, 0.0, h])
    else:
        surface, T_obj_cloud, mesh_path = _helmet()
        belief = Belief(_scene_with(TargetSpec(shape="mesh", mesh=str(mesh_path), position=(0.52, -0.05))))
        tgt = belief.target
        surface = PointCloudSurface(T_obj_cloud.apply(surface.points_m), name="helmet_cloud",
                                    viewpoint_m=np.array([0.0, 0.0, 1.0]))
        lo, hi = surface.bounds_m
        anchor = surface.project(np.array([[0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), hi[2]]])).points_m[0]
    T_ws = tgt.T_world_object
    strokes = _circle_poses(surface, T_ws, np.asarray(anchor, float), d, tilt_rad, method)
    return DrawingTask(name, belief, surface, T_ws, strokes, d)


def _facing_point(T_world_object: Pose, radius_m: float, z_m: float) -> np.ndarray:
    """The point of a vertical cylinder's side facing the robot base, object frame."""
    to_base = T_world_object.rotation.inv().apply(-T_world_object.position * np.array([1, 1, 0]))
    to_base /= np.linalg.norm(to_base)
    return np.array([radius_m * to_base[0], radius_m * to_base[1], z_m])


def _bunny_anchor(surface: Surface, T_world_object: Pose) -> np.ndarray:
    """A point on the bunny's back, on the side toward the robot."""
    to_base = T_world_object.rotation.inv().apply(-T_world_object.position * np.array([1, 1, 0]))
    to_base /= np.linalg.norm(to_base)
    lo, hi = surface.bounds_m
    probe = np.array([0.0, 0.0, 0.0]) + to_base * 0.02 + np.array([0.0, 0.0, hi[2] * 0.62])
    probe[:2] += 0.5 * (lo[:2] + hi[:2])
    return surface.project(probe[None]).points_m[0]


def _captured_top(belief: Belief, seed: int) -> Surface:
    """The cylinder target seen by the depth camera: its top face, in the object frame."""
    from sim import bodies
    from sim.camera import DepthCamera
    from sim.world import World

    world = World("capture")
    try:
        from sim.camera import load_egl_renderer

        load_egl_renderer(world.client)
        bodies.spawn_table(world.client)
        tgt = bodies.spawn_target(world.client, belief.scene.target)
        cam = DepthCamera(world.client, belief.scene.camera, np.random.default_rng(seed))
        cloud = cam.capture()
    finally:
        world.close()
    local = tgt.T_world_object.inverse().apply(cloud.points)
    h, r = belief.scene.target.height, belief.scene.target.radius
    keep = (local[:, 2] > h - 0.01) & (np.linalg.norm(local[:, :2], axis=1) < r + 0.005)
    pts = local[keep]
    if len(pts) < 200:
        raise PlanningFailed(f"the camera saw only {len(pts)} points of the cylinder's top")
    cam_obj = tgt.T_world_object.inverse().apply(np.asarray(belief.scene.camera.position))
    return PointCloudSurface(pts, name="cylinder_cloud", viewpoint_m=cam_obj)


def _helmet() -> tuple[PointCloudSurface, Pose, Path]:
    """The helmet cloud, the transform that stands it on the table (footprint centred, lowest
    point at z = 0), and a mesh file of it for the belief's collision checks."""
    from drawbot.surfaces.procedural import helmet_cloud

    cloud = helmet_cloud()
    lo, hi = cloud.bounds_m
    T = Pose((-0.5 * (lo[0] + hi[0]), -0.5 * (lo[1] + hi[1]), -lo[2]))
    import open3d as o3d

    mesh = cloud.as_mesh()
    o3 = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(T.apply(mesh.vertices_m)),
                                   o3d.utility.Vector3iVector(np.asarray(mesh.faces, dtype=np.int32)))
    # A collision mesh of a few thousand faces: contacts against 80k faces cost ~20 ms a check.
    o3 = o3.simplify_quadric_decimation(target_number_of_triangles=HELMET_COLLISION_FACES)
    path = scratch_dir("drawbot-helmet-") / "helmet.obj"
    lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in np.asarray(o3.vertices)]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in np.asarray(o3.triangles)]
    path.write_text("\n".join(lines) + "\n")
    return cloud, T, path
