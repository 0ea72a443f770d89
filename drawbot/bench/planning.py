"""Reproduce Table III: grasp reasoning and motion planning for a circle of 72 points.

Four tasks (a) cylinder mesh, (b) bunny mesh, (c) captured cylinder cloud, (d)
helmet cloud; for each: the SLERPed pen poses, the common grasps among the
annotated set and the grasps with a solvable motion, and the times to find
the first and all of each. Times: reasoning from scratch until the first
(all) common grasp(s); the pipeline the robot runs - reasoning with early
stopping, planning each common grasp as it comes - until the first motion is
complete; reasoning all and planning every common grasp. World set-up
(mapping, camera capture, belief) is timed apart. Also measures collision
checks and IK per second on the belief. Exit status 1 when a task has no
solvable motion, 2 on bad input.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from drawbot.errors import DrawbotError, PlanningFailed

_log = logging.getLogger(__name__)

#: The paper's Table III per task: the rows in the order printed.
PAPER: dict[str, dict[str, Any]] = {
    "a": {"area": "40x40", "n_pen_poses": 104, "n_grasps": 62, "first_common_index": 1, "n_common": 15,
          "first_solvable_index": 1, "n_solvable": 5, "t_first_common_s": 1.61, "t_all_common_s": 35.01,
          "t_first_solvable_s": 38.54, "t_all_solvable_s": 141.55},
    "b": {"area": "25x25", "n_pen_poses": 219, "n_grasps": 62, "first_common_index": 12, "n_common": 8,
          "first_solvable_index": 12, "n_solvable": 1, "t_first_common_s": 42.13, "t_all_common_s": 136.71,
          "t_first_solvable_s": 12.70, "t_all_solvable_s": 52.71},
    "c": {"area": "40x40", "n_pen_poses": 479, "n_grasps": 62, "first_common_index": 1, "n_common": 12,
          "first_solvable_index": 3, "n_solvable": 3, "t_first_common_s": 6.01, "t_all_common_s": 94.66,
          "t_first_solvable_s": 28.35, "t_all_solvable_s": 81.24},
    "d": {"area": "40x40", "n_pen_poses": 456, "n_grasps": 62, "first_common_index": 0, "n_common": 28,
          "first_solvable_index": 4, "n_solvable": 6, "t_first_common_s": 4.71, "t_all_common_s": 150.93,
          "t_first_solvable_s": 44.14, "t_all_solvable_s": 249.62},
}

ROWS: tuple[tuple[str, str], ...] = (
    ("area", "drawn area (mm)"),
    ("n_pen_poses", "SLERPed pen poses along the stroke"),
    ("n_grasps", "pre-annotated grasps"),
    ("first_common_index", "index of 1st common grasp"),
    ("n_common", "number of common grasps"),
    ("first_solvable_index", "index of 1st common grasp with solvable motion"),
    ("n_solvable", "common grasps with solvable motion"),
    ("t_first_common_s", "time to 1st common grasp (s)"),
    ("t_all_common_s", "time to all common grasps (s)"),
    ("t_first_solvable_s", "time to 1st solvable motion (s)"),
    ("t_all_solvable_s", "time to all solvable motion (s)"),
)
JSON_KEYS = ("task", "n_pen_poses", "n_grasps", "first_common_index", "n_common", "first_solvable_index",
             "n_solvable", "t_first_common_s", "t_all_common_s", "t_first_solvable_s", "t_all_solvable_s")
TARGET_FIRST_SOLVABLE_S = 1.0
TARGET_ALL_COMMON_S = 5.0
TARGET_CHECKS_PER_S = 50_000


@dataclass
class TaskRow:
    task: str
    area: str
    n_pen_poses: int
    n_grasps: int
    first_common_index: int | None
    n_common: int
    first_solvable_index: int | None
    n_solvable: int
    t_first_common_s: float | None
    t_all_common_s: float
    t_first_solvable_s: float | None
    t_all_solvable_s: float
    setup_s: float
    first_failure: str = ""

    def as_json(self) -> dict[str, Any]:
        def num(x: Any) -> Any:
            return None if x is None or (isinstance(x, float) and not math.isfinite(x)) else x

        return {k: num(getattr(self, k)) for k in JSON_KEYS}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--tasks", default="a,b,c,d", help="comma-separated tasks (default: %(default)s)")
    parser.add_argument("--json", metavar="FILE", help="also write the rows as JSON")
    parser.add_argument("--seed", type=int, default=0, help="seed of the camera noise and the planners")
    parser.add_argument("--tip-speed", type=float, default=0.02, help="pen-tip speed limit [m/s]")
    parser.add_argument("--tilt-deg", type=float, default=0.0, help="pen tilt from the normal [deg]")
    parser.add_argument("--pen", default="red", help="the pen to pick (default: %(default)s)")
    parser.add_argument("--order", choices=("pick", "index"), default="pick",
                        help="reasoning order: palm toward the robot at the pick first, or annotation "
                             "index (default: %(default)s); indices in the table are annotation indices")


def _problem(task: Any, pen: str) -> Any:
    from drawbot.grasping.reasoning import ReasoningProblem
    from drawbot.planning.keyposes import inspection_pen_poses
    from sim.panda import HOME_Q

    b = task.belief
    return ReasoningProblem(b.pen_estimates[pen], inspection_pen_poses(pen_length_m=b.pen_specs[pen].length),
                            task.strokes, np.array(HOME_Q))


def run_task(name: str, args: argparse.Namespace) -> TaskRow:
    """Build task ``name`` and measure reasoning and planning on it."""
    from drawbot.grasping.reasoning import GraspReasoner, search_order
    from drawbot.grasping.store import pen_grasps
    from drawbot.planning.task_motion import MotionOptions, plan_task_motion
    from drawbot.trajectory.limits import panda_limits
    from sim.panda import panda_chain
    from sim.scene_checks import BeliefChecks
    from sim.tasks import TASK_DIAMETER_M, build_task

    t0 = time.perf_counter()
    task = build_task(name, tilt_rad=math.radians(args.tilt_deg), seed=args.seed)
    b = task.belief
    if args.pen not in b.pens:
        raise PlanningFailed(f"unknown pen {args.pen!r} (known: {', '.join(b.pens)})")
    spec = b.pen_specs[args.pen]
    grasps = pen_grasps(spec)
    chain = panda_chain(b.panda)
    checks = BeliefChecks(b, args.pen, spec.barrel_radius + 0.008, spec.barrel_radius)
    problem = _problem(task, args.pen)
    if args.order == "pick":
        grasps = tuple(search_order(grasps, problem))
    limits = panda_limits(0.3)
    options = MotionOptions(tip_speed_mps=args.tip_speed, seed=args.seed)
    checks.warm_up()  # the broad phase's sphere model is built once per process: set-up
    setup_s = time.perf_counter() - t0
    d_mm = round(TASK_DIAMETER_M[name] * 1e3)
    with checks.restored():
        # 1. Reasoning alone, all grasps.
        t0 = time.perf_counter()
        t_first_common = None
        verdicts = []
        for v in GraspReasoner(chain, checks).iter_verdicts(problem, grasps):
            verdicts.append(v)
            if v.common and t_first_common is None:
                t_first_common = time.perf_counter() - t0
        t_all_common = time.perf_counter() - t0
        common = [v for v in verdicts if v.common]
        # 2. The pipeline: reason in order, plan each common grasp as it arrives, stop at the first motion.
        t0 = time.perf_counter()
        t_first_solvable = None
        first_failure = ""
        for v in GraspReasoner(chain, checks).iter_verdicts(problem, grasps):
            if not v.common:
                continue
            try:
                plan_task_motion(chain, checks, problem, v, limits, options)
            except PlanningFailed as exc:
                first_failure = first_failure or exc.reason
                continue
            t_first_solvable = time.perf_counter() - t0
            break
        # 3. Everything: plan every common grasp (reasoning time from step 1 included).
        t0 = time.perf_counter()
        solvable = []
        for v in common:
            try:
                plan_task_motion(chain, checks, problem, v, limits, options)
                solvable.append(v.grasp.index)
            except PlanningFailed as exc:
                _log.info("task %s: %s", name, exc.reason)
        t_all_solvable = t_all_common + time.perf_counter() - t0
    if not common:
        first_failure = _summary(verdicts, len(grasps))
    b.close()
    return TaskRow(name, f"{d_mm}x{d_mm}", problem.n_pen_poses, len(grasps),
                   common[0].grasp.index if common else None, len(common),
                   solvable[0] if solvable else None, len(solvable), t_first_common, t_all_common,
                   t_first_solvable, t_all_solvable, setup_s, first_failure)


def _summary(verdicts: list[Any], n: int) -> str:
    from drawbot.grasping.reasoning import ReasoningResult

    return ReasoningResult(tuple(verdicts), n, 0.0).failure_summary()


def measure_checks(n: int = 3000, seed: int = 0, n_segments: int = 200) -> dict[str, float]:
    """Collision checks and IK solves per second on a default belief.

    The same ``n`` configurations near home are checked one at a time (the exact PyBullet
    check) and as one batch (sphere broad phase, the rest exact); then ``n_segments``
    straight joint segments between them, sampled every ``CHECK_STEP_RAD`` and checked one
    batch per segment, as the planners' segment checks do. ``*_exact_fraction``: the share
    of batched configurations the broad phase could not clear; ``batched_agrees``: 1.0 when
    every batched answer equals the one-at-a-time answer.
    """
    from drawbot.config.scene import SceneConfig
    from drawbot.grasping.grasp import grasp_pose
    from sim.belief import Belief
    from sim.panda import HOME_Q, panda_chain
    from sim.scene_checks import BeliefChecks

    b = Belief(SceneConfig())
    try:
        pen = b.scene.pens[0].name
        chk = BeliefChecks(b, pen, 0.014, 0.006)
        chain = panda_chain(b.panda)
        rng = np.random.default_rng(seed)
        qs = np.clip(np.array(HOME_Q) + rng.normal(0.0, 0.3, (n, 7)), chain.lower, chain.upper)
        T_tcp_pen = grasp_pose(0.06, math.pi, True).inverse()
        modes: dict[str, tuple[Callable[..., bool], Callable[..., np.ndarray]]] = {
            "free_hand": (chk.free_hand_ok, chk.free_hand_ok_batch),
            "holding": (lambda q: chk.holding_ok(q, T_tcp_pen),
                        lambda Q, **kw: chk.holding_ok_batch(Q, T_tcp_pen, **kw))}
        out: dict[str, float] = {"batched_agrees": 1.0}
        with chk.restored():
            chk.warm_up()  # the sphere model and the broad phases are built outside the timing
            chk.holding_ok_batch(qs[:16], T_tcp_pen)
            for name, (one, batch) in modes.items():
                t = time.perf_counter()
                single = np.array([one(q) for q in qs])
                out[f"{name}_checks_per_s"] = n / (time.perf_counter() - t)
                e0, t = chk.checks, time.perf_counter()
                batched = batch(qs)
                out[f"{name}_checks_per_s_batched"] = n / (time.perf_counter() - t)
                out[f"{name}_exact_fraction"] = (chk.checks - e0) / n
                out["batched_agrees"] *= float(np.array_equal(single, batched))
            segments = [_segment(qs[2 * i % n], qs[(2 * i + 1) % n]) for i in range(n_segments)]
            for name, (_, batch) in modes.items():
                e0, checked, t = chk.checks, 0, time.perf_counter()
                for Q in segments:
                    ok = batch(Q, stop_at_collision=True)
                    bad = np.flatnonzero(~ok)
                    checked += int(bad[0]) + 1 if len(bad) else len(Q)
                out[f"{name}_segment_checks_per_s"] = checked / (time.perf_counter() - t)
                out[f"{name}_segment_exact_fraction"] = (chk.checks - e0) / checked
        out.update(_measure_ik(chain, qs, rng))
        return out
    finally:
        b.close()


def _segment(q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
    """The configurations a planner's segment check visits from ``q0`` to ``q1``."""
    from drawbot.planning.task_motion import CHECK_STEP_RAD

    k = max(2, int(np.ceil(np.max(np.abs(q1 - q0)) / CHECK_STEP_RAD)) + 1)
    return np.asarray(q0 + np.linspace(0.0, 1.0, k)[:, None] * (q1 - q0))


def _measure_ik(chain: Any, qs: np.ndarray, rng: np.random.Generator) -> dict[str, float]:
    from drawbot.planning.kinematics import solve_ik

    T = chain.fk(qs[:256])
    seeds = np.clip(qs[:256] + rng.normal(0.0, 0.05, (256, 7)), chain.lower, chain.upper)
    t = time.perf_counter()
    solve_ik(chain, T, seeds)
    out = {"ik_batched_per_s": 256 / (time.perf_counter() - t)}
    t = time.perf_counter()
    for k in range(64):
        solve_ik(chain, T[k:k + 1], seeds[k:k + 1])
    out["ik_single_per_s"] = 64 / (time.perf_counter() - t)
    return out


def print_rates(rates: dict[str, float]) -> bool:
    """Print the check and IK rates; True when the planners' batched segment checks reach the target."""
    print(f"collision checks per second (target {TARGET_CHECKS_PER_S:,}):")
    print(f"  one at a time, exact PyBullet check:      {rates['free_hand_checks_per_s']:>9,.0f} free hand, "
          f"{rates['holding_checks_per_s']:>9,.0f} holding the pen")
    print(f"  one batch of the same configurations:     {rates['free_hand_checks_per_s_batched']:>9,.0f} free hand, "
          f"{rates['holding_checks_per_s_batched']:>9,.0f} holding the pen "
          f"({rates['free_hand_exact_fraction']:.1%} / {rates['holding_exact_fraction']:.1%} left to the exact "
          f"check; answers {'equal' if rates['batched_agrees'] == 1.0 else 'DIFFER from'} one at a time)")
    print(f"  straight segments, one batch per segment: {rates['free_hand_segment_checks_per_s']:>9,.0f} free hand, "
          f"{rates['holding_segment_checks_per_s']:>9,.0f} holding the pen "
          f"({rates['free_hand_segment_exact_fraction']:.1%} / {rates['holding_segment_exact_fraction']:.1%} "
          "left to the exact check)")
    print(f"IK solves per second (damped least squares, numpy): {rates['ik_batched_per_s']:,.0f} batched, "
          f"{rates['ik_single_per_s']:,.0f} one at a time")
    worst = min(rates["free_hand_segment_checks_per_s"], rates["holding_segment_checks_per_s"])
    return bool(worst >= TARGET_CHECKS_PER_S and rates["batched_agrees"] == 1.0)


def _fmt(value: Any, key: str) -> str:
    if value is None:
        return "-"
    if key.startswith("t_"):
        return f"{value:.2f}"
    return str(value)


def print_table(rows: list[TaskRow]) -> None:
    names = {"a": "(a) cylinder mesh", "b": "(b) bunny mesh", "c": "(c) cylinder cloud", "d": "(d) helmet cloud"}
    w0 = 48
    head = " " * w0 + "".join(f"{names[r.task]:>22}" for r in rows)
    sub = " " * w0 + "".join(f"{'drawbot':>12}{'paper':>10}" for _ in rows)
    print("Table III - grasp reasoning and motion planning, a circle of 72 points")
    print(head)
    print(sub)
    for key, label in ROWS:
        line = f"{label:<{w0}}"
        for r in rows:
            line += f"{_fmt(getattr(r, key), key):>12}{_fmt(PAPER[r.task][key], key):>10}"
        print(line)
    line = f"{'world set-up, not in the times above (s)':<{w0}}"
    for r in rows:
        line += f"{r.setup_s:>12.2f}{'':>10}"
    print(line)
    for r in rows:
        if r.first_failure:
            print(f"({r.task}) first failure: {r.first_failure}")


def _warm_up(seed: int) -> None:
    """Import the planners' libraries once, outside the timed sections, and seed OMPL."""
    import ompl.geometric  # noqa: F401
    import ruckig  # noqa: F401
    import toppra  # noqa: F401
    import toppra.algorithm  # noqa: F401

    from drawbot.trajectory.rrt import seed_ompl

    seed_ompl(seed)


def run(args: argparse.Namespace) -> int:
    tasks = [t.strip() for t in args.tasks.split(",") if t.strip()]
    bad = [t for t in tasks if t not in PAPER]
    if bad or not tasks:
        raise DrawbotError(f"unknown task(s) {', '.join(bad) or '(none)'}; known: a, b, c, d")
    _warm_up(args.seed)
    rows = []
    for t in tasks:
        _log.info("task %s", t)
        rows.append(run_task(t, args))
    print_table(rows)
    rates = measure_checks(seed=args.seed)
    print()
    checks_met = print_rates(rates)
    worst_first = max((r.t_first_solvable_s if r.t_first_solvable_s is not None else math.inf) for r in rows)
    worst_all = max(r.t_all_common_s for r in rows)
    print(f"targets: 1st solvable motion <= {TARGET_FIRST_SOLVABLE_S:.0f} s: worst {worst_first:.2f} s "
          f"({'met' if worst_first <= TARGET_FIRST_SOLVABLE_S else 'missed'}); all common grasps <= "
          f"{TARGET_ALL_COMMON_S:.0f} s: worst {worst_all:.2f} s "
          f"({'met' if worst_all <= TARGET_ALL_COMMON_S else 'missed'}); checks >= {TARGET_CHECKS_PER_S:,}/s "
          f"(the batched segment checks the planners use, the slower of free hand and holding): "
          f"{'met' if checks_met else 'missed'}")
    if args.json:
        path = Path(args.json)
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(json.dumps([r.as_json() for r in rows], indent=1) + "\n")
        tmp.replace(path)
    return 0 if all(r.n_solvable > 0 for r in rows) else 1
