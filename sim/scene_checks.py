"""The belief's collision checks for grasp reasoning and planning, by checking mode.

:class:`BeliefChecks` answers "is this configuration in collision?" for one pen, free hand
or holding it at a given grasp, with one reset, one collision pass and a few contact
queries (no name strings unless asked for the reason), under the rule of
:mod:`sim.collision` (the held pen's clearances included). Its ``*_ok_batch`` forms answer
the same for many configurations at once, a sphere broad phase in numpy
(:mod:`sim.sphere_model`) clearing most of them and the exact check deciding the rest.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager

import numpy as np
import numpy.typing as npt
import pybullet as p

from drawbot.geometry import Pose
from drawbot.geometry.rotation import matrix_to_quat
from drawbot.planning.broadphase import BroadPhase
from sim.belief_scene import BeliefScene
from sim.bodies import pen_inertial_frame
from sim.collision import (
    MIN_BATCH,
    arm_keeps_off_table,
    arm_table_hits,
    clearance_hits,
    rule_broad_phase,
)
from sim.panda import ARM_JOINTS, GRIPPER_LINKS, TCP_LINK, panda_chain
from sim.sphere_model import BroadPhaseCache, pen_spheres

_JOINTS = list(ARM_JOINTS)


class BeliefChecks:
    """Collision checks on the belief for reasoning and planning (the scene protocol of
    :mod:`drawbot.grasping.reasoning`).

    ``free_hand(q)``: the arm with no pen held, ignoring ``pick_pen`` (the pen the open
    fingers reach around). ``holding(q, T_tcp_pen)``: the arm holding ``held_pen`` at
    ``T_tcp_pen``. Both return None when free, else a reason "link vs body". The fast
    boolean forms (``*_ok``) skip building names. Every call leaves the belief's arm at
    ``q`` (a batch: at one of its rows); use :meth:`restored` to put it back.
    ``checks`` counts exact checks; ``batched`` the configurations through the batch forms.
    """

    def __init__(self, belief: BeliefScene, pen: str, open_m: float, closed_m: float) -> None:
        belief.require_pen(pen)
        self.belief = belief
        self.pen = pen
        self.pen_body = belief.pens[pen]
        self.open_m = open_m
        self.closed_m = closed_m
        self.client = belief.world.client
        self.robot = belief.panda.body
        self.target = belief.target.body_id
        self._T_pen_com = pen_inertial_frame(belief.pen_specs[pen])[0]
        self._mode: str | None = None
        self.checks = 0
        self.batched = 0
        self._broad: BroadPhaseCache | None = None
        self._com_cache: dict[int, tuple[Pose, np.ndarray, tuple[list[float], list[float]]]] = {}
        self._rack_links = list(range(-1, p.getNumJoints(belief.rack.body_id, physicsClientId=self.client)))

    def _filter_resting_pens(self, enable: int, pens: list[int]) -> None:
        """Pens standing in the rack touch it; their contacts cost ~20 us a check and never
        matter for the arm, so they are filtered while checking (and restored afterwards)."""
        rack, table = self.belief.rack.body_id, self.belief.table
        for body in pens:
            for link in self._rack_links:
                p.setCollisionFilterPair(body, rack, -1, link, enable, physicsClientId=self.client)
            p.setCollisionFilterPair(body, table, -1, -1, enable, physicsClientId=self.client)

    @contextmanager
    def restored(self) -> Iterator[None]:
        """Restore the belief's arm, fingers, attachment and pen pose afterwards."""
        b = self.belief
        q, fingers, att = b.panda.q(), b.panda.finger_positions(), b.attachment
        T_pen = b.pen_estimates[self.pen]
        others = [bid for name, bid in b.pens.items() if name != self.pen]
        self._filter_resting_pens(0, others)
        try:
            yield
        finally:
            # Enabling a pair again is PyBullet's default for a dynamic pen against anything.
            self._filter_resting_pens(1, list(b.pens.values()))
            self._set_mode(None)
            b.panda.set_fingers(float(fingers[0]))
            if att is not None:
                b.attach(att.pen, att.T_tcp_pen)
            else:
                b.set_pen_estimate(self.pen, T_pen)
            b.set_q(q)

    def _set_mode(self, mode: str | None) -> None:
        if mode == self._mode:
            return
        b = self.belief
        held = b.attachment is not None and b.attachment.pen == self.pen
        if mode == "hold":
            b.panda.set_fingers(self.closed_m)
            for link in GRIPPER_LINKS:
                p.setCollisionFilterPair(self.robot, self.pen_body, link, -1, 0, physicsClientId=self.client)
            self._filter_resting_pens(1, [self.pen_body])
        else:
            self._filter_resting_pens(0, [self.pen_body])
            if mode == "free":
                b.panda.set_fingers(self.open_m)
            if not held:
                for link in GRIPPER_LINKS:
                    p.setCollisionFilterPair(self.robot, self.pen_body, link, -1, 1,
                                             physicsClientId=self.client)
            if mode == "free":
                T = b.pen_estimates[self.pen]
                p.resetBasePositionAndOrientation(self.pen_body, *(T @ self._T_pen_com).as_tuple(),
                                                  physicsClientId=self.client)
        self._mode = mode

    def _reset(self, q: np.ndarray) -> None:
        p.resetJointStatesMultiDof(self.robot, _JOINTS, [[v] for v in q.tolist()], physicsClientId=self.client)

    def free_hand_ok(self, q: npt.ArrayLike) -> bool:
        self._set_mode("free")
        self._reset(np.asarray(q, dtype=float))
        p.performCollisionDetection(physicsClientId=self.client)
        self.checks += 1
        for cp in p.getContactPoints(bodyA=self.robot, physicsClientId=self.client):
            if cp[2] != self.pen_body and cp[8] < 0.0:
                return False
        return arm_keeps_off_table(self.belief)

    def holding_ok(self, q: npt.ArrayLike, T_tcp_pen: Pose, T_world_tcp: np.ndarray | None = None,
                   touch_m: float = 0.0) -> bool:
        """``T_world_tcp`` (4, 4) may be passed when already known (saves a link-state query).
        ``touch_m``: contacts of the held pen with the target up to this depth are the pen
        touching the surface it draws on, not collisions; 0 (not drawing): the pen keeps its
        clearance to the target. It keeps its clearance to the table either way."""
        self._set_mode("hold")
        qa = np.asarray(q, dtype=float)
        self._reset(qa)
        T_tcp_com, pos_orn = self._tcp_com(T_tcp_pen)
        if T_world_tcp is None:
            s = p.getLinkState(self.robot, TCP_LINK, computeForwardKinematics=True, physicsClientId=self.client)
            pos, orn = p.multiplyTransforms(s[4], s[5], *pos_orn)
        else:
            T_com = T_world_tcp @ T_tcp_com
            pos, orn = T_com[:3, 3].tolist(), matrix_to_quat(T_com[:3, :3]).tolist()
        p.resetBasePositionAndOrientation(self.pen_body, pos, orn, physicsClientId=self.client)
        p.performCollisionDetection(physicsClientId=self.client)
        self.checks += 1
        for cp in p.getContactPoints(bodyA=self.robot, physicsClientId=self.client):
            if cp[8] < 0.0:
                return False
        if not arm_keeps_off_table(self.belief):
            return False
        for cp in p.getContactPoints(bodyA=self.pen_body, physicsClientId=self.client):
            if cp[8] < 0.0 and not (cp[2] == self.robot and cp[4] in GRIPPER_LINKS):
                if cp[2] == self.target and cp[8] > -touch_m:
                    continue
                return False
        return not clearance_hits(self.belief, self.pen, touch_m)

    def free_hand_ok_batch(self, Q: npt.ArrayLike, stop_at_collision: bool = False) -> np.ndarray:
        """:meth:`free_hand_ok` of every row of ``Q`` (B, 7) [rad], as (B,) bools.

        With ``stop_at_collision`` checking ends at the first row in collision: it and every
        row after it come back False (a segment check needs no more)."""
        Qa = _configs(Q)
        self._set_mode("free")
        return self._batch(Qa, self.free_hand_ok, lambda: self._broad_phase(None), stop_at_collision)

    def holding_ok_batch(self, Q: npt.ArrayLike, T_tcp_pen: Pose, touch_m: float = 0.0,
                         stop_at_collision: bool = False) -> np.ndarray:
        """:meth:`holding_ok` of every row of ``Q`` (B, 7) [rad], as (B,) bools (see
        :meth:`free_hand_ok_batch`). The broad phase never excuses the pen touching the
        target: configurations near it go to the exact check, which applies ``touch_m``."""
        Qa = _configs(Q)
        self._set_mode("hold")
        return self._batch(Qa, lambda q: self.holding_ok(q, T_tcp_pen, touch_m=touch_m),
                           lambda: self._broad_phase(T_tcp_pen, touch_m), stop_at_collision)

    def _batch(self, Q: np.ndarray, exact: Callable[[np.ndarray], bool], phase: Callable[[], BroadPhase],
               stop: bool) -> np.ndarray:
        self.batched += len(Q)
        ok = phase().clear(Q) if len(Q) >= MIN_BATCH else np.zeros(len(Q), dtype=bool)
        for i in np.flatnonzero(~ok):
            ok[i] = exact(Q[i])
            if stop and not ok[i]:
                ok[i:] = False
                break
        return ok

    def warm_up(self) -> None:
        """Build what the batch forms need once per process (the Panda's sphere model, the
        pen's spheres: a few seconds the first time) now, not inside the first batch."""
        self._broad_phase(None)
        pen_spheres(self.belief.pen_specs[self.pen])

    def _broad_phase(self, T_tcp_pen: Pose | None, touch_m: float = 0.0) -> BroadPhase:
        if self._broad is None:
            self._broad = BroadPhaseCache(self.belief, panda_chain(self.belief.panda))
        if T_tcp_pen is None:
            return rule_broad_phase(self._broad, {self.pen_body}, (self.open_m, self.open_m))
        return rule_broad_phase(self._broad, {self.pen_body}, (self.closed_m, self.closed_m),
                                (self.belief.pen_specs[self.pen], T_tcp_pen), touch_m)

    def _tcp_com(self, T_tcp_pen: Pose) -> tuple[np.ndarray, tuple[list[float], list[float]]]:
        """T_tcp_com of the held pen as a matrix and as (position, quaternion), cached."""
        hit = self._com_cache.get(id(T_tcp_pen))
        if hit is None or hit[0] is not T_tcp_pen:
            T = T_tcp_pen @ self._T_pen_com
            hit = (T_tcp_pen, T.matrix(), T.as_tuple())
            self._com_cache[id(T_tcp_pen)] = hit
        return hit[1], hit[2]

    def free_hand(self, q: npt.ArrayLike) -> str | None:
        if self.free_hand_ok(q):
            return None
        return self._reason(q, ignore=(self.pen,))

    def holding(self, q: npt.ArrayLike, T_tcp_pen: Pose, touch_m: float = 0.0) -> str | None:
        if self.holding_ok(q, T_tcp_pen, touch_m=touch_m):
            return None
        return self._reason(q, ignore=(), touch_m=touch_m)

    def closed_hand(self, q: npt.ArrayLike) -> str | None:
        """The fingers closed on the pen where it stands (the pick): None when they touch
        nothing but that pen, else the reason (as Pick's own check before it closes)."""
        self._set_mode("hold")
        T = self.belief.pen_estimates[self.pen]
        p.resetBasePositionAndOrientation(self.pen_body, *(T @ self._T_pen_com).as_tuple(),
                                          physicsClientId=self.client)
        self._reset(np.asarray(q, dtype=float))
        p.performCollisionDetection(physicsClientId=self.client)
        self.checks += 1
        hits = self._robot_hits({self.pen_body}) + arm_table_hits(self.belief)
        return sorted(set(hits))[0] if hits else None  # sorted: contact order varies

    def _reason(self, q: npt.ArrayLike, ignore: tuple[str, ...], touch_m: float = 0.0) -> str:
        b = self.belief
        hits = self._robot_hits({b.pens[n] for n in ignore}) + arm_table_hits(b)
        if self._mode == "hold":
            for cp in p.getContactPoints(bodyA=self.pen_body, physicsClientId=self.client):
                if cp[2] == self.target and cp[8] > -touch_m:
                    continue
                if cp[8] < 0.0 and not (cp[2] == self.robot and cp[4] in GRIPPER_LINKS):
                    hits.append(f"held pen '{self.pen}' vs {b.body_name(cp[2], cp[4])}")
            hits += clearance_hits(b, self.pen, touch_m)
        return sorted(set(hits))[0] if hits else "collision"

    def _robot_hits(self, ignore: set[int]) -> list[str]:
        """"link vs body" of every penetrating contact of the arm, bodies in ``ignore`` aside
        (after a collision detection at the configuration in question)."""
        b = self.belief
        return [f"{b.link_name(self.robot, cp[3])} vs {b.body_name(cp[2], cp[4])}"
                for cp in p.getContactPoints(bodyA=self.robot, physicsClientId=self.client)
                if cp[8] < 0.0 and cp[2] not in ignore]


def _configs(Q: npt.ArrayLike) -> np.ndarray:
    Qa = np.asarray(Q, dtype=float)
    if Qa.ndim != 2 or Qa.shape[1] != len(ARM_JOINTS):
        raise ValueError(f"Q must have shape (B, {len(ARM_JOINTS)}), got {Qa.shape}")
    return Qa
