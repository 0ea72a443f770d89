"""Run one tree over many seeds in parallel processes and report the spread of its metrics.

Each seed is a separate ``drawbot-exec TREE --seed k`` process writing its own run
folder under ``--out``; the table lists per seed the success, the lowest layer
coverage, the mean deviation, the wall time, invalidated grasps and recoveries,
then the success rate and the spread (min / median / max).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from drawbot.errors import ConfigError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("tree", help="the tree YAML file to run")
    parser.add_argument("--seeds", type=int, default=10, help="number of seeds, 0..N-1 (default 10)")
    parser.add_argument("--first-seed", type=int, default=0, help="first seed (default 0)")
    parser.add_argument("--jobs", type=int, default=2, help="parallel processes (default 2)")
    parser.add_argument("--out", type=Path, default=Path("runs/sweep"), help="folder of the run folders")
    parser.add_argument("--json", type=Path, default=None, metavar="FILE", help="write one row per seed")
    parser.add_argument("--max-sim-time", type=float, default=None, metavar="S",
                        help="passed to drawbot-exec: stop each run after S seconds of sim time")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="overrides",
                        help="passed to drawbot-exec: replace a value of the tree file (repeatable)")


def run_tree(tree: str | Path, seed: int, folder: Path, max_sim_time: float | None = None,
             overrides: tuple[str, ...] | list[str] = ()) -> tuple[dict[str, Any] | None, int, float, str]:
    """Run ``tree`` with ``drawbot-exec`` in its own process into ``folder``, with ``overrides``
    (``KEY=VALUE``, passed as ``--set``): (its metrics, or None when it wrote none; exit status;
    wall seconds; the last stderr line, the reason when no metrics were written)."""
    cmd = [sys.executable, "-m", "drawbot.cli.exec", str(tree), "--seed", str(seed), "--out", str(folder),
           "--quiet", "--no-svg", "--overwrite"]
    for override in overrides:
        cmd += ["--set", override]
    if max_sim_time is not None:
        cmd += ["--max-sim-time", str(max_sim_time)]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    metrics_path = folder / "metrics.json"
    metrics = json.loads(metrics_path.read_text()) if metrics_path.is_file() else None
    last = (proc.stderr.strip().splitlines() or ["no metrics written"])[-1]
    return metrics, proc.returncode, wall, last


def _run_seed(tree: str, seed: int, out: Path, max_sim_time: float | None,
              overrides: tuple[str, ...] | list[str] = ()) -> dict[str, Any]:
    m, status, wall, last = run_tree(tree, seed, out / f"seed-{seed:03d}", max_sim_time, overrides)
    row: dict[str, Any] = {"seed": seed, "success": False, "coverage_min": 0.0, "mean_dev_mm": None,
                           "wall_s": round(wall, 1), "invalidated_grasps": 0, "recoveries": 0,
                           "given_up": [], "pens_put_back_unfinished": 0, "warnings": 0,
                           "exit": status, "reason": ""}
    if m is None:
        row["reason"] = last
        return row
    layers = m.get("layers", [])
    row.update(
        success=bool(m["success"]),
        coverage_min=min((layer["coverage"] for layer in layers), default=0.0),
        mean_dev_mm=round(float(np.mean([layer["mean_dev_mm"] for layer in layers])), 3) if layers else None,
        invalidated_grasps=sum(1 for e in m.get("events", []) if e["kind"] == "grasp_invalidated"),
        recoveries=sum(layer["recoveries"] for layer in layers),
        given_up=sorted(m.get("given_up") or {}),
        pens_put_back_unfinished=len(m.get("given_up") or {}),
        warnings=len(m.get("warnings") or []),
        reason=m.get("failure_reason", ""),
    )
    return row


def _check_overrides(tree: str | Path, overrides: list[str]) -> None:
    """The tree with its overrides loads (ConfigError otherwise): a bad --set fails the study at once,
    not once per case."""
    if not overrides:
        return
    from drawbot.bt.loader import load_tree_file
    from drawbot.native_output import quiet_native_output

    with quiet_native_output():
        import skills  # noqa: F401  (registers the skills the tree names)
    from drawbot.bt.overrides import Override

    load_tree_file(tree, tuple(Override.parse(o) for o in overrides))


def run(args: argparse.Namespace) -> int:
    if not Path(args.tree).is_file():
        raise ConfigError(f"tree file '{args.tree}' not found")
    if args.seeds < 1 or args.jobs < 1:
        raise ConfigError("--seeds and --jobs must be at least 1")
    _check_overrides(args.tree, args.overrides)
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    args.out.mkdir(parents=True, exist_ok=True)
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        rows = list(pool.map(lambda s: _run_seed(args.tree, s, args.out, args.max_sim_time, args.overrides),
                             seeds))
    print(f"sweep of {args.tree} over {len(seeds)} seeds ({args.jobs} processes)")
    print(f"{'seed':>5} {'ok':>3} {'cov min':>8} {'dev mm':>7} {'wall s':>7} {'invalid':>8} {'recov':>5}  reason")
    for r in rows:
        dev = "-" if r["mean_dev_mm"] is None else f"{r['mean_dev_mm']:.3f}"
        print(f"{r['seed']:5d} {'yes' if r['success'] else 'no':>3} {r['coverage_min']:8.3f} {dev:>7} "
              f"{r['wall_s']:7.1f} {r['invalidated_grasps']:8d} {r['recoveries']:5d}  {r['reason'][:60]}")
    ok = sum(r["success"] for r in rows)
    cov = np.array([r["coverage_min"] for r in rows])
    wall = np.array([r["wall_s"] for r in rows])
    print(f"success {ok}/{len(rows)}; coverage_min min/median/max {cov.min():.3f}/{np.median(cov):.3f}/{cov.max():.3f}; "
          f"wall median {np.median(wall):.1f} s")
    if args.json is not None:
        args.json.write_text(json.dumps(rows, indent=2))
    return 0 if ok == len(rows) else 1
