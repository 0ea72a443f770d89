"""The plant: the physical world, with ground truth, faults and sensors.

Skills never read this module's state directly; they act through
:class:`sim.robot.RobotInterface` and :class:`sim.camera.DepthCamera`. Only the
evaluator (metrics, tests) reads ground truth (``true_*`` methods).

Grasping. Closing the fingers on a pen is simulated with contact physics (the
fingers centre and push the pen). Once both fingers press the same pen and have
stopped, the grip is made rigid by a fixed constraint from the hand to the pen
at their current relative pose (pure friction lets a pressed pen turn in the
hand, see PROBES.md). The paper's error source (1) — the pen shifting in the
hand — is added as a seeded displacement: once the pen is clear of the rack, it
slides along its axis and tilts about the grasp point, blended in over 0.2 s.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pybullet as p
from scipy.spatial.transform import Rotation, Slerp

from drawbot.config.scene import FaultsConfig, SceneConfig
from drawbot.geometry import Pose
from drawbot.surfaces.targets import turns_into_itself
from sim import bodies
from sim.camera import DepthCamera, load_egl_renderer
from sim.contact_surface import contact_spring, set_contact_breaking
from sim.culling import TargetCulling, point_speed, time_to_travel, travel, turn_angle
from sim.ink import InkRecorder
from sim.panda import (
    ARM_JOINTS,
    FINGER_JOINTS,
    FINGER_LINKS,
    FINGER_MAX,
    GRIPPER_LINKS,
    HAND_JOINT,
    HAND_LINK,
    TCP_LINK,
    Panda,
)
from sim.world import World

log = logging.getLogger(__name__)

SETTLE_S = 0.5
DISPLACEMENT_BLEND_S = 0.2
CLEAR_STEPS = 6
SLIP_SATURATION = 0.98  # fraction of the grip's force cap at which the pen slips in the hand
# Parking: a pen at rest with neither the robot nor the held pen within the parking margin of
# its bounding box is held in place by a fixed constraint and its contacts with the rack, table,
# target and other pens are switched off; the robot (or the held pen) coming that close
# releases it again. Contacts of four resting pens with the rack were about 60 % of a plant
# step; a parked pen costs nothing. Checked every PARK_CHECK_STEPS steps; the margin is
# PARK_MIN_MARGIN_M plus how far the robot could move before the next check (its fastest
# point, accelerating at sim.culling.MAX_ACCEL): 4 mm while it draws, 31 mm at 1.5 m/s. The robot
# cannot close that before the next check, so a parked pen is never touched. A fixed 60 mm kept
# a rack pen on physics while the forearm passed 28 mm from it, drawing on the helmet; a 15 mm
# floor still did while it passed 5.4 mm above the red pen (a third of the steps, 170 µs each).
PARK_MIN_MARGIN_M = 0.002
PARK_MAX_MARGIN_M = 0.1  # the margin at 4.9 m/s, beyond any Panda motion
PARK_CHECK_STEPS = 4
#: A parked pen is checked again when the robot's fastest point could have come within the
#: margin (bounded by its speed at the check and MAX_ACCEL), at most this many steps later.
PARK_MAX_WAIT_STEPS = 48
#: A pen on physics with the robot near is looked at again this many steps later.
PARK_CROWDED_WAIT_STEPS = 24
#: No point of an arm link (or of a pen in the hand) is farther than this from the link's
#: centre of mass [m]: a point moves at most |v| + |w| times this.
PARK_LINK_REACH_M = 0.3
PARK_REST_CHECKS = 6  # consecutive checks at rest before a pen is parked
PARK_REST_SPEED = (2e-3, 0.05)  # [m/s], [rad/s]
#: An exact gap to a parked pen serves, less how far the link (or held pen) has moved since,
#: for at most this many steps (a closest-points query on a Panda link costs about 33 µs).
PARK_GAP_MAX_STEPS = 240
_ZERO7 = np.zeros(7)
_ZERO7.setflags(write=False)
_ZERO7_LIST = [0.0] * 7


@dataclass(frozen=True)
class GraspDisplacement:
    """The sampled in-hand fault: ``axial_m`` along the pen axis, ``tilt_rad`` about ``tilt_axis`` (pen frame)."""

    axial_m: float
    tilt_rad: float
    tilt_axis: tuple[float, float, float]


@dataclass
class _Hold:
    pen: str
    constraint: int
    T_comhand_compen: Pose  # as closed by physics
    displacement: GraspDisplacement
    T_target: Pose  # after the displacement
    blend: float = 0.0  # 0 → physics pose, 1 → displaced pose
    clear_steps: int = 0
    displaced: bool = False


class Plant:
    """The simulated physical world: Panda, table, rack with pens, target, depth camera."""

    def __init__(self, scene: SceneConfig, faults: FaultsConfig, seed: int = 0,
                 gui: bool = False) -> None:
        self.scene = scene
        self.faults = faults
        self.seed = seed
        self.rng = np.random.default_rng(seed)
        self.world = World("plant", gui=gui)
        c = self.client = self.world.client
        # EGL renders only bodies created after it is loaded: load it before the scene.
        if scene.camera.renderer != "tiny":
            load_egl_renderer(c)
        self.rate_hz = float(scene.plant.rate_hz)
        self.dt = 1.0 / self.rate_hz
        p.setTimeStep(self.dt, physicsClientId=c)
        p.setPhysicsEngineParameter(numSolverIterations=scene.plant.solver_iterations, physicsClientId=c)
        self.table = bodies.spawn_table(c)
        self.rack = bodies.spawn_rack(c, scene.rack, len(scene.pens), scene.pens)
        self.pen_specs = {spec.name: spec for spec in scene.pens}
        self.pens: dict[str, int] = {}
        for i, spec in enumerate(scene.pens):
            self.pens[spec.name] = bodies.spawn_pen(c, spec, self.rack.slot_poses[i])
        self.target = bodies.spawn_target(c, scene.target)
        set_contact_breaking(c, self.target.triangle_mesh)  # before the first step
        self.T_world_target = self.target.T_world_object  # the true pose (faults may move it)
        self._setup_target_contact()
        if faults.target.when == "start":
            self._displace_target()
        self.T_world_target_perceived = self.T_world_target  # where the target is when the camera looks
        self.panda = Panda(c, self_collision=False)
        self._arm_joints = list(ARM_JOINTS)
        self._arm_forces = self.panda.max_force.tolist()
        self._arm_kp, self._arm_kd = [0.2] * 7, [1.0] * 7
        self._setup_gripper()
        p.enableJointForceTorqueSensor(self.panda.body, HAND_JOINT, True, physicsClientId=c)
        cam = faults.camera
        calibration_error = Pose(cam.offset, Rotation.from_euler("xyz", cam.rotation).as_quat())
        self.camera = DepthCamera(c, scene.camera, np.random.default_rng([seed, 1]), calibration_error)
        self.sim_time = 0.0
        self.steps = 0
        self._q_cmd = np.array(self.panda.q())
        self._qd_cmd = np.zeros(7)
        self._finger_cmd = FINGER_MAX
        self._finger_force = scene.plant.gripper_force
        self._closing = False
        self._hold: _Hold | None = None
        self._grip_candidate_steps = 0
        self.grip_log: list[dict[str, float | str]] = []
        self.slip_log: list[dict[str, float | str | list[str]]] = []
        self.ink = InkRecorder(self, scene.plant.ink_threshold)
        #: Called after every ``observe_every_steps``-th step when set (a recording samples poses
        #: this way); None costs one comparison per step.
        self.step_observer: Callable[[], None] | None = None
        self.observe_every_steps = 1
        # pen -> (constraint, its bounding box: a parked pen does not move)
        self._parked: dict[str, tuple[int, tuple[list[float], list[float]]]] = {}
        self._rest_checks = {name: 0 for name in self.pens}
        self._park_due: dict[str, int] = {}  # a parked pen's next check (plant step)
        # parked pen -> {(body, link): (exact gap [m], step, position, quaternion of the link then)}
        self._park_gaps: dict[str, dict[tuple[int, int], tuple[float, int, tuple, tuple]]] = {}
        self.park_enabled = scene.plant.park_resting_pens
        self._all_links = list(range(p.getNumJoints(self.panda.body, physicsClientId=c)))
        self.culling = (TargetCulling(self) if scene.plant.cull_far_links and self.target.mesh_collision
                        else None)
        if self.culling is not None:
            self.culling.update()
        sigma = scene.plant.ft_noise_sigma
        self._wrench_sigma = np.array([sigma] * 3 + [sigma * 0.05] * 3)
        self._wrench_noise: list[list[float]] | None = [] if sigma > 0 else None
        self._noise_next = 0
        self.command_arm(self._q_cmd)
        self.step(int(SETTLE_S * self.rate_hz))

    # ---- set-up -----------------------------------------------------------
    def _setup_gripper(self) -> None:
        c, body = self.client, self.panda.body
        # Couple the fingers so they close symmetrically (see PROBES.md).
        gear = p.createConstraint(body, FINGER_JOINTS[0], body, FINGER_JOINTS[1], p.JOINT_GEAR,
                                  [1, 0, 0], [0, 0, 0], [0, 0, 0], physicsClientId=c)
        p.changeConstraint(gear, gearRatio=-1, erp=0.1, maxForce=50, physicsClientId=c)
        for link in FINGER_LINKS:
            p.changeDynamics(body, link, lateralFriction=1.2, spinningFriction=0.01,
                             rollingFriction=0.0, contactStiffness=1e5, contactDamping=1e3,
                             physicsClientId=c)

    def _setup_target_contact(self) -> None:
        f = self.faults.contact
        kwargs: dict[str, float] = {"lateralFriction": f.tip_friction}
        spring = contact_spring(self.target.triangle_mesh, f.target_stiffness, f.target_damping)
        if spring is not None:
            kwargs.update(contactStiffness=spring[0], contactDamping=spring[1])
        p.changeDynamics(self.target.body_id, -1, physicsClientId=self.client, **kwargs)

    def _displace_target(self) -> None:
        """Move the true target by the configured fault (once).

        A yaw that turns the target into itself (about the vertical through its origin: an
        upright cylinder, a sphere, a vase or bottle as a mesh file; tested on its surface by
        :func:`drawbot.surfaces.targets.turns_into_itself`): it occupies the same space, so no camera and
        no touch can see it, and only the target's frame, where ink is recorded, would turn. That
        frame has no mark to turn with, so the yaw is left out for such a target (otherwise a
        2 deg yaw of a 40 mm cylinder moved all ink 1.4 mm round it in the recorded frame: the
        letters were drawn where planned on the surface and scored 18-90 % coverage)."""
        f = self.faults.target
        T = self.target.T_world_object
        up = T.rotation.inv().apply([0.0, 0.0, 1.0])  # the vertical, in the object frame
        yaw = 0.0 if f.yaw and turns_into_itself(self.target.mesh, up, f.yaw) else f.yaw
        if f.yaw and not yaw:
            log.info("the target's yaw fault of %.2f deg turns a body of revolution about its axis: left out",
                     np.degrees(f.yaw))
        if not np.any(np.asarray(f.offset)) and yaw == 0.0:
            return
        R = Rotation.from_euler("z", yaw) * T.rotation
        self.T_world_target = Pose(T.position + np.asarray(f.offset), R.as_quat())
        p.resetBasePositionAndOrientation(self.target.body_id, *self.T_world_target.as_tuple(),
                                          physicsClientId=self.client)
        log.info("target displaced by %s m, %.2f rad", f.offset, yaw)

    # ---- commands (reached through sim.robot.RobotInterface) ---------------
    def command_arm(self, q: npt.ArrayLike, qd: npt.ArrayLike | None = None) -> None:
        self._q_cmd = np.array(q, dtype=float)
        self._qd_cmd = _ZERO7 if qd is None else np.array(qd, dtype=float)
        self._send_arm(self._q_cmd.tolist(), _ZERO7_LIST if qd is None else self._qd_cmd.tolist())

    def _send_arm(self, q: list[float], qd: list[float]) -> None:
        """The joint position (and velocity) set-point to the arm's motors."""
        p.setJointMotorControlArray(
            self.panda.body, self._arm_joints, p.POSITION_CONTROL, targetPositions=q, targetVelocities=qd,
            forces=self._arm_forces, positionGains=self._arm_kp, velocityGains=self._arm_kd,
            physicsClientId=self.client)

    def command_gripper(self, per_finger_m: float, force_n: float) -> None:
        """Drive each finger to ``per_finger_m`` with at most ``force_n`` [N]."""
        self._finger_cmd = float(np.clip(per_finger_m, 0.0, FINGER_MAX))
        self._finger_force = float(force_n)
        opening = self._finger_cmd > self.panda.finger_positions().mean() + 1e-4
        if opening and self._hold is not None:
            self._release()
        self._closing = not opening
        self._grip_candidate_steps = 0
        for j in FINGER_JOINTS:
            p.setJointMotorControl2(self.panda.body, j, p.POSITION_CONTROL, targetPosition=self._finger_cmd,
                                    force=self._finger_force, maxVelocity=0.1, physicsClientId=self.client)

    # ---- stepping ---------------------------------------------------------
    def step(self, n: int = 1) -> None:
        for _ in range(int(n)):
            p.stepSimulation(physicsClientId=self.client)
            self.steps += 1
            self.sim_time = self.steps * self.dt
            if self._hold is None and self._closing:
                self._try_grip()
            elif self._hold is not None:
                self._update_hold()
            self.ink.update()
            if self.culling is not None and self.steps >= self.culling.next_step:
                self.culling.update_due()
            if self.steps % PARK_CHECK_STEPS == 0:
                self._update_parking()
            if self.step_observer is not None and self.steps % self.observe_every_steps == 0:
                self.step_observer()

    def step_through(self, qa: np.ndarray, qb: np.ndarray, n: int) -> np.ndarray:
        """``n`` steps with the arm's set-point interpolated from ``qa`` to ``qb``; the mean
        wrist wrench over them (see :meth:`sim.robot.RobotInterface.step_through`)."""
        a, d = qa.tolist(), ((qb - qa) / max(1, n)).tolist()
        total = [0.0] * 6
        for j in range(1, n + 1):
            q = [x + j * dx for x, dx in zip(a, d, strict=True)]
            self._send_arm(q, _ZERO7_LIST)
            self.step(1)
            total = [t + w for t, w in zip(total, self._wrench_list(), strict=True)]
        self._q_cmd, self._qd_cmd = np.array(qb, dtype=float), _ZERO7
        return np.array(total) / max(1, n)

    # ---- parking resting pens ----------------------------------------------
    def park_margin(self) -> float:
        """The parking margin now [m]: PARK_MIN_MARGIN_M plus how far the robot's fastest point
        can get before the next check."""
        return self._park_margin_speed_states()[0]

    def _park_margin_speed_states(self) -> tuple[float, float, list[tuple]]:
        """The parking margin, the speed bound and the arm's link states they came from."""
        states = p.getLinkStates(self.panda.body, self._all_links, computeLinkVelocity=True,
                                 physicsClientId=self.client)
        speed = max(point_speed(s, PARK_LINK_REACH_M) for s in states)
        margin = min(PARK_MAX_MARGIN_M, PARK_MIN_MARGIN_M + travel(speed, PARK_CHECK_STEPS * self.dt))
        return margin, speed, states

    def _parked_gap(self, pen: str, body: int, near: set[tuple[int, int]], states: list[tuple],
                    margin: float) -> float:
        """A lower bound [m] on the distance from the robot and the held pen to a parked pen.

        Each (body, link) near it keeps the exact gap of its last closest-points query, less how
        far any point of it has moved since (its centre of mass plus its turn times
        PARK_LINK_REACH_M); a new query only when that bound is within the margin, or is old."""
        c = self.client
        known = self._park_gaps.setdefault(pen, {})
        gap = PARK_MAX_MARGIN_M
        for b, link in near:
            if b != self.panda.body:
                pos, quat = p.getBasePositionAndOrientation(b, physicsClientId=c)
            elif link >= 0:
                pos, quat = states[link][0], states[link][1]
            else:
                pos, quat = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)  # the fixed base
            rec = known.get((b, link))
            bound = -1.0
            if rec is not None and self.steps - rec[1] <= PARK_GAP_MAX_STEPS:
                g0, _, p0, q0 = rec
                bound = g0 - math.dist(pos, p0) - turn_angle(q0, quat) * PARK_LINK_REACH_M
            if bound <= margin:
                bound = min((cp[8] for cp in p.getClosestPoints(b, body, PARK_MAX_MARGIN_M, linkIndexA=link,
                                                                physicsClientId=c)), default=PARK_MAX_MARGIN_M)
                known[(b, link)] = (bound, self.steps, tuple(pos), tuple(quat))
            gap = min(gap, bound)
        return gap

    def _update_parking(self) -> None:
        c = self.client
        held = self._hold.pen if self._hold is not None else None
        margin: float | None = None  # worked out only when a parked pen is due, or something is near
        speed = 0.0
        states: list[tuple] = []  # the arm's link states, read with the margin
        intruders = {self.panda.body}
        if held is not None:
            intruders.add(self.pens[held])
        for name, body in self.pens.items():
            if name == held:
                self._rest_checks[name] = 0
                continue
            parked = self._parked.get(name)
            if self.steps < self._park_due.get(name, 0):
                continue  # parked: nothing can have come within the margin; crowded: it stays so a while
            box_lo, box_hi = parked[1] if parked is not None else p.getAABB(body, -1, physicsClientId=c)
            lo, hi = [v - PARK_MAX_MARGIN_M for v in box_lo], [v + PARK_MAX_MARGIN_M for v in box_hi]
            near = {(b, link) for b, link in p.getOverlappingObjects(lo, hi, physicsClientId=c) or ()
                    if b in intruders}
            # Bounding boxes first (one broad-phase query), then the exact distance for the
            # links they flag: an elbow's box is large, the elbow itself may be far.
            if (near or parked is not None) and margin is None:
                margin, speed, states = self._park_margin_speed_states()
            if parked is not None:  # how near the robot is: a parked pen is checked when it could be crowded
                assert margin is not None
                gap = self._parked_gap(name, body, near, states, margin)
                crowded = not self.park_enabled or gap <= margin
                if crowded:
                    self._unpark(name)
                else:
                    wait = int(time_to_travel(speed, gap - margin) / self.dt) // PARK_CHECK_STEPS * PARK_CHECK_STEPS
                    self._park_due[name] = self.steps + min(PARK_MAX_WAIT_STEPS, max(PARK_CHECK_STEPS, wait))
                continue
            crowded = not self.park_enabled or any(
                p.getClosestPoints(b, body, margin, linkIndexA=link, physicsClientId=c) for b, link in near)
            if crowded:  # on physics anyway: whether it may be parked can wait
                self._rest_checks[name] = 0
                self._park_due[name] = self.steps + PARK_CROWDED_WAIT_STEPS
                continue
            v, w = p.getBaseVelocity(body, physicsClientId=c)
            at_rest = (v[0] ** 2 + v[1] ** 2 + v[2] ** 2 < PARK_REST_SPEED[0] ** 2
                       and w[0] ** 2 + w[1] ** 2 + w[2] ** 2 < PARK_REST_SPEED[1] ** 2)
            self._rest_checks[name] = self._rest_checks[name] + 1 if at_rest else 0
            if self._rest_checks[name] >= PARK_REST_CHECKS:
                self._park(name, (list(box_lo), list(box_hi)))

    def _contact_partners(self, body: int) -> list[tuple[int, int]]:
        """(body, link) pairs a parked pen stops touching: everything but the robot."""
        c = self.client
        others = [self.rack.body_id, self.table, self.target.body_id,
                  *(b for b in self.pens.values() if b != body)]
        return [(o, link) for o in others for link in range(-1, p.getNumJoints(o, physicsClientId=c))]

    def _park(self, pen: str, zone: tuple[list[float], list[float]]) -> None:
        c, body = self.client, self.pens[pen]
        pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=c)
        cid = p.createConstraint(body, -1, -1, -1, p.JOINT_FIXED, [0, 0, 0], [0, 0, 0], pos,
                                 [0, 0, 0, 1], orn, physicsClientId=c)
        p.changeConstraint(cid, maxForce=100.0, physicsClientId=c)
        for other, link in self._contact_partners(body):
            p.setCollisionFilterPair(body, other, -1, link, 0, physicsClientId=c)
        self._parked[pen] = (cid, zone)
        self._park_due[pen] = 0
        self._park_gaps[pen] = {}

    def _unpark(self, pen: str) -> None:
        c, body = self.client, self.pens[pen]
        self._park_due[pen] = 0
        cid, _ = self._parked.pop(pen)
        p.removeConstraint(cid, physicsClientId=c)
        for other, link in self._contact_partners(body):
            p.setCollisionFilterPair(body, other, -1, link, 1, physicsClientId=c)
        p.resetBaseVelocity(body, [0, 0, 0], [0, 0, 0], physicsClientId=c)
        bodies.wake(c, body)
        self._rest_checks[pen] = 0

    def parked_pens(self) -> list[str]:
        return sorted(self._parked)

    def set_pen_pose(self, pen: str, T_world_pen: Pose) -> None:
        """Teleport a pen (benches and tests set up scenes this way); a parked pen is released first."""
        if pen in self._parked:
            self._unpark(pen)
        self._park_due.pop(pen, None)
        bodies.set_pen_pose(self.client, self.pens[pen], self.pen_specs[pen], T_world_pen)

    # ---- grasp model ------------------------------------------------------
    def _finger_contacts(self) -> set[int]:
        touched: list[set[int]] = []
        for link in FINGER_LINKS:
            pts = p.getContactPoints(bodyA=self.panda.body, linkIndexA=link, physicsClientId=self.client)
            touched.append({cp[2] for cp in pts if cp[2] in self.pens.values() and cp[9] > 0.05})
        return touched[0] & touched[1]

    def _try_grip(self) -> None:
        common = self._finger_contacts()
        moving = np.max(np.abs([s[1] for s in p.getJointStates(self.panda.body, list(FINGER_JOINTS),
                                                                physicsClientId=self.client)]))
        if not common or moving > 2e-3:
            self._grip_candidate_steps = 0
            return
        self._grip_candidate_steps += 1
        if self._grip_candidate_steps < 4:
            return
        body = next(iter(common))
        name = next(n for n, b in self.pens.items() if b == body)
        self._grip(name)

    def _grip(self, pen: str) -> None:
        c, body = self.client, self.pens[pen]
        T_w_comhand = self.panda.link_com_pose(HAND_LINK)
        pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=c)
        T_w_compen = Pose(pos, orn)
        T_ch_cp = T_w_comhand.inverse() @ T_w_compen
        cid = p.createConstraint(self.panda.body, HAND_LINK, body, -1, p.JOINT_FIXED, [0, 0, 0],
                                 T_ch_cp.position.tolist(), [0, 0, 0], T_ch_cp.quaternion.tolist(),
                                 physicsClientId=c)
        p.changeConstraint(cid, maxForce=self.faults.contact.hold_force, physicsClientId=c)
        if self.faults.target.when == "first_grasp" and not self.grip_log:
            self._displace_target()
        for link in GRIPPER_LINKS:
            p.setCollisionFilterPair(self.panda.body, body, link, -1, 0, physicsClientId=c)
        # The fingers stay where they closed on the barrel (their collisions with the pen are
        # off now: the constraint holds it).
        for j, pos in zip(FINGER_JOINTS, self.panda.finger_positions(), strict=True):
            p.setJointMotorControl2(self.panda.body, j, p.POSITION_CONTROL, targetPosition=float(pos),
                                    force=self._finger_force, physicsClientId=c)
        disp = self._sample_displacement()
        T_target = self._displaced(pen, T_ch_cp, disp)
        self._hold = _Hold(pen=pen, constraint=cid, T_comhand_compen=T_ch_cp, displacement=disp,
                           T_target=T_target)
        self.grip_log.append({"pen": pen, "sim_time": round(self.sim_time, 4),
                              "axial_mm": round(disp.axial_m * 1e3, 3),
                              "tilt_deg": round(float(np.degrees(disp.tilt_rad)), 3)})
        log.debug("gripped %s; pending displacement %s", pen, disp)

    def _sample_displacement(self) -> GraspDisplacement:
        f = self.faults.grasp
        axial = float(self.rng.uniform(-f.axial, f.axial)) if f.axial > 0 else 0.0
        tilt = float(self.rng.uniform(0.0, f.tilt)) if f.tilt > 0 else 0.0
        phi = float(self.rng.uniform(0.0, 2 * np.pi))
        return GraspDisplacement(axial, tilt, (float(np.cos(phi)), float(np.sin(phi)), 0.0))

    def _displaced(self, pen: str, T_ch_cp: Pose, d: GraspDisplacement) -> Pose:
        """T_comhand_compen after sliding ``d.axial_m`` and tilting about the grasp point."""
        body = self.pens[pen]
        pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=self.client)
        T_pen_com = self.true_pen_pose(pen).inverse() @ Pose(pos, orn)  # constant for a rigid body
        T_ch_pen = T_ch_cp @ T_pen_com.inverse()
        # Grasp point: the point of the pen axis nearest the TCP, in the pen frame.
        T_hand_tcp = self.panda.link_com_pose(HAND_LINK).inverse() @ self.panda.link_pose(TCP_LINK)
        tcp_in_pen = T_ch_pen.inverse().apply(T_hand_tcp.position)
        pivot = np.array([0.0, 0.0, float(tcp_in_pen[2])])
        R = Rotation.from_rotvec(np.asarray(d.tilt_axis) * d.tilt_rad)
        # In the pen frame: rotate about the pivot, then slide along the (new) axis.
        shift = Pose(pivot + R.apply(-pivot) + R.apply([0.0, 0.0, d.axial_m]), R.as_quat())
        return T_ch_pen @ shift @ T_pen_com

    def _update_hold(self) -> None:
        h = self._hold
        assert h is not None
        c = self.client
        if not h.displaced:
            body = self.pens[h.pen]
            touching = [cp for cp in p.getContactPoints(bodyA=body, physicsClientId=c)
                        if cp[2] != self.panda.body]
            h.clear_steps = 0 if touching else h.clear_steps + 1
            if h.clear_steps >= CLEAR_STEPS:
                h.displaced = True
        if h.displaced and h.blend >= 1.0:
            self._slip_if_saturated(h)
        if h.displaced and h.blend < 1.0:
            h.blend = min(1.0, h.blend + 1.0 / max(1.0, DISPLACEMENT_BLEND_S * self.rate_hz))
            a, b = h.T_comhand_compen, h.T_target
            pos = (1 - h.blend) * a.position + h.blend * b.position
            q = Slerp([0.0, 1.0], Rotation.from_quat([a.quaternion, b.quaternion]))([h.blend])[0].as_quat()
            self._set_hold_pose(h, Pose(pos, q))

    def _slip_if_saturated(self, h: _Hold) -> None:
        """Plastic slip: when the grip's force saturates on any axis, the pen stays where
        the load pushed it (the constraint is re-anchored at the current relative pose)."""
        c = self.client
        state = p.getConstraintState(h.constraint, physicsClientId=c)
        cap = self.faults.contact.hold_force
        if max(abs(v) for v in state[:3]) < SLIP_SATURATION * cap:
            return
        pos, orn = p.getBasePositionAndOrientation(self.pens[h.pen], physicsClientId=c)
        T_now = self.panda.link_com_pose(HAND_LINK).inverse() @ Pose(pos, orn)
        slipped = T_now.distance_to(h.T_target)
        turned = T_now.angle_to(h.T_target)
        h.T_target = T_now
        self._set_hold_pose(h, T_now)
        touching = sorted({self._body_label(cp[2]) for cp in p.getContactPoints(bodyA=self.pens[h.pen],
                                                                                   physicsClientId=c)
                           if cp[9] > 0.0})
        self.slip_log.append({"pen": h.pen, "sim_time": round(self.sim_time, 4),
                              "slip_mm": round(slipped * 1e3, 3), "turn_deg": round(float(np.degrees(turned)), 3),
                              "touching": touching})

    def _body_label(self, body: int) -> str:
        """A body's name for logs: a pen's colour, "target", "rack", "table" or "robot"."""
        for name, bid in self.pens.items():
            if bid == body:
                return f"pen {name}"
        if body == self.target.body_id:
            return "target"
        if body == self.rack.body_id:
            return "rack"
        if body == self.panda.body:
            return "robot"
        return "table" if body == getattr(self, "table", None) else f"body {body}"

    def _set_hold_pose(self, h: _Hold, T_ch_cp: Pose) -> None:
        """Move the grip to ``T_ch_cp``: the constraint keeps parent frame F_p = the closing pose,
        and enforces T_ch_cp = F_p · F_c⁻¹, so the child frame becomes F_c = T_ch_cp⁻¹ · F_p."""
        child = T_ch_cp.inverse() @ h.T_comhand_compen
        p.changeConstraint(h.constraint, jointChildPivot=child.position.tolist(),
                           jointChildFrameOrientation=child.quaternion.tolist(),
                           maxForce=self.faults.contact.hold_force, physicsClientId=self.client)

    def _release(self) -> None:
        h = self._hold
        if h is None:
            return
        p.removeConstraint(h.constraint, physicsClientId=self.client)
        body = self.pens[h.pen]
        for link in GRIPPER_LINKS:
            p.setCollisionFilterPair(self.panda.body, body, link, -1, 1, physicsClientId=self.client)
        self._hold = None

    # ---- sensors (reached through the robot interface) ---------------------
    def joint_positions(self) -> np.ndarray:
        return self.panda.q()

    def joint_velocities(self) -> np.ndarray:
        return self.panda.qd()

    def finger_positions(self) -> np.ndarray:
        return self.panda.finger_positions()

    def finger_velocities(self) -> np.ndarray:
        states = p.getJointStates(self.panda.body, list(FINGER_JOINTS), physicsClientId=self.client)
        return np.array([s[1] for s in states])

    def wrist_wrench(self) -> np.ndarray:
        """Reaction wrench (Fx, Fy, Fz, Mx, My, Mz) at the hand joint [N, N·m], noisy."""
        return np.array(self._wrench_list())

    def _wrench_list(self) -> list[float]:
        """:meth:`wrist_wrench` as six floats (the drawing loop reads it every plant step)."""
        w = p.getJointState(self.panda.body, HAND_JOINT, physicsClientId=self.client)[2]
        if self._wrench_noise is None:
            return list(w)
        if self._noise_next >= len(self._wrench_noise):  # drawn in blocks: one rng call per 1024
            self._wrench_noise = (self.rng.normal(0.0, 1.0, (1024, 6)) * self._wrench_sigma).tolist()
            self._noise_next = 0
        e = self._wrench_noise[self._noise_next]
        self._noise_next += 1
        return [a + b for a, b in zip(w, e, strict=True)]

    # ---- ground truth (evaluator only) --------------------------------------
    def true_pen_pose(self, pen: str) -> Pose:
        return bodies.pen_pose(self.client, self.pens[pen], self.pen_specs[pen])

    def true_camera_pose(self) -> Pose:
        """T_world_camera of the depth camera's optical frame as it truly is (calibration faults
        included)."""
        return self.camera.true_pose

    def true_held_pen(self) -> str | None:
        return None if self._hold is None else self._hold.pen

    def true_T_tcp_pen(self) -> Pose | None:
        """The held pen's true pose in the TCP frame, or None."""
        if self._hold is None:
            return None
        return self.panda.tcp_pose().inverse() @ self.true_pen_pose(self._hold.pen)

    def true_displacement(self) -> GraspDisplacement | None:
        return None if self._hold is None else self._hold.displacement

    def close(self) -> None:
        set_contact_breaking(self.client, False)  # a process-wide value: PyBullet's default again
        self.world.close()

