"""Common-grasp reasoning and the task motion on task (a) of Table III, in a DIRECT belief world."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from drawbot.errors import PlanningFailed
from drawbot.geometry import Pose
from drawbot.grasping.reasoning import (
    GraspReasoner,
    ReasoningProblem,
    reason_common_grasps,
    search_order,
)
from drawbot.grasping.store import pen_grasps
from drawbot.planning.keyposes import inspection_pen_poses
from drawbot.planning.penposes import PenPoseSequence
from drawbot.planning.task_motion import plan_task_motion
from drawbot.trajectory.limits import panda_limits
from drawbot.trajectory.timing import check_trajectory
from sim.panda import HOME_Q, panda_chain
from sim.scene_checks import BeliefChecks
from sim.tasks import build_task

PEN = "red"
LIMITS = panda_limits(0.3)


@pytest.fixture(scope="module")
def world() -> Iterator[dict[str, Any]]:
    task = build_task("a")
    b = task.belief
    spec = b.pen_specs[PEN]
    checks = BeliefChecks(b, PEN, spec.barrel_radius + 0.008, spec.barrel_radius)
    chain = panda_chain(b.panda)
    problem = ReasoningProblem(b.pen_estimates[PEN], inspection_pen_poses(), task.strokes, np.array(HOME_Q))
    grasps = tuple(search_order(pen_grasps(spec), problem))
    with checks.restored():
        result = GraspReasoner(chain, checks).reason(problem, grasps)
    yield {"task": task, "belief": b, "checks": checks, "chain": chain, "problem": problem,
           "grasps": grasps, "result": result}
    b.close()


def _close(T: Pose, goal: np.ndarray) -> None:
    G = Pose.from_matrix(goal)
    assert T.distance_to(G) < 1e-4, T.distance_to(G)
    assert np.degrees(T.angle_to(G)) < 0.1


def test_common_grasps_exist_and_every_rejection_has_a_reason(world: dict[str, Any]) -> None:
    res = world["result"]
    assert len(res.verdicts) == len(world["grasps"]) and res.common
    for v in res.rejected:
        assert v.reason.startswith(f"grasp {v.grasp.index}: ") and len(v.reason) > 25
    assert any("pick pose" in v.reason for v in res.rejected)


def test_ik_solutions_reproduce_the_key_and_drawing_poses(world: dict[str, Any]) -> None:
    b, pb = world["belief"], world["problem"]
    with world["checks"].restored():
        for v in world["result"].common[:3]:
            T_pen_tcp = v.grasp.T_pen_tcp.matrix()
            _close(b.fk(v.q["pick"]), pb.T_world_pen_pick.matrix() @ T_pen_tcp)
            _close(b.fk(v.q["inspection"]), pb.inspections[v.inspection_index].matrix() @ T_pen_tcp)
            seq: PenPoseSequence = pb.strokes[0]
            goals = seq.rolled(v.rolls[0]) @ T_pen_tcp
            for k in range(0, len(seq), 7):
                _close(b.fk(v.q_strokes[0][k]), goals[k])
            assert np.max(np.abs(np.diff(v.q_strokes[0], axis=0))) <= 0.2 + 1e-9  # no branch flips
            assert np.max(np.abs(v.rolls[0] - v.rolls[0][0])) <= np.radians(10.0) + 1e-9


def test_a_grasp_inside_the_rack_is_rejected_at_the_pick(world: dict[str, Any]) -> None:
    low = min(g.height_m for g in world["grasps"])
    blocked = [v for v in world["result"].verdicts if v.grasp.height_m == low and "rack" in v.reason]
    assert blocked, [v.reason for v in world["result"].verdicts if v.grasp.height_m == low]
    # Either the open hand already hits the rack at the pick pose, or the fingers would as they close.
    assert all(("at the pick pose" in v.reason and v.stage == "pick")
               or ("closing the fingers" in v.reason and v.stage == "closing") for v in blocked)


def test_the_planned_motion_is_free_when_densely_rechecked_and_within_limits(world: dict[str, Any]) -> None:
    b, checks = world["belief"], world["checks"]
    v = world["result"].common[0]
    with checks.restored():
        motion = plan_task_motion(world["chain"], checks, world["problem"], v, LIMITS)
    T_tcp_pen = v.grasp.T_pen_tcp.inverse()
    names = [s.name for s in motion.segments]
    assert names[0] == "home → pre-pick" and "stroke 1" in names and names[-1] == "→ home"
    for seg in motion.segments:
        c = check_trajectory(seg.motion.trajectory, LIMITS if seg.kind != "line" else LIMITS.scaled(0.5, 0.5, 0.5),
                             dt=2e-3)
        assert c["v_ratio"] <= 1.02 and c["a_ratio"] <= 1.08, (seg.name, c)
        assert c["v_start"] < 1e-6 and c["v_end"] < 1e-6, seg.name
        in_rack = seg.name in ("approach", "lift", "place", "retreat") or not seg.held
        if in_rack:
            b.detach()
            b.set_gripper(b.pen_specs[PEN].barrel_radius + 0.008)
        else:
            b.attach(PEN, T_tcp_pen)
            b.set_gripper(b.pen_specs[PEN].barrel_radius)
        depth = 0.002 if seg.name.startswith(("stroke", "pen ")) else 0.0
        traj = seg.motion.trajectory
        q_prev = None
        for t in np.linspace(0.0, traj.duration, max(2, int(traj.duration / 0.01))):
            q = traj.sample(float(t))[0]
            if q_prev is not None and np.max(np.abs(q - q_prev)) < 0.01:
                continue
            hits = b.collisions(q, ignore_pens=(PEN,) if in_rack else (), penetration_m=depth)
            assert not hits, (seg.name, float(t), hits)
            q_prev = q
    b.detach(world["problem"].T_world_pen_pick)


def test_the_same_seed_gives_the_same_verdicts(world: dict[str, Any]) -> None:
    with world["checks"].restored():
        again = GraspReasoner(world["chain"], world["checks"]).reason(world["problem"], world["grasps"])
    first = world["result"]
    assert [v.reason for v in again.verdicts] == [v.reason for v in first.verdicts]
    for a, b in zip(again.common, first.common, strict=True):
        np.testing.assert_array_equal(a.q_strokes[0], b.q_strokes[0])


def _moved(seq: PenPoseSequence, dx: float) -> PenPoseSequence:
    T = seq.T_world_pen.copy()
    T[:, 0, 3] += dx
    return PenPoseSequence(T, seq.source_index, seq.slerped)


def test_a_stroke_out_of_reach_names_the_nearest_miss(world: dict[str, Any]) -> None:
    pb = dataclasses.replace(world["problem"], strokes=(_moved(world["problem"].strokes[0], 0.6),))
    with world["checks"].restored():
        res = GraspReasoner(world["chain"], world["checks"]).reason(pb, world["grasps"][:16])
    assert not res.common
    summary = res.failure_summary()
    assert "no grasp reaches the" in summary and "nearest miss" in summary, summary


def test_a_surface_facing_away_is_refused(world: dict[str, Any]) -> None:
    seq = world["problem"].strokes[0]
    flip = Rotation.from_rotvec([np.pi, 0.0, 0.0]).as_matrix()
    T = seq.T_world_pen.copy()
    T[:, :3, :3] = T[:, :3, :3] @ flip  # the pen axis into the object, away from the robot
    pb = dataclasses.replace(world["problem"], strokes=(PenPoseSequence(T, seq.source_index, seq.slerped),))
    with pytest.raises(PlanningFailed, match="facing away from the robot"):
        GraspReasoner(world["chain"], world["checks"]).reason(pb, world["grasps"])


def test_an_empty_grasp_set_is_refused(world: dict[str, Any]) -> None:
    with pytest.raises(PlanningFailed, match="grasp set is empty"):
        reason_common_grasps(world["chain"], world["checks"], world["problem"], ())


def test_a_start_in_collision_is_refused(world: dict[str, Any]) -> None:
    checks = world["checks"]
    rng = np.random.default_rng(0)
    with checks.restored():
        q_bad = next(q for q in rng.uniform(world["chain"].lower, world["chain"].upper, (500, 7))
                     if checks.free_hand(q) is not None)
        pb = dataclasses.replace(world["problem"], q_home=q_bad)
        with pytest.raises(PlanningFailed, match="start configuration is in collision"):
            plan_task_motion(world["chain"], checks, pb, world["result"].common[0], LIMITS)


def test_two_strokes_get_a_pen_up_transition_between_them(world: dict[str, Any]) -> None:
    seq = world["problem"].strokes[0]
    half = len(seq) // 2
    parts = tuple(PenPoseSequence(seq.T_world_pen[a:b], seq.source_index[a:b], seq.slerped[a:b])
                  for a, b in ((0, half), (half + 3, len(seq))))
    pb = dataclasses.replace(world["problem"], strokes=parts)
    checks = world["checks"]
    with checks.restored():
        res = GraspReasoner(world["chain"], checks).reason(pb, world["grasps"], stop_after=1)
        v = res.common[0]
        motion = plan_task_motion(world["chain"], checks, pb, v, LIMITS)
    assert len(v.q_strokes) == 2 and {"hover end 1", "hover start 2", "hover end 2"} <= set(v.q)
    names = [s.name for s in motion.segments]
    i = names.index("pen up 1")
    assert names[i:i + 4] == ["pen up 1", "→ hover start 2", "pen down 2", "stroke 2"]
    up = motion.segments[i].motion.waypoints
    T0, T1 = world["chain"].fk(up[0]), world["chain"].fk(up[-1])
    axis = parts[0].rolled(v.rolls[0])[-1][:3, 2]
    np.testing.assert_allclose(T1[:3, 3] - T0[:3, 3], pb.hover_m * axis, atol=1e-4)  # lifted along the axis


def test_the_closing_check_agrees_with_picks_own(world: dict[str, Any]) -> None:
    """Pick closes the belief's fingers on the barrel at the pick pose and rejects a grasp
    whose fingers touch anything else; the reasoner must reject the same grasps, and no
    common grasp may fail Pick's check."""
    b, res = world["belief"], world["result"]
    spec = b.pen_specs[PEN]

    def pick_check(q: np.ndarray) -> list[str]:
        b.set_gripper(spec.barrel_radius)
        return b.collisions(q, ignore_pens=(PEN,))

    with world["checks"].restored():
        closing = [v for v in res.rejected if v.stage == "closing"]
        assert closing  # in the rack, some grasps clear it open but not closed
        for v in closing:
            assert pick_check(v.q["pick"]), v.reason
        for v in res.common:
            assert not pick_check(v.q["pick"]), v.grasp.index
