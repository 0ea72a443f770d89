"""The whole motion of one pen's task for a common grasp: transfers, lines and drawing.

Key configurations come from the grasp reasoning (:class:`GraspVerdict`); between
adjacent ones the arm moves by

* joint-space transfers (straight when collision-free, else OMPL RRT-Connect
  then shortcutting; ruckig-timed, jerk-limited) - home → pre-pick, lift →
  inspection → hover above the first stroke, between strokes, back to the rack;
* straight TCP lines, IK-tracked (approach and lift at the pick, pen down and
  pen up at every stroke; toppra-timed);
* drawing segments through every pen pose of a stroke, toppra-timed under the
  joint limits and a pen-tip speed limit.

Every segment starts and ends at rest. Collision checks are callables of the
belief (:class:`~drawbot.grasping.reasoning.SceneChecks`); nothing here sees a
simulator.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from drawbot.errors import PlanningFailed
from drawbot.geometry import Pose
from drawbot.grasping.reasoning import GraspVerdict, ReasoningProblem, SceneChecks
from drawbot.planning.kinematics import SerialChain, solve_ik
from drawbot.planning.lines import plan_line
from drawbot.planning.transfer import plan_transfer
from drawbot.trajectory.limits import JointLimits
from drawbot.trajectory.moves import PlannedMotion
from drawbot.trajectory.stroke_timing import time_drawing

log = logging.getLogger(__name__)

CHECK_STEP_RAD = 0.02


@dataclass(frozen=True)
class MotionSegment:
    """One rest-to-rest piece: ``kind`` is transfer | line | draw; ``held`` whether the pen is in hand."""

    name: str
    kind: str
    motion: PlannedMotion
    held: bool


@dataclass(frozen=True)
class TaskMotion:
    grasp_index: int
    segments: tuple[MotionSegment, ...]
    planning_time_s: float

    @property
    def duration_s(self) -> float:
        return float(sum(s.motion.trajectory.duration for s in self.segments))


@dataclass(frozen=True)
class MotionOptions:
    tip_speed_mps: float = 0.02
    line_step_m: float = 0.005
    rrt_timeout_s: float = 1.0
    seed: int = 0
    touch_m: float = 0.002


class ModeChecker:
    """Collision callables for one mode: free hand (``T_tcp_pen`` None), or holding the pen at
    ``T_tcp_pen``, touching the target up to ``touch_m`` deep [m] (0: not at all; the belief
    then keeps the pen's clearance to it)."""

    def __init__(self, checks: SceneChecks, T_tcp_pen: Pose | None, touch_m: float = 0.0) -> None:
        self.checks, self.T_tcp_pen, self.touch_m = checks, T_tcp_pen, touch_m

    def is_valid(self, q: np.ndarray) -> bool:
        if self.T_tcp_pen is None:
            return self.checks.free_hand_ok(q)
        return self.checks.holding_ok(q, self.T_tcp_pen, None, touch_m=self.touch_m)

    def reason(self, q: np.ndarray) -> str | None:
        if self.T_tcp_pen is None:
            return self.checks.free_hand(q)
        return self.checks.holding(q, self.T_tcp_pen, touch_m=self.touch_m)

    def first_invalid(self, Q: np.ndarray) -> int:
        """The first row of ``Q`` (B, 7) [rad] in collision, in order, or -1: the rows as one
        batch, as :meth:`is_valid` would answer them one by one (a planner's motion check)."""
        if self.T_tcp_pen is None:
            ok = self.checks.free_hand_ok_batch(Q, stop_at_collision=True)
        else:
            ok = self.checks.holding_ok_batch(Q, self.T_tcp_pen, touch_m=self.touch_m, stop_at_collision=True)
        bad = np.flatnonzero(~ok)
        return int(bad[0]) if len(bad) else -1

    def first_collision(self, q0: np.ndarray, q1: np.ndarray) -> str | None:
        """The first configuration in collision every ``CHECK_STEP_RAD`` along the joint segment,
        as "at s=0.42: reason", or None; the samples are checked as one batch."""
        n = max(2, int(np.ceil(np.max(np.abs(q1 - q0)) / CHECK_STEP_RAD)) + 1)
        S = np.linspace(0.0, 1.0, n)
        Q = q0 + S[:, None] * (q1 - q0)
        k = self.first_invalid(Q)
        if k < 0:
            return None
        return f"at s={S[k]:.2f}: {self.reason(Q[k]) or 'collision'}"


def chain_ik(chain: SerialChain) -> Callable[[Pose, np.ndarray], np.ndarray]:
    """``ik(T_world_tcp, seed)``: one pose by :func:`solve_ik` from ``seed`` (7,) [rad], on its
    branch; PlanningFailed with the miss when it does not converge."""

    def ik(T: Pose, seed: np.ndarray) -> np.ndarray:
        res = solve_ik(chain, T.matrix()[None], np.asarray(seed, float)[None], iterations=40, max_step_rad=0.1)
        if not res.converged[0]:
            raise PlanningFailed(f"no IK (miss {res.err_m[0] * 1e3:.1f} mm, {np.degrees(res.err_rad[0]):.1f} deg)")
        return res.q[0]
    return ik


def plan_task_motion(chain: SerialChain, checks: SceneChecks, problem: ReasoningProblem,
                     verdict: GraspVerdict, limits: JointLimits,
                     options: MotionOptions = MotionOptions()) -> TaskMotion:
    """All segments of the task for ``verdict`` (a common grasp); PlanningFailed naming the
    segment that has no motion, e.g. "grasp 12: transfer inspection → hover start 1: ..."."""
    if not verdict.common:
        raise PlanningFailed(f"{verdict.describe()}: not a common grasp, nothing to plan")
    t0 = time.perf_counter()
    g = verdict.grasp
    T_tcp_pen = g.T_pen_tcp.inverse()
    free, held = ModeChecker(checks, None), ModeChecker(checks, T_tcp_pen)
    touch = ModeChecker(checks, T_tcp_pen, options.touch_m)
    lo, hi = chain.lower, chain.upper
    q = verdict.q
    segs: list[MotionSegment] = []

    def transfer(name: str, a: np.ndarray, b: np.ndarray, chk: ModeChecker, is_held: bool) -> None:
        try:
            m = plan_transfer(a, b, limits, chk.first_collision, chk.is_valid, lo, hi,
                              seed=options.seed, timeout_s=options.rrt_timeout_s, first_invalid=chk.first_invalid)
        except PlanningFailed as exc:
            raise PlanningFailed(f"grasp {g.index}: transfer {name}: {exc.reason}") from exc
        segs.append(MotionSegment(name, "transfer", m, is_held))

    def line(name: str, a: np.ndarray, b: np.ndarray, chk: ModeChecker, is_held: bool) -> None:
        try:
            m = plan_line(chain, a, b, limits.scaled(0.5, 0.5, 0.5), chk.first_collision,
                          step_m=options.line_step_m)
        except PlanningFailed as exc:
            raise PlanningFailed(f"grasp {g.index}: line {name}: {exc.reason}") from exc
        segs.append(MotionSegment(name, "line", m, is_held))

    def tips(Q: np.ndarray) -> np.ndarray:
        T = chain.fk(np.atleast_2d(Q))
        return T[:, :3, 3] + np.einsum("bij,j->bi", T[:, :3, :3], T_tcp_pen.position)

    start = free.reason(problem.q_home)
    if start is not None:
        raise PlanningFailed(f"the start configuration is in collision ({start}); move the arm clear first")
    transfer("home → pre-pick", problem.q_home, q["pre-pick"], free, False)
    line("approach", q["pre-pick"], q["pick"], free, False)
    # Sliding out of (and back into) its sleeve the pen touches the rack: those two lines
    # check the arm only, as the pick itself does.
    line("lift", q["pick"], q["lift"], free, True)
    transfer("lift → inspection", q["lift"], q["inspection"], held, True)
    prev = q["inspection"]
    for s, q_path in enumerate(verdict.q_strokes, start=1):
        transfer(f"→ hover start {s}", prev, q[f"hover start {s}"], held, True)
        line(f"pen down {s}", q[f"hover start {s}"], q_path[0], touch, True)
        try:
            traj = time_drawing(q_path, limits, tips, options.tip_speed_mps)
        except PlanningFailed as exc:
            raise PlanningFailed(f"grasp {g.index}: stroke {s}: {exc.reason}") from exc
        segs.append(MotionSegment(f"stroke {s}", "draw", PlannedMotion(traj, q_path, "drawing"), True))
        line(f"pen up {s}", q_path[-1], q[f"hover end {s}"], touch, True)
        prev = q[f"hover end {s}"]
    transfer("→ above the rack", prev, q["lift"], held, True)
    line("place", q["lift"], q["pick"], free, True)
    line("retreat", q["pick"], q["pre-pick"], free, False)
    transfer("→ home", q["pre-pick"], problem.q_home, free, False)
    return TaskMotion(g.index, tuple(segs), time.perf_counter() - t0)
