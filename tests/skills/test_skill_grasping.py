"""ReasonGrasps, NextGrasp and InvalidateGrasp ticked in small trees in a real DIRECT world."""

from __future__ import annotations

import dataclasses

import numpy as np
import py_trees
from grasptest import circle_plan, put
from skilltest import Scripted, Status, blackboard, context, tick_tree

from drawbot.drawing import LayerPlan, StrokePlan
from drawbot.planning.penposes import PenPoseSequence
from sim.session import Session
from skills import keys
from skills.grasping import (
    GraspParams,
    InvalidateGrasp,
    InvalidateGraspParams,
    NextGrasp,
    ReasonGrasps,
    ReasonGraspsParams,
)

SESSION_ARGS = dict(seed=3)



def test_reason_then_choose_invalidate_and_choose_the_next(session: Session) -> None:
    put(keys.DRAWING, circle_plan(session))
    reason = ReasonGrasps("reason", ReasonGraspsParams(pen="red"))
    first = NextGrasp("first", GraspParams(pen="red"))
    invalidate = InvalidateGrasp("invalidate", InvalidateGraspParams(pen="red", reason="tip slipped"))
    second = NextGrasp("second", GraspParams(pen="red"))
    after = Scripted("after", [Status.SUCCESS])
    root = py_trees.composites.Sequence("seq", memory=True, children=[reason, first, invalidate, second, after])
    history = tick_tree(root, context(session))
    # One chunk of 16 grasps per tick: RUNNING for four ticks, then SUCCESS and the rest in one tick.
    assert [h["reason"] for h in history] == [Status.RUNNING] * 4 + [Status.SUCCESS]
    assert all(h["first"] == Status.INVALID for h in history[:-1])
    last = history[-1]
    assert [last[n] for n in ("first", "invalidate", "second", "after")] == [Status.SUCCESS] * 4
    cands = blackboard(keys.GRASP_CANDIDATES)["red"]  # type: ignore[index]
    assert cands["n_grasps"] == 64 and len(cands["common"]) >= 2
    assert len(cands["rejected"]) == 64 - len(cands["common"])
    assert all(r.startswith(f"grasp {i}: ") for i, r in cands["rejected"].items())
    c0, c1 = cands["common"][:2]
    assert blackboard(keys.INVALID_GRASPS) == {"red": {c0: "tip slipped"}}
    choice = blackboard(keys.GRASP_CHOICE)["red"]  # type: ignore[index]
    assert choice["grasp"] == c1
    g = cands["verdicts"][c1].grasp
    np.testing.assert_allclose(choice["T_tcp_pen"][0], g.T_pen_tcp.inverse().position, atol=1e-12)
    assert "more left" in second.feedback_message


def test_next_grasp_fails_when_every_common_grasp_is_invalid(session: Session) -> None:
    put(keys.DRAWING, circle_plan(session))
    reason = ReasonGrasps("reason", ReasonGraspsParams(pen="red", stop_after=1))
    root = py_trees.composites.Sequence("seq", memory=True, children=[reason])
    tick_tree(root, context(session))
    common = blackboard(keys.GRASP_CANDIDATES)["red"]["common"]  # type: ignore[index]
    assert common
    put(keys.INVALID_GRASPS, {"red": {i: "refine failed" for i in common}})
    nxt = NextGrasp("next", GraspParams(pen="red"))
    history = tick_tree(py_trees.composites.Sequence("s2", memory=True, children=[nxt]), context(session))
    assert [h["next"] for h in history] == [Status.FAILURE]
    assert f"all {len(common)} common grasps of pen 'red' were invalidated" in nxt.feedback_message
    assert "refine failed" in nxt.feedback_message


def test_a_drawing_out_of_reach_fails_with_the_nearest_miss(session: Session) -> None:
    plan = circle_plan(session)["red"]
    far = []
    for s in plan.strokes:
        T = s.poses.T_world_pen.copy()
        T[:, 0, 3] += 0.6
        far.append(StrokePlan(s.points_m + [0.6, 0, 0], s.normals, PenPoseSequence(T, s.poses.source_index,
                                                                                  s.poses.slerped)))
    put(keys.DRAWING, {"red": dataclasses.replace(plan, strokes=tuple(far))})
    reason = ReasonGrasps("reason", ReasonGraspsParams(pen="red"))
    history = tick_tree(py_trees.composites.Sequence("seq", memory=True, children=[reason]), context(session))
    assert history[-1]["reason"] == Status.FAILURE
    assert all(h["reason"] == Status.RUNNING for h in history[:-1])
    assert "no grasp reaches the" in reason.feedback_message and "nearest miss" in reason.feedback_message
    assert isinstance(plan, LayerPlan)


def test_the_invalidate_loop_tries_the_next_grasp_and_keeps_the_reason(session: Session) -> None:
    """draw_cycle's shape with scripted leaves for pick and drawing: the first attempt fails,
    its grasp is invalidated with the failing skill's reason, the pen is not held so nothing
    is put back, and the next candidate is drawn with."""
    from skills.conditions import HoldingPen, HoldingPenParams

    put(keys.DRAWING, circle_plan(session))
    ctx = context(session)
    reason = ReasonGrasps("reason", ReasonGraspsParams(pen="red", stop_after=2))
    attempts = {"n": 0}

    class Attempt(py_trees.behaviour.Behaviour):
        """Fails the first time (logging a skill failure, as Pick would), succeeds the second."""

        def update(self) -> Status:
            attempts["n"] += 1
            if attempts["n"] == 1:
                ctx.log_event("skill_failed", skill="pick red", pen="red", reason="fingers blocked at 9.0 mm")
                return Status.FAILURE
            return Status.SUCCESS

    put_back = Scripted("put back", [Status.SUCCESS])
    loop = py_trees.decorators.Retry("grasp candidates", py_trees.composites.Sequence("next", memory=True, children=[
        NextGrasp("next grasp", GraspParams(pen="red")),
        py_trees.composites.Selector("draw or invalidate", memory=True, children=[
            Attempt("attempt"),
            py_trees.decorators.SuccessIsFailure("invalidate, try the next", py_trees.composites.Sequence(
                "invalidate", memory=True, children=[
                    InvalidateGrasp("invalidate grasp", InvalidateGraspParams(pen="red")),
                    py_trees.composites.Selector("back if held", memory=True, children=[
                        py_trees.decorators.Inverter("not held", HoldingPen("holding", HoldingPenParams(pen="red"))),
                        put_back])]))])]), num_failures=3)
    root = py_trees.composites.Sequence("seq", memory=True, children=[reason, loop])
    history = tick_tree(root, ctx)
    assert history[-1]["seq"] == Status.SUCCESS and attempts["n"] == 2
    assert put_back.ticks == 0  # the pen was not in the hand: nothing to put back
    assert any(h["holding"] == Status.FAILURE for h in history)
    c0, c1 = blackboard(keys.GRASP_CANDIDATES)["red"]["common"][:2]  # type: ignore[index]
    assert blackboard(keys.INVALID_GRASPS) == {"red": {c0: "pick red: fingers blocked at 9.0 mm"}}
    assert blackboard(keys.GRASP_CHOICE)["red"]["grasp"] == c1  # type: ignore[index]
    kinds = [e["kind"] for e in ctx.events if e["kind"].startswith("grasp_") and e["kind"] != "grasp_rejected"]
    assert kinds == ["grasp_next", "grasp_invalidated", "grasp_next"]
