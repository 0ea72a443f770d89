"""Parking: pens at rest away from the robot are held still and cost no contact work;
the robot coming near, or a teleport, hands them back to physics. Ground truth only."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pybullet as p
import pytest
from skilltest_path import add_skilltest_path

add_skilltest_path()
from skilltest import make_session  # noqa: E402

from drawbot.geometry import Pose  # noqa: E402
from sim.session import Session  # noqa: E402


@pytest.fixture()
def session() -> Iterator[Session]:
    s = make_session(seed=3)
    yield s
    s.close()


def _rack_contacts(s: Session, pen: str) -> int:
    pl = s.plant
    return len(p.getContactPoints(bodyA=pl.pens[pen], bodyB=pl.rack.body_id, physicsClientId=pl.client))


def _gap(s: Session, pen: str) -> float:
    """The exact distance [m] from the robot to a pen (0.1 when farther)."""
    pl = s.plant
    return min((cp[8] for cp in p.getClosestPoints(pl.panda.body, pl.pens[pen], 0.1, physicsClientId=pl.client)),
               default=0.1)


def test_resting_pens_are_parked_in_place_and_touch_nothing(session: Session) -> None:
    pl = session.plant
    before = {name: pl.true_pen_pose(name) for name in pl.pens}
    session.robot.step(240)
    assert pl.parked_pens() == sorted(pl.pens)
    for name in pl.pens:
        assert _rack_contacts(session, name) == 0
        assert pl.true_pen_pose(name).distance_to(before[name]) < 1e-5


def test_a_teleported_pen_is_released_and_falls_back_into_its_slot(session: Session) -> None:
    pl = session.plant
    session.robot.step(240)
    slot = pl.true_pen_pose("green")
    pl.set_pen_pose("green", Pose(slot.position + [0.0, 0.0, 0.004], slot.quaternion))
    assert "green" not in pl.parked_pens()
    session.robot.step(240)
    after = pl.true_pen_pose("green")
    # Gravity, not the parking constraint, brought it down onto the seat again.
    assert after.distance_to(slot) < 5e-4
    assert "green" in pl.parked_pens()


def test_the_hand_coming_near_releases_the_pen_before_it_can_touch_it(session: Session) -> None:
    pl, robot, belief = session.plant, session.robot, session.belief
    robot.step(240)
    assert "red" in pl.parked_pens()
    top = pl.true_pen_pose("red").apply([0.0, 0.0, pl.pen_specs["red"].length])
    # Fingers closed, straight down onto the red pen's top, in small steps.
    robot.gripper_close()
    robot.step(120)
    q = robot.joint_positions()
    released_at = None
    for height in np.linspace(0.25, 0.0, 51):
        T = Pose(top + [0.0, 0.0, height], [1.0, 0.0, 0.0, 0.0])
        q = belief.ik(T, q)
        robot.command_joints(q)
        for _ in range(24):
            robot.step(1)
            if "red" not in pl.parked_pens():
                break
            # parked: nothing of the robot ever reaches the pen
            assert _gap(session, "red") > 0.0
        if released_at is None and "red" not in pl.parked_pens():
            released_at = height
            # released before the hand could touch it: the exact gap is still open
            assert _gap(session, "red") > 0.0
            assert not p.getContactPoints(pl.panda.body, pl.pens["red"], physicsClientId=pl.client)
            break
    assert released_at is not None
    assert "red" not in pl.parked_pens()
    robot.step(1)
    assert _rack_contacts(session, "red") > 0  # back on physics: it rests on the rack again


def test_a_hand_holding_still_just_above_a_parked_pen_leaves_it_parked(session: Session) -> None:
    # While drawing on the helmet the forearm passes 5.4 mm above the red pen for seconds; the
    # margin is how far the robot can get before the next check, so it stays parked.
    pl, robot, belief = session.plant, session.robot, session.belief
    robot.step(240)
    top = pl.true_pen_pose("red").apply([0.0, 0.0, pl.pen_specs["red"].length])
    robot.gripper_close()
    robot.step(120)
    q = robot.joint_positions()
    for height in np.linspace(0.25, 0.03, 23):  # down to 30 mm above the top, then creep
        q = belief.ik(Pose(top + [0.0, 0.0, height], [1.0, 0.0, 0.0, 0.0]), q)
        robot.command_joints(q)
        robot.step(24)
    height = 0.03
    while _gap(session, "red") > 0.008:
        height -= 0.001
        q = belief.ik(Pose(top + [0.0, 0.0, height], [1.0, 0.0, 0.0, 0.0]), q)
        robot.command_joints(q)
        robot.step(48)
    assert "red" in pl.parked_pens()
    gap = _gap(session, "red")
    robot.step(480)
    assert "red" in pl.parked_pens()
    assert abs(_gap(session, "red") - gap) < 5e-4
