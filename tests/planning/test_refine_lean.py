"""Refinement falls back to leaning the pen when no roll offset keeps the hand clear (no
simulator: a DH chain, a hand of points and a wall beyond the stroke)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from panda_dh import panda_dh_chain

from drawbot.config.scene import PenSpec
from drawbot.errors import PlanningFailed
from drawbot.geometry import Pose
from drawbot.grasping.problem import GraspVerdict, ReasoningProblem
from drawbot.mapping.base import SurfacePath
from drawbot.pen_model import tip_contact_radii
from drawbot.planning.kinematics import solve_ik
from drawbot.planning.lean import MAX_LEAN_RAD, RIM_RAMP_RAD, LeanCone
from drawbot.planning.penposes import pen_pose_sequence
from drawbot.planning.refine import refine_strokes

Q0 = np.array([0.0, 0.3, 0.0, -2.0, 0.0, 2.3, 0.785])  # the TCP pointing down, in front of the base
PEN_TCP_M = 0.09  # the TCP this far up the pen from its tip
HAND = np.array([[0.06 * np.cos(a), 0.06 * np.sin(a), z] for a in np.radians(np.arange(0, 360, 15))
                 for z in (-0.06, 0.0)])  # a hand round the TCP axis, TCP frame: no roll helps
WALL_BEYOND_M = 0.04  # a wall this far beyond the stroke (away from the base)


class WallChecks:
    """The hand must stay on the robot's side of a wall at x = ``wall_x``."""

    def __init__(self, wall_x: float) -> None:
        self.chain, self.wall_x = panda_dh_chain(), wall_x

    def holding(self, q: np.ndarray, T_tcp_pen: Pose, touch_m: float = 0.0) -> str | None:
        T = self.chain.fk(np.asarray(q)[None])[0]
        x = (T[:3, :3] @ HAND.T).T[:, 0] + T[0, 3]
        return "panda_hand vs wall" if x.max() > self.wall_x else None

    def holding_ok(self, q: np.ndarray, T_tcp_pen: Pose, T_world_tcp: np.ndarray | None = None,
                   touch_m: float = 0.0) -> bool:
        return self.holding(q, T_tcp_pen, touch_m) is None


def _setup() -> tuple[object, WallChecks, ReasoningProblem, GraspVerdict, Pose]:
    chain = panda_dh_chain()
    T_tcp = chain.fk(Q0[None])[0]
    T_tcp_pen = Pose.from_matrix(np.array([[1.0, 0, 0, 0], [0, -1.0, 0, 0], [0, 0, -1.0, PEN_TCP_M], [0, 0, 0, 1]]))
    tip = T_tcp[:3, 3] + PEN_TCP_M * T_tcp[:3, 2]
    pts = tip + np.column_stack([np.zeros(11), np.linspace(-0.01, 0.01, 11), np.zeros(11)])
    seq = pen_pose_sequence(SurfacePath(pts, np.tile([0.0, 0.0, 1.0], (11, 1))))  # a top face
    T_pen0 = (Pose.from_matrix(T_tcp) @ T_tcp_pen).matrix()  # the pen where the arm holds it at Q0
    roll = float(np.arctan2(*(seq.T_world_pen[0, :3, :3].T @ T_pen0[:3, 0])[[1, 0]]))
    rolls = np.full(len(seq), roll)
    T_goal = seq.rolled(rolls) @ T_tcp_pen.inverse().matrix()
    q = solve_ik(chain, T_goal, np.tile(Q0, (len(seq), 1)), iterations=60).q
    problem = ReasoningProblem(Pose(), (), (seq,), Q0)
    verdict = GraspVerdict(SimpleNamespace(index=0), True, q_strokes=(q,), rolls=(rolls,))  # type: ignore[arg-type]
    return chain, WallChecks(float(tip[0]) + WALL_BEYOND_M), problem, verdict, T_tcp_pen


def test_refinement_leans_the_pen_when_no_roll_offset_clears_the_wall() -> None:
    chain, checks, problem, verdict, T_tcp_pen = _setup()
    with pytest.raises(PlanningFailed, match="wall.*turned up to 30 deg"):
        refine_strokes(chain, checks, problem, verdict, T_tcp_pen, lean=LeanCone(0.0))  # type: ignore[arg-type]
    paths, rolls, leaned = refine_strokes(chain, checks, problem, verdict, T_tcp_pen)  # type: ignore[arg-type]
    (T,) = leaned
    assert T is not None and len(T) == len(paths[0]) == len(rolls[0]) == len(problem.strokes[0])
    lean_deg = np.degrees(np.arccos(np.clip(T[:, 2, 2], -1.0, 1.0)))  # the normal is world +z
    assert 5.0 <= lean_deg.max() <= 30.0 + 1e-6
    T_fk = chain.fk(paths[0])  # (N, 4, 4) the TCP along the refined path reaches the leaned poses
    assert np.allclose(T_fk @ T_tcp_pen.matrix(), T, atol=1e-3)
    assert all(checks.holding_ok(q, T_tcp_pen) for q in paths[0])
    assert np.max(np.abs(np.diff(paths[0], axis=0))) <= 0.2


def test_refinement_leans_about_the_apex_of_the_pen_it_holds() -> None:
    """Refinement leans with the same cone as drawing (LeanCone.of_pen): the rim of the
    pen's rounded apex, not its centre, lands on each stroke point."""
    chain, checks, problem, verdict, T_tcp_pen = _setup()
    spec = PenSpec(name="black", tip_apex_radius=0.0015)
    cone = LeanCone.of_pen(spec)
    assert cone.tip_radii_m == tip_contact_radii(spec) and cone.max_lean_rad == MAX_LEAN_RAD
    _, _, (T,) = refine_strokes(chain, checks, problem, verdict, T_tcp_pen, lean=cone)  # type: ignore[arg-type]
    assert T is not None
    seq, (flat, rho) = problem.strokes[0], cone.tip_radii_m
    a, n = T[:, :3, 2], seq.T_world_pen[:, :3, 2]
    lean = np.arccos(np.clip(np.sum(a * n, axis=1), -1.0, 1.0))
    rim = lean > RIM_RAMP_RAD
    assert rim.any()
    down = -n + np.sum(n * a, axis=1, keepdims=True) * a  # the flat's direction most against the normal
    low = T[:, :3, 3] + rho * a + flat * down / np.linalg.norm(down, axis=1, keepdims=True) - rho * n
    assert np.allclose(low[rim], seq.T_world_pen[rim, :3, 3], atol=1e-9)
    assert np.linalg.norm(T[rim, :3, 3] - seq.T_world_pen[rim, :3, 3], axis=1).min() > 0.5 * flat
