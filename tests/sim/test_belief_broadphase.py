"""The sphere broad phase in front of the exact PyBullet checks: it encloses the links, it never
clears a configuration the exact check rejects, and batched checks answer as the single ones."""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Any

import numpy as np
import pybullet as p
import pytest
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

from drawbot.config.scene import SceneConfig
from drawbot.geometry import Pose
from drawbot.grasping.grasp import grasp_pose
from drawbot.pen_model import pen_parts
from drawbot.planning.kinematics import solve_ik
from drawbot.planning.spheres import part_vertices
from drawbot.planning.task_motion import ModeChecker
from sim.belief import Belief
from sim.panda import HOME_Q, panda_chain
from sim.scene_checks import BeliefChecks
from sim.sphere_model import (
    LINK_MARGIN_M,
    LINK_SPHERES,
    PEN_MARGIN_M,
    TABLE_PAIRS,
    link_group,
    link_hull_vertices,
    pen_spheres,
)

PEN = "red"
T_TCP_PEN = grasp_pose(0.06, math.pi, True).inverse()


@pytest.fixture(scope="module")
def world() -> Iterator[dict[str, Any]]:
    b = Belief(SceneConfig())
    spec = b.pen_specs[PEN]
    chk = BeliefChecks(b, PEN, spec.barrel_radius + 0.008, spec.barrel_radius)
    chain = panda_chain(b.panda)
    rng = np.random.default_rng(7)
    with chk.restored():
        chk.free_hand_ok_batch(np.array([HOME_Q] * 16))  # builds the sphere model
        yield {"belief": b, "checks": chk, "chain": chain, "rng": rng, "Q": _configs(b, chain, rng, 1200)}
    b.close()


def _configs(b: Belief, chain: Any, rng: np.random.Generator, n: int) -> np.ndarray:
    """Configurations with the hand near the rack, the pens, the target and the table (IK to
    points within 6 cm of them, hand roughly down, jittered), near home, and anywhere."""
    c = b.world.client
    boxes = [p.getAABB(bid, physicsClientId=c) for bid in (*b.pens.values(), b.rack.body_id, b.target.body_id)]
    boxes.append(((0.2, -0.4, 0.0), (0.7, 0.4, 0.02)))
    k = rng.integers(len(boxes), size=n)
    pts = np.array([rng.uniform(np.array(boxes[i][0]) - 0.06, np.array(boxes[i][1]) + 0.06) for i in k])
    T = np.repeat(np.eye(4)[None], n, axis=0)
    T[:, :3, :3] = Rotation.from_euler("xyz", np.column_stack(
        [np.pi + rng.normal(0, 0.6, n), rng.normal(0, 0.6, n), rng.uniform(-np.pi, np.pi, n)])).as_matrix()
    T[:, :3, 3] = pts
    res = solve_ik(chain, T, rng.uniform(chain.lower, chain.upper, (n, 7)), iterations=60, max_step_rad=0.3)
    near = np.clip(res.q[res.converged] + rng.normal(0, 0.02, (int(res.converged.sum()), 7)), chain.lower,
                   chain.upper)
    home = np.clip(np.array(HOME_Q) + rng.normal(0, 0.3, (n // 4, 7)), chain.lower, chain.upper)
    return np.vstack([near, home, rng.uniform(chain.lower, chain.upper, (n // 4, 7))])


def _touching(b: Belief, chain: Any, rng: np.random.Generator, n: int) -> np.ndarray:
    """Configurations holding the pen at T_TCP_PEN with its tip within ±3 mm of the target's side."""
    t = b.scene.target
    a = rng.uniform(np.pi / 2, 3 * np.pi / 2, n)  # the side facing the robot
    normal = np.column_stack([np.cos(a), np.sin(a), np.zeros(n)])
    tip = np.column_stack([t.position[0] + t.radius * normal[:, 0], t.position[1] + t.radius * normal[:, 1],
                           rng.uniform(0.02, t.height - 0.02, n)]) + normal * rng.uniform(-0.003, 0.003, (n, 1))
    T = []
    for i in range(n):
        z = normal[i]
        x = np.cross([0.0, 0.0, 1.0], z)
        R = np.stack([x, np.cross(z, x), z], axis=1) @ Rotation.from_euler("z", rng.uniform(-np.pi, np.pi)).as_matrix()
        T.append(Pose.from_rotation(tip[i], Rotation.from_matrix(R)).matrix() @ T_TCP_PEN.inverse().matrix())
    res = solve_ik(chain, np.array(T), np.repeat(np.array(HOME_Q)[None], n, axis=0), iterations=80)
    return np.asarray(res.q[res.converged])


def test_the_spheres_enclose_every_link_hull_and_the_pen(world: dict[str, Any]) -> None:
    b, model = world["belief"], world["checks"]._broad.model
    rng = np.random.default_rng(1)
    for link in LINK_SPHERES:
        V = link_hull_vertices(b.world.client, b.panda.body, link)
        hull = V[ConvexHull(V).vertices]
        inner = rng.dirichlet(np.ones(len(hull)) * 0.05, 1000) @ hull  # points in the hull, many near faces
        shrunk = type(model.links[link])(model.links[link].centres, model.links[link].radii - LINK_MARGIN_M + 1e-9)
        assert shrunk.contains(V).all() and shrunk.contains(inner).all(), link
    spec = b.pen_specs[PEN]
    pts = np.vstack([part_vertices(part) for part in pen_parts(spec)])
    pen = pen_spheres(spec)
    assert type(pen)(pen.centres, pen.radii - PEN_MARGIN_M + 1e-9).contains(pts).all()


def test_every_pair_pybullet_checks_is_checked(world: dict[str, Any]) -> None:
    chk = world["checks"]
    model = chk._broad.model
    phase = chk._broad_phase(None)
    names = phase.spheres.groups
    tested = {frozenset((names[phase.spheres.group[i]], names[phase.spheres.group[j]]))
              for level in phase._levels for f in level.fines if f.kind == "self"
              for i, j in zip(f.s, f.k, strict=True)}
    tested |= {frozenset(t.links) for t in phase.tables}
    for a, b_ in (tuple(pr) for pr in model.pairs):
        if a >= 0 and b_ >= 0:
            assert frozenset((link_group(a), link_group(b_))) in tested, (a, b_)
    assert {frozenset(pr) for pr in TABLE_PAIRS} <= set(model.pairs)


def test_pair_tables_bound_the_exact_distance(world: dict[str, Any]) -> None:
    b, chk, rng = world["belief"], world["checks"], world["rng"]
    c, body = b.world.client, b.panda.body
    tables = chk._broad.model.tables
    Q = rng.uniform(world["chain"].lower, world["chain"].upper, (300, 7))
    for q in Q:
        b.panda.set_q(q)
        for t in tables:
            a, bb = (int(name.split()[1]) for name in t.links)
            if t.clear(q[None])[0]:
                assert all(cp[8] > 0.0 for cp in p.getClosestPoints(body, body, 0.01, a, bb, physicsClientId=c))


@pytest.mark.parametrize("mode", ["free", "holding"])
def test_the_batch_answers_as_the_exact_check_near_every_obstacle(world: dict[str, Any], mode: str) -> None:
    chk, Q = world["checks"], world["Q"]
    if mode == "free":
        single = np.array([chk.free_hand_ok(q) for q in Q])
        batch = chk.free_hand_ok_batch(Q)
        phase = chk._broad_phase(None)
    else:
        single = np.array([chk.holding_ok(q, T_TCP_PEN) for q in Q])
        batch = chk.holding_ok_batch(Q, T_TCP_PEN)
        phase = chk._broad_phase(T_TCP_PEN)
    cleared = phase.clear(Q)
    assert np.array_equal(batch, single)
    assert not np.any(cleared & ~single)  # never a false "clear"
    assert 0.2 < single.mean() < 0.9 and cleared.mean() > 0.3  # both kinds are there, and the phase works


def test_a_pen_touching_the_target_is_left_to_the_exact_check(world: dict[str, Any]) -> None:
    b, chk, chain = world["belief"], world["checks"], world["chain"]
    Q = _touching(b, chain, world["rng"], 150)
    valid = {}
    for touch_m in (0.0, 0.002):
        valid[touch_m] = np.array([chk.holding_ok(q, T_TCP_PEN, touch_m=touch_m) for q in Q])
        assert np.array_equal(chk.holding_ok_batch(Q, T_TCP_PEN, touch_m=touch_m), valid[touch_m])
    cleared = chk._broad_phase(T_TCP_PEN).clear(Q)
    assert len(Q) > 100 and valid[0.002].sum() > valid[0.0].sum()  # some do touch
    assert not np.any(cleared & ~valid[0.0]) and cleared.mean() < 0.1  # only tips kept clear are cleared


def _first_collision_reference(b: Belief, q0: np.ndarray, q1: np.ndarray, ignore: tuple[str, ...]) -> str | None:
    """The segment check as it was: every sample through :meth:`Belief.collisions`."""
    n = max(2, int(np.ceil(np.max(np.abs(q1 - q0)) / 0.006)) + 1)
    for s in np.linspace(0.0, 1.0, n):
        hits = b.collisions(q0 + s * (q1 - q0), ignore_pens=ignore)
        if hits:
            return f"at s={s:.2f}: {hits[0]}"
    return None


@pytest.mark.parametrize("attached", [False, True])
def test_segment_checks_find_the_same_first_collision(world: dict[str, Any], attached: bool) -> None:
    b, chk, Q, rng = world["belief"], world["checks"], world["Q"], world["rng"]
    pairs = rng.integers(len(Q), size=(25, 2))
    if attached:
        b.attach(PEN, T_TCP_PEN)
    try:
        for ignore in ((), (PEN,)):
            found = []
            for i, j in pairs:
                q0, q1 = Q[i], Q[i] + np.clip(Q[j] - Q[i], -0.4, 0.4)
                got = b.first_collision_on_segment(q0, q1, ignore_pens=ignore)
                assert got == _first_collision_reference(b, q0, q1, ignore)
                found.append(got is None)
            assert 0 < sum(found) < len(found)
    finally:
        b.detach(b.pen_estimates[PEN])
        b.set_pen_estimate(PEN, b.slot_pose(PEN))
    for T in (None, T_TCP_PEN):
        checker = ModeChecker(chk, T)
        for i, j in pairs:
            q0, q1 = Q[i], Q[j]
            n = max(2, int(np.ceil(np.max(np.abs(q1 - q0)) / 0.02)) + 1)
            want = None
            for s in np.linspace(0.0, 1.0, n):
                q = q0 + s * (q1 - q0)
                if not checker.is_valid(q):
                    want = f"at s={s:.2f}: {checker.reason(q) or 'collision'}"
                    break
            assert checker.first_collision(q0, q1) == want


@pytest.mark.parametrize("attached", [False, True])
def test_first_invalid_answers_as_the_rows_one_by_one_and_leaves_the_arm_there(
        world: dict[str, Any], attached: bool) -> None:
    """Belief.first_invalid (a planner's motion check) finds the row the exact check finds first,
    and leaves the arm where checking the rows one by one would: at that row, else the last."""
    b, Q, rng = world["belief"], world["Q"], world["rng"]
    if attached:
        b.attach(PEN, T_TCP_PEN)
    try:
        answers = []
        for i, j in rng.integers(len(Q), size=(30, 2)):
            S = np.linspace(0.0, 1.0, 40)
            rows = Q[i] + S[:, None] * (np.clip(Q[j] - Q[i], -0.4, 0.4))
            rows = rows[rng.permutation(len(rows))]  # any order, e.g. a bisection's
            want = next((k for k, q in enumerate(rows) if b.collisions(q)), -1)
            got = b.first_invalid(rows)
            assert got == want
            np.testing.assert_allclose(b.panda.q(), rows[want], atol=1e-12)
            answers.append(got < 0)
        assert 0 < sum(answers) < len(answers)
    finally:
        if attached:
            b.detach(b.pen_estimates[PEN])
            b.set_pen_estimate(PEN, b.slot_pose(PEN))
