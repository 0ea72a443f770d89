"""The belief world: the planning scene the robot believes in.

Built from estimates, never from the plant's ground truth: pens where
perception (or the rack prior) put them, the target where it was detected, the
held pen attached at the *assumed* grasp. IK, forward kinematics and collision
checks run here. Planners get it as callables (``is_valid(q)``, ``ik(pose)``).
"""

from __future__ import annotations


import functools
import logging
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
import pybullet as p

from drawbot.config.scene import SceneConfig
from drawbot.errors import PlanningFailed
from drawbot.geometry import Pose
from drawbot.geometry.rotation import rotvec_between
from drawbot.pen_model import TriangleMesh
from sim import bodies
from sim.panda import ARM_JOINTS, GRIPPER_LINKS, HAND_LINK, HOME_Q, TCP_LINK, Panda
from sim.world import World

if TYPE_CHECKING:
    from sim.broadphase import BroadPhaseCache

log = logging.getLogger(__name__)

TABLE_CLEARANCE_M = 0.006  # the held pen keeps this far from the table (a seated pen's apex is 10 mm up)
TARGET_CLEARANCE_M = 0.003


@dataclass(frozen=True)
class Attachment:
    """The held pen as the belief assumes it: T_tcp_pen."""

    pen: str
    T_tcp_pen: Pose


class Belief:
    """The robot's planning scene (a DIRECT client of its own)."""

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
        self.target = bodies.spawn_target(c, scene.target)
        self.panda = Panda(c, self_collision=True)
        self.attachment: Attachment | None = None
        self._dls_cache: tuple[np.ndarray, np.ndarray] | None = None  # ik_track_pose: (q, pseudo-inverse)
        self.obstacles = [self.table, self.rack.body_id, self.target.body_id]
        self._ik_rng = np.random.default_rng(0)
        self._broad: BroadPhaseCache | None = None  # built on the first segment check

    # ---- scene updates -------------------------------------------------
    def slot_pose(self, pen: str) -> Pose:
        """The rack slot pose assigned to ``pen`` (the pen frame standing in it)."""
        names = [s.name for s in self.scene.pens]
        if pen not in names:
            raise PlanningFailed(f"unknown pen '{pen}' (known: {', '.join(names)})")
        return self.rack.slot_poses[names.index(pen)]

    def set_pen_estimate(self, pen: str, T_world_pen: Pose) -> None:
        self._require_pen(pen)
        self.pen_estimates[pen] = T_world_pen
        bodies.set_pen_pose(self.world.client, self.pens[pen], self.pen_specs[pen], T_world_pen)

    def attach(self, pen: str, T_tcp_pen: Pose) -> None:
        """The robot now holds ``pen`` at the assumed grasp ``T_tcp_pen``."""
        self._require_pen(pen)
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

    def _require_pen(self, pen: str) -> None:
        if pen not in self.pens:
            raise PlanningFailed(f"unknown pen '{pen}' (known: {', '.join(self.pens)})")

    def _update_attached(self) -> None:
        if self.attachment is None:
            return
        a = self.attachment
        T = self.panda.tcp_pose() @ a.T_tcp_pen
        bodies.set_pen_pose(self.world.client, self.pens[a.pen], self.pen_specs[a.pen], T)

    def set_gripper(self, per_finger_m: float) -> None:
        """The finger opening collision checks assume (each finger, [m])."""
        self.panda.set_fingers(per_finger_m)

    # ---- kinematics ------------------------------------------------------
    def set_q(self, q: npt.ArrayLike) -> None:
        self.panda.set_q(q)
        self._update_attached()

    def hand_tcp(self) -> Pose:
        """T_hand_tcp: the TCP in the hand link's frame (a constant of the gripper)."""
        return self.panda.link_pose(HAND_LINK).inverse() @ self.panda.tcp_pose()

    def fk(self, q: npt.ArrayLike) -> Pose:
        """T_world_tcp at ``q`` (7,) [rad]."""
        self.panda.set_q(q)
        return self.panda.tcp_pose()

    def ik(self, T_world_tcp: Pose, seed: npt.ArrayLike, *, tol_m: float = 2e-4,
           tol_rad: float = 2e-3, restarts: int = 12) -> np.ndarray:
        """Joint configuration (7,) placing the TCP at ``T_world_tcp``, near ``seed``.

        PyBullet's damped-least-squares IK from the seed, refined by re-solving
        from its own answer until FK agrees within ``tol_m`` / ``tol_rad``;
        random restarts when the seed's branch fails or leaves the joint limits.
        Raises PlanningFailed with the residual when no solution is found.
        """
        seed_q = np.asarray(seed, dtype=float)
        best: tuple[float, np.ndarray] | None = None
        for attempt in range(restarts + 1):
            if attempt == 0:
                start = seed_q
            elif attempt == 1:
                start = np.array(HOME_Q)
            else:
                start = self._random_q(seed_q, attempt)
            q = self._solve_from(T_world_tcp, start)
            if q is None:
                continue
            pose = self.fk(q)
            err_p = pose.distance_to(T_world_tcp)
            err_r = pose.angle_to(T_world_tcp)
            if err_p <= tol_m and err_r <= tol_rad:
                return q
            score = err_p + 0.05 * err_r
            if best is None or score < best[0]:
                best = (score, q)
        if best is None:
            raise PlanningFailed(f"no IK solution within joint limits for TCP at {np.round(T_world_tcp.position, 4)}")
        pose = self.fk(best[1])
        raise PlanningFailed(
            f"no IK solution for TCP at {np.round(T_world_tcp.position, 4)}: best residual "
            f"{pose.distance_to(T_world_tcp) * 1e3:.1f} mm, {np.degrees(pose.angle_to(T_world_tcp)):.1f} deg"
        )

    def ik_local(self, T_world_tcp: Pose, seed: npt.ArrayLike, *, iterations: int = 60,
                 tol_m: float = 1e-4, tol_rad: float = 1e-3, damping: float = 0.01,
                 max_step_rad: float = 0.1) -> np.ndarray:
        """IK that stays on the seed's branch: damped least squares on the TCP Jacobian,
        starting at ``seed``. For tracking paths in small steps (no branch flips).
        Raises PlanningFailed with the residual when it does not converge."""
        q = np.asarray(seed, dtype=float).copy()
        target_p, target_q = T_world_tcp.position, T_world_tcp.quaternion
        fingers = self.panda.finger_positions().tolist()
        for _ in range(iterations):
            pos, quat = self._tcp_at(q)
            e_p, e_r = target_p - pos, rotvec_between(quat, target_q)
            if float(e_p @ e_p) < tol_m * tol_m and float(e_r @ e_r) < tol_rad * tol_rad:
                return q
            q = self._dls_step(q, e_p, e_r, fingers, damping, max_step_rad)
        pose = self.fk(q)
        raise PlanningFailed(
            f"local IK did not converge: residual {pose.distance_to(T_world_tcp) * 1e3:.2f} mm, "
            f"{np.degrees(pose.angle_to(T_world_tcp)):.2f} deg")

    def ik_track_pose(self, T_world_tcp: Pose, seed: npt.ArrayLike, seed_tcp: Pose | None = None, *,
                      iterations: int = 4, tol_m: float = 1e-4, tol_rad: float = 1e-3,
                      damping: float = 0.01, max_step_rad: float = 0.05) -> tuple[np.ndarray, Pose | None]:
        """Best-effort IK for control loops, never raising (the caller watches the residual):
        :meth:`ik_local`'s steps from ``seed`` (the previous command) until within ``tol_m`` /
        ``tol_rad``, at most ``iterations``; the last step is not re-checked. Also returns
        T_world_tcp at the answer when it was computed (None when not). ``seed_tcp``, the TCP
        at ``seed`` when the caller knows it, saves one forward kinematics."""
        q = np.asarray(seed, dtype=float)
        target_p, target_q = T_world_tcp.position, T_world_tcp.quaternion
        fingers = self.panda.finger_positions().tolist()
        for i in range(iterations):
            if i == 0 and seed_tcp is not None:
                pos, quat = seed_tcp.position, seed_tcp.quaternion
            else:
                pos, quat = self._tcp_at(q)
            e_p, e_r = target_p - pos, rotvec_between(quat, target_q)
            if float(e_p @ e_p) < tol_m * tol_m and float(e_r @ e_r) < tol_rad * tol_rad:
                return q, (seed_tcp if i == 0 and seed_tcp is not None else Pose(pos, quat))
            q = self._dls_step(q, e_p, e_r, fingers, damping, max_step_rad, reuse_rad=TRACK_JACOBIAN_REUSE_RAD)
        return q, None

    def _tcp_at(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(position, quaternion) of the TCP with the arm set to ``q``."""
        self.panda.set_q(q)
        s = p.getLinkState(self.panda.body, TCP_LINK, computeForwardKinematics=True,
                           physicsClientId=self.world.client)
        return np.asarray(s[4]), np.asarray(s[5])

    def _dls_step(self, q: np.ndarray, e_p: np.ndarray, e_r: np.ndarray, fingers: list[float],
                  damping: float, max_step_rad: float, reuse_rad: float = 0.0) -> np.ndarray:
        """One damped least-squares step toward the TCP error (e_p [m], e_r [rad]), the largest
        joint change capped at ``max_step_rad``, clipped to the joint limits. With ``reuse_rad``,
        the last step's pseudo-inverse serves while no joint has moved further than that from
        where it was computed (a tracking loop moves a fraction of a milliradian per step; the
        residual is checked and corrected at the next step either way)."""
        cached = self._dls_cache
        if reuse_rad > 0.0 and cached is not None and float(np.max(np.abs(q - cached[0]))) < reuse_rad:
            pinv = cached[1]
        else:
            zeros = [0.0] * 9
            lin, ang = p.calculateJacobian(self.panda.body, TCP_LINK, [0.0, 0.0, 0.0], q.tolist() + fingers,
                                           zeros, zeros, physicsClientId=self.world.client)
            Jw = _IK_WEIGHTS[:, None] * np.array(lin + ang)[:, :7]
            pinv = Jw.T @ np.linalg.inv(Jw @ Jw.T + _DAMPING_EYE * damping**2)
            self._dls_cache = (q.copy(), pinv) if reuse_rad > 0.0 else None
        dq = pinv @ (_IK_WEIGHTS * np.concatenate([e_p, e_r]))
        step = float(np.abs(dq).max())
        if step > max_step_rad:
            dq *= max_step_rad / step
        return np.minimum(np.maximum(q + dq, self.panda.lower), self.panda.upper)

    def _random_q(self, seed_q: np.ndarray, attempt: int) -> np.ndarray:
        spread = min(1.0, 0.3 * attempt)
        lo, hi = self.panda.lower, self.panda.upper
        return np.clip(seed_q + self._ik_rng.uniform(-spread, spread, size=7) * (hi - lo) / 2, lo, hi)

    def _solve_from(self, T: Pose, start: np.ndarray) -> np.ndarray | None:
        c = self.world.client
        q = start.copy()
        for _ in range(4):
            self.panda.set_q(q)
            sol = p.calculateInverseKinematics(
                self.panda.body, TCP_LINK, T.position.tolist(), T.quaternion.tolist(),
                maxNumIterations=200, residualThreshold=1e-7, physicsClientId=c)
            q = np.array(sol[: len(ARM_JOINTS)])
            pose = self.fk(q)
            if pose.distance_to(T) < 5e-5 and pose.angle_to(T) < 5e-4:
                break
        # Revolute joints may come back outside their range by a turn.
        for i in range(7):
            while q[i] > self.panda.upper[i] and q[i] - 2 * np.pi >= self.panda.lower[i]:
                q[i] -= 2 * np.pi
            while q[i] < self.panda.lower[i] and q[i] + 2 * np.pi <= self.panda.upper[i]:
                q[i] += 2 * np.pi
        if not self.panda.within_limits(q, margin=0.0):
            return None
        return q

    # ---- collisions -------------------------------------------------------
    def collisions(self, q: npt.ArrayLike, ignore_pens: tuple[str, ...] = (),
                   penetration_m: float = 0.0) -> list[str]:
        """Names of colliding pairs at ``q``: self-collision, arm vs scene, held pen vs scene.

        Contacts deeper than ``penetration_m`` count; pens in ``ignore_pens`` are skipped
        (the pen about to be grasped, whose neighbourhood the open fingers enter).
        """
        c = self.world.client
        self.set_q(q)
        p.performCollisionDetection(physicsClientId=c)
        ignored = {self.pens[n] for n in ignore_pens}
        found: list[str] = []
        robot = self.panda.body
        for cp in p.getContactPoints(bodyA=robot, physicsClientId=c):
            if cp[8] > -penetration_m:
                continue
            other = cp[2]
            if other in ignored:
                continue
            found.append(f"{self._link_name(robot, cp[3])} vs {self._body_name(other, cp[4])}")
        if self.attachment is not None and self.attachment.pen not in ignore_pens:
            held = self.pens[self.attachment.pen]
            for cp in p.getContactPoints(bodyA=held, physicsClientId=c):
                if cp[8] > -penetration_m or cp[2] in ignored:
                    continue
                if cp[2] == robot and cp[4] in GRIPPER_LINKS:
                    continue
                found.append(f"held pen '{self.attachment.pen}' vs {self._body_name(cp[2], cp[4])}")
            # The real tip reaches about a millimetre past the model (Bullet's margin) and the
            # pen's pose is only known to a fraction of a millimetre: keep a clearance to the
            # surface it draws on, or a transfer drags ink across it.
            # (A caller that allows touching, penetration_m > 0, is drawing: no clearance then.)
            if penetration_m == 0.0 and p.getClosestPoints(held, self.target.body_id, TARGET_CLEARANCE_M,
                                                           physicsClientId=c):
                found.append(f"held pen '{self.attachment.pen}' within {TARGET_CLEARANCE_M * 1e3:.0f} mm "
                             "of the target")
            # A held pen grazing the table is dragged and slides in the grip (the plant's
            # tracking sags a few millimetres below the plan): keep it clear of the table.
            if p.getClosestPoints(held, self.table, TABLE_CLEARANCE_M, physicsClientId=c):
                found.append(f"held pen '{self.attachment.pen}' within {TABLE_CLEARANCE_M * 1e3:.0f} mm "
                             "of the table")
        return sorted(set(found))

    def is_valid(self, q: npt.ArrayLike) -> bool:
        return self.panda.within_limits(q, margin=0.0) and not self.collisions(q)

    def first_collision_on_segment(self, q0: npt.ArrayLike, q1: npt.ArrayLike, step_rad: float = 0.006,
                                   ignore_pens: tuple[str, ...] = ()) -> str | None:
        """The first collision along the straight joint segment, as "at s=0.42: a vs b", or None.

        Checked every ``step_rad`` of the largest joint's travel: 0.006 rad moves a point at
        the Panda's full reach (0.85 m) by about 5 mm, less than a pen tip's clearance. The
        samples go through the sphere broad phase (:mod:`sim.broadphase`) at once; only those
        it cannot clear get :meth:`collisions`, in order. The arm ends where it did, at the
        colliding sample or at ``q1``.
        """
        a, b = np.asarray(q0, float), np.asarray(q1, float)
        n = max(2, int(np.ceil(np.max(np.abs(b - a)) / step_rad)) + 1)
        S = np.linspace(0.0, 1.0, n)
        Q = a + S[:, None] * (b - a)
        clear = self._broad_clear(Q, ignore_pens)
        for s, q, ok in zip(S, Q, clear):
            if ok:
                continue
            hits = self.collisions(q, ignore_pens=ignore_pens)
            if hits:
                return f"at s={s:.2f}: {hits[0]}"
        if clear[-1]:
            self.set_q(b)
        return None

    def _broad_clear(self, Q: np.ndarray, ignore_pens: tuple[str, ...]) -> np.ndarray:
        """(B,) which rows of ``Q`` the broad phase finds certainly free of what
        :meth:`collisions` (no penetration allowed) would report."""
        from sim.kinematics import MIN_BATCH, panda_chain
        from sim.broadphase import BroadPhaseCache

        if len(Q) < MIN_BATCH:
            return np.zeros(len(Q), dtype=bool)
        if self._broad is None:
            self._broad = BroadPhaseCache(self, panda_chain(self))
        skip = {self.pens[n] for n in ignore_pens}
        att = self.attachment
        held = None
        if att is not None:
            skip.add(self.pens[att.pen])
            if att.pen not in ignore_pens:
                held = (self.pen_specs[att.pen], att.T_tcp_pen)
        f = self.panda.finger_positions()
        phase = self._broad.get(skip, (float(f[0]), float(f[1])), held, held_target_clearance_m=TARGET_CLEARANCE_M,
                                held_table_clearance_m=TABLE_CLEARANCE_M)
        return phase.clear(Q)

    def _link_name(self, body: int, link: int) -> str:
        if link < 0:
            return p.getBodyInfo(body, physicsClientId=self.world.client)[0].decode()
        return p.getJointInfo(body, link, physicsClientId=self.world.client)[12].decode()

    def _body_name(self, body: int, link: int) -> str:
        if body == self.panda.body:
            return self._link_name(body, link)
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
        from drawbot.pen_model import TriangleMesh

        c = self.world.client
        mesh = TriangleMesh(np.asarray(vertices_world, dtype=float), np.asarray(faces, dtype=int))
        col = p.createCollisionShape(p.GEOM_MESH, vertices=mesh.vertices.tolist(),
                                     indices=mesh.faces.reshape(-1).tolist(),
                                     flags=p.GEOM_FORCE_CONCAVE_TRIMESH, physicsClientId=c)
        body = p.createMultiBody(0.0, col, -1, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0], physicsClientId=c)
        old = self.target.body_id
        p.removeBody(old, physicsClientId=c)
        self.target = bodies.Target(body_id=body, mesh=mesh, T_world_object=Pose(), mesh_collision=True)
        self.obstacles = [b if b != old else body for b in self.obstacles]
        self._target_estimate = Pose()

    def target_pose(self) -> Pose:
        """T_world_object of the target: the last estimate, else the scene's nominal pose."""
        estimate: Pose | None = getattr(self, "_target_estimate", None)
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
    import trimesh

    m: Any = trimesh.load(path, force="mesh", process=False)
    return TriangleMesh(np.asarray(m.vertices, dtype=np.float64) * np.asarray(scale), np.asarray(m.faces))


_IK_WEIGHTS = np.array([1.0, 1.0, 1.0, 0.3, 0.3, 0.3])  # position vs rotation error [m vs rad]
TRACK_JACOBIAN_REUSE_RAD = 0.01  # ik_track_pose reuses a pseudo-inverse this close (each joint)
_DAMPING_EYE = np.eye(6)
