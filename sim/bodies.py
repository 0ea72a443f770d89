"""Static and dynamic bodies of the drawing scene: table, pen rack, pens, target object.

The rack lives in :mod:`sim.rack` and is re-exported here.

World frame: origin at the robot base, z up, table top at z = 0. Every function
takes an explicit pybullet client id. Lengths in m, masses in kg.
"""

from __future__ import annotations

import atexit
import functools
import hashlib
import logging
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet as p
import pybullet_data
import trimesh
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

from drawbot.config.layout import TABLE_CENTRE_X_M, TABLE_SIZE_M
from drawbot.config.scene import PenSpec, TargetSpec
from drawbot.errors import ConfigError
from drawbot.geometry.pose import Pose
from drawbot.pen_model import CollisionPart, TriangleMesh, pen_mesh, pen_parts
from drawbot.surfaces.targets import BUNNY_HEIGHT, target_mesh
from sim.rack import Rack, seat_depth, spawn_rack, yaw_pose

__all__ = [
    "BUNNY_HEIGHT", "Rack", "Target", "pen_inertial_frame", "pen_pose", "seat_depth",
    "set_pen_pose", "spawn_pen", "spawn_rack", "spawn_table", "spawn_target", "wake",
]

log = logging.getLogger(__name__)

#: Table top size (x, y) [m] and the x of its centre: the robot base sits 0.25 m from the -x edge.
TABLE_SIZE = TABLE_SIZE_M
TABLE_CENTRE_X = TABLE_CENTRE_X_M
_TABLE_URDF_TOP = 0.625  # top of table/table.urdf above its base frame

#: pybullet_data's folder (the Panda, the table, meshes), and its Stanford bunny (``shape: bunny``).
PYBULLET_DATA = Path(pybullet_data.getDataPath())
BUNNY_FILE = PYBULLET_DATA / "bunny.obj"
#: Collision margin of triangle-mesh targets [m]. PyBullet's default of 1 mm puts the contact
#: on a 1 mm shell around every triangle; where the bunny's faces fold, the tip's contact
#: jumped 1-2 mm ahead of the apex onto the next face's shell (see ``spawn_target``).
TRIMESH_MARGIN_M = 1e-4
#: A convex mesh file with at most this many vertices collides as its hull, which is exact and
#: touches more smoothly than a triangle mesh: a 30 mm circle on a 128-section PLY cylinder
#: (R 40 mm) was inked 100 % with 100 % of the force in band as a hull, 99.0 % and 80.5 % as a
#: triangle mesh (the primitive cylinder: 100 %, 99.8 %). A hull's contact visits every vertex:
#: the helmet drew at 9.1x real time with 385, 6.4x with 6,145.
HULL_MAX_VERTICES = 6200
#: The most vertices and triangle indices PyBullet takes in memory (``createCollisionShape(...,
#: vertices=, indices=)``; measured: one more of either fails with "createCollisionShape
#: failed"). A larger mesh (a scan of 175 k faces or more) is read from a file instead.
PYBULLET_MAX_VERTICES = 131072
PYBULLET_MAX_INDICES = 524288
_MESH_DIR: Path | None = None


@dataclass(frozen=True, eq=False)
class Target:
    """The object to draw on: ``mesh`` in the object frame, ``T_world_object`` its pose.

    The object frame has its origin at the centre of the footprint on the table
    (z = 0 at the lowest point), z up, yawed by the spec's ``yaw``.
    """

    body_id: int
    mesh: TriangleMesh
    T_world_object: Pose
    #: collides as a mesh (triangle mesh or convex hull), whose contacts PyBullet reports on a
    #: shell ``margin_m`` outside it; primitives (cylinder, box, sphere) are exact
    mesh_collision: bool = False
    #: the collision margin of a mesh target [m] (PyBullet's default is 1 mm)
    margin_m: float = 0.001
    #: collides as a concave triangle mesh (not a convex hull): see :mod:`sim.contact_surface`
    triangle_mesh: bool = False


def spawn_table(client: int) -> int:
    """pybullet_data's table, top at z = 0, spanning x ∈ [-0.25, 1.25], y ∈ [-0.5, 0.5] [m]."""
    return p.loadURDF(
        str(Path(pybullet_data.getDataPath()) / "table" / "table.urdf"),
        basePosition=[TABLE_CENTRE_X, 0.0, -_TABLE_URDF_TOP],
        useFixedBase=True,
        physicsClientId=client,
    )


def scratch_dir(prefix: str) -> Path:
    """A new temporary directory that is removed when the process exits (the simulator reads
    the mesh files it holds while loading bodies, never later)."""
    path = Path(tempfile.mkdtemp(prefix=prefix))
    atexit.register(shutil.rmtree, path, ignore_errors=True)
    return path


def _cache_dir() -> Path:
    global _MESH_DIR
    if _MESH_DIR is None:
        _MESH_DIR = scratch_dir("drawbot-meshes-")
    return _MESH_DIR


def _write_obj(lines: list[str]) -> str:
    """Write OBJ ``lines`` to the per-process cache (named by content); returns the path."""
    text = "\n".join(lines) + "\n"
    path = _cache_dir() / f"{hashlib.sha1(text.encode()).hexdigest()[:20]}.obj"
    if not path.exists():
        tmp = path.with_suffix(".tmp")
        tmp.write_text(text)
        tmp.replace(path)
    return str(path)


def _hull_file(vertices: np.ndarray) -> str:
    """An OBJ file of the convex hull of ``vertices`` (K, 3)."""
    hull = ConvexHull(vertices)
    lines = [f"v {x:.9f} {y:.9f} {z:.9f}" for x, y, z in np.asarray(vertices).tolist()]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in hull.simplices.tolist()]
    return _write_obj(lines)


def _mesh_file(vertices: np.ndarray, faces: np.ndarray, normals: np.ndarray) -> str:
    """An OBJ file with per-vertex ``normals``: pybullet's EGL renderer only draws meshes
    loaded from files (in-memory ``vertices=`` visuals come out empty). Python floats and ints
    format as numpy's scalars do, five times faster (a 128 k-face mesh: 8 s)."""
    lines = [f"v {x:.9f} {y:.9f} {z:.9f}" for x, y, z in np.asarray(vertices).tolist()]
    lines += [f"vn {x:.6f} {y:.6f} {z:.6f}" for x, y, z in np.asarray(normals).tolist()]
    lines += [f"f {a}//{a} {b}//{b} {c}//{c}" for a, b, c in (np.asarray(faces) + 1).tolist()]
    return _write_obj(lines)


def _compound(client: int, parts: list[CollisionPart]) -> int:
    kinds = {"cylinder": p.GEOM_CYLINDER, "box": p.GEOM_BOX, "hull": p.GEOM_MESH}
    return p.createCollisionShapeArray(
        [kinds[part.kind] for part in parts],
        radii=[part.radius for part in parts],
        halfExtents=[list(part.half_extents) for part in parts],
        lengths=[part.length for part in parts],
        fileNames=[_hull_file(part.vertices) if part.vertices is not None else ""
                   for part in parts],
        meshScales=[[1.0, 1.0, 1.0]] * len(parts),
        collisionFramePositions=[part.T_pen_part.position.tolist() for part in parts],
        collisionFrameOrientations=[part.T_pen_part.quaternion.tolist() for part in parts],
        physicsClientId=client,
    )


def _flat_visual(client: int, mesh: TriangleMesh, colour: tuple[float, ...]) -> int:
    """A visual shape of ``mesh`` with one normal per face (sharp edges render sharp)."""
    tri = mesh.vertices[mesh.faces].reshape(-1, 3)
    normals = np.repeat(mesh.face_normals, 3, axis=0)
    path = _mesh_file(tri, np.arange(len(tri)).reshape(-1, 3), normals)
    return p.createVisualShape(p.GEOM_MESH, fileName=path, meshScale=[1.0, 1.0, 1.0],
                               rgbaColor=list(colour), physicsClientId=client)


@functools.lru_cache(maxsize=64)
def pen_inertial_frame(spec: PenSpec) -> tuple[Pose, np.ndarray]:
    """T_pen_com (centre of mass, principal axes) and the principal moments (3,) [kg·m²].

    Uniform density over the pen mesh. Each principal axis is the one nearest
    to the pen axis of the same index, with a non-negative component along it.
    """
    com, inertia = pen_mesh(spec).mass_properties(spec.mass)
    moments, axes = np.linalg.eigh(inertia)
    nearest = np.abs(axes).argmax(axis=0)
    if len(set(nearest.tolist())) == 3:
        order = np.argsort(nearest)
        moments, axes = moments[order], axes[:, order]
    axes = axes * np.where(np.diag(axes) < 0, -1.0, 1.0)[None, :]
    if np.linalg.det(axes) < 0:
        axes[:, 2] *= -1
    return Pose.from_rotation(com, Rotation.from_matrix(axes)), moments


def spawn_pen(client: int, spec: PenSpec, T_world_pen: Pose, allow_sleep: bool = True) -> int:
    """A dynamic pen: visual = :func:`pen_mesh`, collision = compound of :func:`pen_parts`.

    The body's base frame is its centre-of-mass frame; use :func:`pen_pose` and
    :func:`set_pen_pose` to read and write T_world_pen. With ``allow_sleep`` the
    pen may deactivate once at rest (a pen in the rack then costs no solver
    time and cannot creep); contact with a moving body, a constraint to one,
    :func:`set_pen_pose` or :func:`wake` wake it.
    """
    T_pen_com, moments = pen_inertial_frame(spec)
    col = _compound(client, pen_parts(spec))
    vis = _flat_visual(client, pen_mesh(spec), spec.colour)
    body = p.createMultiBody(spec.mass, col, vis, *T_world_pen.as_tuple(),
                             baseInertialFramePosition=T_pen_com.position.tolist(),
                             baseInertialFrameOrientation=T_pen_com.quaternion.tolist(),
                             physicsClientId=client)
    p.changeDynamics(body, -1, lateralFriction=spec.lateral_friction, spinningFriction=1e-4,
                     rollingFriction=1e-5, localInertiaDiagonal=moments.tolist(),
                     physicsClientId=client)
    if allow_sleep:
        p.changeDynamics(body, -1, activationState=p.ACTIVATION_STATE_ENABLE_SLEEPING,
                         physicsClientId=client)
    set_pen_pose(client, body, spec, T_world_pen)
    return body


def wake(client: int, body_id: int) -> None:
    """Wake a sleeping body so the next step simulates it."""
    p.changeDynamics(body_id, -1, activationState=p.ACTIVATION_STATE_WAKE_UP,
                     physicsClientId=client)


def pen_pose(client: int, body_id: int, spec: PenSpec) -> Pose:
    """T_world_pen (apex frame) of a pen body spawned by :func:`spawn_pen`."""
    pos, quat = p.getBasePositionAndOrientation(body_id, physicsClientId=client)
    T_pen_com, _ = pen_inertial_frame(spec)
    return Pose(pos, quat) @ T_pen_com.inverse()


def set_pen_pose(client: int, body_id: int, spec: PenSpec, T_world_pen: Pose) -> None:
    """Teleport the pen so its apex frame is ``T_world_pen``; velocities are zeroed."""
    T_pen_com, _ = pen_inertial_frame(spec)
    p.resetBasePositionAndOrientation(body_id, *(T_world_pen @ T_pen_com).as_tuple(),
                                      physicsClientId=client)
    p.resetBaseVelocity(body_id, [0, 0, 0], [0, 0, 0], physicsClientId=client)
    wake(client, body_id)


def spawn_target(client: int, spec: TargetSpec, edge_normals: bool = True) -> Target:
    """A static target resting on the table at ``spec.position`` turned by ``spec.yaw``.

    Cylinder (axis vertical), box and sphere collide as exact primitives, the helmet and
    a convex mesh file (up to :data:`HULL_MAX_VERTICES`) as their hull; the bunny and other
    mesh files as a static concave triangle mesh (an open one too: a triangle collides from
    either side). The visual is always ``Target.mesh``, seen from both sides when it is
    open, so what the camera sees is the ground-truth surface.

    ``edge_normals``: a triangle mesh gets Bullet's internal-edge data, which turns the contact
    normals of a tip sliding over an edge between faces to the faces' (the plant needs it). A
    world that asks only distances and penetrations, as the belief does, goes without: the
    data change no distance, and building them took 17 s for a 128 k-face mesh of slivers
    (a CAD export of a cylinder) against 0.9 s without.
    """
    if spec.scale <= 0:
        raise ConfigError(f"target.scale must be positive, got {spec.scale}")
    mesh = target_mesh(spec, BUNNY_FILE)
    T_world_object = yaw_pose(spec.position[0], spec.position[1], 0.0, spec.yaw)
    lo, hi = mesh.bounds
    hull = spec.shape == "helmet" or (spec.shape == "mesh" and _convex_within(mesh, HULL_MAX_VERTICES))
    if spec.shape == "cylinder" and spec.lying:
        col = p.createCollisionShape(p.GEOM_CYLINDER, radius=spec.radius, height=spec.height,
                                     collisionFramePosition=[0, 0, spec.radius],
                                     collisionFrameOrientation=p.getQuaternionFromEuler([0.0, np.pi / 2, 0.0]),
                                     physicsClientId=client)
    elif spec.shape == "cylinder":
        col = p.createCollisionShape(p.GEOM_CYLINDER, radius=spec.radius, height=spec.height,
                                     collisionFramePosition=[0, 0, 0.5 * spec.height],
                                     physicsClientId=client)
    elif spec.shape == "box":
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=[0.5 * s for s in spec.size],
                                     collisionFramePosition=[0, 0, 0.5 * spec.size[2]],
                                     physicsClientId=client)
    elif spec.shape == "sphere":
        col = p.createCollisionShape(p.GEOM_SPHERE, radius=spec.radius,
                                     collisionFramePosition=[0, 0, spec.radius],
                                     physicsClientId=client)
    elif hull:  # convex: its hull is exact, and contacts are smoother than a trimesh's
        col = p.createCollisionShape(p.GEOM_MESH, vertices=mesh.vertices.tolist(), physicsClientId=client)
    else:
        # Internal-edge filtering: without it a tip sliding over the triangle mesh is knocked
        # by the edges between triangles (contact normals of the edge, not the face).
        col = _triangle_mesh_shape(client, mesh, edge_normals)
    vis = _smooth_visual(client, mesh, spec.colour)
    body = p.createMultiBody(0.0, col, vis, *T_world_object.as_tuple(), physicsClientId=client)
    p.changeDynamics(body, -1, lateralFriction=spec.lateral_friction, physicsClientId=client)
    mesh_collision = spec.shape not in ("cylinder", "box", "sphere")
    triangle_mesh = mesh_collision and not hull  # the triangle mesh of the last branch
    if triangle_mesh:
        p.changeDynamics(body, -1, collisionMargin=TRIMESH_MARGIN_M, physicsClientId=client)
    margin = float(p.getDynamicsInfo(body, -1, physicsClientId=client)[-1])
    log.debug("target %s: %d faces, height %.4f m", spec.shape, len(mesh.faces), hi[2] - lo[2])
    return Target(body_id=body, mesh=mesh, T_world_object=T_world_object,
                  mesh_collision=mesh_collision, margin_m=margin, triangle_mesh=triangle_mesh)


def _triangle_mesh_shape(client: int, mesh: TriangleMesh, edge_normals: bool) -> int:
    """A static concave collision shape of ``mesh``'s triangles, with Bullet's internal-edge data
    when ``edge_normals`` (see :func:`spawn_target`); handed over in memory, or as an OBJ file
    when it exceeds what PyBullet takes so (:data:`PYBULLET_MAX_VERTICES`)."""
    flags = p.GEOM_FORCE_CONCAVE_TRIMESH | (p.GEOM_CONCAVE_INTERNAL_EDGE if edge_normals else 0)
    if len(mesh.vertices) <= PYBULLET_MAX_VERTICES and mesh.faces.size <= PYBULLET_MAX_INDICES:
        return int(p.createCollisionShape(p.GEOM_MESH, vertices=mesh.vertices.tolist(),
                                          indices=mesh.faces.reshape(-1).tolist(), flags=flags,
                                          physicsClientId=client))
    return int(p.createCollisionShape(p.GEOM_MESH, fileName=_visual_file(mesh), flags=flags,
                                      physicsClientId=client))


def _convex_within(mesh: TriangleMesh, max_vertices: int) -> bool:
    """Whether ``mesh`` is closed and convex with at most ``max_vertices`` vertices."""
    if len(mesh.vertices) > max_vertices or not mesh.is_closed:
        return False
    return bool(trimesh.Trimesh(mesh.vertices, mesh.faces, process=False).is_convex)


def _smooth_visual(client: int, mesh: TriangleMesh, colour: tuple[float, ...]) -> int:
    """A visual shape of ``mesh``: smooth vertex normals, faces sharper than 45° kept sharp
    (:func:`_visual_file`)."""
    path = _visual_file(mesh)
    if not Path(path).exists():  # its folder was cleared: write it again
        _visual_file.cache_clear()
        path = _visual_file(mesh)
    return p.createVisualShape(p.GEOM_MESH, fileName=path, meshScale=[1.0, 1.0, 1.0],
                               rgbaColor=list(colour), physicsClientId=client)


@functools.lru_cache(maxsize=8)
def _visual_file(mesh: TriangleMesh) -> str:
    """The OBJ file of ``mesh``'s visual, made once per mesh (the plant and the belief show the
    same mesh object; a 128 k-face mesh took 5 s to shade and write).

    PyBullet draws a face from its front only (EGL and TinyRenderer alike: the depth camera saw
    no point of a bowl open at the top whose normals face out), so an open mesh gets a second,
    reversed copy of its faces with the normals turned: it is seen from both sides."""
    tm = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    sm = trimesh.graph.smooth_shade(tm, angle=np.radians(45.0))
    v, f, n = np.asarray(sm.vertices), np.asarray(sm.faces), np.asarray(sm.vertex_normals)
    if not mesh.is_closed:
        v, f, n = np.vstack([v, v]), np.vstack([f, f[:, ::-1] + len(v)]), np.vstack([n, -n])
    return _mesh_file(v, f, n)
