"""Scene bodies: table top at z = 0, pens settle upright in the rack, targets rest on the table."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pybullet as p
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from drawbot.config.scene import PenSpec, RackSpec, TargetSpec, default_pens
from drawbot.errors import ConfigError
from drawbot.geometry.pose import Pose
from drawbot.pen_model import pen_mesh
from sim.bodies import (
    BUNNY_HEIGHT,
    TRIMESH_MARGIN_M,
    pen_pose,
    set_pen_pose,
    spawn_pen,
    spawn_rack,
    spawn_table,
    spawn_target,
)

RATE_HZ = 240.0


@pytest.fixture(scope="module")
def client() -> Iterator[int]:
    c = p.connect(p.DIRECT)
    p.setGravity(0, 0, -9.81, physicsClientId=c)
    p.setPhysicsEngineParameter(fixedTimeStep=1 / RATE_HZ, numSolverIterations=150,
                                physicsClientId=c)
    spawn_table(c)
    yield c
    p.disconnect(c)


@pytest.fixture()
def scratch(client: int) -> Iterator[int]:
    """The module client; bodies added by the test are removed afterwards."""
    before = {p.getBodyUniqueId(i, physicsClientId=client)
              for i in range(p.getNumBodies(physicsClientId=client))}
    yield client
    for i in reversed(range(p.getNumBodies(physicsClientId=client))):
        body = p.getBodyUniqueId(i, physicsClientId=client)
        if body not in before:
            p.removeBody(body, physicsClientId=client)


def step(client: int, seconds: float) -> None:
    for _ in range(int(round(seconds * RATE_HZ))):
        p.stepSimulation(physicsClientId=client)


def tilt_deg(T: Pose) -> float:
    return float(np.degrees(np.arccos(np.clip(T.R[2, 2], -1.0, 1.0))))


def top_of_mesh(triangles: np.ndarray, x: float, y: float) -> float:
    """Highest z where the vertical line through (x, y) meets the triangles (M, 3, 3)."""
    a, b, c = triangles[:, 0, :2], triangles[:, 1, :2], triangles[:, 2, :2]
    q = np.array([x, y])

    def cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
        return u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]

    area = cross(b - a, c - a)
    keep = np.abs(area) > 1e-15  # vertical faces do not face the line
    triangles, a, b, c, area = triangles[keep], a[keep], b[keep], c[keep], area[keep]
    w1 = cross(q - a, c - a) / area
    w2 = cross(b - a, q - a) / area
    inside = (w1 >= 0) & (w2 >= 0) & (w1 + w2 <= 1)
    z = (1 - w1 - w2) * triangles[:, 0, 2] + w1 * triangles[:, 1, 2] + w2 * triangles[:, 2, 2]
    return float(z[inside].max())


def test_table_top_is_at_z_zero(client: int) -> None:
    for x, y in [(0.0, 0.0), (0.5, 0.3), (1.0, -0.4)]:
        hit = p.rayTest([x, y, 0.5], [x, y, -0.5], physicsClientId=client)[0]
        assert hit[0] >= 0
        assert hit[3][2] == pytest.approx(0.0, abs=1e-6)


def test_pens_settle_upright_in_the_rack(scratch: int) -> None:
    pens = default_pens()
    rack = spawn_rack(scratch, RackSpec(), len(pens), pens)
    bodies = [spawn_pen(scratch, spec, rack.slot_poses[i]) for i, spec in enumerate(pens)]
    step(scratch, 1.0)
    for spec, body, slot in zip(pens, bodies, rack.slot_poses, strict=True):
        T = pen_pose(scratch, body, spec)
        assert tilt_deg(T) < 2.0, spec.name
        assert T.distance_to(slot) < 0.002, spec.name
        assert slot.position[2] > 0  # the apex hangs in the seat, clear of the table


def test_a_pen_dropped_near_its_slot_finds_the_seat(scratch: int) -> None:
    spec = PenSpec(name="dropped")
    rack = spawn_rack(scratch, RackSpec(position=(0.3, -0.3)), 1, [spec])
    slot = rack.slot_poses[0]
    tilted = Pose(slot.position + [0.001, -0.0008, 0.004], Rotation.from_rotvec(
        [0.01, 0.0, 0.0]).as_quat()) @ Pose((0, 0, 0), slot.quaternion)
    body = spawn_pen(scratch, spec, tilted)
    step(scratch, 1.0)
    T = pen_pose(scratch, body, spec)
    assert tilt_deg(T) < 2.0
    assert T.distance_to(slot) < 0.002


def test_rack_slots_are_spaced_along_the_rack_x(scratch: int) -> None:
    spec = RackSpec(position=(0.3, 0.35), yaw=0.4, slot_spacing=0.05)
    rack = spawn_rack(scratch, spec, 3)
    positions = np.array([T.position for T in rack.slot_poses])
    steps = np.diff(positions, axis=0)
    np.testing.assert_allclose(np.linalg.norm(steps, axis=1), 0.05, atol=1e-12)
    np.testing.assert_allclose(steps[:, :2] / 0.05, [[np.cos(0.4), np.sin(0.4)]] * 2, atol=1e-12)
    np.testing.assert_allclose(positions[1, :2], spec.position, atol=1e-12)
    for T in rack.slot_poses:
        assert tilt_deg(T) < 1e-9


def test_pen_pose_round_trips_set_pen_pose(scratch: int) -> None:
    spec = PenSpec(name="pose")
    body = spawn_pen(scratch, spec, Pose((0.6, 0.2, 0.3)))
    T = Pose((0.41, -0.13, 0.27), Rotation.from_euler("xyz", [0.3, -1.1, 2.0]).as_quat())
    set_pen_pose(scratch, body, spec, T)
    back = pen_pose(scratch, body, spec)
    assert back.distance_to(T) < 1e-6
    assert back.angle_to(T) < 1e-6


def test_pen_has_the_spec_mass_and_a_centre_of_mass_on_its_axis(scratch: int) -> None:
    spec = PenSpec(name="mass", mass=0.02)
    body = spawn_pen(scratch, spec, Pose((0.6, 0.0, 0.3)))
    info = p.getDynamicsInfo(body, -1, physicsClientId=scratch)
    assert info[0] == pytest.approx(0.02)
    com_in_pen = np.asarray(info[3])
    assert 0.4 * spec.length < com_in_pen[2] < 0.7 * spec.length
    assert abs(com_in_pen[0]) < 0.5e-3 and abs(com_in_pen[1]) < 1e-9


def test_a_pen_lying_on_the_table_rests_on_its_nominal_radius(scratch: int) -> None:
    spec = PenSpec(name="lying")
    lying = Pose((0.7, -0.3, 0.02), Rotation.from_euler("xy", [0.5 * np.pi, 0.5 * np.pi]).as_quat())
    body = spawn_pen(scratch, spec, lying)
    step(scratch, 1.0)
    T = pen_pose(scratch, body, spec)
    assert abs(T.R[2, 2]) < 0.2  # still lying
    # The collision shape matches the visual surface: the mesh's lowest point is on the table.
    lowest = T.apply(pen_mesh(spec).vertices)[:, 2].min()
    assert lowest == pytest.approx(0.0, abs=0.5e-3)


@pytest.mark.parametrize("target", [
    TargetSpec(shape="cylinder", radius=0.04, height=0.1),
    TargetSpec(shape="box", size=(0.1, 0.06, 0.04), yaw=0.5),
    TargetSpec(shape="sphere", radius=0.05),
    TargetSpec(shape="bunny", scale=1.0),
], ids=lambda t: t.shape)
def test_targets_rest_on_the_table(scratch: int, target: TargetSpec) -> None:
    t = spawn_target(scratch, target)
    lo, hi = t.mesh.bounds
    assert lo[2] == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(0.5 * (lo[:2] + hi[:2]), 0.0, atol=1e-9)
    world = t.T_world_object.apply(t.mesh.vertices)
    assert world[:, 2].min() == pytest.approx(0.0, abs=1e-9)
    # The collision shape matches the mesh: a ray down through the object hits both alike.
    x, y = target.position[0] + 0.005, target.position[1] - 0.004
    hit = p.rayTest([x, y, 1.0], [x, y, -0.1], physicsClientId=scratch)[0]
    assert hit[0] == t.body_id
    assert hit[3][2] == pytest.approx(top_of_mesh(world[t.mesh.faces], x, y), abs=1e-3)
    assert t.triangle_mesh == (target.shape == "bunny")  # collides as a triangle mesh
    if target.shape == "bunny":
        assert hi[2] == pytest.approx(BUNNY_HEIGHT)
    if target.shape == "cylinder":
        assert hi[2] == pytest.approx(0.1) and hi[0] == pytest.approx(0.04)


def test_a_mesh_file_target_is_scaled_and_stood_on_the_table(scratch: int, tmp_path: Path) -> None:
    path = tmp_path / "block.obj"
    trimesh.creation.box(extents=(0.02, 0.03, 0.04)).export(path)
    t = spawn_target(scratch, TargetSpec(shape="mesh", mesh=str(path), scale=2.0,
                                         position=(0.8, 0.3)))
    lo, hi = t.mesh.bounds
    np.testing.assert_allclose(hi - lo, [0.04, 0.06, 0.08], atol=1e-9)
    p.stepSimulation(physicsClientId=scratch)
    pen = spawn_pen(scratch, PenSpec(name="probe"), Pose((0.8, 0.3, 0.1)))
    step(scratch, 0.5)
    assert p.getContactPoints(pen, t.body_id, physicsClientId=scratch)  # the mesh collides


def test_bad_targets_give_config_errors(scratch: int, tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="no such file"):
        spawn_target(scratch, TargetSpec(shape="mesh", mesh=str(tmp_path / "missing.obj")))
    with pytest.raises(ConfigError, match="needs a file name"):
        spawn_target(scratch, TargetSpec(shape="mesh"))
    with pytest.raises(ConfigError, match="scale must be positive"):
        spawn_target(scratch, TargetSpec(shape="bunny", scale=0.0))


def test_a_tip_on_a_triangle_mesh_target_touches_within_its_small_margin(scratch: int, tmp_path: Path) -> None:
    """Triangle-mesh targets collide with a 0.1 mm margin (PyBullet's default shell is 1 mm):
    a cone resting apex-down on a mesh plate (a ring: not convex) touches it that close to the
    mesh itself."""
    path = tmp_path / "plate.obj"
    trimesh.creation.annulus(r_min=0.02, r_max=0.05, height=0.01, sections=64).export(path)
    t = spawn_target(scratch, TargetSpec(shape="mesh", mesh=str(path), position=(0.8, 0.3)))
    assert t.mesh_collision and t.triangle_mesh and t.margin_m == pytest.approx(TRIMESH_MARGIN_M)
    cone = trimesh.creation.cone(radius=0.004, height=0.016)
    cone.apply_transform(trimesh.transformations.rotation_matrix(np.pi, [1.0, 0.0, 0.0]))  # apex down
    col = p.createCollisionShape(p.GEOM_MESH, vertices=cone.vertices.tolist(), physicsClientId=scratch)
    tip = p.createMultiBody(0.02, col, -1, [0.835, 0.3, 0.03], physicsClientId=scratch)
    step(scratch, 2.0)
    contacts = p.getContactPoints(bodyA=t.body_id, bodyB=tip, physicsClientId=scratch)
    assert contacts
    heights = [cp[5][2] - 0.01 for cp in contacts]  # above the plate's top face
    assert max(abs(h) for h in heights) < 1.5 * TRIMESH_MARGIN_M, heights


def test_a_convex_mesh_file_collides_as_its_hull(scratch: int, tmp_path: Path) -> None:
    """A convex mesh file (a 128-section cylinder) collides as its hull, with PyBullet's hull
    margin and not the triangle mesh's; a ray down through it meets the mesh's top, on that
    margin's shell (which the ink recorder takes off)."""
    path = tmp_path / "cylinder.ply"
    trimesh.creation.cylinder(radius=0.04, height=0.1, sections=128).export(path)
    t = spawn_target(scratch, TargetSpec(shape="mesh", mesh=str(path), position=(0.8, 0.3)))
    assert t.mesh_collision and t.margin_m != pytest.approx(TRIMESH_MARGIN_M)
    hit = p.rayTest([0.81, 0.3, 1.0], [0.81, 0.3, -0.1], physicsClientId=scratch)[0]
    assert hit[0] == t.body_id and hit[3][2] == pytest.approx(0.1 + t.margin_m, abs=1e-5)


@pytest.mark.parametrize("limit", [None, 100], ids=["in memory", "from a file"])
def test_a_triangle_mesh_beyond_pybullets_limits_collides_from_a_file(scratch: int, tmp_path: Path,
                                                                        monkeypatch: pytest.MonkeyPatch,
                                                                        limit: int | None) -> None:
    """A mesh with more vertices than PyBullet takes in memory (here the limit is lowered to 100
    for a torus of 1024 vertices) is handed over as an OBJ file and collides as the same
    surface: a ray down onto it hits the mesh's top there, as the in-memory shape's does."""
    import sim.bodies as bodies

    if limit is not None:
        monkeypatch.setattr(bodies, "PYBULLET_MAX_VERTICES", limit)
    path = tmp_path / "torus.ply"
    trimesh.creation.torus(major_radius=0.04, minor_radius=0.015).export(path)
    t = spawn_target(scratch, TargetSpec(shape="mesh", mesh=str(path), position=(0.7, 0.2)))
    assert t.triangle_mesh and len(t.mesh.vertices) > 100
    x, y = 0.7 + 0.043, 0.2 - 0.004  # over the tube
    hit = p.rayTest([x, y, 1.0], [x, y, -0.1], physicsClientId=scratch)[0]
    assert hit[0] == t.body_id
    world = t.T_world_object.apply(t.mesh.vertices)
    assert hit[3][2] == pytest.approx(top_of_mesh(world[t.mesh.faces], x, y), abs=1e-4)
