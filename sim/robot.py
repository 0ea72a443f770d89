"""The robot interface: everything a skill may do to or read from the plant.

Joint commands, gripper open/close with a force limit, joint encoders, the
wrist force/torque reading, and stepping time. No ground truth passes through
here: the held pen's true pose, the target's true pose and the injected
faults stay inside :class:`sim.plant.Plant`.
"""

from __future__ import annotations

import time

import numpy as np
import numpy.typing as npt

from drawbot.trajectory.limits import as_joint_vector
from sim.panda import FINGER_MAX
from sim.plant import Plant


class RobotInterface:
    """The Panda as a skill sees it (a thin, honest view of the plant); it satisfies
    :class:`drawbot.interfaces.Robot`."""

    dof = 7

    def __init__(self, plant: Plant) -> None:
        self._plant = plant
        self.rate_hz = plant.rate_hz
        self.dt = plant.dt
        self._encoder_sigma = plant.scene.plant.encoder_noise_sigma
        self._ft_sigma = float(plant.scene.plant.ft_noise_sigma)
        self._rng = np.random.default_rng([plant.seed, 2])
        self._first_step_wall: float | None = None
        self._watching = False

    # time
    @property
    def sim_time(self) -> float:
        return self._plant.sim_time

    def step(self, n: int = 1) -> None:
        """Advance the plant ``n`` control steps of ``dt`` seconds."""
        self._note_first_step()
        self._plant.step(n)

    def _note_first_step(self) -> None:
        if self._watching:
            self._first_step_wall = time.perf_counter()
            self._watching = False

    def step_through(self, q_from: npt.ArrayLike, q_to: npt.ArrayLike, n: int) -> np.ndarray:
        """Advance ``n`` plant steps with the joint set-point moved linearly from ``q_from`` to
        ``q_to`` (reached at the last step); returns the mean wrist wrench (6,) over them, as
        :meth:`wrist_wrench` reads it. A control loop's step between its control ticks."""
        qa = as_joint_vector(q_from, self.dof, "q_from")
        qb = as_joint_vector(q_to, self.dof, "q_to")
        self._note_first_step()
        return self._plant.step_through(qa, qb, int(n))

    def watch_first_step(self) -> None:
        """Start noting the wall time of the next :meth:`step` (for the run's time split)."""
        self._first_step_wall = None
        self._watching = True

    def first_step_wall(self) -> float | None:
        """perf_counter() at the first step since :meth:`watch_first_step`, or None."""
        self._watching = False
        return self._first_step_wall

    # arm
    def joint_positions(self) -> np.ndarray:
        """Encoder reading (7,) [rad]."""
        q = self._plant.joint_positions()
        if self._encoder_sigma > 0:
            q = q + self._rng.normal(0.0, self._encoder_sigma, q.shape)
        return q

    def joint_velocities(self) -> np.ndarray:
        return self._plant.joint_velocities()

    def command_joints(self, q: npt.ArrayLike, qd: npt.ArrayLike | None = None) -> None:
        """Set the joint position (and velocity feed-forward) set-point for the next steps."""
        qv = as_joint_vector(q, self.dof, "q")
        qdv = None if qd is None else as_joint_vector(qd, self.dof, "qd")
        self._plant.command_arm(qv, qdv)

    # gripper
    def gripper_open(self, width_m: float = 2 * FINGER_MAX, force_n: float = 40.0) -> None:
        """Open to a total finger gap of ``width_m``."""
        self._plant.command_gripper(min(width_m, 2 * FINGER_MAX) / 2.0, force_n)

    def gripper_close(self, force_n: float | None = None) -> None:
        """Close with at most ``force_n`` per finger (default: the plant's gripper force)."""
        force = self._plant.scene.plant.gripper_force if force_n is None else force_n
        self._plant.command_gripper(0.0, force)

    def gripper_width(self) -> float:
        """Total gap between the fingers [m], from the finger encoders."""
        return float(np.sum(self._plant.finger_positions()))

    def gripper_speed(self) -> float:
        """|d width / dt| [m/s]."""
        return float(np.sum(np.abs(self._plant.finger_velocities())))

    # sensing
    def wrist_wrench(self) -> np.ndarray:
        """Wrist force/torque (6,) [N, N·m] in the hand-joint frame."""
        return self._plant.wrist_wrench()

    @property
    def wrench_noise_sigma_n(self) -> float:
        """The wrist sensor's force noise, one sigma per reading [N]: its datasheet figure,
        what a force filter is tuned with."""
        return self._ft_sigma
