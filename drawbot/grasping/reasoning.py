"""Common-grasp reasoning: which annotated grasps work at every key pose of a task.

A grasp is *common* when, with the held pen attached at it, the arm has an
IK solution that is within its limits and collision-free (self-collision
included) at the pick pose (fingers open, before and after the approach), at
the lift after the pick, at one or more inspection poses, and at every drawing
pose, with joint-space continuity along each stroke: every IK is seeded from
the previous pose's solution, and a joint jump above ``max_joint_step_rad``
(an IK branch flip) counts as a failure. Above each stroke the arm hovers
(``hover_m`` along the pen axis) before pen down and after pen up.

The pen's roll about its axis is free: per stroke a base roll is chosen among
``n_roll_candidates`` (the ``n_base_rolls`` that turn the hand least from where
it comes are tried), and along the stroke the roll may drift within
``±max_roll_rad`` of it by at most ``roll_step_rad`` per pose (a layered
search over roll, greedy in the change: the previous roll first, then one
and two steps either way).

Grasps are reasoned in the given order (see :func:`search_order`) in chunks
(batched IK in numpy); each grasp stops at its first failing pose, and every
rejected grasp keeps its reason, e.g. ``grasp 17: no IK at drawing pose 43 of
104 (nearest miss 31.0 mm)``.
Collision checks come from a :class:`SceneChecks` built by ``sim`` on the
belief world; IK from a :class:`~drawbot.planning.kinematics.SerialChain`.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Iterator, Sequence

import numpy as np

from drawbot.errors import PlanningFailed
from drawbot.geometry.rotation import rolls_about_z
from drawbot.grasping.grasp import Grasp
from drawbot.grasping.problem import (
    GraspVerdict,
    ReasoningOptions,
    ReasoningProblem,
    ReasoningResult,
    SceneChecks,
)
from drawbot.planning.kinematics import SerialChain, solve_ik
from drawbot.planning.penposes import facing_angle_rad, offset_along_axis

log = logging.getLogger(__name__)


class _Chunk:
    """Per-grasp state of a chunk being reasoned (rows = grasps)."""

    def __init__(self, grasps: Sequence[Grasp]) -> None:
        self.grasps = list(grasps)
        self.T_pen_tcp = np.array([g.T_pen_tcp.matrix() for g in grasps])
        self.T_tcp_pen = [g.T_pen_tcp.inverse() for g in grasps]
        self.alive = np.ones(len(grasps), dtype=bool)
        self.reason = [""] * len(grasps)
        self.stage = [""] * len(grasps)
        self.progress = np.zeros(len(grasps))
        self.miss = np.full(len(grasps), np.nan)
        self.q: list[dict[str, np.ndarray]] = [{} for _ in grasps]
        self.q_strokes: list[list[np.ndarray]] = [[] for _ in grasps]
        self.rolls: list[list[np.ndarray]] = [[] for _ in grasps]
        self.inspection = np.full(len(grasps), -1)

    def fail(self, row: int, stage: str, reason: str, progress: float, miss: float = np.nan) -> None:
        self.alive[row] = False
        self.stage[row] = stage
        self.reason[row] = reason
        self.progress[row] = progress
        self.miss[row] = miss


class GraspReasoner:
    """Reasons the common grasps of a :class:`ReasoningProblem` (see the module docstring)."""

    def __init__(self, chain: SerialChain, checks: SceneChecks,
                 options: ReasoningOptions = ReasoningOptions()) -> None:
        self.chain = chain
        self.checks = checks
        self.opt = options
        rng = np.random.default_rng(options.seed)
        self._random_seeds = rng.uniform(chain.lower, chain.upper, size=(options.n_random_seeds, chain.dof))

    # ---- the public entry points ----------------------------------------------
    def iter_verdicts(self, problem: ReasoningProblem, grasps: Sequence[Grasp]) -> Iterator[GraspVerdict]:
        """Verdicts in grasp order, chunk by chunk (stop iterating to stop reasoning)."""
        _validate(problem, self.chain.T_world_base[:3, 3])
        t0 = time.perf_counter()
        for a in range(0, len(grasps), self.opt.chunk_size):
            chunk = _Chunk(grasps[a:a + self.opt.chunk_size])
            self._reason_chunk(problem, chunk)
            t = time.perf_counter() - t0
            for r, g in enumerate(chunk.grasps):
                yield GraspVerdict(
                    g, bool(chunk.alive[r]), "" if chunk.alive[r] else f"grasp {g.index}: {chunk.reason[r]}",
                    chunk.stage[r], chunk.q[r], tuple(chunk.q_strokes[r]), tuple(chunk.rolls[r]),
                    int(chunk.inspection[r]), 1.0 if chunk.alive[r] else float(chunk.progress[r]),
                    float(chunk.miss[r]), t)

    def reason(self, problem: ReasoningProblem, grasps: Sequence[Grasp],
               stop_after: int | None = None) -> ReasoningResult:
        """All verdicts, or those up to the chunk where ``stop_after`` common grasps were found."""
        t0 = time.perf_counter()
        out: list[GraspVerdict] = []
        found = 0
        chunk_end = None
        for k, v in enumerate(self.iter_verdicts(problem, grasps)):
            if chunk_end is not None and k >= chunk_end:
                break
            out.append(v)
            found += v.common
            if stop_after is not None and found >= stop_after and chunk_end is None:
                chunk_end = (k // self.opt.chunk_size + 1) * self.opt.chunk_size
        return ReasoningResult(tuple(out), len(grasps), time.perf_counter() - t0)

    # ---- one chunk ------------------------------------------------------------
    def _reason_chunk(self, pb: ReasoningProblem, ch: _Chunk) -> None:
        n_strokes = len(pb.strokes)
        n_keys = 3 + 2 * n_strokes + 1
        T_pick = pb.T_world_pen_pick.matrix() @ ch.T_pen_tcp  # (B, 4, 4) TCP at the pick
        T_pre = T_pick.copy()
        T_pre[:, :3, 3] -= pb.approach_m * T_pick[:, :3, 2]
        T_lift = T_pick.copy()
        T_lift[:, 2, 3] += pb.lift_m
        self._global_stage(ch, "pick", T_pick, [pb.q_home], held=False, progress=0.0)
        self._closing_stage(ch, progress=0.5 / n_keys)
        self._local_stage(ch, "pre-pick", T_pre, "pick", held=False, progress=1 / n_keys)
        self._local_stage(ch, "lift", T_lift, "pick", held=True, progress=2 / n_keys)
        for s in range(n_strokes):
            label = f"stroke {s + 1} of {n_strokes}: " if n_strokes > 1 else ""
            base = (3 + 2 * s) / n_keys
            self._draw_stage(ch, pb, s, label, base, 1 / n_keys)
            if not ch.alive.any():
                return
        self._inspection_stage(ch, pb, progress=(n_keys - 1) / n_keys)

    def _closing_stage(self, ch: _Chunk, progress: float) -> None:
        """The fingers closing at the pick must touch the pen alone (not the rack or a
        neighbour); skipped for scene checks without a closed-hand check."""
        closed_hand = getattr(self.checks, "closed_hand", None)
        if closed_hand is None:
            return
        for r in self._rows(ch):
            hit = closed_hand(ch.q[r]["pick"])
            if hit is not None:
                ch.fail(r, "closing", f"closing the fingers would touch more than the pen ({hit})", progress)

    def _rows(self, ch: _Chunk) -> np.ndarray:
        return np.flatnonzero(ch.alive)

    def _ok(self, ch: _Chunk, r: int, q: np.ndarray, held: bool, T_world_tcp: np.ndarray | None = None,
            touch: bool = False) -> bool:
        if held:
            return self.checks.holding_ok(q, ch.T_tcp_pen[r], T_world_tcp,
                                          touch_m=self.opt.touch_m if touch else 0.0)
        return self.checks.free_hand_ok(q)

    def _why(self, ch: _Chunk, r: int, q: np.ndarray, held: bool, touch: bool = False) -> str:
        if held:
            hit = self.checks.holding(q, ch.T_tcp_pen[r], touch_m=self.opt.touch_m if touch else 0.0)
        else:
            hit = self.checks.free_hand(q)
        return hit or "collision"

    def _global_stage(self, ch: _Chunk, name: str, T_goal: np.ndarray, seeds: list[np.ndarray],
                      held: bool, progress: float, rows: np.ndarray | None = None,
                      per_row_seeds: list[list[np.ndarray]] | None = None,
                      final: bool = True) -> list[tuple[int, str, float]]:
        """IK from several seeds per row; the first collision-free solution in seed order wins.

        Rows without one fail (``final``) or are returned as (row, reason, miss) for a retry."""
        rows = self._rows(ch) if rows is None else rows
        failed: list[tuple[int, str, float]] = []
        if len(rows) == 0:
            return failed
        all_seeds = [(per_row_seeds[i] if per_row_seeds else []) + list(seeds) + list(self._random_seeds)
                     for i in range(len(rows))]
        S = max(len(s) for s in all_seeds)
        seed_arr = np.array([(s + [s[-1]] * (S - len(s))) for s in all_seeds])  # (R, S, n)
        goals = np.repeat(T_goal[rows], S, axis=0)
        res = solve_ik(self.chain, goals, seed_arr.reshape(-1, self.chain.dof),
                       iterations=self.opt.global_iterations, max_step_rad=0.35)
        q = res.q.reshape(len(rows), S, -1)
        conv = res.converged.reshape(len(rows), S)
        err = res.err_m.reshape(len(rows), S)
        for i, r in enumerate(rows):
            hit = ""
            # Of the solutions, the nearest to where the arm comes from first (the first seed).
            ref = seed_arr[i, 0]
            ks = np.flatnonzero(conv[i])
            ks = ks[np.argsort(np.max(np.abs(q[i, ks] - ref), axis=1))]
            for k in ks:
                if self._ok(ch, r, q[i, k], held, T_goal[r] if held else None):
                    ch.q[r][name] = q[i, k]
                    break
                if not hit:
                    hit = self._why(ch, r, q[i, k], held)
            else:
                if conv[i].any():
                    failed.append((r, f"in collision at the {name} pose ({hit}; "
                                      f"{int(conv[i].sum())} IK solutions tried)", np.nan))
                else:
                    failed.append((r, f"no IK at the {name} pose (nearest miss {err[i].min() * 1e3:.1f} mm)",
                                   float(err[i].min())))
        if final:
            for r, why, miss in failed:
                ch.fail(r, name, why, progress, miss)
        return failed

    def _local_stage(self, ch: _Chunk, name: str, T_goal: np.ndarray, from_name: str, held: bool,
                     progress: float) -> None:
        """A pose close to an earlier one (pre-pick, lift): IK seeded from it, else global."""
        rows = self._rows(ch)
        if len(rows) == 0:
            return
        seeds = np.array([ch.q[r][from_name] for r in rows])
        res = solve_ik(self.chain, T_goal[rows], seeds, iterations=self.opt.global_iterations, max_step_rad=0.1)
        retry = []
        for i, r in enumerate(rows):
            if res.converged[i] and self._ok(ch, r, res.q[i], held, T_goal[r] if held else None):
                ch.q[r][name] = res.q[i]
            else:
                retry.append(r)
        if retry:
            self._global_stage(ch, name, T_goal, [], held, progress, rows=np.array(retry),
                               per_row_seeds=[[ch.q[r][from_name]] for r in retry])

    def _draw_stage(self, ch: _Chunk, pb: ReasoningProblem, s: int, label: str, base: float,
                    width: float) -> None:
        seq = pb.strokes[s]
        N = len(seq)
        T_pen = seq.T_world_pen
        rows = self._rows(ch)
        if len(rows) == 0:
            return
        # The roll about the pen axis is free: try base rolls in order of how little they turn
        # the hand from where it was, hovering above the start first.
        prev = "lift" if s == 0 else f"hover end {s}"
        name = f"hover start {s + 1}"
        R_prev = self.chain.fk(np.array([ch.q[r][prev] for r in rows]))[:, :3, :3]
        cands = 2 * np.pi * np.arange(self.opt.n_roll_candidates) / self.opt.n_roll_candidates
        T_hover_pen = offset_along_axis(T_pen[0], pb.hover_m)
        order = {}
        for i, r in enumerate(rows):
            R = (T_hover_pen @ rolls_about_z(cands) @ ch.T_pen_tcp[r])[:, :3, :3]
            turn = np.arccos(np.clip((np.einsum("kij,ij->k", R, R_prev[i]) - 1) / 2, -1, 1))
            order[r] = cands[np.argsort(turn)][: self.opt.n_base_rolls]
        base_roll = np.zeros(len(ch.grasps))
        pending = list(rows)
        for c in range(self.opt.n_base_rolls):
            T_hover = np.repeat(np.eye(4)[None], len(ch.grasps), axis=0)
            for r in pending:
                T_hover[r] = T_hover_pen @ rolls_about_z(order[r][c:c + 1])[0] @ ch.T_pen_tcp[r]
            failed = self._global_stage(ch, name, T_hover, [pb.q_home], True, base, rows=np.array(pending),
                                        per_row_seeds=[[ch.q[r][prev]] for r in pending],
                                        final=c == self.opt.n_base_rolls - 1)
            bad = {f[0] for f in failed}
            for r in pending:
                if r not in bad:
                    base_roll[r] = order[r][c]
            pending = [r for r in pending if r in bad]
            if not pending:
                break
        rows = self._rows(ch)
        if len(rows) == 0:
            return
        T0 = T_pen[0] @ rolls_about_z(base_roll) @ ch.T_pen_tcp
        res = solve_ik(self.chain, T0[rows], np.array([ch.q[r][name] for r in rows]),
                       iterations=self.opt.global_iterations, max_step_rad=0.1)
        for i, r in enumerate(rows):
            if not res.converged[i]:
                ch.fail(r, "drawing", f"{label}no IK at drawing pose 1 of {N} "
                                      f"(nearest miss {res.err_m[i] * 1e3:.1f} mm)", base, float(res.err_m[i]))
            elif not self._ok(ch, r, res.q[i], True, T0[r], touch=True):
                ch.fail(r, "drawing", f"{label}collision at drawing pose 1 of {N} "
                                      f"({self._why(ch, r, res.q[i], True, touch=True)})", base)
        keep = ch.alive[rows]
        rows, q0 = rows[keep], res.q[keep]
        if len(rows) == 0:
            return
        q_path = np.zeros((len(rows), N, self.chain.dof))
        q_path[:, 0] = q0
        roll = np.zeros((len(rows), N))
        live = np.ones(len(rows), dtype=bool)
        self._track(ch, rows, live, q_path, roll, base_roll[rows], T_pen, label, base, width)
        for i, r in enumerate(rows):
            if live[i]:
                ch.q_strokes[r].append(q_path[i])
                ch.rolls[r].append(base_roll[r] + roll[i])
                ch.q[r][f"stroke end {s + 1}"] = q_path[i, -1]
        # Pen up after the stroke: hover above its end, seeded from the last pose.
        rows = self._rows(ch)
        if len(rows):
            T_end = offset_along_axis(T_pen[-1], pb.hover_m)
            T_up = np.repeat(np.eye(4)[None], len(ch.grasps), axis=0)
            for r in rows:
                T_up[r] = T_end @ rolls_about_z(np.array([ch.rolls[r][-1][-1]]))[0] @ ch.T_pen_tcp[r]
            self._local_stage(ch, f"hover end {s + 1}", T_up, f"stroke end {s + 1}", True, base + width)

    def _track(self, ch: _Chunk, rows: np.ndarray, live: np.ndarray, q_path: np.ndarray, roll: np.ndarray,
               base_roll: np.ndarray, T_pen: np.ndarray, label: str, base: float, width: float) -> None:
        """Follow the stroke pose by pose with seeded IK; roll detours on failure."""
        opt = self.opt
        N = len(T_pen)
        deltas = [0.0]
        k = 1
        while k * opt.roll_step_rad <= opt.max_roll_rad + 1e-12:
            deltas += [k * opt.roll_step_rad, -k * opt.roll_step_rad]
            k += 1
        deltas = deltas[:5]  # at most two steps either way from the previous roll per pose
        for k in range(1, N):
            pending = np.flatnonzero(live)
            if len(pending) == 0:
                return
            best_err = np.full(len(rows), np.inf)
            last_fail: dict[int, str] = {}
            for d in deltas:
                if len(pending) == 0:
                    break
                r_try = roll[pending, k - 1] + d
                within = np.abs(r_try) <= opt.max_roll_rad + 1e-12
                cand = pending[within]
                if len(cand) == 0:
                    continue
                r_try = r_try[within]
                goals = T_pen[k] @ rolls_about_z(base_roll[cand] + r_try) @ ch.T_pen_tcp[rows[cand]]
                q_prev = q_path[cand, k - 1]
                seed = q_prev + (q_prev - q_path[cand, k - 2]) if k >= 2 else q_prev
                seed = np.clip(seed, self.chain.lower, self.chain.upper)
                res = solve_ik(self.chain, goals, seed, iterations=opt.track_iterations, max_step_rad=0.1)
                best_err[cand] = np.minimum(best_err[cand], res.err_m)
                jump = np.max(np.abs(res.q - q_prev), axis=1)
                accepted = []
                for j, i in enumerate(cand):
                    r = rows[i]
                    if not res.converged[j]:
                        last_fail.setdefault(i, "ik")
                        continue
                    if jump[j] > opt.max_joint_step_rad:
                        last_fail[i] = f"joint jump of {jump[j]:.2f} rad"
                        continue
                    if not self._ok(ch, r, res.q[j], True, goals[j], touch=True):
                        last_fail[i] = "collision"
                        continue
                    q_path[i, k] = res.q[j]
                    roll[i, k] = r_try[j]
                    accepted.append(i)
                pending = np.setdiff1d(pending, accepted)
            for i in (int(x) for x in pending):
                r = rows[i]
                why = last_fail.get(i, "ik")
                prog = base + width * k / N
                where = f"drawing pose {k + 1} of {N}"
                if why == "ik":
                    ch.fail(r, "drawing", f"{label}no IK at {where} (nearest miss {best_err[i] * 1e3:.1f} mm)",
                            prog, float(best_err[i]))
                elif why == "collision":
                    goal = T_pen[k] @ rolls_about_z(np.array([base_roll[i] + roll[i, k - 1]]))[0] @ ch.T_pen_tcp[r]
                    q_try = solve_ik(self.chain, goal[None], q_path[i, k - 1][None],
                                     iterations=opt.track_iterations).q[0]
                    ch.fail(r, "drawing", f"{label}collision at {where} "
                                          f"({self._why(ch, r, q_try, True, touch=True)})", prog)
                else:
                    ch.fail(r, "drawing", f"{label}{why} at {where} (IK branch flip)", prog)
                live[i] = False

    def _inspection_stage(self, ch: _Chunk, pb: ReasoningProblem, progress: float) -> None:
        rows = self._rows(ch)
        if len(rows) == 0:
            return
        for c, T_insp in enumerate(pb.inspections):
            pending = np.array([r for r in rows if ch.inspection[r] < 0])
            if len(pending) == 0:
                break
            T_goal = T_insp.matrix() @ ch.T_pen_tcp
            sub = _Chunk([ch.grasps[r] for r in pending])
            sub.q = [dict(ch.q[r]) for r in pending]
            self._global_stage(sub, "inspection", T_goal[pending], [pb.q_home], True, progress,
                               per_row_seeds=[[ch.q[r]["lift"]] for r in pending])
            for j, r in enumerate(pending):
                if sub.alive[j]:
                    ch.q[r]["inspection"] = sub.q[j]["inspection"]
                    ch.inspection[r] = c
                else:
                    ch.reason[r] = sub.reason[j]
        for r in rows:
            if ch.inspection[r] < 0:
                ch.fail(r, "inspection", f"none of the {len(pb.inspections)} inspection poses is reachable "
                                         f"(last: {ch.reason[r]})", progress)


def search_order(grasps: Sequence[Grasp], problem: ReasoningProblem,
                 base_xy: tuple[float, float] = (0.0, 0.0)) -> list[Grasp]:
    """The grasps in the order to reason them: palm toward the robot at the pick first (the
    ranking a pick uses), so early stopping finds a common grasp after few trials."""
    from drawbot.grasping.grasp import rank_grasps_for_pick

    return rank_grasps_for_pick(tuple(grasps), problem.T_world_pen_pick, base_xy)


#: A stroke whose mean pen axis points further than this from the robot faces away from it.
FACING_AWAY_RAD = np.radians(120.0)


def _validate(pb: ReasoningProblem, base_m: np.ndarray) -> None:
    if not pb.strokes or any(len(s) == 0 for s in pb.strokes):
        raise PlanningFailed("nothing to draw: the task has no pen poses")
    for i, seq in enumerate(pb.strokes, start=1):
        angle = facing_angle_rad(seq, base_m)
        if angle > FACING_AWAY_RAD:
            raise PlanningFailed(f"stroke {i} is on a side facing away from the robot (its surface normal "
                                 f"points {np.degrees(angle):.0f} deg away from the robot base): turn the "
                                 "object or anchor the drawing on the side facing the robot")
    if not pb.inspections:
        raise PlanningFailed("no inspection poses were given")
    if np.asarray(pb.q_home).shape != (7,):
        raise ValueError(f"q_home must have shape (7,), got {np.shape(pb.q_home)}")


def reason_common_grasps(chain: SerialChain, checks: SceneChecks, problem: ReasoningProblem,
                         grasps: Sequence[Grasp], options: ReasoningOptions = ReasoningOptions(),
                         stop_after: int | None = None) -> ReasoningResult:
    """Reason ``grasps`` against ``problem``; PlanningFailed for an empty grasp set."""
    if len(grasps) == 0:
        raise PlanningFailed("no grasps to reason about: the grasp set is empty")
    return GraspReasoner(chain, checks, options).reason(problem, grasps, stop_after)


__all__ = ["FACING_AWAY_RAD", "GraspReasoner", "GraspVerdict", "ReasoningOptions", "ReasoningProblem",
           "ReasoningResult", "SceneChecks", "reason_common_grasps", "search_order"]
