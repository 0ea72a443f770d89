"""MoveToJoints with the held pen pressed on the target (as a drawing error leaves it): the
motion backs the pen off along its axis first, then moves; judged from the plant's contacts."""

from __future__ import annotations

import numpy as np
import py_trees
import pybullet as p
from skilltest import Status, context, tick_tree

from drawbot.geometry import Pose
from sim.panda import HOME_Q
from sim.session import Session
from skills.motion import MoveToJoints, MoveToJointsParams
from skills.pick import Pick, PickParams

PEN = "black"
TOP_M = (0.55, -0.12, 0.1)  # the default scene's cylinder: the centre of its top [m]
UPRIGHT = (0.0, 0.0, 0.0, 1.0)  # the pen frame as the world: apex down


def _pen_on_target_n(session: Session) -> float:
    """The plant's normal force [N] between the held pen and the target (ground truth)."""
    plant = session.plant
    cps = p.getContactPoints(plant.pens[PEN], plant.target.body_id, physicsClientId=plant.client)
    return float(sum(cp[9] for cp in cps))


def test_a_pen_pressed_on_the_target_is_backed_off_before_moving_home(session: Session) -> None:
    ctx = context(session)
    pick = Pick("pick", PickParams(pen=PEN))
    above = MoveToJoints("above", MoveToJointsParams(q=tuple(HOME_Q)))
    history = tick_tree(py_trees.composites.Sequence("pick", memory=True, children=[pick, above]), ctx)
    assert history[-1]["pick"] == Status.SUCCESS
    belief, robot = session.belief, session.robot
    T_pen_tcp = belief.attachment.T_tcp_pen.inverse()  # type: ignore[union-attr]
    x, y, z = TOP_M
    q_up = belief.ik(Pose((x, y, z + 0.03), UPRIGHT) @ T_pen_tcp, robot.joint_positions())
    q_in = belief.ik(Pose((x, y, z - 0.001), UPRIGHT) @ T_pen_tcp, q_up)
    for q in (q_up, q_in):  # the plant driven there directly, as a drawing error leaves the arm
        q0 = robot.joint_positions()
        for s in np.linspace(0.0, 1.0, 480)[1:]:
            robot.command_joints(q0 + s * (q - q0))
            robot.step(1)
        robot.step(240)
    assert _pen_on_target_n(session) > 1.0
    assert belief.collisions(robot.joint_positions()), "the pen should start in contact"

    home = MoveToJoints("home", MoveToJointsParams(q=tuple(HOME_Q)))
    history = tick_tree(py_trees.composites.Sequence("home", memory=True, children=[home]), ctx)
    assert all(h["home"] == Status.RUNNING for h in history[:-1]) and len(history) > 2
    assert history[-1]["home"] == Status.SUCCESS, home.feedback_message
    np.testing.assert_allclose(robot.joint_positions(), HOME_Q, atol=3e-3)
    assert _pen_on_target_n(session) == 0.0
    assert session.plant.true_held_pen() == PEN
