"""The belief's sphere model for the collision broad phase, built from its PyBullet bodies:
the Panda as spheres, the scene as simple shapes.

:func:`panda_spheres` covers every link's collision hull (the meshes PyBullet
loaded, as PyBullet reports them) with spheres (:mod:`drawbot.planning.spheres`);
:func:`scene_obstacles` bounds every other body of the belief by boxes,
cylinders and balls; :func:`broad_phase` puts them together for one checking
mode (finger opening, held pen, ignored bodies) as a
:class:`~drawbot.planning.broadphase.BroadPhase`. Its "certainly clear" implies
the exact PyBullet check finds no contact; anything else goes to that check.
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
from collections.abc import Collection
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pybullet as p
import trimesh

from drawbot.config.scene import PenSpec
from drawbot.geometry import Pose
from drawbot.pen_model import pen_parts
from drawbot.planning.broadphase import BroadPhase
from drawbot.planning.collision_model import (
    ArmSpheres,
    HeldClearances,
    Obstacles,
    PairTable,
    joint_lever_m,
)
from drawbot.planning.kinematics import SerialChain
from drawbot.planning.spheres import SphereSet, cover_along_axis, cover_convex, radial_extent
from sim.belief_scene import BeliefScene
from sim.bodies import pen_inertial_frame
from sim.model_cache import cached
from sim.panda import ALWAYS_TOUCHING, ARM_JOINTS, FINGER_JOINTS, GRIPPER_LINKS, HAND_LINK, TCP_LINK
from sim.rack import COLLISION_MARGIN

#: Spheres per Panda link (PyBullet link index; -1 is the base, link0).
LINK_SPHERES: dict[int, int] = {-1: 4, 0: 4, 1: 4, 2: 4, 3: 4, 4: 4, 5: 4, 6: 3, 8: 4, 9: 2, 10: 2}
#: Every sphere reaches this far past its hull cell [m]: Bullet's margin around a hull, plus slack.
LINK_MARGIN_M = COLLISION_MARGIN + 0.0005
#: Spacing [m] of the held pen's spheres along its axis, and their margin past the parts.
PEN_SPACING_M = 0.012
PEN_MARGIN_M = COLLISION_MARGIN + 0.0005
#: Added around every obstacle [m]: Bullet's margins, and contacts reported a little early.
OBSTACLE_PAD_M = 0.001
HELD = "held pen"
#: Link pairs two joints apart (or one) that sit a few centimetres from each other in most
#: configurations, closer than their spheres can tell: tested by exact distances tabulated over
#: the joints between them, at this grid step [rad].
TABLE_PAIRS: dict[tuple[int, int], float] = {(1, 3): 0.05, (2, 4): 0.05, (4, 6): 0.05, (4, 8): 0.05,
                                             (5, 8): 0.01}
#: Farther apart than this [m] counts as this far in a table.
TABLE_MAX_M = 0.15
#: Slack [m] for PyBullet's distance queries (GJK) in a table.
TABLE_EPS_M = 0.0005


@dataclass(frozen=True, eq=False)
class PandaSpheres:
    """Spheres of every Panda link in its URDF frame, and the fixed frames that place the gripper.

    links: link index -> spheres (link frame; -1: the base link, fixed in the world);
    T_world_base: (4, 4) the base link's frame; T_l7_hand, T_hand_tcp: (4, 4);
    T_hand_finger0 / finger_axis: each finger's frame at zero opening and its unit sliding
    axis, hand frame; pairs: the link pairs PyBullet tests for self-collision; tables: those
    of them tested by :class:`PairTable` (:data:`TABLE_PAIRS`) rather than by spheres.
    """

    links: dict[int, SphereSet]
    T_world_base: np.ndarray
    T_l7_hand: np.ndarray
    T_hand_tcp: np.ndarray
    T_hand_finger0: dict[int, np.ndarray]
    finger_axis: dict[int, np.ndarray]
    pairs: frozenset[frozenset[int]]
    tables: tuple[PairTable, ...] = ()


@functools.lru_cache(maxsize=32)
def _link_cover(path: str, T_link_mesh: tuple[float, ...], k: int) -> SphereSet:
    m: Any = trimesh.load(path, force="mesh", process=False)
    V = np.asarray(m.vertices, dtype=np.float64)
    return cover_convex(V, k, LINK_MARGIN_M).transformed(np.array(T_link_mesh).reshape(4, 4))


def link_covers(client: int, body: int, links: dict[int, int]) -> list[SphereSet]:
    """:func:`link_cover` of each of ``links`` (link -> number of spheres), from the disk cache
    (:mod:`sim.model_cache`) when an earlier process built them from the same model: the
    plant's culling of a mesh target asks for every arm link's, 2-5 s of CPU to build."""
    key = (_fingerprint(client, body), tuple(links.items()), LINK_MARGIN_M, p.getAPIVersion())
    return cached("link_covers", key, _MODEL_SOURCES,
                  lambda: [link_cover(client, body, link, k) for link, k in links.items()])


def link_cover(client: int, body: int, link: int, k: int) -> SphereSet:
    """``k`` spheres covering a Panda link's collision mesh (grown by :data:`LINK_MARGIN_M`),
    in the link's URDF frame."""
    dyn = p.getDynamicsInfo(body, link, physicsClientId=client)
    shapes = p.getCollisionShapeData(body, link, physicsClientId=client)
    if len(shapes) != 1 or shapes[0][2] != p.GEOM_MESH or tuple(shapes[0][3]) != (1.0, 1.0, 1.0):
        raise ValueError(f"Panda link {link}: expected one unscaled collision mesh, got {shapes}")
    T = (Pose(dyn[3], dyn[4]) @ Pose(shapes[0][5], shapes[0][6])).matrix()
    return _link_cover(shapes[0][4].decode(), tuple(T.reshape(-1).round(12)), k)


def link_hull_vertices(client: int, body: int, link: int) -> np.ndarray:
    """(N, 3) the vertices of ``link``'s collision meshes in its URDF frame."""
    dyn = p.getDynamicsInfo(body, link, physicsClientId=client)
    T_link_inertial = Pose(dyn[3], dyn[4])
    out = []
    for shape in p.getCollisionShapeData(body, link, physicsClientId=client):
        if shape[2] != p.GEOM_MESH:
            raise ValueError(f"link {link}: collision shape type {shape[2]} is not a mesh")
        m: Any = trimesh.load(shape[4].decode(), force="mesh", process=False)
        V = np.asarray(m.vertices, dtype=np.float64) * np.asarray(shape[3])
        out.append((T_link_inertial @ Pose(shape[5], shape[6])).apply(V))
    return np.vstack(out)


_MODELS: dict[tuple, PandaSpheres] = {}
#: The modules whose code builds the sphere model: a change to one builds it again (not from disk).
_MODEL_SOURCES = (Path(__file__), *(Path(inspect.getfile(t)) for t in (SphereSet, PairTable, BroadPhase)))


def _fingerprint(client: int, body: int) -> tuple:
    """What the sphere model depends on: the base pose, every joint and collision shape."""
    joints = tuple(tuple(p.getJointInfo(body, j, physicsClientId=client)[2:17])
                   for j in range(p.getNumJoints(body, physicsClientId=client)))
    shapes = tuple((tuple(p.getCollisionShapeData(body, j, physicsClientId=client)),
                    tuple(p.getDynamicsInfo(body, j, physicsClientId=client)[3:5]))
                   for j in range(-1, p.getNumJoints(body, physicsClientId=client)))
    return (p.getBasePositionAndOrientation(body, physicsClientId=client), joints, shapes)


def panda_spheres(belief: BeliefScene, chain: SerialChain) -> PandaSpheres:
    """The sphere model of the belief's Panda (see :class:`PandaSpheres`); ``chain`` is its arm
    (:func:`sim.panda.panda_chain`). Built once per process for a Panda model and base
    pose (about two seconds); leaves the Panda's state as found."""
    key = _fingerprint(belief.world.client, belief.panda.body)
    if key not in _MODELS:
        settings = (key, LINK_SPHERES, LINK_MARGIN_M, TABLE_PAIRS, TABLE_MAX_M, TABLE_EPS_M, p.getAPIVersion())
        _MODELS[key] = cached("panda_spheres", settings, _MODEL_SOURCES, lambda: _build_panda_spheres(belief, chain))
    return _MODELS[key]


def _build_panda_spheres(belief: BeliefScene, chain: SerialChain) -> PandaSpheres:
    panda, c = belief.panda, belief.world.client
    body = panda.body
    links: dict[int, SphereSet] = {}
    for link, k in LINK_SPHERES.items():
        links[link] = link_cover(c, body, link, k)
    q, fingers = panda.q(), panda.finger_positions()
    try:
        panda.set_q(np.zeros(7))
        panda.set_fingers(0.0)
        hand = panda.link_pose(HAND_LINK)
        T_l7_hand = (panda.link_pose(ARM_JOINTS[-1]).inverse() @ hand).matrix()
        T_hand_tcp = (hand.inverse() @ panda.link_pose(TCP_LINK)).matrix()
        T0 = {f: (hand.inverse() @ panda.link_pose(f)).matrix() for f in FINGER_JOINTS}
        panda.set_fingers(0.04)
        axis = {f: ((hand.inverse() @ panda.link_pose(f)).position - T0[f][:3, 3]) / 0.04 for f in FINGER_JOINTS}
        pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=c)
        dyn = p.getDynamicsInfo(body, -1, physicsClientId=c)
        T_world_base = (Pose(pos, orn) @ Pose(dyn[3], dyn[4]).inverse()).matrix()
        model = PandaSpheres(links, T_world_base, T_l7_hand, T_hand_tcp, T0, axis, _self_pairs(c, body))
        spheres = arm_spheres(model, (0.0, 0.0))
        tables = tuple(_pair_table(belief, chain, spheres, a, b, step) for (a, b), step in TABLE_PAIRS.items()
                       if frozenset((a, b)) in model.pairs)
    finally:
        panda.set_q(q)
        for j, v in zip(FINGER_JOINTS, fingers, strict=True):
            p.resetJointState(body, j, float(v), 0.0, physicsClientId=c)
    return dataclasses.replace(model, tables=tables)


def _pair_table(belief: BeliefScene, chain: SerialChain, spheres: ArmSpheres, a: int, b: int,
                step_rad: float) -> PairTable:
    """Exact distances between links ``a`` < ``b`` over a grid of the joints between them (the
    other joints do not change them), less the most the links can approach within half a step."""
    c, body = belief.world.client, belief.panda.body
    frame_b = b if b in ARM_JOINTS else ARM_JOINTS[-1]
    joints = tuple(range(a + 1, frame_b + 1))
    lower, upper = chain.lower[list(joints)], chain.upper[list(joints)]
    n = tuple(int(np.ceil((hi - lo) / step_rad)) + 1 for lo, hi in zip(lower, upper, strict=True))
    d = np.empty(n)
    for idx in np.ndindex(*n):
        for j, i, lo in zip(joints, idx, lower, strict=True):
            p.resetJointState(body, ARM_JOINTS[j], float(lo + i * step_rad), 0.0, physicsClientId=c)
        cps = p.getClosestPoints(body, body, TABLE_MAX_M, a, b, physicsClientId=c)
        d[idx] = min([TABLE_MAX_M] + [cp[8] for cp in cps])
    slack = sum(joint_lever_m(chain, spheres, link_group(b), j) for j in joints) * 0.5 * step_rad
    return PairTable((link_group(a), link_group(b)), joints, lower.copy(), np.full(len(joints), step_rad),
                     d - slack - TABLE_EPS_M)


def _self_pairs(client: int, body: int) -> frozenset[frozenset[int]]:
    """Link pairs PyBullet tests for self-collision: all but parent-child and ALWAYS_TOUCHING."""
    shaped = [j for j in range(-1, p.getNumJoints(body, physicsClientId=client))
              if p.getCollisionShapeData(body, j, physicsClientId=client)]
    parent = {j: p.getJointInfo(body, j, physicsClientId=client)[16] for j in shaped if j >= 0}
    skip = {frozenset(a) for a in ALWAYS_TOUCHING} | {frozenset((j, pj)) for j, pj in parent.items()}
    return frozenset(frozenset((a, b)) for i, a in enumerate(shaped) for b in shaped[i + 1:]
                     if frozenset((a, b)) not in skip)


def link_group(link: int) -> str:
    return f"link {link}"


@functools.lru_cache(maxsize=16)
def pen_spheres(spec: PenSpec) -> SphereSet:
    """Spheres covering the pen ``spec`` in its pen frame (apex at the origin, +z to the back)."""
    return cover_along_axis(pen_parts(spec), PEN_SPACING_M, PEN_MARGIN_M)


def arm_spheres(model: PandaSpheres, fingers_m: tuple[float, float],
                held: SphereSet | None = None) -> ArmSpheres:
    """The moving spheres for one finger opening (each finger [m]) and an optional held pen
    (its spheres in the TCP frame); hand, fingers and pen ride on link 7's frame."""
    sets: list[tuple[int, str, SphereSet]] = [(j, link_group(j), model.links[j]) for j in ARM_JOINTS]
    T_l7 = {HAND_LINK: model.T_l7_hand}
    for f, d in zip(FINGER_JOINTS, fingers_m, strict=True):
        T = model.T_hand_finger0[f].copy()
        T[:3, 3] += d * model.finger_axis[f]
        T_l7[f] = model.T_l7_hand @ T
    for link, T in T_l7.items():
        sets.append((ARM_JOINTS[-1], link_group(link), model.links[link].transformed(T)))
    if held is not None:
        sets.append((ARM_JOINTS[-1], HELD, held.transformed(model.T_l7_hand @ model.T_hand_tcp)))
    groups = tuple(name for _, name, _ in sets)
    return ArmSpheres(np.vstack([s.centres for _, _, s in sets]), np.concatenate([s.radii for _, _, s in sets]),
                      np.concatenate([np.full(len(s), f) for f, _, s in sets]),
                      np.concatenate([np.full(len(s), g) for g, (_, _, s) in enumerate(sets)]), groups)


def _shape_obstacles(client: int, body: int, link: int, tag: str, acc: dict[str, list]) -> None:
    """Bound one link's collision shapes: boxes, cylinders and spheres as they are, a link of
    boxes only by their common bounding box, anything else by its world AABB."""
    if link < 0:
        pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=client)
    else:
        pos, orn = p.getLinkState(body, link, computeForwardKinematics=True, physicsClientId=client)[:2]
    T_world_inertial = Pose(pos, orn)
    shapes = p.getCollisionShapeData(body, link, physicsClientId=client)
    if not shapes:
        return
    if len(shapes) == 1 and shapes[0][2] in (p.GEOM_CYLINDER, p.GEOM_SPHERE):
        s = shapes[0]
        T = (T_world_inertial @ Pose(s[5], s[6])).matrix()
        if s[2] == p.GEOM_SPHERE:
            acc["ball"].append((T[:3, 3], s[3][0] + OBSTACLE_PAD_M, tag))
        else:
            acc["cyl"].append((T, s[3][1] + OBSTACLE_PAD_M, 0.5 * s[3][0] + OBSTACLE_PAD_M, tag))
        return
    if all(s[2] == p.GEOM_BOX for s in shapes):
        local = Pose(shapes[0][5], shapes[0][6])  # the box children's bounding box, in the first one's frame
        corners = []
        for s in shapes:
            h = 0.5 * np.asarray(s[3])
            signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
            corners.append((local.inverse() @ Pose(s[5], s[6])).apply(signs * h))
        C = np.vstack(corners)
        lo, hi = C.min(axis=0), C.max(axis=0)
        T = (T_world_inertial @ local).matrix()
        T[:3, 3] = T[:3, :3] @ (0.5 * (lo + hi)) + T[:3, 3]
        acc["box"].append((T, 0.5 * (hi - lo) + OBSTACLE_PAD_M, tag))
        return
    lo, hi = (np.asarray(v) for v in p.getAABB(body, link, physicsClientId=client))
    T = np.eye(4)
    T[:3, 3] = 0.5 * (lo + hi)
    acc["box"].append((T, 0.5 * (hi - lo) + OBSTACLE_PAD_M, tag))


def _target_obstacle(belief: BeliefScene, acc: dict[str, list]) -> None:
    """A mesh target by the bounding box of its mesh in its body frame; a primitive as it is."""
    c, body = belief.world.client, belief.target.body_id
    shapes = p.getCollisionShapeData(body, -1, physicsClientId=c)
    if any(s[2] == p.GEOM_MESH for s in shapes):
        pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=c)
        lo, hi = belief.target.mesh.bounds
        T = Pose(pos, orn).matrix()
        T[:3, 3] = T[:3, :3] @ (0.5 * (lo + hi)) + T[:3, 3]
        acc["box"].append((T, 0.5 * (hi - lo) + OBSTACLE_PAD_M, "target"))
    else:
        _shape_obstacles(c, body, -1, "target", acc)


def _pen_obstacle(client: int, body: int, spec: PenSpec, tag: str, acc: dict[str, list]) -> None:
    """A resting pen as the cylinder about its axis that holds all its parts."""
    pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=client)
    T_world_pen = Pose(pos, orn) @ pen_inertial_frame(spec)[0].inverse()
    radius, z0, z1 = radial_extent(pen_parts(spec))
    T = T_world_pen.matrix()
    T[:3, 3] += T[:3, 2] * 0.5 * (z0 + z1)
    acc["cyl"].append((T, radius + COLLISION_MARGIN + OBSTACLE_PAD_M,
                       0.5 * (z1 - z0) + COLLISION_MARGIN + OBSTACLE_PAD_M, tag))


def scene_obstacles(belief: BeliefScene, skip_bodies: Collection[int], model: PandaSpheres) -> Obstacles:
    """Every body of the belief but the robot and ``skip_bodies``, bounded; the robot's base
    link as balls (tag "base"); the table top as a floor (tag "table")."""
    c = belief.world.client
    acc: dict[str, list] = {"box": [], "cyl": [], "ball": []}
    pens = {bid: name for name, bid in belief.pens.items()}
    floor_z = None
    for i in range(p.getNumBodies(physicsClientId=c)):
        body = p.getBodyUniqueId(i, physicsClientId=c)
        if body == belief.panda.body or body in skip_bodies:
            continue
        if body == belief.table and _is_level_box(c, body):
            floor_z = float(p.getAABB(body, -1, physicsClientId=c)[1][2]) + OBSTACLE_PAD_M
        elif body == belief.target.body_id:
            _target_obstacle(belief, acc)
        elif body in pens:
            _pen_obstacle(c, body, belief.pen_specs[pens[body]], f"pen {pens[body]}", acc)
        else:
            tag = "rack" if body == belief.rack.body_id else ("table" if body == belief.table else f"body {body}")
            for link in range(-1, p.getNumJoints(body, physicsClientId=c)):
                _shape_obstacles(c, body, link, tag, acc)
    base = model.links[-1].transformed(model.T_world_base)
    for centre, r in zip(base.centres, base.radii, strict=True):
        acc["ball"].append((centre, r, "base"))
    return _pack(floor_z, acc)


def _is_level_box(client: int, body: int) -> bool:
    shapes = p.getCollisionShapeData(body, -1, physicsClientId=client)
    _, orn = p.getBasePositionAndOrientation(body, physicsClientId=client)
    return (len(shapes) == 1 and shapes[0][2] == p.GEOM_BOX and p.getNumJoints(body, physicsClientId=client) == 0
            and np.allclose(Pose((0, 0, 0), orn).matrix()[:3, :3] @ Pose(shapes[0][5], shapes[0][6]).R, np.eye(3),
                            atol=1e-9))


def _pack(floor_z: float | None, acc: dict[str, list]) -> Obstacles:
    box, cyl, ball = acc["box"], acc["cyl"], acc["ball"]
    return Obstacles(
        floor_z=floor_z, floor_tag="table",
        box_T=np.array([b[0] for b in box]).reshape(-1, 4, 4), box_half=np.array([b[1] for b in box]).reshape(-1, 3),
        box_tags=tuple(b[2] for b in box),
        cyl_T=np.array([b[0] for b in cyl]).reshape(-1, 4, 4), cyl_radius=np.array([b[1] for b in cyl]),
        cyl_half=np.array([b[2] for b in cyl]), cyl_tags=tuple(b[3] for b in cyl),
        ball_centres=np.array([b[0] for b in ball]).reshape(-1, 3), ball_radii=np.array([b[1] for b in ball]),
        ball_tags=tuple(b[2] for b in ball))


def broad_phase(chain: SerialChain, model: PandaSpheres, obstacles: Obstacles, fingers_m: tuple[float, float],
                held: SphereSet | None = None, held_clearances: HeldClearances | None = None,
                arm_table_clearance_m: float = 0.0) -> BroadPhase:
    """The broad phase of one checking mode.

    Every link is tested against every obstacle (the table with ``arm_table_clearance_m`` to
    spare), the base link only where PyBullet tests the pair; link pairs as PyBullet tests them
    (:attr:`PandaSpheres.pairs`); the held pen against every obstacle (with ``held_clearances`` to spare from the target, the table, the
    rack and the other pens) and every link but the gripper's, which hold it."""
    links = {link_group(j): j for j in model.links}
    gap = held_clearances
    arm_links = [j for j in ARM_JOINTS if j in model.links]

    def clearance(group: str, tag: str) -> float | None:
        if tag == "base":
            if group == HELD:
                return 0.0
            return 0.0 if frozenset((links[group], -1)) in model.pairs else None
        if group == HELD and gap is not None:
            if tag == "target":
                return gap.target
            if tag == "table":
                return gap.table
            if tag == "rack" or tag.startswith("pen "):
                return gap.rack
        if tag == "table" and group != HELD:
            return arm_table_clearance_m
        return 0.0

    tabled = {frozenset(t.links) for t in model.tables}
    pairs = [(link_group(a), link_group(b)) for a, b in (tuple(pr) for pr in model.pairs)
             if a >= 0 and b >= 0 and frozenset((link_group(a), link_group(b))) not in tabled]
    if held is not None:
        pairs += [(HELD, link_group(j)) for j in arm_links if j not in GRIPPER_LINKS]
    return BroadPhase(chain, arm_spheres(model, fingers_m, held), obstacles, pairs, clearance, model.tables)


class BroadPhaseCache:
    """The broad phases of one belief, rebuilt when a body they bound has moved.

    ``get`` reads every other body's pose (a few microseconds) to know; the sphere model
    is built once, on first use.
    """

    def __init__(self, belief: BeliefScene, chain: SerialChain) -> None:
        self.belief, self.chain = belief, chain
        self._model: PandaSpheres | None = None
        self._obstacles: dict[tuple, Obstacles] = {}
        self._phases: dict[tuple, BroadPhase] = {}

    @property
    def model(self) -> PandaSpheres:
        if self._model is None:
            self._model = panda_spheres(self.belief, self.chain)
        return self._model

    def _signature(self, skip: frozenset[int]) -> tuple:
        c = self.belief.world.client
        out = []
        for i in range(p.getNumBodies(physicsClientId=c)):
            body = p.getBodyUniqueId(i, physicsClientId=c)
            if body != self.belief.panda.body and body not in skip:
                pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=c)
                out.append((body, pos, orn))
        return tuple(out)

    def get(self, skip_bodies: Collection[int], fingers_m: tuple[float, float],
            held: tuple[PenSpec, Pose] | None = None, held_clearances: HeldClearances | None = None,
            arm_table_clearance_m: float = 0.0) -> BroadPhase:
        """The broad phase ignoring ``skip_bodies``, fingers open ``fingers_m`` (each, [m]), holding
        ``held`` = (pen, T_tcp_pen) or nothing, which keeps ``held_clearances``, the arm keeping
        ``arm_table_clearance_m`` from the table."""
        skip = frozenset(skip_bodies)
        okey = (skip, self._signature(skip))
        obstacles = self._obstacles.get(okey)
        if obstacles is None:
            if len(self._obstacles) > 8:
                self._obstacles.clear()
                self._phases.clear()
            obstacles = self._obstacles[okey] = scene_obstacles(self.belief, skip, self.model)
        hkey = None if held is None else (held[0], held[1].matrix().round(12).tobytes())
        key = (id(obstacles), tuple(round(float(f), 9) for f in fingers_m), hkey, held_clearances,
               arm_table_clearance_m)
        phase = self._phases.get(key)
        if phase is None:
            if len(self._phases) > 64:
                self._phases.clear()
            spheres = None if held is None else pen_spheres(held[0]).transformed(held[1].matrix())
            phase = self._phases[key] = broad_phase(self.chain, self.model, obstacles, fingers_m, spheres,
                                                    held_clearances, arm_table_clearance_m)
        return phase
