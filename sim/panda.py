"""The Franka Panda from pybullet_data: joint indices, limits, kinematics helpers."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pybullet as p

from drawbot.geometry import Pose
from drawbot.planning.kinematics import SerialChain
from drawbot.trajectory.limits import as_joint_vector

PANDA_URDF = "franka_panda/panda.urdf"
ARM_JOINTS: tuple[int, ...] = (0, 1, 2, 3, 4, 5, 6)
FINGER_JOINTS: tuple[int, int] = (9, 10)
HAND_JOINT = 8  # panda_hand_joint: the wrist F/T sensor sits here
HAND_LINK = 8
TCP_LINK = 11  # panda_grasptarget, between the finger pads
FINGER_LINKS: tuple[int, int] = (9, 10)
GRIPPER_LINKS: tuple[int, ...] = (8, 9, 10, 11)
FINGER_MAX = 0.04  # per finger [m]
HOME_Q: tuple[float, ...] = (0.0, -0.6, 0.0, -2.3, 0.0, 1.75, 0.785)
# Pairs that touch in every configuration and must not count as self-collision.
ALWAYS_TOUCHING: tuple[tuple[int, int], ...] = ((6, 8), (9, 10), (7, 9), (7, 10), (6, 9), (6, 10))


_ARM_JOINT_LIST = list(ARM_JOINTS)
_ZERO_VELOCITIES = [[0.0]] * len(ARM_JOINTS)


class Panda:
    """A Panda body in one client; ``set_q`` teleports, ``tcp_pose`` is forward kinematics."""

    def __init__(self, client: int, self_collision: bool = False,
                 base: Pose | None = None) -> None:
        self.client = client
        base = base or Pose()
        flags = p.URDF_USE_INERTIA_FROM_FILE
        if self_collision:
            flags |= p.URDF_USE_SELF_COLLISION
        self.body = p.loadURDF(PANDA_URDF, base.position.tolist(), base.quaternion.tolist(),
                               useFixedBase=True, flags=flags, physicsClientId=client)
        info = [p.getJointInfo(self.body, j, physicsClientId=client) for j in ARM_JOINTS]
        self.lower = np.array([i[8] for i in info])
        self.upper = np.array([i[9] for i in info])
        self.max_force = np.array([i[10] for i in info])
        self.max_velocity = np.array([i[11] for i in info])
        if self_collision:
            for a, b in ALWAYS_TOUCHING:
                p.setCollisionFilterPair(self.body, self.body, a, b, 0, physicsClientId=client)
        self.set_q(HOME_Q)
        self.set_fingers(FINGER_MAX)

    @property
    def dof(self) -> int:
        return len(ARM_JOINTS)

    def set_q(self, q: npt.ArrayLike) -> None:
        """Teleport the arm joints to ``q`` (7,) [rad], zero velocity."""
        qv = as_joint_vector(q, self.dof)
        p.resetJointStatesMultiDof(self.body, _ARM_JOINT_LIST, [[v] for v in qv.tolist()],
                                   targetVelocities=_ZERO_VELOCITIES, physicsClientId=self.client)

    def set_fingers(self, per_finger_m: float) -> None:
        """Teleport both fingers to an opening of ``per_finger_m`` each."""
        for j in FINGER_JOINTS:
            p.resetJointState(self.body, j, per_finger_m, 0.0, physicsClientId=self.client)

    def q(self) -> np.ndarray:
        states = p.getJointStates(self.body, list(ARM_JOINTS), physicsClientId=self.client)
        return np.array([s[0] for s in states])

    def qd(self) -> np.ndarray:
        states = p.getJointStates(self.body, list(ARM_JOINTS), physicsClientId=self.client)
        return np.array([s[1] for s in states])

    def finger_positions(self) -> np.ndarray:
        states = p.getJointStates(self.body, list(FINGER_JOINTS), physicsClientId=self.client)
        return np.array([s[0] for s in states])

    def link_pose(self, link: int) -> Pose:
        """World pose of a link's URDF frame (not its centre of mass)."""
        s = p.getLinkState(self.body, link, computeForwardKinematics=True, physicsClientId=self.client)
        return Pose(s[4], s[5])

    def link_com_pose(self, link: int) -> Pose:
        """World pose of a link's centre-of-mass frame (the frame constraints use)."""
        s = p.getLinkState(self.body, link, computeForwardKinematics=True, physicsClientId=self.client)
        return Pose(s[0], s[1])

    def tcp_pose(self) -> Pose:
        """T_world_tcp: the grasp target between the finger pads."""
        return self.link_pose(TCP_LINK)

    def within_limits(self, q: npt.ArrayLike, margin: float = 1e-4) -> bool:
        qv = np.asarray(q, dtype=float)
        return bool(np.all(qv >= self.lower + margin) and np.all(qv <= self.upper - margin))

    def clip(self, q: npt.ArrayLike) -> np.ndarray:
        return np.clip(np.asarray(q, dtype=float), self.lower, self.upper)


def panda_chain(panda: Panda) -> SerialChain:
    """``panda``'s arm as a SerialChain ending at the TCP (``panda_grasptarget``): its joint
    frames read from the PyBullet model at q = 0 (the arm is put back where it was)."""
    c = panda.client
    q_saved = panda.q()
    panda.set_q(np.zeros(7))
    frames = [panda.link_pose(j).matrix() for j in ARM_JOINTS]
    T_tcp = panda.link_pose(TCP_LINK).matrix()
    axes = np.array([p.getJointInfo(panda.body, j, physicsClientId=c)[13] for j in ARM_JOINTS], dtype=float)
    panda.set_q(q_saved)
    origins = [np.eye(4)] + [np.linalg.inv(frames[i - 1]) @ frames[i] for i in range(1, 7)]
    return SerialChain(T_world_base=frames[0], origins=np.array(origins), axes=axes,
                       T_last_tool=np.linalg.inv(frames[-1]) @ T_tcp,
                       lower=panda.lower.copy(), upper=panda.upper.copy())


def reference_chain() -> SerialChain:
    """The Panda's SerialChain read from a Panda of its own, in a private DIRECT client: forward
    kinematics for an observer, which must not move a run's arm (:func:`panda_chain`
    teleports the arm it reads and back, which changes what the plant does next)."""
    from sim.world import World

    with World("reference chain") as world:
        return panda_chain(Panda(world.client))
