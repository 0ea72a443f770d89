"""Pick and PlacePen ticked inside small trees in a real DIRECT world.

Statuses are asserted after every tick; results are checked on the blackboard
and against the plant's ground truth (which the skills never read).
"""

from __future__ import annotations

import numpy as np
import py_trees
import pytest
from skilltest import Scripted, Status, blackboard, context, tick_tree

from drawbot.errors import PlanningFailed
from sim.evaluate import pen_placement
from sim.session import Session
from skills import keys
from skills.motion import MoveToJoints, MoveToJointsParams
from skills.pick import Pick, PickParams
from skills.place import ROLLS, PlacePen, PlacePenParams
from skills.show import ShowToCamera, ShowToCameraParams

SESSION_ARGS = dict(seed=3, axial=0.002, tilt=0.03)



def test_pick_then_place_blue(session: Session) -> None:
    ctx = context(session)
    before = Scripted("before", [Status.RUNNING, Status.SUCCESS])
    pick = Pick("pick", PickParams(pen="blue"))
    after = Scripted("after", [Status.SUCCESS])
    root = py_trees.composites.Sequence("seq", memory=True, children=[before, pick, after])
    history = tick_tree(root, ctx)
    # tick 1: the scripted leaf runs; tick 2: it succeeds and Pick starts; Pick runs for many ticks.
    assert history[0]["before"] == Status.RUNNING and history[0]["pick"] == Status.INVALID
    assert history[1]["before"] == Status.SUCCESS and history[1]["pick"] == Status.RUNNING
    running = [h["pick"] for h in history[1:-1]]
    assert len(running) > 10 and all(s == Status.RUNNING for s in running)
    assert history[-1]["pick"] == Status.SUCCESS and history[-1]["after"] == Status.SUCCESS
    assert root.status == Status.SUCCESS
    assert blackboard(keys.HELD_PEN) == "blue"
    assert blackboard(keys.CURRENT_PEN) == "blue"
    grasps = blackboard(keys.GRASPS)
    assert isinstance(grasps, dict) and "blue" in grasps
    # Ground truth: the plant holds the blue pen, lifted out of the rack.
    assert session.plant.true_held_pen() == "blue"
    slot = session.plant.rack.slot_poses[2]
    assert session.plant.true_pen_pose("blue").position[2] > slot.position[2] + 0.08
    # The belief assumes the planned grasp; the truth differs by the injected displacement only.
    T_true = session.plant.true_T_tcp_pen()
    T_assumed = session.belief.attachment.T_tcp_pen
    assert T_true is not None
    assert T_true.distance_to(T_assumed) < 0.006
    assert T_true.angle_to(T_assumed) < np.radians(4.0)

    show = ShowToCamera("show", ShowToCameraParams(pen="blue"))
    place = PlacePen("place", PlacePenParams(pen="blue"))
    root2 = py_trees.composites.Sequence("seq2", memory=True, children=[show, place])
    history = tick_tree(root2, ctx)
    shown = next(i for i, h in enumerate(history) if h["show"] == Status.SUCCESS)
    assert all(h["show"] == Status.RUNNING for h in history[:shown])
    assert all(h["place"] == Status.RUNNING for h in history[shown:-1])
    assert history[-1]["place"] == Status.SUCCESS
    seen = blackboard(keys.INSPECTIONS)
    assert isinstance(seen, dict) and seen["blue"]["points"] >= 150
    assert blackboard(keys.HELD_PEN) is None
    assert "blue" in blackboard(keys.PLACED)  # type: ignore[operator]
    assert session.plant.true_held_pen() is None
    row = next(r for r in pen_placement(session.plant) if r["pen"] == "blue")
    assert row["slot_pos_err_mm"] < 5.0 and row["tilt_deg"] < 5.0


def test_pick_unknown_pen_fails_on_the_first_tick_with_the_known_names(session: Session) -> None:
    ctx = context(session)
    pick = Pick("pick", PickParams(pen="purple"))
    history = tick_tree(py_trees.composites.Sequence("seq", memory=True, children=[pick]), ctx)
    assert len(history) == 1 and history[0]["pick"] == Status.FAILURE
    assert "unknown pen 'purple'" in pick.feedback_message
    assert "red" in pick.feedback_message
    assert blackboard(keys.HELD_PEN) is None


def test_place_without_a_pen_in_hand_fails_and_a_fallback_recovers(session: Session) -> None:
    ctx = context(session)
    place = PlacePen("place", PlacePenParams(pen="red"))
    recover = Scripted("recover", [Status.RUNNING, Status.SUCCESS])
    root = py_trees.composites.Selector("fallback", memory=True, children=[place, recover])
    history = tick_tree(root, ctx)
    assert history[0]["place"] == Status.FAILURE and history[0]["recover"] == Status.RUNNING
    assert history[1]["recover"] == Status.SUCCESS and root.status == Status.SUCCESS
    assert "the robot holds nothing" in place.feedback_message


def test_move_home_reaches_the_configuration(session: Session) -> None:
    ctx = context(session)
    q_goal = (0.2, -0.4, 0.1, -2.0, 0.0, 1.6, 0.6)
    move = MoveToJoints("move", MoveToJointsParams(q=q_goal))
    history = tick_tree(py_trees.composites.Sequence("seq", memory=True, children=[move]), ctx)
    assert history[-1]["move"] == Status.SUCCESS and len(history) > 2
    np.testing.assert_allclose(session.robot.joint_positions(), q_goal, atol=3e-3)
    assert "straight move" in move.feedback_message


def test_move_to_pose_and_gripper(session: Session) -> None:
    from skills.motion import Gripper, GripperParams, MoveToPose, MoveToPoseParams

    ctx = context(session)
    move = MoveToPose("pose", MoveToPoseParams(position=(0.45, -0.05, 0.35), rpy=(np.pi, 0.0, 0.0)))
    close = Gripper("close", GripperParams(action="close", force=10.0))
    open_ = Gripper("open", GripperParams(action="open", width=0.06))
    root = py_trees.composites.Sequence("seq", memory=True, children=[move, close, open_])
    history = tick_tree(root, ctx)
    assert root.status == Status.SUCCESS
    order = [next(i for i, h in enumerate(history) if h[n] == Status.SUCCESS) for n in ("pose", "close", "open")]
    assert order == sorted(order)
    tcp = session.belief.fk(session.robot.joint_positions())
    assert np.linalg.norm(tcp.position - (0.45, -0.05, 0.35)) < 1e-3
    assert abs(session.robot.gripper_width() - 0.06) < 2e-3


def test_a_pen_whose_descent_fails_as_it_stands_is_put_back_turned_about_its_axis(
        session: Session, monkeypatch: pytest.MonkeyPatch) -> None:
    """The descent into the slot planned as the pen stands is refused (scripted: a branch flip
    on the way down); PlacePen turns the pen about its own axis and puts it back that way. The
    plant has it upright in its slot, turned by the roll that worked, and the belief says so."""
    ctx = context(session)
    T_before = session.plant.true_pen_pose("black")
    tick_tree(py_trees.composites.Sequence("seq", memory=True, children=[Pick("pick", PickParams(pen="black"))]), ctx)
    assert session.plant.true_held_pen() == "black"
    real_plan, calls = PlacePen._plan, []

    def flip_first(self: PlacePen, *args: object) -> object:
        calls.append(args)
        if len(calls) == 1:
            raise PlanningFailed("Cartesian move: joint jump of 5.0 rad at pose 13 of 26 (IK branch flip)")
        return real_plan(self, *args)  # type: ignore[arg-type]

    monkeypatch.setattr(PlacePen, "_plan", flip_first)
    place = PlacePen("place", PlacePenParams(pen="black"))
    history = tick_tree(py_trees.composites.Sequence("seq2", memory=True, children=[place]), ctx)
    assert history[-1]["place"] == Status.SUCCESS, place.feedback_message
    assert all(h["place"] == Status.RUNNING for h in history[:-1])
    assert len(calls) >= 2 and blackboard(keys.HELD_PEN) is None and "black" in blackboard(keys.PLACED)  # type: ignore[operator]
    assert session.plant.true_held_pen() is None
    row = next(r for r in pen_placement(session.plant) if r["pen"] == "black")
    assert row["slot_pos_err_mm"] < 5.0 and row["tilt_deg"] < 5.0
    T_after = session.plant.true_pen_pose("black")
    turned = np.degrees(T_before.angle_to(T_after))
    rolls = np.degrees(np.abs(ROLLS[1:len(calls)]))
    assert abs(turned - rolls[-1]) < 5.0, (turned, rolls)  # turned by the roll that worked
    assert np.degrees(session.belief.pen_estimates["black"].angle_to(T_after)) < 5.0
