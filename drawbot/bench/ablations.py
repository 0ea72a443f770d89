"""The paper's ablations (section VI.C): each craft on and off, the same task and faults.

* ``inhand_mesh`` / ``inhand_cloud`` — in-hand estimation on/off, a circle on the
  cylinder (mesh model / scanned cloud) under the default grasp displacement;
  plotted: the ink's distance from each planned point, blue off (the assumed
  grasp), orange on (the corrected one).
* ``impedance`` — impedance on/off, a star on a cylinder 3 mm further away than
  perception saw it; plotted: the measured contact force per point.
* ``recovery`` — error detection and recovery on/off, a circle across a box edge;
  plotted: the tip deviation per point with the detected errors marked, and the
  pen's turn beside it.

Each arm is a tree in ``trees/ablations/`` run by ``drawbot-exec`` in its own
process; the numbers come from its run folder (ground truth). ``--json FILE``
writes one row per arm: ``{"experiment", "arm", "coverage", "mean_dev_mm",
"max_dev_mm", "force_in_band", "recoveries"}`` (plus ``success``, ``exit``,
``wall_s``, ``run``).
"""

from __future__ import annotations

import argparse
import json
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from drawbot.bench.sweep import run_tree
from drawbot.errors import ConfigError

TREES = Path(__file__).resolve().parents[2] / "trees" / "ablations"
EXPERIMENTS: dict[str, str] = {
    "inhand_mesh": "in-hand estimation, circle on the cylinder (mesh)",
    "inhand_cloud": "in-hand estimation, circle on the cylinder (point cloud)",
    "impedance": "impedance, star on a cylinder displaced 3 mm",
    "recovery": "error recovery, circle across a box edge (traced round the edge in contact)",
    "edge_lift": "lifting the pen over the edge, circle across a box edge (recovery on in both)",
}
ARMS = ("on", "off")
#: The paper's ablation outcomes, for the side-by-side column (section VI.C, figures).
PAPER = {
    "inhand_mesh": "tip error up to ~5 mm before, ~1 mm after",
    "inhand_cloud": "as for the mesh",
    "impedance": "a star tip lost without impedance",
    "recovery": "drawing broke off at the edge without recovery",
    "edge_lift": "(not in the paper: it turns the pen round the edge in contact)",
}
#: Arms that are another experiment's tree (run once, reported under both names).
TREE_OF: dict[tuple[str, str], str] = {
    ("edge_lift", "on"): "../circle_box_edge",  # every craft on: the task tree itself
    ("edge_lift", "off"): "recovery_on",
}


#: 'on' arms that still switch a craft off (recovery on, edge lifting off: the paper's set-up).
NOT_ALL_CRAFTS = {("recovery", "on")}


def _tree(experiment: str, arm: str) -> str:
    return TREE_OF.get((experiment, arm), f"{experiment}_{arm}")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--only", nargs="+", choices=sorted(EXPERIMENTS), default=None,
                        help="run only these experiments")
    parser.add_argument("--seed", type=int, default=0, help="seed of every run (default 0)")
    parser.add_argument("--jobs", type=int, default=2, help="parallel processes (default 2)")
    parser.add_argument("--out", type=Path, default=Path("runs/ablations"), help="folder of the run folders")
    parser.add_argument("--json", type=Path, default=None, metavar="FILE", help="write one row per arm")
    parser.add_argument("--plots", type=Path, default=None, metavar="DIR",
                        help="where the plots go (default: the --out folder)")
    parser.add_argument("--trees", type=Path, default=TREES, help=argparse.SUPPRESS)


def _run_tree(trees: Path, name: str, seed: int, out: Path) -> tuple[Any, ...]:
    folder = out / Path(name).name
    return (folder, *run_tree(trees / f"{name}.yaml", seed, folder))


def _arm_row(experiment: str, arm: str, result: tuple[Any, ...]) -> dict[str, Any]:
    folder, m, status, wall, last = result
    row: dict[str, Any] = {"experiment": experiment, "arm": arm, "coverage": 0.0, "mean_dev_mm": None,
                           "coverage_landed": 0.0, "mean_dev_landed_mm": None,
                           "max_dev_mm": None, "force_in_band": None, "recoveries": 0, "success": False,
                           "exit": status, "wall_s": round(wall, 1), "run": str(folder), "reason": ""}
    if m is None:
        row["reason"] = last
        return row
    layers = m.get("layers") or []
    if layers:
        row.update(coverage=min(x["coverage"] for x in layers),
                   coverage_landed=min(x.get("coverage_landed", x["coverage"]) for x in layers),
                   mean_dev_landed_mm=round(float(np.mean([x.get("mean_dev_landed_mm", x["mean_dev_mm"])
                                                           for x in layers])), 3),
                   mean_dev_mm=round(float(np.mean([x["mean_dev_mm"] for x in layers])), 3),
                   max_dev_mm=max(x["max_dev_mm"] for x in layers),
                   force_in_band=min(x["force_in_band"] for x in layers),
                   recoveries=sum(x["recoveries"] for x in layers))
    row.update(success=bool(m.get("success")), reason=m.get("failure_reason", ""),
               realtime=m.get("drawing_realtime_factor"))
    return row


def _load(folder: Path, name: str) -> Any:
    path = folder / name
    return json.loads(path.read_text()) if path.is_file() else None


def _plot(experiment: str, rows: dict[str, dict[str, Any]], out: Path) -> Path | None:
    """One figure per experiment from the two arms' run folders."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = {"off": "tab:blue", "on": "tab:orange"}
    folders = {arm: Path(r["run"]) for arm, r in rows.items()}
    if experiment.startswith("inhand"):
        fig, ax = plt.subplots(figsize=(8, 3.6))
        for arm in ("off", "on"):
            plan = _load(folders[arm], "plan.json") or {}
            for pen, p in plan.items():
                dev = np.array(p["ink_dev_mm"], dtype=float)
                dev[dev < 0] = np.nan
                ax.plot(dev, color=colours[arm], label=f"in-hand estimation {arm} ({pen})")
        ax.axhline(1.0, color="grey", lw=0.8, ls="--", label="coverage tolerance 1 mm")
        ax.set_xlabel("planned point")
        ax.set_ylabel("ink from the plan [mm]")
        ax.set_title(EXPERIMENTS[experiment])
    elif experiment == "impedance":
        fig, ax = plt.subplots(figsize=(8, 3.6))
        for arm in ("off", "on"):
            samples = (_load(folders[arm], "samples.json") or {}).get("draw", [])
            trace = [s for s in samples if s["phase"] == "trace"]
            ax.plot([s["index"] for s in trace], [s["force_n"] for s in trace], ".", ms=2.5,
                    color=colours[arm], label=f"impedance {arm}")
        ax.axhspan(2.0, 4.0, color="green", alpha=0.12, label="band 3 ± 1 N")
        ax.set_xlabel("stroke point")
        ax.set_ylabel("contact force [N]")
        ax.set_title(EXPERIMENTS[experiment])
    else:
        fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 3.6))
        for arm in ("off", "on"):
            samples = (_load(folders[arm], "samples.json") or {}).get("draw", [])
            trace = [s for s in samples if s["phase"] == "trace"]
            ax.plot([s["index"] for s in trace], [s["dev_mm"] for s in trace], ".", ms=2.5,
                    color=colours[arm], label=f"{experiment.replace('_', ' ')} {arm}")
            ax2.plot([s["index"] for s in trace], [s["turn_deg"] for s in trace], ".", ms=2.5,
                     color=colours[arm], label=f"{experiment.replace('_', ' ')} {arm}")
            metrics = _load(folders[arm], "metrics.json") or {}
            errors = [e for e in metrics.get("events", []) if e["kind"] == "draw_error"]
            if errors:
                ax.plot([e["index"] for e in errors], [3.0] * len(errors), "x", color="red", ms=7,
                        label=f"detected errors ({arm})" if arm == "on" else None)
        ax.axhline(3.0, color="grey", lw=0.8, ls="--", label="threshold 3 mm")
        ax.set_xlabel("stroke point")
        ax.set_ylabel("tip deviation [mm]")
        ax2.set_xlabel("stroke point")
        ax2.set_ylabel("pen turn since the stroke start [deg]")
        fig.suptitle(EXPERIMENTS[experiment])  # one title over both panels: it is wider than either
        ax.set_title("tip deviation")
        ax2.set_title("hand rotation")
        ax2.legend(fontsize=8)
    ax.legend(fontsize=8)
    fig.tight_layout()
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"{experiment}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def run(args: argparse.Namespace) -> int:
    experiments = args.only or list(EXPERIMENTS)
    missing = [f"{_tree(e, a)}.yaml" for e in experiments for a in ARMS
               if not (args.trees / f"{_tree(e, a)}.yaml").is_file()]
    if missing:
        raise ConfigError(f"ablation trees missing in {args.trees}: {', '.join(missing)}")
    if args.jobs < 1:
        raise ConfigError("--jobs must be at least 1")
    args.out.mkdir(parents=True, exist_ok=True)
    jobs = [(e, a) for e in experiments for a in ARMS]
    names = list(dict.fromkeys(_tree(e, a) for e, a in jobs))  # a tree shared by two arms runs once
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        runs = pool.map(lambda n: _run_tree(args.trees, n, args.seed, args.out), names)
        results = dict(zip(names, runs, strict=True))
    rows = [_arm_row(e, a, results[_tree(e, a)]) for e, a in jobs]
    print(f"ablations (seed {args.seed}); ground truth from each run folder under {args.out}")
    print("coverage / mean dev: against the plan on the object; 'landed': against the plan as it lands on "
          "the object where it really is (differs only when the target moved after perception)")
    print(f"{'experiment':<14} {'arm':<4} {'ok':>3} {'coverage':>9} {'mean dev':>9} {'max dev':>8} "
          f"{'landed':>8} {'l. dev':>7} {'in band':>8} {'recov':>6} {'rt x':>5} {'wall s':>7}  paper / reason")
    for r in rows:
        def num(v: Any, fmt: str) -> str:
            return "-" if v is None else format(v, fmt)
        note = PAPER[r["experiment"]] if r["arm"] == "off" else ""
        if r["reason"]:
            note = (note + "; " if note else "") + r["reason"][:70]
        print(f"{r['experiment']:<14} {r['arm']:<4} {'yes' if r['success'] else 'no':>3} "
              f"{100 * r['coverage']:8.1f}% {num(r['mean_dev_mm'], '9.3f')} {num(r['max_dev_mm'], '8.3f')} "
              f"{100 * r['coverage_landed']:7.1f}% {num(r['mean_dev_landed_mm'], '7.3f')} "
              f"{num(None if r['force_in_band'] is None else 100 * r['force_in_band'], '7.1f')}% "
              f"{r['recoveries']:6d} {num(r.get('realtime'), '5.1f')} {r['wall_s']:7.1f}  {note}")
    plots = args.plots or args.out
    for e in experiments:
        arms = {r["arm"]: r for r in rows if r["experiment"] == e}
        path = _plot(e, arms, plots)
        if path is not None:
            print(f"plot: {path}")
    # "Every craft on": the 'on' arms, except recovery's, which traces the edge in contact.
    on = [r for r in rows if r["arm"] == "on" and (r["experiment"], r["arm"]) not in NOT_ALL_CRAFTS]
    ok_object = all(r["coverage"] >= 0.98 and (r["mean_dev_mm"] or 0.0) <= 0.5 for r in on)
    ok = all(r["coverage_landed"] >= 0.98 and (r["mean_dev_landed_mm"] or 0.0) <= 0.5 for r in on)
    print(f"targets, every craft on ({', '.join(r['experiment'] for r in on)}): coverage >= 98 % and mean deviation <= 0.5 mm: landed "
          f"{'met' if ok else 'missed'}, on the object {'met' if ok_object else 'missed'}")
    imp = {r["arm"]: r for r in rows if r["experiment"] == "impedance"}
    if "on" in imp and imp["on"]["force_in_band"] is not None:
        on_ = imp["on"]
        met = on_["force_in_band"] >= 0.95 and on_["coverage"] >= 0.98
        print(f"impedance on with the target 3 mm off: force in band {100 * on_['force_in_band']:.1f} % "
              f"(>= 95 %), coverage on the object {100 * on_['coverage']:.1f} % (>= 98 %): "
              f"{'met' if met else 'missed'}; landed {100 * on_['coverage_landed']:.1f} % (without the "
              f"offset found by touch, the 3 mm the camera did not see shift the ink across the cylinder "
              f"by up to 3 mm x sin(angle round it))")
    if args.json is not None:
        keys = ("experiment", "arm", "coverage", "mean_dev_mm", "max_dev_mm", "force_in_band", "recoveries",
                "coverage_landed", "mean_dev_landed_mm", "success", "exit", "wall_s", "run")
        args.json.write_text(json.dumps([{k: r[k] for k in keys} for r in rows], indent=2))
    return 0 if ok and ok_object else 1
