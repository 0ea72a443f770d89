"""Pen pose estimation in the rack and in the hand, uneven vs even templates, against ground truth.

Rack cases: every pen is put back in its slot turned by a random roll, tilted
by up to ``--rack-tilt`` about its seat and shifted by up to ``--seat-play``;
one capture per case, every pen of it estimated with each template. In-hand
cases: a random pen and pick grasp, a random displacement (up to ``--axial``
along the axis and ``--tilt`` about the grasp point), the arm at the first
reachable inspection pose; one capture, estimated with each template; the tip
error is reported before (the displacement itself) and after the correction.
Ground truth is read from the plant here, and only here.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from drawbot.errors import DrawbotError, PerceptionError
from drawbot.geometry.pose import Pose
from drawbot.perception.pens import pen_model
from drawbot.perception.register import axis_angle_between, roll_about_z
from drawbot.perception.templates import TEMPLATE_MODES

_log = logging.getLogger(__name__)

#: Success thresholds per case: (position [m], axis [rad]).
SUCCESS = {"rack_pose": (0.001, math.radians(1.0)), "in_hand": (0.0005, math.radians(1.0))}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--cases", type=int, default=50, help="seeded cases per kind (default: %(default)s)"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--kinds", default="rack_pose,in_hand", help="comma-separated: rack_pose, in_hand"
    )
    parser.add_argument("--templates", default=",".join(TEMPLATE_MODES), help="uneven, even")
    parser.add_argument("--noise", type=float, default=0.0005, help="depth noise sigma [m]")
    parser.add_argument("--axial", type=float, default=0.005, help="max in-hand axial shift [m]")
    parser.add_argument("--tilt", type=float, default=5.0, help="max in-hand tilt [deg]")
    parser.add_argument("--rack-tilt", type=float, default=0.5, help="max tilt in the rack [deg]")
    parser.add_argument(
        "--seat-play", type=float, default=0.0002, help="max apex offset in the seat [m]"
    )
    parser.add_argument("--json", metavar="FILE", help="also write the rows as JSON")


@dataclass
class Samples:
    """Per-estimate errors of one (case, template) pair."""

    pos_m: list[float] = field(default_factory=list)
    axis_rad: list[float] = field(default_factory=list)
    roll_rad: list[float] = field(default_factory=list)
    time_s: list[float] = field(default_factory=list)
    cpu_s: list[float] = field(default_factory=list)
    before_m: list[float] = field(default_factory=list)
    failures: list[str] = field(default_factory=list)

    def add(
        self,
        pos: float,
        axis: float,
        t: float,
        cpu: float,
        before: float | None = None,
        roll: float | None = None,
    ) -> None:
        """One estimate's errors: position [m], axis [rad], wall and CPU time [s], the error
        before correction [m] and |roll error| [rad] when the roll was reported as measured."""
        self.pos_m.append(pos)
        self.axis_rad.append(axis)
        if roll is not None:
            self.roll_rad.append(roll)
        self.time_s.append(t)
        self.cpu_s.append(cpu)
        if before is not None:
            self.before_m.append(before)


def _pct(values: list[float], q: float, scale: float) -> float | None:
    return None if not values else float(np.percentile(values, q) * scale)


def summarise(case: str, template: str, s: Samples) -> dict[str, Any]:
    """One JSON row: the issue's keys plus maxima, failures and (in hand) the errors before correction."""
    pos_lim, axis_lim = SUCCESS[case]
    n = len(s.pos_m) + len(s.failures)
    ok = sum(1 for p, a in zip(s.pos_m, s.axis_rad, strict=True) if p <= pos_lim and a <= axis_lim)
    row: dict[str, Any] = {
        "case": case,
        "template": template,
        "n": n,
        "success_rate": ok / n if n else None,
        "pos_err_mm_p50": _pct(s.pos_m, 50, 1e3),
        "pos_err_mm_p95": _pct(s.pos_m, 95, 1e3),
        "pos_err_mm_max": _pct(s.pos_m, 100, 1e3),
        "axis_err_deg_p50": _pct(s.axis_rad, 50, 180 / math.pi),
        "axis_err_deg_p95": _pct(s.axis_rad, 95, 180 / math.pi),
        "axis_err_deg_max": _pct(s.axis_rad, 100, 180 / math.pi),
        "roll_measured": len(s.roll_rad),
        "roll_err_deg_p50": _pct(s.roll_rad, 50, 180 / math.pi),
        "roll_err_deg_p95": _pct(s.roll_rad, 95, 180 / math.pi),
        "time_s_p50": _pct(s.time_s, 50, 1.0),
        "cpu_s_p50": _pct(s.cpu_s, 50, 1.0),
        "cpu_s_p95": _pct(s.cpu_s, 95, 1.0),
        "failures": len(s.failures),
    }
    if s.before_m:
        row.update(
            {
                "before_pos_err_mm_p50": _pct(s.before_m, 50, 1e3),
                "before_pos_err_mm_p95": _pct(s.before_m, 95, 1e3),
                "before_pos_err_mm_max": _pct(s.before_m, 100, 1e3),
            }
        )
    return row


def _roll_error(observable: bool, T_true: Pose, T_est: Pose) -> float | None:
    """|roll error| [rad] about the true pen axis, None when the estimate did not measure it."""
    return abs(roll_about_z(T_true, T_est)) if observable else None


def _tilt_about(
    T: Pose, pivot_local: np.ndarray, rotvec: np.ndarray, shift_local: np.ndarray
) -> Pose:
    """T turned by ``rotvec`` (its own frame) about ``pivot_local``, then shifted by ``shift_local``."""
    R = Rotation.from_rotvec(rotvec)
    local = Pose(pivot_local + R.apply(-pivot_local) + R.apply(shift_local), R.as_quat())
    return T @ local


def _random_tilt(rng: np.random.Generator, max_rad: float) -> np.ndarray:
    phi = rng.uniform(0.0, 2 * np.pi)
    return np.array([np.cos(phi), np.sin(phi), 0.0]) * rng.uniform(0.0, max_rad)


def run_rack(
    session: Any,
    args: argparse.Namespace,
    modes: list[str],
    results: dict[tuple[str, str], Samples],
) -> None:
    from drawbot.perception.rack import (
        RackDetectConfig,
        detect_rack_pens,
        rack_layout,
        rack_registration,
    )
    from drawbot.perception.segment import fit_plane, valid_points

    plant = session.plant
    layout = rack_layout(session.belief.rack, session.scene.pens)
    rng = np.random.default_rng([args.seed, 10])
    for case in range(args.cases):
        truth: dict[str, Pose] = {}
        for i, spec in enumerate(layout.pens):
            roll = rng.uniform(-np.pi, np.pi)
            T = layout.slots[i] @ Pose((0, 0, 0), Rotation.from_euler("z", roll).as_quat())
            play = rng.uniform(-1, 1, 2) * args.seat_play
            T = Pose(T.position + np.array([play[0], play[1], 0.0]), T.quaternion)
            T = _tilt_about(
                T, np.zeros(3), _random_tilt(rng, math.radians(args.rack_tilt)), np.zeros(3)
            )
            plant.set_pen_pose(spec.name, T)
            truth[spec.name] = plant.true_pen_pose(spec.name)
        cloud = valid_points(session.camera.capture())
        plane = fit_plane(cloud.points, seed=case)
        for mode in modes:
            cfg = RackDetectConfig(registration=rack_registration(mode, case))  # type: ignore[arg-type]
            for spec in layout.pens:  # the pen models are drawn once per run in a tree
                pen_model(spec, case)
            cpu0 = time.process_time()
            det = detect_rack_pens(cloud, plane, layout, config=cfg)
            cpu = (time.process_time() - cpu0) / max(len(det.pens), 1)
            s = results.setdefault(("rack_pose", mode), Samples())
            for why in det.failures.values():
                s.failures.append(f"case {case}: {why}")
            for name, d in det.pens.items():
                T_true = truth[name]
                s.add(
                    d.T_world_pen.distance_to(T_true),
                    axis_angle_between(d.T_world_pen, T_true),
                    d.time_s,
                    cpu,
                    roll=_roll_error(d.registration.roll_observable, T_true, d.T_world_pen),
                )
        _log.info("rack case %d done", case)
    for i, spec in enumerate(layout.pens):
        plant.set_pen_pose(spec.name, layout.slots[i])


def run_in_hand(
    session: Any,
    args: argparse.Namespace,
    modes: list[str],
    results: dict[tuple[str, str], Samples],
) -> None:

    from drawbot.grasping.grasp import rank_grasps_for_pick, small_grasp_set
    from drawbot.perception.inhand import InHandConfig, estimate_in_hand, inspection_poses
    from drawbot.planning.keyposes import INSPECTION_CENTRE_M

    plant, belief = session.plant, session.belief
    rng = np.random.default_rng([args.seed, 20])
    specs = list(session.scene.pens)
    eye = session.camera.T_world_camera.position
    q_home = np.array(plant.panda.q())
    for case in range(args.cases):
        spec = specs[case % len(specs)]
        slot = specs.index(spec)
        T_slot = belief.rack.slot_poses[slot]
        grasps = rank_grasps_for_pick(small_grasp_set(spec), T_slot)[:6]
        g = grasps[int(rng.integers(len(grasps)))]
        T_tcp_pen = g.T_pen_tcp.inverse()
        belief.set_gripper(spec.barrel_radius)
        q = None
        for T_tcp in inspection_poses(INSPECTION_CENTRE_M, eye, T_tcp_pen, spec.length):
            try:
                q = belief.ik(T_tcp, q_home)
            except DrawbotError:
                continue
            if not belief.collisions(q):
                break
            q = None
        if q is None:
            raise PerceptionError(
                f"in-hand case {case}: no inspection pose reachable with {g.describe()}"
            )
        pivot = np.array([0.0, 0.0, g.height_m])
        axial = rng.uniform(-args.axial, args.axial)
        T_tcp_pen_true = _tilt_about(
            T_tcp_pen,
            pivot,
            _random_tilt(rng, math.radians(args.tilt)),
            np.array([0.0, 0.0, axial]),
        )
        plant.panda.set_q(q)
        plant.panda.set_fingers(spec.barrel_radius)
        plant.set_pen_pose(spec.name, plant.panda.tcp_pose() @ T_tcp_pen_true)
        T_true = plant.true_pen_pose(spec.name)
        cloud = session.camera.capture()
        belief.set_q(q)
        T_world_tcp = belief.fk(q)
        meshes = belief.link_meshes()
        before = float(np.linalg.norm((T_world_tcp @ T_tcp_pen).position - T_true.position))
        for mode in modes:
            cfg = InHandConfig()
            cfg = replace(cfg, registration=replace(cfg.registration, template=mode, seed=case))  # type: ignore[arg-type]
            s = results.setdefault(("in_hand", mode), Samples())
            pen_model(spec, case)  # drawn once per run in a tree, not timed here
            cpu0 = time.process_time()
            try:
                est = estimate_in_hand(cloud, spec, T_world_tcp, T_tcp_pen, meshes, cfg)
            except PerceptionError as exc:
                s.failures.append(f"case {case}: {exc}")
                continue
            T_est = T_world_tcp @ est.T_tcp_pen
            s.add(
                T_est.distance_to(T_true),
                axis_angle_between(T_est, T_true),
                est.time_s,
                time.process_time() - cpu0,
                before,
                _roll_error(est.registration.roll_observable, T_true, T_est),
            )
        plant.set_pen_pose(spec.name, T_slot)
        _log.info("in-hand case %d done", case)
    plant.panda.set_q(q_home)
    belief.set_q(q_home)


def _fmt(x: float | None, nd: int = 2) -> str:
    return "-" if x is None else f"{x:.{nd}f}"


def print_table(rows: list[dict[str, Any]]) -> None:
    head = (
        f"{'case':10s} {'template':8s} {'n':>4s} {'success':>8s} {'fail':>4s} "
        f"{'pos p50':>8s} {'p95':>6s} {'max':>6s} {'axis p50':>8s} {'p95':>6s} {'max':>6s} "
        f"{'roll n':>6s} {'p50':>5s} {'p95':>5s} "
        f"{'time p50':>8s} {'cpu p50':>7s} {'p95':>6s} {'before p50':>10s} {'p95':>6s} {'max':>6s}"
    )
    print(head)
    print("-" * len(head))
    for r in rows:
        rate = None if r["success_rate"] is None else 100.0 * r["success_rate"]
        print(
            f"{r['case']:10s} {r['template']:8s} {r['n']:4d} {_fmt(rate, 1):>7s}% "
            f"{r['failures']:4d} {_fmt(r['pos_err_mm_p50']):>8s} {_fmt(r['pos_err_mm_p95']):>6s} "
            f"{_fmt(r['pos_err_mm_max']):>6s} {_fmt(r['axis_err_deg_p50']):>8s} "
            f"{_fmt(r['axis_err_deg_p95']):>6s} {_fmt(r['axis_err_deg_max']):>6s} "
            f"{r['roll_measured']:6d} {_fmt(r['roll_err_deg_p50'], 1):>5s} "
            f"{_fmt(r['roll_err_deg_p95'], 1):>5s} "
            f"{_fmt(r['time_s_p50'], 3):>8s} {_fmt(r['cpu_s_p50'], 3):>7s} {_fmt(r['cpu_s_p95'], 3):>6s} "
            f"{_fmt(r.get('before_pos_err_mm_p50')):>10s} "
            f"{_fmt(r.get('before_pos_err_mm_p95')):>6s} {_fmt(r.get('before_pos_err_mm_max')):>6s}"
        )
    print(
        "position [mm] (rack: apex; in hand: tip after correction, 'before' = uncorrected), "
        "axis [deg], roll [deg] over the estimates that report it measured, wall and CPU time [s] "
        "per estimate; success = pos <= 1 mm (in hand 0.5 mm) "
        "and axis <= 1 deg"
    )


def run(args: argparse.Namespace) -> int:
    from drawbot.config.scene import FaultsConfig, GraspFault, SceneConfig
    from sim.session import Session

    kinds = [k.strip() for k in args.kinds.split(",") if k.strip()]
    modes = [m.strip() for m in args.templates.split(",") if m.strip()]
    bad = [k for k in kinds if k not in SUCCESS] + [m for m in modes if m not in TEMPLATE_MODES]
    if bad:
        raise DrawbotError(
            f"unknown kind or template {bad[0]!r} (kinds: {', '.join(SUCCESS)}; "
            f"templates: {', '.join(TEMPLATE_MODES)})"
        )
    if args.cases < 1:
        raise DrawbotError(f"--cases must be positive, got {args.cases}")
    scene = SceneConfig()
    scene = replace(scene, camera=replace(scene.camera, depth_noise_sigma=args.noise))
    results: dict[tuple[str, str], Samples] = {}
    t0 = time.perf_counter()
    with Session(
        scene, FaultsConfig(grasp=GraspFault(axial=0.0, tilt=0.0)), seed=args.seed
    ) as session:
        if "rack_pose" in kinds:
            run_rack(session, args, modes, results)
        if "in_hand" in kinds:
            run_in_hand(session, args, modes, results)
    rows = [
        summarise(case, mode, results[(case, mode)])
        for case in kinds
        for mode in modes
        if (case, mode) in results
    ]
    print_table(rows)
    for (case, mode), s in results.items():
        for f in s.failures[:3]:
            print(f"  {case}/{mode} failure: {f}")
    print(f"{len(kinds)} kinds x {args.cases} cases in {time.perf_counter() - t0:.0f} s")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=2)
    return 0
