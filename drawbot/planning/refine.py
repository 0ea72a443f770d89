"""Refine and re-plan the drawing motion after in-hand estimation corrected the grasp.

*Refine*: every drawing pose's IK is re-solved with the corrected T_tcp_pen,
each seeded from the planned solution at that pose (all poses of a stroke in
one batch), keeping the planned roll; joint continuity and collisions are
re-checked. *Re-plan*: the transfers and pen-up / pen-down lines around the
strokes are planned again from where the arm is now. Either step failing
raises PlanningFailed with the reason (so a tree can invalidate the grasp and
try the next one).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from drawbot.errors import PlanningFailed
from drawbot.geometry import Pose
from drawbot.grasping.reasoning import GraspVerdict, ReasoningProblem, SceneChecks
from drawbot.motion.limits import JointLimits
from drawbot.motion.planner import PlannedMotion
from drawbot.planning.drawing import time_drawing
from drawbot.planning.kinematics import SerialChain, solve_ik
from drawbot.planning.lines import plan_line
from drawbot.planning.motion import MotionOptions, MotionSegment, _Checker, _ik_fn
from drawbot.planning.penposes import offset_along_axis
from drawbot.planning.transfer import plan_transfer


@dataclass(frozen=True)
class DrawingMotion:
    """From the current configuration through every stroke to a hover above the last one."""

    grasp_index: int
    segments: tuple[MotionSegment, ...]
    q_strokes: tuple[np.ndarray, ...]
    max_joint_change_rad: float  # the largest change of a drawing solution by the refinement
    planning_time_s: float

    @property
    def duration_s(self) -> float:
        return float(sum(s.motion.trajectory.duration for s in self.segments))


def _rz(roll: np.ndarray) -> np.ndarray:
    c, s = np.cos(roll), np.sin(roll)
    R = np.zeros((len(roll), 4, 4))
    R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1] = c, -s, s, c
    R[:, 2, 2] = R[:, 3, 3] = 1.0
    return R


def refine_strokes(chain: SerialChain, checks: SceneChecks, problem: ReasoningProblem, verdict: GraspVerdict,
                   T_tcp_pen: Pose, *, max_joint_step_rad: float = 0.2, touch_m: float = 0.002
                   ) -> tuple[np.ndarray, ...]:
    """The drawing IK re-solved for the corrected grasp ``T_tcp_pen``; PlanningFailed naming the
    first pose without a solution, with a joint jump, or in collision."""
    if not verdict.common or len(verdict.q_strokes) != len(problem.strokes):
        raise PlanningFailed(f"{verdict.describe()}: no drawing solution to refine")
    T_pen_tcp = T_tcp_pen.inverse().matrix()
    out = []
    n_strokes = len(problem.strokes)
    for s, (seq, q_old, rolls) in enumerate(zip(problem.strokes, verdict.q_strokes, verdict.rolls, strict=True)):
        label = f"stroke {s + 1} of {n_strokes}: " if n_strokes > 1 else ""
        N = len(seq)
        goals = seq.T_world_pen @ _rz(rolls) @ T_pen_tcp
        res = solve_ik(chain, goals, q_old, iterations=40, max_step_rad=0.1)
        bad = np.flatnonzero(~res.converged)
        if len(bad):
            k = int(bad[0])
            raise PlanningFailed(f"refine: {label}no IK at drawing pose {k + 1} of {N} with the corrected "
                                 f"grasp (nearest miss {res.err_m[k] * 1e3:.1f} mm)")
        jumps = np.max(np.abs(np.diff(res.q, axis=0)), axis=1) if N > 1 else np.zeros(0)
        if len(jumps) and jumps.max() > max_joint_step_rad:
            k = int(np.argmax(jumps > max_joint_step_rad)) + 1
            raise PlanningFailed(f"refine: {label}joint jump of {jumps[k - 1]:.2f} rad at drawing pose "
                                 f"{k + 1} of {N} with the corrected grasp (IK branch flip)")
        for k in range(N):
            if not checks.holding_ok(res.q[k], T_tcp_pen, goals[k], touch_m=touch_m):
                why = checks.holding(res.q[k], T_tcp_pen, touch_m=touch_m) or "collision"
                raise PlanningFailed(f"refine: {label}collision at drawing pose {k + 1} of {N} with the "
                                     f"corrected grasp ({why})")
        out.append(res.q)
    return tuple(out)


def refine_and_replan(chain: SerialChain, checks: SceneChecks, problem: ReasoningProblem,
                      verdict: GraspVerdict, T_tcp_pen: Pose, q_now: npt.ArrayLike, limits: JointLimits,
                      options: MotionOptions = MotionOptions()) -> DrawingMotion:
    """Refine the strokes for ``T_tcp_pen``, then plan from ``q_now`` through all of them."""
    t0 = time.perf_counter()
    q_strokes = refine_strokes(chain, checks, problem, verdict, T_tcp_pen, touch_m=options.touch_m)
    change = max(float(np.max(np.abs(a - b))) for a, b in zip(q_strokes, verdict.q_strokes, strict=True))
    held = _Checker(checks, T_tcp_pen)
    touch = _Checker(checks, T_tcp_pen, options.touch_m)
    ik = _ik_fn(chain)
    T_pen_tcp = T_tcp_pen.inverse().matrix()
    segs: list[MotionSegment] = []
    prev = np.asarray(q_now, dtype=float)
    g = verdict.grasp.index
    for s, (seq, q_path, rolls) in enumerate(zip(problem.strokes, q_strokes, verdict.rolls, strict=True), start=1):
        T_hover = offset_along_axis(seq.T_world_pen[0], problem.hover_m) @ _rz(rolls[:1])[0] @ T_pen_tcp
        try:
            q_hover = ik(Pose.from_matrix(T_hover), q_path[0])
            m = plan_transfer(prev, q_hover, limits, held.first_collision, held.is_valid, chain.lower,
                              chain.upper, seed=options.seed, timeout_s=options.rrt_timeout_s)
            segs.append(MotionSegment(f"→ hover start {s}", "transfer", m, True))
            m = plan_line(chain, q_hover, q_path[0], limits.scaled(0.5, 0.5, 0.5), touch.first_collision,
                          step_m=options.line_step_m)
            segs.append(MotionSegment(f"pen down {s}", "line", m, True))
            tip = T_tcp_pen.position

            def tips(Q: np.ndarray, tip: np.ndarray = tip) -> np.ndarray:
                T = chain.fk(np.atleast_2d(Q))
                return T[:, :3, 3] + np.einsum("bij,j->bi", T[:, :3, :3], tip)

            traj = time_drawing(q_path, limits, tips, options.tip_speed_mps)
            segs.append(MotionSegment(f"stroke {s}", "draw", PlannedMotion(traj, q_path, "drawing"), True))
            T_up = offset_along_axis(seq.T_world_pen[-1], problem.hover_m) @ _rz(rolls[-1:])[0] @ T_pen_tcp
            q_up = ik(Pose.from_matrix(T_up), q_path[-1])
            m = plan_line(chain, q_path[-1], q_up, limits.scaled(0.5, 0.5, 0.5), touch.first_collision,
                          step_m=options.line_step_m)
            segs.append(MotionSegment(f"pen up {s}", "line", m, True))
        except PlanningFailed as exc:
            raise PlanningFailed(f"replan: grasp {g}: stroke {s}: {exc.reason}") from exc
        prev = m.q_goal
    return DrawingMotion(g, tuple(segs), q_strokes, change, time.perf_counter() - t0)
