"""The belief's collision rule, and its exact and batched check of the belief as it stands.

One rule for every check of the belief (this module's :class:`BeliefCollisions`, which the
skills' motions use, and :class:`sim.scene_checks.BeliefChecks`, which grasp reasoning and
RefineReplan plan with): a contact between the arm, the held pen and the scene counts
when it penetrates, and the held pen keeps a clearance

* :data:`TARGET_CLEARANCE_M` from the target, unless it is allowed to touch it (drawing: pen
  down and pen up, the drawing poses themselves);
* :data:`TABLE_CLEARANCE_M` from the table, always;
* :data:`RACK_CLEARANCE_M` from the rack and the other pens, always (the pick's lift and the
  place's descent, which must enter the slot, check the arm alone);

and the arm (every link but its base, which stands on the table; the hand and fingers too)
keeps :data:`ARM_TABLE_CLEARANCE_M` from the table, always. Only the held pen may touch the
target while drawing (``penetration_m``): the arm never gets that allowance.

The clearances are safety margins the execution enforces (a plan that keeps them can be
executed as planned), so the planner keeps them too (:func:`held_pen_clearances`).
"""

from __future__ import annotations

from collections.abc import Collection

import numpy as np
import numpy.typing as npt
import pybullet as p

from drawbot.config.scene import PenSpec
from drawbot.geometry import Pose
from drawbot.planning.broadphase import BroadPhase
from drawbot.planning.collision_model import HeldClearances
from sim.belief_scene import BeliefScene
from sim.panda import GRIPPER_LINKS, panda_chain
from sim.sphere_model import BroadPhaseCache

#: The held pen keeps this far from the table [m] (a seated pen's apex is 10 mm up). A held pen
#: grazing the table is dragged and slides in the grip (the plant's tracking sags a few
#: millimetres below the plan).
TABLE_CLEARANCE_M = 0.006
#: The held pen keeps this far from the target [m] when it is not drawing: the real tip reaches
#: about a millimetre past the model (Bullet's margin) and the pen's pose is only known to a
#: fraction of a millimetre, and a transfer closer than this drags ink across the surface.
TARGET_CLEARANCE_M = 0.003
#: The held pen keeps this far from the rack and the other pens [m]. Its far end sweeps a
#: transfer 0.1–0.15 m from the hand, where the plant's tracking lags the plan by up to 2 mm
#: at transfer speed (measured), and Bullet's margin adds about a millimetre: a plan that only
#: grazed the rack drove a held pen into it at 36 N, and it slid 40 mm in the grip.
RACK_CLEARANCE_M = 0.005
#: The arm keeps this far from the table [m]. Its joints are position-controlled, and a plan
#: may be followed a few tenths of a millimetre low (0.4 mm measured on a fast transfer; the
#: drawing controller presses the tip past the believed surface, along a normal that points
#: down on an underside). A hand planned 0.15 mm above the table for a stroke 37 mm up the
#: cylinder (no clearance kept) was driven 0.5 mm into it as the stroke began: 470-550 N of
#: hand-table contact, a 150 N wrist reading, and no plan out of it.
ARM_TABLE_CLEARANCE_M = 0.003
#: Batches smaller than this go straight to the exact check (numpy costs more than it saves).
MIN_BATCH = 16


def held_pen_clearances(touch_m: float) -> HeldClearances:
    """The clearances [m] the held pen keeps when it may touch the target ``touch_m`` deep
    (0: it may not touch it, and keeps :data:`TARGET_CLEARANCE_M`)."""
    return HeldClearances(0.0 if touch_m > 0.0 else TARGET_CLEARANCE_M, TABLE_CLEARANCE_M, RACK_CLEARANCE_M)


def clearance_hits(scene: BeliefScene, pen: str, touch_m: float) -> list[str]:
    """The clearances of :func:`held_pen_clearances` that ``pen`` (held, where its body is now)
    does not keep, as reasons "held pen 'red' within 3 mm of the target"."""
    c, body = scene.world.client, scene.pens[pen]
    gap = held_pen_clearances(touch_m)
    found = []
    if gap.target > 0.0 and p.getClosestPoints(body, scene.target.body_id, gap.target, physicsClientId=c):
        found.append(f"held pen '{pen}' within {gap.target * 1e3:.0f} mm of the target")
    if p.getClosestPoints(body, scene.table, gap.table, physicsClientId=c):
        found.append(f"held pen '{pen}' within {gap.table * 1e3:.0f} mm of the table")
    if p.getClosestPoints(body, scene.rack.body_id, gap.rack, physicsClientId=c):
        found.append(f"held pen '{pen}' within {gap.rack * 1e3:.0f} mm of the rack")
    for other, other_body in scene.pens.items():
        if other != pen and p.getClosestPoints(body, other_body, gap.rack, physicsClientId=c):
            found.append(f"held pen '{pen}' within {gap.rack * 1e3:.0f} mm of pen '{other}'")
    return found


def _arm_links_near_table(scene: BeliefScene) -> set[int]:
    """The arm's links (its base aside) within :data:`ARM_TABLE_CLEARANCE_M` of the table where
    the belief's arm is now."""
    return {cp[3] for cp in p.getClosestPoints(scene.panda.body, scene.table, ARM_TABLE_CLEARANCE_M,
                                               physicsClientId=scene.world.client) if cp[3] >= 0}


def arm_table_hits(scene: BeliefScene) -> list[str]:
    """:func:`_arm_links_near_table` as reasons "panda_hand within 3 mm of the table"."""
    return [f"{scene.link_name(scene.panda.body, link)} within {ARM_TABLE_CLEARANCE_M * 1e3:.0f} mm of the table"
            for link in sorted(_arm_links_near_table(scene))]


def arm_keeps_off_table(scene: BeliefScene) -> bool:
    """Whether the belief's arm, where it is now, keeps :data:`ARM_TABLE_CLEARANCE_M` from the
    table (its base aside)."""
    return not _arm_links_near_table(scene)


def rule_broad_phase(cache: BroadPhaseCache, skip_bodies: Collection[int], fingers_m: tuple[float, float],
                     held: tuple[PenSpec, Pose] | None = None, touch_m: float = 0.0) -> BroadPhase:
    """The sphere broad phase of this module's rule (``cache.get``): the held pen, if any, with
    its clearances for a touch of ``touch_m`` (:func:`held_pen_clearances`), the arm with
    :data:`ARM_TABLE_CLEARANCE_M` from the table."""
    return cache.get(skip_bodies, fingers_m, held, None if held is None else held_pen_clearances(touch_m),
                     ARM_TABLE_CLEARANCE_M)


class BeliefCollisions:
    """Collisions of the belief as it stands (its fingers, its held pen), at any ``q``.

    :meth:`hits` is the exact check with every reason; :meth:`first_hit_on_segment` checks a
    joint segment's samples as one batch through the sphere broad phase first. Both leave the
    belief's arm at the last configuration checked.
    """

    def __init__(self, scene: BeliefScene) -> None:
        self.scene = scene
        self._broad: BroadPhaseCache | None = None  # built on the first segment check

    def hits(self, q: npt.ArrayLike, ignore_pens: tuple[str, ...] = (), penetration_m: float = 0.0) -> list[str]:
        """Names of colliding pairs at ``q`` (7,) [rad]: self-collision, arm vs scene, held pen vs
        scene, and the held pen's clearances (sorted).

        The held pen's contacts with the target count deeper than ``penetration_m`` (more than
        0: the pen is drawing, and may touch it), every other contact at once, and the arm's
        clearance from the table always; pens in ``ignore_pens`` are skipped (the pen about to
        be grasped, whose neighbourhood the open fingers enter; the held pen: the arm alone is
        checked).
        """
        b = self.scene
        c = b.world.client
        b.set_q(q)
        p.performCollisionDetection(physicsClientId=c)
        ignored = {b.pens[n] for n in ignore_pens}
        found: list[str] = []
        robot = b.panda.body
        target = b.target.body_id
        for cp in p.getContactPoints(bodyA=robot, physicsClientId=c):
            if cp[8] > 0.0:
                continue
            other = cp[2]
            if other in ignored:
                continue
            found.append(f"{b.link_name(robot, cp[3])} vs {b.body_name(other, cp[4])}")
        found += arm_table_hits(b)
        if b.attachment is not None and b.attachment.pen not in ignore_pens:
            held = b.pens[b.attachment.pen]
            for cp in p.getContactPoints(bodyA=held, physicsClientId=c):
                if cp[8] > (-penetration_m if cp[2] == target else 0.0) or cp[2] in ignored:
                    continue
                if cp[2] == robot and cp[4] in GRIPPER_LINKS:
                    continue
                found.append(f"held pen '{b.attachment.pen}' vs {b.body_name(cp[2], cp[4])}")
            found += clearance_hits(b, b.attachment.pen, penetration_m)
        return sorted(set(found))

    def first_hit_on_segment(self, q0: npt.ArrayLike, q1: npt.ArrayLike, step_rad: float = 0.006,
                             ignore_pens: tuple[str, ...] = ()) -> str | None:
        """The first collision along the straight joint segment, as "at s=0.42: a vs b", or None.

        Checked every ``step_rad`` of the largest joint's travel: 0.006 rad moves a point at
        the Panda's full reach (0.85 m) by about 5 mm, less than a pen tip's clearance. The
        samples go through the sphere broad phase at once; only those it cannot clear get
        :meth:`hits`, in order. The arm ends where it did, at the colliding sample or at ``q1``.
        """
        a, b = np.asarray(q0, float), np.asarray(q1, float)
        n = max(2, int(np.ceil(np.max(np.abs(b - a)) / step_rad)) + 1)
        S = np.linspace(0.0, 1.0, n)
        Q = a + S[:, None] * (b - a)
        clear = self._broad_clear(Q, ignore_pens)
        for s, q, ok in zip(S, Q, clear, strict=True):
            if ok:
                continue
            hits = self.hits(q, ignore_pens=ignore_pens)
            if hits:
                return f"at s={s:.2f}: {hits[0]}"
        if clear[-1]:
            self.scene.set_q(b)
        return None

    def first_invalid(self, Q: npt.ArrayLike, ignore_pens: tuple[str, ...] = ()) -> int:
        """The index of the first row of ``Q`` (B, 7) [rad], in the given order, that :meth:`hits`
        finds in collision, or -1 when none is: the same answer as checking the rows one by one
        in that order, with the rows the sphere broad phase certainly clears skipped. The arm is
        left where the one-by-one check leaves it: at the colliding row, else at the last."""
        Q = np.asarray(Q, dtype=float)
        clear = self._broad_clear(Q, ignore_pens)
        for k in np.flatnonzero(~clear):
            if self.hits(Q[k], ignore_pens=ignore_pens):
                return int(k)
        if len(Q) and clear[-1]:
            self.scene.set_q(Q[-1])
        return -1

    def _broad_clear(self, Q: np.ndarray, ignore_pens: tuple[str, ...]) -> np.ndarray:
        """(B,) which rows of ``Q`` the broad phase finds certainly free of what :meth:`hits`
        (no penetration allowed) would report."""
        if len(Q) < MIN_BATCH:
            return np.zeros(len(Q), dtype=bool)
        b = self.scene
        if self._broad is None:
            self._broad = BroadPhaseCache(b, panda_chain(b.panda))
        skip = {b.pens[n] for n in ignore_pens}
        att = b.attachment
        held = None
        if att is not None:
            skip.add(b.pens[att.pen])
            if att.pen not in ignore_pens:
                held = (b.pen_specs[att.pen], att.T_tcp_pen)
        f = b.panda.finger_positions()
        return rule_broad_phase(self._broad, skip, (float(f[0]), float(f[1])), held).clear(Q)
