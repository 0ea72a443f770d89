"""RefineReplan ticked in small trees in a real DIRECT world: refine, re-plan, or fail so the
fallback invalidates the grasp."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import py_trees
import pytest
from grasptest import circle_plan, put
from skilltest import Status, blackboard, context, tick_tree

from drawbot.geometry import Pose
from drawbot.trajectory.timing import check_trajectory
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
from skills.refine import RefineReplan, RefineReplanParams

SESSION_ARGS = dict(seed=4)


@pytest.fixture(scope="module")
def reasoned(session: Session) -> dict[str, object]:
    """The blackboard after ReasonGrasps and NextGrasp (kept for every test)."""
    py_trees.blackboard.Blackboard.clear()
    put(keys.DRAWING, circle_plan(session))
    root = py_trees.composites.Sequence("seq", memory=True, children=[
        ReasonGrasps("reason", ReasonGraspsParams(pen="red", stop_after=2)),
        NextGrasp("next", GraspParams(pen="red"))])
    tick_tree(root, context(session))
    assert root.status == Status.SUCCESS
    return {k: blackboard(k) for k in (keys.DRAWING, keys.GRASP_CANDIDATES, keys.GRASP_CHOICE)}


@pytest.fixture(autouse=True)
def restore(reasoned: dict[str, object]) -> Iterator[None]:
    py_trees.blackboard.Blackboard.clear()
    for k, v in reasoned.items():
        put(k, v)
    yield
    py_trees.blackboard.Blackboard.clear()


def _corrected(shift_m: float) -> list[list[float]]:
    choice = blackboard(keys.GRASP_CHOICE)["red"]  # type: ignore[index]
    T = Pose(*choice["T_tcp_pen"]) @ Pose((0.0, 0.0, shift_m))  # the pen slid along its axis
    return [T.position.tolist(), T.quaternion.tolist()]


def test_a_small_correction_is_refined_and_replanned(session: Session) -> None:
    put(keys.IN_HAND, {"red": {"T_tcp_pen": _corrected(0.003)}})
    refine = RefineReplan("refine", RefineReplanParams(pen="red"))
    history = tick_tree(py_trees.composites.Sequence("seq", memory=True, children=[refine]), context(session))
    assert [h["refine"] for h in history] == [Status.RUNNING, Status.SUCCESS]
    entry = blackboard(keys.REFINE)["red"]  # type: ignore[index]
    assert entry["ok"] and entry["reason"] == ""
    assert 1e-4 < entry["max_joint_change_rad"] < 0.2
    motion = entry["motion"]
    names = [s.name for s in motion.segments]
    assert names == ["→ hover start 1", "pen down 1", "stroke 1", "pen up 1"]
    q_now = session.robot.joint_positions()
    np.testing.assert_allclose(motion.segments[0].motion.trajectory.sample(0.0)[0], q_now, atol=1e-6)
    for seg in motion.segments:
        c = check_trajectory(seg.motion.trajectory, context(session).limits.scaled(1, 1, 1), dt=2e-3)
        assert c["v_start"] < 1e-6 and c["v_end"] < 1e-6 and c["v_ratio"] <= 1.02
    # The refined drawing puts the corrected pen tip on the stroke (belief FK, 0.1 mm).
    cands = blackboard(keys.GRASP_CANDIDATES)["red"]  # type: ignore[index]
    problem = cands["problem"]
    T_tcp_pen = Pose(*_corrected(0.003))
    tips = problem.strokes[0].tips_m
    for k in range(0, len(tips), 9):
        T = session.belief.fk(motion.q_strokes[0][k]) @ T_tcp_pen
        assert np.linalg.norm(T.position - tips[k]) < 1e-4


def test_an_unsolvable_correction_fails_and_the_fallback_invalidates_the_grasp(session: Session) -> None:
    put(keys.IN_HAND, {"red": {"T_tcp_pen": _corrected(0.4)}})  # 40 cm: no arm reaches that
    chosen = blackboard(keys.GRASP_CHOICE)["red"]["grasp"]  # type: ignore[index]
    refine = RefineReplan("refine", RefineReplanParams(pen="red"))
    invalidate = InvalidateGrasp("invalidate", InvalidateGraspParams(pen="red"))
    root = py_trees.composites.Selector("fallback", memory=True, children=[refine, invalidate])
    history = tick_tree(root, context(session))
    assert [h["refine"] for h in history] == [Status.RUNNING, Status.FAILURE]
    assert history[-1]["invalidate"] == Status.SUCCESS and history[-1]["fallback"] == Status.SUCCESS
    assert "refine: no IK at drawing pose 1 of" in refine.feedback_message
    invalid = blackboard(keys.INVALID_GRASPS)["red"]  # type: ignore[index]
    assert list(invalid) == [chosen] and invalid[chosen].startswith("refine: no IK")
    assert "red" not in blackboard(keys.GRASP_CHOICE)  # type: ignore[operator]


def test_the_transfers_it_plans_pass_the_execution_time_check(session: Session) -> None:
    """Every transfer RefineReplan plans is free under the check the skills execute with
    (Belief.first_collision_on_segment along its waypoints, Belief.collisions at 100 Hz along
    its timing), the belief holding the pen at the corrected grasp."""
    put(keys.IN_HAND, {"red": {"T_tcp_pen": _corrected(0.003)}})
    refine = RefineReplan("refine", RefineReplanParams(pen="red"))
    tick_tree(py_trees.composites.Sequence("seq", memory=True, children=[refine]), context(session))
    motion = blackboard(keys.REFINE)["red"]["motion"]  # type: ignore[index]
    transfers = [s for s in motion.segments if s.kind == "transfer"]
    assert transfers
    b = session.belief
    q, fingers, T_pen = b.panda.q(), b.panda.finger_positions(), b.pen_estimates["red"]
    b.set_gripper(b.pen_specs["red"].barrel_radius)
    b.attach("red", Pose(*_corrected(0.003)))
    try:
        for seg in transfers:
            W = seg.motion.waypoints
            for a, c in zip(W[:-1], W[1:], strict=True):
                assert b.first_collision_on_segment(a, c) is None, seg.name
            traj = seg.motion.trajectory
            for t in np.linspace(0.0, traj.duration, max(2, int(traj.duration * 100))):
                assert b.collisions(traj.sample(float(t))[0]) == [], (seg.name, t)
    finally:
        b.detach(T_pen)
        b.set_gripper(float(fingers[0]))
        b.set_q(q)
