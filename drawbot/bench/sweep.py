"""Run trees over grid values and seeds in parallel processes and report how often they succeed.

A study is the cartesian product of the trees, the points of the grid (``--grid
KEY=V1,V2,...``, repeatable: YAML values split at the commas outside brackets, braces
and quotes) and the seeds; each case is one ``drawbot-exec`` process writing its run
folder under ``--out``: ``runs/<case id>/``. Each finished case's row is kept at once
(``cases/<case id>.json``; ``--resume`` skips the cases kept), the study's rows go to
``sweep.json`` and ``sweep.csv`` (and ``--json FILE``), and ``sweep.html`` shows the
robustness envelope: per grid key the success rate and the coverage against its value,
the failure reasons counted with links to their runs, the slowest and worst cases.
``--engine ray`` runs each case as a Ray task (a local cluster, or ``--address``).
A case past ``--case-timeout`` is killed and its row says so; Ctrl-C ends the running
cases, keeps the finished rows and exits 130.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from drawbot.bench.study.cases import Case, GridAxis, build_cases, grid_points, parse_grid
from drawbot.bench.study.process import exec_tree
from drawbot.bench.study.rows import RUN_FIELDS, keep_row, kept_rows, load_rows, write_rows
from drawbot.errors import ConfigError

__all__ = ["RUN_FIELDS", "add_arguments", "run", "run_tree"]

#: Exit status of a study stopped by Ctrl-C.
INTERRUPTED_STATUS = 130


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("trees", nargs="*", metavar="TREE", help="the tree YAML files to run")
    parser.add_argument("--seeds", type=int, default=10, help="number of seeds, 0..N-1 (default 10)")
    parser.add_argument("--first-seed", type=int, default=0, help="first seed (default 0)")
    parser.add_argument("--grid", action="append", default=[], metavar="KEY=V1,V2,...",
                        help="run every value of a tree-file key (repeatable: the product of all grids), "
                             "e.g. faults.grasp.axial=0mm,1mm,2mm or faults.camera.offset=[1mm,0mm,0mm],[2mm,0mm,0mm]")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="overrides",
                        help="passed to drawbot-exec: replace a value of the tree file (repeatable)")
    parser.add_argument("--max-sim-time", type=float, default=None, metavar="S",
                        help="passed to drawbot-exec: stop each run after S seconds of sim time")
    parser.add_argument("--jobs", type=int, default=2,
                        help="parallel processes (default 2); with --engine ray, the CPUs of the local cluster")
    parser.add_argument("--engine", choices=("local", "ray"), default="local",
                        help="local processes (default) or Ray tasks")
    parser.add_argument("--address", default=None, metavar="HOST:PORT",
                        help="with --engine ray: join the Ray cluster there ('auto': the one this machine is in) "
                             "instead of starting a local one")
    parser.add_argument("--ship-runs", action="store_true",
                        help="with --engine ray: always send run folders (their small files) back to --out, "
                             "as for workers that do not see it")
    parser.add_argument("--case-timeout", type=float, default=None, metavar="S",
                        help="kill a case after S wall seconds (its row says so)")
    parser.add_argument("--resume", action="store_true", help="skip the cases whose rows --out holds")
    parser.add_argument("--out", type=Path, default=Path("runs/sweep"), help="the study's folder")
    parser.add_argument("--json", type=Path, default=None, metavar="FILE", help="also write the rows here")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--report", type=Path, default=None, metavar="DIR",
                        help="rebuild DIR/sweep.html from DIR/sweep.json and exit")


def run_tree(tree: str | Path, seed: int, folder: Path, max_sim_time: float | None = None,
             overrides: tuple[str, ...] | list[str] = ()) -> tuple[dict[str, Any] | None, int, float, str]:
    """Run ``tree`` with ``drawbot-exec`` in its own process into ``folder``, with ``overrides``
    (``KEY=VALUE``, passed as ``--set``): (its metrics, or None when it wrote none; exit status;
    wall seconds; the last stderr line, the reason when no metrics were written)."""
    result = exec_tree(tree, seed, folder, max_sim_time, overrides)
    return result.metrics, result.status, result.wall_s, result.last_line


def _validate(cases: Sequence[Case]) -> None:
    """Every (tree, grid point) of ``cases`` loads with its overrides (ConfigError otherwise):
    a bad key or value fails the study at once, not once per case."""
    from drawbot.bt.loader import load_tree_file
    from drawbot.native_output import quiet_native_output

    with quiet_native_output():
        import skills  # noqa: F401  (registers the skills the trees name)
    from drawbot.bt.overrides import Override

    for case in {(c.tree, c.point): c for c in cases}.values():
        load_tree_file(case.tree, tuple(Override.parse(o) for o in case.all_overrides))


def _check_arguments(args: argparse.Namespace) -> list[GridAxis]:
    if not args.trees:
        raise ConfigError("no tree given (drawbot-bench sweep TREE... or --report DIR)")
    missing = next((t for t in args.trees if not Path(t).is_file()), None)
    if missing is not None:
        raise ConfigError(f"tree file '{missing}' not found")
    if args.seeds < 1 or args.jobs < 1:
        raise ConfigError("--seeds and --jobs must be at least 1")
    if args.case_timeout is not None and args.case_timeout <= 0:
        raise ConfigError(f"--case-timeout must be positive, got {args.case_timeout:g}")
    if args.engine != "ray" and (args.address or args.ship_runs):
        raise ConfigError("--address and --ship-runs are for --engine ray")
    return parse_grid(args.grid, args.overrides)


def _engine(args: argparse.Namespace) -> Any:
    """The engine's run function, ``(cases, spec, on_row) -> start-up seconds``; Ray is imported here."""
    from drawbot.bench.study import engines

    if args.engine == "ray":
        engines.import_ray()
        return lambda cases, spec, on_row: engines.run_ray(cases, spec, args.jobs, args.address, on_row)
    return lambda cases, spec, on_row: engines.run_local(cases, spec, args.jobs, on_row)


def run(args: argparse.Namespace) -> int:
    if args.report is not None:
        return _rebuild_report(args.report)
    axes = _check_arguments(args)
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    cases = build_cases(args.trees, axes, seeds, args.overrides, args.max_sim_time)
    try:
        _validate(cases)
    except KeyboardInterrupt:
        print("drawbot-bench sweep: interrupted while checking the trees; no case ran", file=sys.stderr)
        return INTERRUPTED_STATUS
    engine = _engine(args)
    from drawbot.bench.study.engines import RunSpec
    from drawbot.bench.study.progress import CaseProgress

    spec = RunSpec.here(args.out, args.case_timeout, args.ship_runs)
    rows = kept_rows(args.out, cases) if args.resume else {}
    todo = [c for c in cases if c.case_id not in rows]
    started = time.perf_counter()
    interrupted = False
    start_s = 0.0
    with CaseProgress(len(cases), len(rows), not args.quiet) as progress:
        def on_row(case: Case, row: dict[str, Any]) -> None:
            keep_row(args.out, row)
            rows[case.case_id] = row
            progress.advance(row)

        try:
            if todo:
                start_s = engine(todo, spec, on_row)
        except KeyboardInterrupt:
            interrupted = True
    wall = time.perf_counter() - started
    ordered = [rows[c.case_id] for c in cases if c.case_id in rows]
    write_rows(args.out, ordered, args.json)
    _write_envelope(args.out, ordered)
    _print_table(args, axes, cases, ordered)
    kept = len(cases) - len(todo)
    print(f"study: {len(ordered)}/{len(cases)} cases finished ({len(ordered) - kept} run now, {kept} kept "
          "from before) in "
          f"{wall:.1f} s wall, engine {args.engine}" + (f" (started in {start_s:.1f} s)" if start_s else "")
          + f"; rows in {args.out / 'sweep.json'}, "
          f"envelope {args.out / 'sweep.html'}")
    if interrupted:
        print(f"drawbot-bench sweep: interrupted: {len(ordered)} of {len(cases)} cases finished "
              "(--resume runs the rest)", file=sys.stderr)
        return INTERRUPTED_STATUS
    return 0 if ordered and all(r["success"] for r in ordered) else 1


def _write_envelope(out: Path, rows: Sequence[dict[str, Any]]) -> None:
    from drawbot.report.envelope import write_envelope

    try:
        write_envelope(out, rows)
    except Exception as exc:  # noqa: BLE001 -- the rows stand without their page
        print(f"drawbot-bench sweep: sweep.html not written: {type(exc).__name__}: {exc}", file=sys.stderr)


def _rebuild_report(folder: Path) -> int:
    from drawbot.report.envelope import write_envelope

    if not (folder / "sweep.json").is_file():
        raise ConfigError(f"--report {folder}: no sweep.json there")
    try:
        rows = load_rows(folder)
    except ValueError as exc:
        raise ConfigError(f"--report {folder}: sweep.json is not JSON rows: {exc}") from None
    path = write_envelope(folder, rows)
    print(f"{path}  ({len(rows)} cases)")
    return 0


def _print_table(args: argparse.Namespace, axes: Sequence[GridAxis], cases: Sequence[Case],
                 rows: Sequence[dict[str, Any]]) -> None:
    trees = list(dict.fromkeys(args.trees))
    points = grid_points(cases)
    if len(points) == 1:
        print(f"sweep of {trees[0]} over {args.seeds} seeds ({args.jobs} processes)")
    else:
        print(f"sweep of {', '.join(trees)}: {len(points)} (tree, grid point) pairs x {args.seeds} seeds = "
              f"{len(cases)} cases ({args.jobs} {'processes' if args.engine == 'local' else 'CPUs, ray'})")
    lead = ([("tree", 16)] if len(trees) > 1 else []) + [(a.key.rsplit(".", 1)[-1], max(8, *map(len, a.values)))
                                                         for a in axes]
    head = "".join(f"{name[:width]:<{width}} " for name, width in lead)
    print(f"{head}{'seed':>5} {'ok':>3} {'cov min':>8} {'dev mm':>7} {'wall s':>7} {'invalid':>8} {'recov':>5} {'rescan':>6} {'lost':>4}  reason")
    for r in rows:
        values = ([Path(r["tree"]).stem] if len(trees) > 1 else []) + [str(r.get(a.key, "")) for a in axes]
        cells = "".join(f"{v[:width]:<{width}} " for v, (_, width) in zip(values, lead, strict=True))
        dev = "-" if r["mean_dev_mm"] is None else f"{r['mean_dev_mm']:.3f}"
        print(f"{cells}{r['seed']:5d} {'yes' if r['success'] else 'no':>3} {r['coverage_min']:8.3f} {dev:>7} "
              f"{r['wall_s']:7.1f} {r['invalidated_grasps']:8d} {r['recoveries']:5d} {r.get('rescans', 0):6d} "
              f"{r.get('lost_pens', 0):4d}  {r['reason'][:60]}")
    if len(points) > 1:
        for tree, point in points:
            mine = [r for r in rows if r["tree"] == tree and all(r.get(k) == v for k, v in point)]
            if mine:
                where = " ".join([Path(tree).stem] + [f"{k}={v}" for k, v in point])
                cov = np.median([r["coverage_min"] for r in mine])
                print(f"  {where}: success {sum(r['success'] for r in mine)}/{len(mine)}, "
                      f"coverage_min median {cov:.3f}")
    if not rows:
        print("success 0/0 (no case finished)")
        return
    ok = sum(r["success"] for r in rows)
    cov = np.array([r["coverage_min"] for r in rows])
    wall = np.array([r["wall_s"] for r in rows])
    print(f"success {ok}/{len(rows)}; coverage_min min/median/max {cov.min():.3f}/{np.median(cov):.3f}/{cov.max():.3f}; "
          f"wall median {np.median(wall):.1f} s")
