"""One collision rule for the belief: the planners' checks (BeliefChecks, by mode) and the
check of the belief as it stands (Belief.collisions, which the skills execute with) agree on
every configuration, the held pen's clearances to the table, the target and the other pens
included."""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Any

import numpy as np
import pybullet as p
import pytest

from drawbot.config.scene import SceneConfig
from drawbot.geometry import Pose
from drawbot.grasping.grasp import grasp_pose
from drawbot.planning.task_motion import ModeChecker
from drawbot.planning.transfer import plan_transfer
from drawbot.trajectory.limits import panda_limits
from sim.belief import Belief
from sim.collision import (
    ARM_TABLE_CLEARANCE_M,
    RACK_CLEARANCE_M,
    TABLE_CLEARANCE_M,
    TARGET_CLEARANCE_M,
    held_pen_clearances,
)
from sim.panda import HOME_Q
from sim.scene_checks import BeliefChecks

PEN = "red"
T_TCP_PEN = grasp_pose(0.06, math.pi, True).inverse()
UPRIGHT = (0.0, 0.0, 0.0, 1.0)  # the pen frame as the world: +z (apex to back) up, apex down
#: Gaps [m] of the pen's apex above the table and above the target's top, across both clearances.
GAPS_M = (0.0015, 0.0025, 0.0035, 0.0045, 0.0055, 0.0065, 0.008, 0.012)
TARGET_TOP_M = 0.1  # the default scene's cylinder: 100 mm tall, at (0.55, -0.12)
NEIGHBOUR = "green"  # a pen resting in the rack, whose back end the held pen comes down on


@pytest.fixture(scope="module")
def world() -> Iterator[dict[str, Any]]:
    b = Belief(SceneConfig())
    spec = b.pen_specs[PEN]
    checks = BeliefChecks(b, PEN, spec.barrel_radius + 0.008, spec.barrel_radius)
    with checks.restored():
        b.set_gripper(spec.barrel_radius)
        b.attach(PEN, T_TCP_PEN)
        yield {"belief": b, "checks": checks}
    b.close()


def _descend(b: Belief, x: float, y: float, z0: float) -> dict[float, np.ndarray]:
    """gap [m] -> q with the held pen upright, apex down ``gap`` above (x, y, z0) [m]; each
    solution seeded from the one above it, from 50 mm down (one arm posture throughout)."""
    q = np.array(HOME_Q)
    out = {}
    for g in (0.05, 0.02, *sorted(GAPS_M, reverse=True)):
        q = b.ik(Pose((x, y, z0 + g), UPRIGHT) @ T_TCP_PEN.inverse(), q)
        out[g] = q
    return {g: out[g] for g in GAPS_M}


@pytest.fixture(scope="module")
def configs(world: dict[str, Any]) -> dict[str, dict[float, np.ndarray]]:
    b = world["belief"]
    T = b.pen_estimates[NEIGHBOUR]
    back = T.position + T.R[:, 2] * b.pen_specs[NEIGHBOUR].length
    return {"table": _descend(b, 0.45, -0.05, 0.0), "target": _descend(b, 0.55, -0.12, TARGET_TOP_M),
            "pen": _descend(b, float(back[0]), float(back[1]), float(back[2]))}


def test_the_planner_and_the_executor_refuse_the_same_configurations(world: dict[str, Any],
                                                                     configs: dict[str, Any]) -> None:
    b, checks = world["belief"], world["checks"]
    for what, q in ((f"{g * 1e3:.1f} mm above the {k}", q) for k, qs in configs.items() for g, q in qs.items()):
        executor = b.collisions(q)
        assert checks.holding_ok(q, T_TCP_PEN) == (not executor), (what, executor)
        if executor:  # the planner names a reason of the executor's
            assert checks.holding(q, T_TCP_PEN) in executor, what


def test_a_held_pen_keeps_its_clearances(world: dict[str, Any], configs: dict[str, Any]) -> None:
    checks = world["checks"]
    assert held_pen_clearances(0.0) == (TARGET_CLEARANCE_M, TABLE_CLEARANCE_M, RACK_CLEARANCE_M)
    for g in GAPS_M:
        over_table, over_target = configs["table"][g], configs["target"][g]
        # Bullet's margin makes the modelled tip reach ~1 mm past the apex: 1 mm of slack each side.
        if g < TABLE_CLEARANCE_M - 0.001:
            assert not checks.holding_ok(over_table, T_TCP_PEN), g
        if g > TABLE_CLEARANCE_M + 0.001:
            assert checks.holding_ok(over_table, T_TCP_PEN), g
        if g < TARGET_CLEARANCE_M - 0.001:
            assert not checks.holding_ok(over_target, T_TCP_PEN), g
        if g > TARGET_CLEARANCE_M + 0.001:
            assert checks.holding_ok(over_target, T_TCP_PEN), g
            # Drawing (touch allowed) the target needs no clearance; the table still does.
            assert checks.holding_ok(over_target, T_TCP_PEN, touch_m=0.002), g


def test_a_held_pen_keeps_clear_of_the_other_pens(world: dict[str, Any], configs: dict[str, Any]) -> None:
    """Coming down on a resting pen's back end: refused within :data:`RACK_CLEARANCE_M` (a
    transfer that grazes a resting pen knocks it over), accepted beyond, by both checks."""
    b, checks = world["belief"], world["checks"]
    refused = accepted = 0
    for g, q in configs["pen"].items():
        if g < RACK_CLEARANCE_M - 0.001:
            refused += 1
            assert not checks.holding_ok(q, T_TCP_PEN), g
            assert f"within 5 mm of pen '{NEIGHBOUR}'" in " ".join(b.collisions(q)), g
        if g > RACK_CLEARANCE_M + 0.001:
            accepted += 1
            assert checks.holding_ok(q, T_TCP_PEN), g
            assert not b.collisions(q), g
    assert refused >= 3 and accepted >= 2


def test_batched_checks_answer_as_the_exact_ones(world: dict[str, Any], configs: dict[str, Any]) -> None:
    checks = world["checks"]
    Q = np.array([q for qs in configs.values() for q in qs.values()] * 2)  # 48 rows: through the broad phase
    for touch in (0.0, 0.002):
        batch = checks.holding_ok_batch(Q, T_TCP_PEN, touch_m=touch)
        single = np.array([checks.holding_ok(q, T_TCP_PEN, touch_m=touch) for q in Q])
        np.testing.assert_array_equal(batch, single)


def test_a_transfer_planned_with_the_held_checks_is_accepted_by_the_executor(world: dict[str, Any]) -> None:
    """The pen held 8 mm above the table at both ends: the straight joint segment between them
    sags to about 5 mm (inside the table clearance). The transfer plan_transfer finds with the
    planners' checks (as RefineReplan plans its transfers) passes the executor's segment check."""
    b, checks = world["belief"], world["checks"]
    q0 = _descend(b, 0.40, 0.0, 0.0)[0.008]
    q1 = _descend(b, 0.45, 0.0, 0.0)[0.008]
    held = ModeChecker(checks, T_TCP_PEN)
    m = plan_transfer(q0, q1, panda_limits(), held.first_collision, held.is_valid, b.panda.lower, b.panda.upper,
                      seed=0, timeout_s=2.0)
    for a, c in zip(m.waypoints[:-1], m.waypoints[1:], strict=True):
        assert b.first_collision_on_segment(a, c) is None, m.method
    for t in np.linspace(0.0, m.trajectory.duration, max(2, int(m.trajectory.duration * 100))):
        assert b.collisions(m.trajectory.sample(float(t))[0]) == [], (m.method, t)


def _arm_gap(b: Belief, q: np.ndarray) -> float:
    """The least distance [m] from the belief's arm at ``q`` (its base aside) to the table."""
    b.set_q(q)
    c = b.world.client
    return min((cp[8] for cp in p.getClosestPoints(b.panda.body, b.table, 0.1, physicsClientId=c) if cp[3] >= 0),
               default=0.1)


def _hand_low(b: Belief, gap_m: float) -> np.ndarray:
    """q holding the pen level 0.1 m or more up, apex away from the robot (off the target), the
    hand's width upright below it, lowered until the arm is ``gap_m`` [m] from the table: down
    from 0.2 m in 2 mm steps tracked from the step above (one arm posture), then a bisection."""
    T_pen = np.eye(4)
    T_pen[:3, :3] = [[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]  # columns: x +y, y down, axis -x

    def solve(z: float, seed: np.ndarray) -> np.ndarray:
        T_pen[:3, 3] = (0.45, 0.15, z)
        return b.ik_local(Pose.from_matrix(T_pen) @ T_TCP_PEN.inverse(), seed)

    T_pen[:3, 3] = (0.45, 0.15, 0.2)
    z, q = 0.2, b.ik(Pose.from_matrix(T_pen) @ T_TCP_PEN.inverse(), np.array(HOME_Q))
    while _arm_gap(b, q_next := solve(z - 0.002, q)) > gap_m:
        z, q = z - 0.002, q_next
    lo, hi = z - 0.002, z
    for _ in range(12):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if _arm_gap(b, solve(mid, q)) > gap_m else (mid, hi)
    return solve(hi, q)


@pytest.mark.parametrize("gap_m", [0.001, -0.001])
def test_the_arm_keeps_its_clearance_from_the_table(world: dict[str, Any], gap_m: float) -> None:
    """The hand 1 mm above the table, or 1 mm into it with the held pen drawing (allowed to touch
    the target 2 mm deep): refused by every check, the planner's (exact and batched, free hand
    or holding) and the executor's; 1 mm past the clearance, accepted."""
    b, checks = world["belief"], world["checks"]
    q = _hand_low(b, gap_m)
    assert abs(_arm_gap(b, q) - gap_m) < 2e-4
    executor = b.collisions(q, penetration_m=0.002)
    assert any("within 3 mm of the table" in h for h in executor), executor
    assert not checks.holding_ok(q, T_TCP_PEN, touch_m=0.002)
    assert not checks.holding_ok_batch(np.array([q] * 20), T_TCP_PEN).any()
    assert checks.holding(q, T_TCP_PEN) in b.collisions(q)
    with checks.restored():
        assert not checks.free_hand_ok(q)
    q_ok = _hand_low(b, ARM_TABLE_CLEARANCE_M + 0.001)
    assert b.collisions(q_ok) == [] and checks.holding_ok(q_ok, T_TCP_PEN)
    assert checks.holding_ok_batch(np.array([q_ok] * 20), T_TCP_PEN).all()
