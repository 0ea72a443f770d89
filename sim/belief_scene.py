"""The belief's bodies and their state: what the robot believes the scene holds.

Built from estimates, never from the plant's ground truth: pens where
perception (or the rack prior) put them, the target where it was detected, the
held pen attached at the *assumed* grasp. :class:`BeliefScene` keeps those
bodies in a DIRECT client of its own and moves them; the checks and the IK
that read them live in :mod:`sim.collision`, :mod:`sim.scene_checks` and
:mod:`sim.ik`, and :class:`sim.belief.Belief` puts them together.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pybullet as p

from drawbot.config.scene import SceneConfig
from drawbot.errors import PlanningFailed
from drawbot.geometry import Pose
from drawbot.pen_model import TriangleMesh
from sim import bodies
from sim.model_cache import cached
from sim.panda import GRIPPER_LINKS, HAND_LINK, Panda
from sim.world import World


@dataclass(frozen=True)
class Attachment:
    """The held pen as the belief assumes it: T_tcp_pen."""

    pen: str
    T_tcp_pen: Pose


class BeliefScene:
    """The bodies of the robot's planning scene (a DIRECT client of its own): table, rack,
    pens at their estimates, target, the Panda with self-collision, the held pen."""

    def __init__(self, scene: SceneConfig, gui: bool = False) -> None:
        self.scene = scene
        self.world = World("belief", gui=gui)
        c = self.world.client
        self.table = bodies.spawn_table(c)
        self.rack = bodies.spawn_rack(c, scene.rack, len(scene.pens), scene.pens)
        self.pen_specs = {spec.name: spec for spec in scene.pens}
        self.pens: dict[str, int] = {}
        self.pen_estimates: dict[str, Pose] = {}
        for i, spec in enumerate(scene.pens):
            T = self.rack.slot_poses[i]
            self.pens[spec.name] = bodies.spawn_pen(c, spec, T)
            self.pen_estimates[spec.name] = T
        self.target = bodies.spawn_target(c, scene.target, edge_normals=False)
        self.panda = Panda(c, self_collision=True)
        self.attachment: Attachment | None = None
        self._target_estimate: Pose | None = None

    # ---- scene updates -------------------------------------------------
    def slot_pose(self, pen: str) -> Pose:
        """The rack slot pose assigned to ``pen`` (the pen frame standing in it)."""
        names = [s.name for s in self.scene.pens]
        if pen not in names:
            raise PlanningFailed(f"unknown pen '{pen}' (known: {', '.join(names)})")
        return self.rack.slot_poses[names.index(pen)]

    def require_pen(self, pen: str) -> None:
        """PlanningFailed naming the known pens unless ``pen`` is one of them."""
        if pen not in self.pens:
            raise PlanningFailed(f"unknown pen '{pen}' (known: {', '.join(self.pens)})")

    def set_pen_estimate(self, pen: str, T_world_pen: Pose) -> None:
        self.require_pen(pen)
        self.pen_estimates[pen] = T_world_pen
        bodies.set_pen_pose(self.world.client, self.pens[pen], self.pen_specs[pen], T_world_pen)

    def attach(self, pen: str, T_tcp_pen: Pose) -> None:
        """The robot now holds ``pen`` at the assumed grasp ``T_tcp_pen``."""
        self.require_pen(pen)
        self.attachment = Attachment(pen, T_tcp_pen)
        for link in GRIPPER_LINKS:
            p.setCollisionFilterPair(self.panda.body, self.pens[pen], link, -1, 0,
                                     physicsClientId=self.world.client)
        self._update_attached()

    def update_attachment(self, T_tcp_pen: Pose) -> None:
        """Correct the assumed in-hand pose (after in-hand estimation)."""
        if self.attachment is None:
            raise PlanningFailed("no pen is attached")
        self.attachment = Attachment(self.attachment.pen, T_tcp_pen)
        self._update_attached()

    def detach(self, T_world_pen: Pose | None = None) -> None:
        """The robot let go of its pen; it now rests at ``T_world_pen`` (default: where it is)."""
        if self.attachment is None:
            return
        pen = self.attachment.pen
        T = T_world_pen or (self.panda.tcp_pose() @ self.attachment.T_tcp_pen)
        self.attachment = None
        for link in GRIPPER_LINKS:
            p.setCollisionFilterPair(self.panda.body, self.pens[pen], link, -1, 1,
                                     physicsClientId=self.world.client)
        self.set_pen_estimate(pen, T)

    def _update_attached(self) -> None:
        if self.attachment is None:
            return
        a = self.attachment
        T = self.panda.tcp_pose() @ a.T_tcp_pen
        bodies.set_pen_pose(self.world.client, self.pens[a.pen], self.pen_specs[a.pen], T)

    def set_gripper(self, per_finger_m: float) -> None:
        """The finger opening collision checks assume (each finger, [m])."""
        self.panda.set_fingers(per_finger_m)

    def set_q(self, q: npt.ArrayLike) -> None:
        """The arm at ``q`` (7,) [rad], the held pen with it."""
        self.panda.set_q(q)
        self._update_attached()

    def hand_tcp(self) -> Pose:
        """T_hand_tcp: the TCP in the hand link's frame (a constant of the gripper)."""
        return self.panda.link_pose(HAND_LINK).inverse() @ self.panda.tcp_pose()

    def fk(self, q: npt.ArrayLike) -> Pose:
        """T_world_tcp at ``q`` (7,) [rad] (the arm is left there; the held pen is not moved)."""
        self.panda.set_q(q)
        return self.panda.tcp_pose()

    # ---- names -----------------------------------------------------------
    def link_name(self, body: int, link: int) -> str:
        """The URDF name of ``link`` of ``body`` (-1: its base)."""
        if link < 0:
            return p.getBodyInfo(body, physicsClientId=self.world.client)[0].decode()
        return p.getJointInfo(body, link, physicsClientId=self.world.client)[12].decode()

    def body_name(self, body: int, link: int) -> str:
        """What a contact's other side is called in a reason: a Panda link, "table", "rack",
        "target", "pen 'red'"."""
        if body == self.panda.body:
            return self.link_name(body, link)
        if body == self.table:
            return "table"
        if body == self.rack.body_id:
            return "rack"
        if body == self.target.body_id:
            return "target"
        for name, bid in self.pens.items():
            if bid == body:
                return f"pen '{name}'"
        return f"body {body}"

    def close(self) -> None:
        self.world.close()

    # ---- perception support -------------------------------------------------
    def set_target_estimate(self, T_world_object: Pose) -> None:
        """Move the belief's target to where perception found it (object frame as in the scene)."""
        self._target_estimate = T_world_object
        p.resetBasePositionAndOrientation(self.target.body_id, *T_world_object.as_tuple(),
                                          physicsClientId=self.world.client)

    def set_target_surface(self, vertices_world: npt.ArrayLike, faces: npt.ArrayLike) -> None:
        """Replace the believed target by a scanned surface (world-frame triangle mesh): it
        becomes the obstacle collision checks see and the surface drawings are mapped onto."""
        c = self.world.client
        mesh = TriangleMesh(np.asarray(vertices_world, dtype=float), np.asarray(faces, dtype=int))
        col = p.createCollisionShape(p.GEOM_MESH, vertices=mesh.vertices.tolist(),
                                     indices=mesh.faces.reshape(-1).tolist(),
                                     flags=p.GEOM_FORCE_CONCAVE_TRIMESH, physicsClientId=c)
        body = p.createMultiBody(0.0, col, -1, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0], physicsClientId=c)
        old = self.target.body_id
        p.removeBody(old, physicsClientId=c)
        self.target = bodies.Target(body_id=body, mesh=mesh, T_world_object=Pose(), mesh_collision=True)
        self._target_estimate = Pose()

    def target_pose(self) -> Pose:
        """T_world_object of the target: the last estimate, else the scene's nominal pose."""
        estimate = self._target_estimate
        return estimate if estimate is not None else self.target.T_world_object

    def link_meshes(self, links: tuple[int, ...] = GRIPPER_LINKS[:3]) -> list[TriangleMesh]:
        """World-frame visual meshes of the robot's ``links`` at the current belief q (default:
        hand and fingers) — what a camera sees of them, to remove the robot's own points."""
        c = self.world.client
        meshes: list[TriangleMesh] = []
        for shape in p.getVisualShapeData(self.panda.body, physicsClientId=c):
            link, geom, scale, path = shape[1], shape[2], shape[3], shape[4].decode()
            if link not in links or geom != p.GEOM_MESH:
                continue
            local = _visual_mesh(path, tuple(float(s) for s in scale))
            meshes.append(local.transformed(self.panda.link_pose(link) @ Pose(shape[5], shape[6])))
        return meshes


@functools.lru_cache(maxsize=16)
def _visual_mesh(path: str, scale: tuple[float, float, float]) -> TriangleMesh:
    """The mesh file at ``path`` scaled by ``scale``; parsed once per mesh file and kept in the
    disk cache (:mod:`sim.model_cache`): trimesh took 1.4 s of CPU for the Panda's eight visual
    OBJ files, which every run and bench process read again."""
    import trimesh

    def parse() -> tuple[np.ndarray, np.ndarray]:
        m: Any = trimesh.load(path, force="mesh", process=False)
        return np.asarray(m.vertices, dtype=np.float64), np.asarray(m.faces)

    vertices, faces = cached("visual_mesh", (path, trimesh.__version__), (Path(path),), parse)
    return TriangleMesh(vertices * np.asarray(scale), faces)
