"""InHandEstimate ticked inside a small tree in a real DIRECT world with a seeded grasp fault.

The plant displaces the pen in the hand once it leaves the rack (4 mm along
the axis at most, 3 deg of tilt); the skill must find that displacement from
the camera alone and correct the belief's attachment (eq. 2). Checked against
the plant's true in-hand pose, which the skill never reads.
"""

from __future__ import annotations

import numpy as np
import py_trees
from skilltest import Scripted, Status, blackboard, context, tick_tree

from drawbot.perception.register import axis_angle_between
from sim.session import Session
from skills import keys
from skills.inhand import InHandEstimate, InHandEstimateParams
from skills.pick import Pick, PickParams

SESSION_ARGS = dict(seed=7, axial=0.004, tilt=np.radians(3.0))



def test_pick_then_estimate_corrects_the_attachment_to_the_true_grasp(session: Session) -> None:
    pick = Pick("pick", PickParams(pen="red"))
    estimate = InHandEstimate("estimate", InHandEstimateParams(pen="red"))
    after = Scripted("after", [Status.SUCCESS])
    root = py_trees.composites.Sequence("seq", memory=True, children=[pick, estimate, after])
    history = tick_tree(root, context(session))
    started = next(i for i, h in enumerate(history) if h["estimate"] != Status.INVALID)
    assert all(h["pick"] == Status.RUNNING for h in history[: started - 1])
    assert history[started]["pick"] == Status.SUCCESS
    running = [h["estimate"] for h in history[started:-1]]
    assert len(running) > 5 and all(s == Status.RUNNING for s in running)  # it moves, then measures
    assert history[-1]["estimate"] == Status.SUCCESS and history[-1]["after"] == Status.SUCCESS

    T_true = session.plant.true_T_tcp_pen()
    assumed = session.belief.attachment
    assert T_true is not None and assumed is not None and assumed.pen == "red"
    entry = blackboard(keys.IN_HAND)["red"]  # type: ignore[index]
    from drawbot.geometry import Pose

    T_before = Pose(*entry["T_tcp_pen_assumed"])
    T_after = assumed.T_tcp_pen
    assert T_after.distance_to(Pose(*entry["T_tcp_pen"])) < 1e-12
    before = T_before.distance_to(T_true)  # the tip (pen origin) error of the nominal grasp
    after = T_after.distance_to(T_true)
    assert before > 1e-3  # the seeded displacement is there to be found
    assert after < 0.6e-3, (before, after)  # tip within 0.6 mm after the correction
    assert axis_angle_between(T_after, T_true) < np.radians(0.5)
    assert abs(entry["tip_correction_mm"] - before * 1e3) < 0.6
    assert entry["fitness"] > 0.8


def test_a_pen_that_is_not_held_fails_with_the_reason(session: Session) -> None:
    held = session.belief.attachment.pen if session.belief.attachment else None
    estimate = InHandEstimate("estimate", InHandEstimateParams(pen="blue"))
    history = tick_tree(
        py_trees.composites.Sequence("seq", memory=True, children=[estimate]), context(session)
    )
    assert [h["estimate"] for h in history] == [Status.FAILURE]
    # The reason names what the hand holds: the module's pick test may or may not have run
    # before this one on the same test worker.
    expected = f"the robot holds '{held}'" if held is not None else "the robot holds nothing"
    assert expected in estimate.feedback_message
