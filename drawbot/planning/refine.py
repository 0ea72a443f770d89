"""Refine and re-plan the drawing motion after in-hand estimation corrected the grasp.

*Refine*: every drawing pose's IK is re-solved with the corrected T_tcp_pen,
each seeded from the planned solution at that pose (all poses of a stroke in
one batch), keeping the planned roll; joint continuity and collisions are
re-checked; when no roll offset fits any more, the stroke is planned again with the pen
leaning off the normal (up to ``max_lean_rad``, :mod:`drawbot.planning.lean`). *Re-plan*: the transfers and pen-up / pen-down lines around the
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
from drawbot.geometry.rotation import rolls_about_z
from drawbot.grasping.reasoning import GraspVerdict, ReasoningProblem, SceneChecks
from drawbot.planning.kinematics import SerialChain, solve_ik
from drawbot.planning.lean import LeanCone, choose_leaned_roll
from drawbot.planning.lines import plan_line
from drawbot.planning.penposes import PenPoseSequence, offset_along_axis
from drawbot.planning.task_motion import ModeChecker, MotionOptions, MotionSegment, chain_ik
from drawbot.planning.transfer import plan_transfer
from drawbot.trajectory.limits import JointLimits
from drawbot.trajectory.moves import PlannedMotion
from drawbot.trajectory.stroke_timing import time_drawing


@dataclass(frozen=True)
class DrawingMotion:
    """From the current configuration through every stroke to a hover above the last one."""

    grasp_index: int
    segments: tuple[MotionSegment, ...]
    q_strokes: tuple[np.ndarray, ...]
    max_joint_change_rad: float  # the largest change of a drawing solution by the refinement
    planning_time_s: float
    rolls: tuple[np.ndarray, ...] = ()  # per stroke (N,): the pen's roll at each drawing pose
    #: per stroke: the drawing poses T_world_pen (N, 4, 4) where the pen leans off the normal, else None
    leaned: tuple[np.ndarray | None, ...] = ()

    @property
    def duration_s(self) -> float:
        return float(sum(s.motion.trajectory.duration for s in self.segments))


#: Roll offsets [rad] about the pen axis tried, in order, when a stroke's planned rolls do not fit
#: the corrected grasp (the hand may then graze the table or the target).
ROLL_OFFSETS_RAD = tuple(np.radians(a) for a in (0.0, 10.0, -10.0, 20.0, -20.0, 30.0, -30.0))


def _refine_stroke(chain: SerialChain, checks: SceneChecks, seq: object, q_old: np.ndarray, rolls: np.ndarray,
                   T_pen_tcp: np.ndarray, T_tcp_pen: Pose, label: str, max_joint_step_rad: float,
                   touch_m: float) -> np.ndarray:
    N = len(seq)  # type: ignore[arg-type]
    goals = seq.T_world_pen @ rolls_about_z(rolls) @ T_pen_tcp  # type: ignore[attr-defined]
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
    return res.q


def _leaned_stroke(chain: SerialChain, checks: SceneChecks, seq: PenPoseSequence, q_old: np.ndarray,
                   T_tcp_pen: Pose, lean: LeanCone, max_joint_step_rad: float, touch_m: float
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(joint path (N, 7), rolls (N,), leaned poses T_world_pen (N, 4, 4)): the stroke planned
    again leaning (:func:`~drawbot.planning.lean.choose_leaned_roll` from the planned first
    solution), then every pose tracked and checked; PlanningFailed naming why not."""
    ik = chain_ik(chain)
    T_pen_tcp = T_tcp_pen.inverse()

    def collisions(q: np.ndarray) -> list[str]:
        return [] if checks.holding_ok(q, T_tcp_pen, touch_m=touch_m) else [
            checks.holding(q, T_tcp_pen, touch_m=touch_m) or "collision"]

    poses = choose_leaned_roll(seq, 0, T_pen_tcp, q_old[0], ik, ik, collisions, chain.lower, chain.upper,
                               "held", max_lean_rad=lean.max_lean_rad, tip_radii_m=lean.tip_radii_m)
    q = [poses.q_first]
    for k, T in enumerate(poses.T_world_pen[1:], start=2):
        q.append(ik(Pose.from_matrix(T) @ T_pen_tcp, q[-1]))
        if float(np.max(np.abs(q[-1] - q[-2]))) > max_joint_step_rad or collisions(q[-1]):
            raise PlanningFailed(f"leaning: joint jump or collision at drawing pose {k} of {len(seq)}")
    R = seq.T_world_pen[:, :3, :3]
    x = np.einsum("nji,nj->ni", R, poses.T_world_pen[:, :3, 0])  # the leaned x in the upright frames
    return np.array(q), np.arctan2(x[:, 1], x[:, 0]), poses.T_world_pen


def refine_strokes(chain: SerialChain, checks: SceneChecks, problem: ReasoningProblem, verdict: GraspVerdict,
                   T_tcp_pen: Pose, *, max_joint_step_rad: float = 0.2, touch_m: float = 0.002,
                   lean: LeanCone | None = None
                   ) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...], tuple[np.ndarray | None, ...]]:
    """The drawing IK re-solved for the corrected grasp ``T_tcp_pen``: (joint paths, rolls,
    leaned poses or None) per stroke. The planned rolls first; when they no longer fit, the
    whole stroke turned about the pen axis by the offsets of :data:`ROLL_OFFSETS_RAD`, then
    leaning within ``lean`` (:meth:`LeanCone.of_pen`, as drawing leans; by default the 30 deg
    cone with a sharp apex). PlanningFailed naming the first pose without a solution,
    with a joint jump, or in collision at the planned rolls."""
    if not verdict.common or len(verdict.q_strokes) != len(problem.strokes):
        raise PlanningFailed(f"{verdict.describe()}: no drawing solution to refine")
    lean = LeanCone() if lean is None else lean
    T_pen_tcp = T_tcp_pen.inverse().matrix()
    paths, out_rolls = [], []
    leaned: list[np.ndarray | None] = []
    n_strokes = len(problem.strokes)
    for s, (seq, q_old, rolls) in enumerate(zip(problem.strokes, verdict.q_strokes, verdict.rolls, strict=True)):
        label = f"stroke {s + 1} of {n_strokes}: " if n_strokes > 1 else ""
        first: PlanningFailed | None = None
        for offset in ROLL_OFFSETS_RAD:
            try:
                q = _refine_stroke(chain, checks, seq, q_old, rolls + offset, T_pen_tcp, T_tcp_pen, label,
                                   max_joint_step_rad, touch_m)
            except PlanningFailed as exc:
                first = first or exc
                continue
            paths.append(q)
            out_rolls.append(rolls + offset)
            leaned.append(None)
            break
        else:
            assert first is not None
            why = (f"{first.reason} (and with the pen turned up to "
                   f"{np.degrees(max(ROLL_OFFSETS_RAD)):.0f} deg either way)")
            if lean.max_lean_rad <= 0.0:
                raise PlanningFailed(why)
            try:
                q, r, T = _leaned_stroke(chain, checks, seq, q_old, T_tcp_pen, lean, max_joint_step_rad, touch_m)
            except PlanningFailed as exc:
                raise PlanningFailed(f"{why}; {label}{exc.reason}") from exc
            paths.append(q)
            out_rolls.append(r)
            leaned.append(T)
    return tuple(paths), tuple(out_rolls), tuple(leaned)


def refine_and_replan(chain: SerialChain, checks: SceneChecks, problem: ReasoningProblem,
                      verdict: GraspVerdict, T_tcp_pen: Pose, q_now: npt.ArrayLike, limits: JointLimits,
                      options: MotionOptions = MotionOptions(), cone: LeanCone | None = None) -> DrawingMotion:
    """Refine the strokes for ``T_tcp_pen`` (leaning within ``cone`` where it must), then plan
    from ``q_now`` through all of them."""
    t0 = time.perf_counter()
    q_strokes, roll_list, leaned = refine_strokes(chain, checks, problem, verdict, T_tcp_pen,
                                                  touch_m=options.touch_m, lean=cone)
    change = max(float(np.max(np.abs(a - b))) for a, b in zip(q_strokes, verdict.q_strokes, strict=True))
    held = ModeChecker(checks, T_tcp_pen)
    touch = ModeChecker(checks, T_tcp_pen, options.touch_m)
    ik = chain_ik(chain)
    T_pen_tcp = T_tcp_pen.inverse().matrix()
    segs: list[MotionSegment] = []
    prev = np.asarray(q_now, dtype=float)
    g = verdict.grasp.index
    for s, (seq, q_path, rolls, lean) in enumerate(zip(problem.strokes, q_strokes, roll_list, leaned, strict=True),
                                                   start=1):
        if lean is None:
            T_hover = offset_along_axis(seq.T_world_pen[0], problem.hover_m) @ rolls_about_z(rolls[:1])[0] @ T_pen_tcp
        else:
            T_hover = offset_along_axis(lean[0], problem.hover_m) @ T_pen_tcp
        try:
            q_hover = ik(Pose.from_matrix(T_hover), q_path[0])
            m = plan_transfer(prev, q_hover, limits, held.first_collision, held.is_valid, chain.lower,
                              chain.upper, seed=options.seed, timeout_s=options.rrt_timeout_s,
                              first_invalid=held.first_invalid)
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
            T_up = (offset_along_axis(seq.T_world_pen[-1], problem.hover_m) @ rolls_about_z(rolls[-1:])[0]
                    if lean is None else offset_along_axis(lean[-1], problem.hover_m)) @ T_pen_tcp
            q_up = ik(Pose.from_matrix(T_up), q_path[-1])
            m = plan_line(chain, q_path[-1], q_up, limits.scaled(0.5, 0.5, 0.5), touch.first_collision,
                          step_m=options.line_step_m)
            segs.append(MotionSegment(f"pen up {s}", "line", m, True))
        except PlanningFailed as exc:
            raise PlanningFailed(f"replan: grasp {g}: stroke {s}: {exc.reason}") from exc
        prev = m.q_goal
    return DrawingMotion(g, tuple(segs), q_strokes, change, time.perf_counter() - t0, roll_list, leaned)
