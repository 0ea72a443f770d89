"""The grasp model, from the plant's ground truth.

* A closed gripper holds a pen through fast moves (TCP peak ≥ 1 m/s, direction changes).
* The true in-hand pose differs from the planned grasp by the physics of closing plus
  the seeded displacement, and nothing more.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import py_trees
import pytest
from skilltest_path import add_skilltest_path

add_skilltest_path()
from skilltest import context, make_session, tick_tree  # noqa: E402

from drawbot.trajectory.limits import panda_limits  # noqa: E402
from drawbot.trajectory.timing import time_point_to_point  # noqa: E402
from sim.session import Session  # noqa: E402
from skills.execution import follow  # noqa: E402
from skills.pick import Pick, PickParams  # noqa: E402


@pytest.fixture(scope="module")
def held() -> Iterator[Session]:
    """A session whose robot holds the red pen, with a known injected displacement."""
    py_trees.blackboard.Blackboard.clear()
    s = make_session(seed=11, axial=0.003, tilt=0.05)
    tick_tree(py_trees.composites.Sequence("seq", memory=True, children=[Pick("pick", PickParams(pen="red"))]),
              context(s))
    assert s.plant.true_held_pen() == "red"
    s.robot.step(120)  # let the displacement blend in
    yield s
    s.close()
    py_trees.blackboard.Blackboard.clear()


def test_true_grasp_differs_from_the_plan_by_the_injected_displacement(held: Session) -> None:
    log = held.plant.grip_log[-1]
    T_true = held.plant.true_T_tcp_pen()
    T_plan = held.belief.attachment.T_tcp_pen
    assert T_true is not None
    # Along the pen axis: the planned grasp height vs the true one.
    axis = T_plan.R[:, 2]
    axial = float(np.dot(T_plan.position - T_true.position, axis))
    tilt = np.degrees(T_true.angle_to(T_plan))
    assert abs(log["axial_mm"]) > 0.3 and log["tilt_deg"] > 0.3  # the fault is really injected
    # The pen slid by the injected amount (axial measured plan - true, so the sign flips) and
    # tilted by it; what closing itself did on top of that stays under 0.5 mm / 0.5 deg.
    assert abs(axial * 1e3 + log["axial_mm"]) < 0.5
    assert abs(tilt - log["tilt_deg"]) < 0.5
    assert T_true.distance_to(T_plan) > 1e-4  # only perception could reveal it


def test_grasp_holds_through_a_fast_move_with_direction_changes(held: Session) -> None:
    ctx = context(held)
    robot, belief = held.robot, held.belief
    qa = robot.joint_positions()
    qb = qa + np.array([1.2, 0.35, 0.0, 0.45, 0.0, -0.3, 0.0])
    limits = panda_limits(1.0)
    legs = [time_point_to_point(qa, qb, limits), time_point_to_point(qb, qa, limits),
            time_point_to_point(qa, qb, limits)]
    # Peak TCP speed of the planned motion, by finite differences of FK.
    ts = np.linspace(0.0, legs[0].duration, 200)
    tcp = np.array([belief.fk(legs[0].sample(float(t))[0]).position for t in ts])
    peak = float(np.max(np.linalg.norm(np.diff(tcp, axis=0), axis=1) / np.diff(ts)))
    assert peak >= 1.0, f"the test move only reaches {peak:.2f} m/s"
    T0 = held.plant.true_T_tcp_pen()
    worst_mm, worst_deg = 0.0, 0.0
    for leg in legs:
        for _ in follow(ctx, leg, "fast move"):
            T = held.plant.true_T_tcp_pen()
            assert T is not None, "the pen was dropped"
            worst_mm = max(worst_mm, T.distance_to(T0) * 1e3)
            worst_deg = max(worst_deg, float(np.degrees(T.angle_to(T0))))
    assert held.plant.true_held_pen() == "red"
    assert worst_mm < 1.0 and worst_deg < 1.0, (worst_mm, worst_deg)


def test_wrist_force_torque_reads_the_hand_weight_with_modelled_noise(held: Session) -> None:
    held.robot.command_joints(held.robot.joint_positions())
    held.robot.step(60)
    readings = np.array([held.robot.wrist_wrench() for _ in range(200)])
    force = np.linalg.norm(readings[:, :3].mean(axis=0))
    # Hand and fingers weigh about 1 kg (PROBES: 10.06 N at rest), plus the 15 g pen.
    assert 9.0 < force < 11.5, force
    sigma = held.scene.plant.ft_noise_sigma
    assert 0.7 * sigma < readings[:, 2].std() < 1.3 * sigma
