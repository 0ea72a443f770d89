"""The robot and the camera as skills see them: structural protocols, no simulator.

A skill's context (:class:`skills.context.SkillContext`) holds one of each. The
simulated world satisfies them with :class:`sim.robot.RobotInterface` and
:class:`sim.camera.CameraView`; a real arm and sensor would with their drivers.
Neither protocol passes ground truth: the robot reports its encoders, gripper
and wrist sensor, the camera its noisy world-frame cloud and its *calibrated*
pose.

Units: joints [rad], [rad/s]; lengths [m]; forces [N], torques [N·m]; time [s].
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from drawbot.geometry.pose import Pose
from drawbot.perception.camera import Intrinsics
from drawbot.perception.cloud import PointCloud


@runtime_checkable
class Robot(Protocol):
    """A 7-joint arm with a two-finger gripper and a wrist force/torque sensor, stepped in
    control steps of ``dt`` seconds."""

    @property
    def dt(self) -> float:
        """One control step [s]."""
        ...

    @property
    def sim_time(self) -> float:
        """Time since the run started [s]."""
        ...

    def step(self, n: int = 1) -> None:
        """Advance ``n`` control steps with the current set-points."""
        ...

    def step_through(self, q_from: npt.ArrayLike, q_to: npt.ArrayLike, n: int) -> np.ndarray:
        """Advance ``n`` steps with the joint set-point moved linearly from ``q_from`` (7,)
        to ``q_to`` (7,) [rad]; the mean wrist wrench (6,) [N, N·m] over them."""
        ...

    def watch_first_step(self) -> None:
        """Start noting the wall time of the next step (a skill's planning/executing split)."""
        ...

    def first_step_wall(self) -> float | None:
        """``time.perf_counter()`` at the first step since :meth:`watch_first_step`, or None."""
        ...

    def joint_positions(self) -> np.ndarray:
        """Encoder reading (7,) [rad]."""
        ...

    def joint_velocities(self) -> np.ndarray:
        """Joint velocities (7,) [rad/s]."""
        ...

    def command_joints(self, q: npt.ArrayLike, qd: npt.ArrayLike | None = None) -> None:
        """Set the joint position set-point (7,) [rad] (and velocity feed-forward [rad/s])."""
        ...

    def gripper_open(self, width_m: float = ..., force_n: float = ...) -> None:
        """Open to a total finger gap of ``width_m`` (default: fully) with ``force_n`` per finger."""
        ...

    def gripper_close(self, force_n: float | None = None) -> None:
        """Close with at most ``force_n`` per finger (default: the gripper's own force)."""
        ...

    def gripper_width(self) -> float:
        """Total gap between the fingers [m], from the finger encoders."""
        ...

    def gripper_speed(self) -> float:
        """How fast the gap changes, |d width / dt| [m/s]."""
        ...

    def wrist_wrench(self) -> np.ndarray:
        """Wrist force/torque (6,) [N, N·m] in the hand-joint frame."""
        ...

    @property
    def wrench_noise_sigma_n(self) -> float:
        """The wrist sensor's force noise, one sigma per reading [N] (its datasheet figure)."""
        ...


@runtime_checkable
class Camera(Protocol):
    """A fixed, calibrated depth camera."""

    @property
    def T_world_camera(self) -> Pose:
        """The calibrated pose of the optical frame (x right, y down, z along the view),
        with :attr:`correction` applied."""
        ...

    @property
    def correction(self) -> Pose:
        """E, a self-calibration's correction of the installed calibration: the pose in use
        is T_world_camera(installed) · E (the identity until :meth:`set_correction`)."""
        ...

    def set_correction(self, T_installed_corrected: Pose) -> None:
        """Use T_world_camera(installed) · ``T_installed_corrected`` from now on, for the pose
        and for back-projecting every later capture."""
        ...

    @property
    def intrinsics(self) -> Intrinsics:
        """Pinhole intrinsics [px]."""
        ...

    def capture(self) -> PointCloud:
        """One noisy point cloud of everything in view: world frame [m], background dropped,
        back-projected with :attr:`T_world_camera`."""
        ...
