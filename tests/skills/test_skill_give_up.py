"""A stroke the arm cannot follow: the drawing fails as a planning failure (not a contact
error), the loop is left at once, the pen goes back in its slot and the pen is given up with
the reason, in a small tree on a real plant (ground truth from the plant)."""

from __future__ import annotations

import py_trees
from skilltest import Status, blackboard, context, make_session, tick_tree

from sim.evaluate import pen_placement
from skills import keys
from skills.conditions import (
    ContactError,
    DrawErrorParams,
    DrawingDone,
    GiveUpPen,
    HoldingPen,
    HoldingPenParams,
)
from skills.draw import DrawParams, DrawWithImpedance
from skills.mapstrokes import MapStrokes, MapStrokesParams
from skills.pick import Pick, PickParams
from skills.place import PlacePen, PlacePenParams
from skills.recover import RecoverError, RecoverParams

Sel, Seq, D = py_trees.composites.Selector, py_trees.composites.Sequence, py_trees.decorators


def give_up_black() -> py_trees.behaviour.Behaviour:
    """The draw cycle's "give up": put the black pen back if held, then GiveUpPen."""
    return Seq("give up", memory=True, children=[
        Sel("put back if held", memory=True, children=[
            D.Inverter("not held", HoldingPen("held?", HoldingPenParams(pen="black"))),
            PlacePen("put back", PlacePenParams(pen="black"))]),
        GiveUpPen("give up black", DrawErrorParams(pen="black"))])


def test_an_unfollowable_stroke_puts_the_pen_back_and_gives_it_up_with_the_reason() -> None:
    pen = DrawErrorParams(pen="black")
    draw = DrawWithImpedance("draw", DrawParams(pen="black"))
    loop = D.Retry("draw loop", Sel("draw or recover", memory=True, children=[
        draw,
        D.Inverter("leave unless a contact error", ContactError("contact error?", pen)),
        D.SuccessIsFailure("recover", RecoverError("recover error", RecoverParams(pen="black")))]),
        num_failures=12)
    attempt = Seq("attempt", memory=True, children=[
        Pick("pick", PickParams(pen="black")), loop, DrawingDone("drawn?", pen),
        PlacePen("place", PlacePenParams(pen="black"))])
    give_up = give_up_black()
    # A 16 mm circle 10 mm above the table on the cylinder: with the pen along the normal the
    # hand is in the table at every roll.
    root = Seq("job", memory=True, children=[
        MapStrokes("map", MapStrokesParams(artwork="circle", size=0.016, height=0.010, pens=("black",))),
        Sel("draw, or give up", memory=True, children=[attempt, give_up])])
    with make_session(seed=1) as session:
        ctx = context(session)
        history = tick_tree(root, ctx)
        assert history[-1]["job"] == Status.SUCCESS  # the tree goes on
        assert any(h["attempt"] == Status.FAILURE for h in history)
        assert history[-1]["give up black"] == Status.SUCCESS
        # Drawing failed once and was not retried; nothing was "recovered".
        draw_failures = sum(1 for a, b in zip(history, history[1:], strict=False)
                            if a["draw"] != Status.FAILURE and b["draw"] == Status.FAILURE)
        assert draw_failures == 1
        assert all(h["recover error"] == Status.INVALID for h in history)
        assert not [e for e in ctx.events if e["kind"] in ("recovery", "unrecoverable")]
        reason = blackboard(keys.GIVEN_UP)["black"]  # type: ignore[index]
        assert reason.startswith("pen 'black' cannot draw stroke 0 from point 0: no roll of pen 'black' can "
                                 "follow the stroke"), reason
        assert "vs table" in reason
        (event,) = [e for e in ctx.events if e["kind"] == "pen_given_up"]
        assert event["reason"] == reason
        # Ground truth: the pen is back upright in its slot, not in the hand.
        row = next(r for r in pen_placement(session.plant) if r["pen"] == "black")
        assert not row["held"] and row["slot_pos_err_mm"] < 5.0 and row["tilt_deg"] < 5.0, row


def test_within_budget_until_the_pens_sim_time_is_spent() -> None:
    """WithinBudget starts the pen's clock the first time it is asked; once the plant has
    run past the budget it fails and records why on the pen's progress, which the drawing
    loop, DrawingDone and GiveUpPen then report."""
    from skills.conditions import BudgetParams, WithinBudget
    from skills.motion import MoveToJoints, MoveToJointsParams

    first = WithinBudget("budget before", BudgetParams(pen="red", budget=0.5))
    later = WithinBudget("budget after", BudgetParams(pen="red", budget=0.5))
    root = Seq("job", memory=True, children=[
        first, MoveToJoints("away", MoveToJointsParams(q=(0.3, -0.6, 0.0, -2.2, 0.0, 1.6, 0.8))), later])
    with make_session(seed=1) as session:
        ctx = context(session)
        t0 = session.robot.sim_time
        history = tick_tree(root, ctx)
        assert history[0]["budget before"] == Status.SUCCESS
        assert blackboard(keys.BUDGET_START) == {"red": t0}
        assert session.robot.sim_time > t0 + 0.5
        assert history[-1]["budget after"] == Status.FAILURE and history[-1]["job"] == Status.FAILURE
        progress = blackboard(keys.DRAW_PROGRESS)["red"]  # type: ignore[index]
        assert progress["kind"] == "budget"
        assert progress["reason"].startswith("the budget of 0.5 s sim for 'red' is spent ("), progress["reason"]
        assert later.feedback_message == progress["reason"]


def test_giving_up_names_the_pick_not_the_question_that_found_the_hand_empty() -> None:
    """A pick that cannot be planned leaves the hand empty; "put it back if held" then asks
    HoldingPen, whose "no" (under an inverter) is the answer the tree wanted, not a cause:
    the pen is given up with the pick's reason."""
    give_up = give_up_black()
    root = Sel("pick, or give up", memory=True, children=[
        Pick("pick", PickParams(pen="black", grasp=9999)), give_up])
    with make_session(seed=1) as session:
        ctx = context(session)
        history = tick_tree(root, ctx)
        assert history[0]["pick"] == Status.FAILURE
        assert history[-1]["held?"] == Status.FAILURE and history[-1]["not held"] == Status.SUCCESS
        assert history[-1]["put back"] == Status.INVALID
        assert history[-1]["give up black"] == Status.SUCCESS and history[-1]["pick, or give up"] == Status.SUCCESS
        reason = blackboard(keys.GIVEN_UP)["black"]  # type: ignore[index]
        assert reason.startswith("pick: grasp 9999 does not exist"), reason
        failed = [e["skill"] for e in ctx.events if e["kind"] == "skill_failed"]
        assert failed == ["pick"], failed
        row = next(r for r in pen_placement(session.plant) if r["pen"] == "black")
        assert not row["held"] and row["slot_pos_err_mm"] < 5.0, row
