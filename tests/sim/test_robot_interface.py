"""The robot interface's streamed set-points: RobotInterface.step_through against the same
set-points commanded one plant step at a time; the session hands skills the protocols."""

from __future__ import annotations

import numpy as np

from drawbot.config.scene import FaultsConfig, PlantSpec, SceneConfig
from drawbot.interfaces import Camera, Robot
from sim.session import Session


def _scene() -> SceneConfig:
    return SceneConfig(plant=PlantSpec(ft_noise_sigma=0.0))


def test_step_through_is_the_same_motion_as_commanding_every_step() -> None:
    moves = 30
    with Session(_scene(), FaultsConfig(), seed=0) as session:
        robot = session.robot
        q0 = robot.joint_positions()
        q1 = q0 + np.array([0.02, -0.01, 0.0, 0.015, 0.0, 0.01, 0.0])
        means = []
        for k in range(moves):
            a, b = q0 + (q1 - q0) * (k / moves), q0 + (q1 - q0) * ((k + 1) / moves)
            means.append(robot.step_through(a, b, 4))
        q_streamed, t_streamed = robot.joint_positions(), robot.sim_time
    with Session(_scene(), FaultsConfig(), seed=0) as session:
        robot = session.robot
        readings = []
        for k in range(moves):
            a, b = q0 + (q1 - q0) * (k / moves), q0 + (q1 - q0) * ((k + 1) / moves)
            for j in range(1, 5):
                robot.command_joints(a + (b - a) * (j / 4))
                robot.step(1)
                readings.append(robot.wrist_wrench())
        q_stepped, t_stepped = robot.joint_positions(), robot.sim_time
    assert abs(t_streamed - t_stepped) < 1e-12
    assert np.max(np.abs(q_streamed - q_stepped)) < 1e-9
    assert np.allclose(q_stepped, q1, atol=2e-3)  # the arm got there
    # each call's wrench is the mean of its four steps' readings
    stepped = np.mean(np.array(readings).reshape(moves, 4, 6), axis=1)
    assert np.allclose(np.array(means), stepped, atol=1e-6)


def test_the_session_hands_skills_a_robot_and_a_camera_protocol() -> None:
    with Session(_scene(), FaultsConfig(), seed=0) as session:
        assert isinstance(session.robot, Robot) and isinstance(session.camera, Camera)
        assert not hasattr(session.camera, "client") and not hasattr(session.camera, "render")
        assert session.robot.wrench_noise_sigma_n == 0.0 and session.robot.dt == session.plant.dt
