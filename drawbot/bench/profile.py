"""Where a run's time goes: a table per phase and per skill, from a run folder or a tree it runs.

``drawbot-bench profile RUN_DIR`` reads the folder's ``metrics.json`` and ``timeline.json``;
``drawbot-bench profile TREE.yaml`` first runs the tree with ``drawbot-exec`` (in its own
process, into ``--out``) and adds the process's own wall and CPU time (start-up and imports
included). The phase table splits the run's wall time into the skills' planning (computation
before a skill moves the plant) and executing (plant steps and the control between them), and
the run's overhead: set-up, py_trees' own tick work, snapshots, snapshot graphs, renders,
evaluation, files, report, and what no phase holds. The skill table gives, per skill class,
its updates, wall seconds planning and executing, CPU seconds, and the sim seconds it was
running (from the timeline). Runs written before the phase and per-skill timing existed get
the per-skill wall time from the timeline instead (the time between snapshots, given to the
skills running in them), marked as such.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from drawbot.errors import ConfigError

#: Overhead phases in the order printed (``timing.phases`` of ``metrics.json``).
OVERHEAD_PHASES = ("set-up", "snapshots", "snapshot graphs", "renders", "evaluation", "files", "report")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("target", type=Path, help="a run folder, or a tree YAML file to run first")
    parser.add_argument("--out", type=Path, default=None,
                        help="with a tree: the run folder (default runs/profile/<tree>)")
    parser.add_argument("--seed", type=int, default=0, help="with a tree: the run seed (default 0)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="with a tree: an override passed to drawbot-exec (repeatable)")
    parser.add_argument("--json", type=Path, default=None, metavar="FILE", help="also write the tables as JSON")


def run_tree_process(tree: Path, out: Path, seed: int, overrides: list[str]) -> dict[str, float]:
    """Run ``tree`` with ``drawbot-exec`` into ``out`` (SVG snapshots on, as a user runs it):
    the process's exit status, wall and CPU seconds (user + system, its children included)."""
    cmd = [sys.executable, "-m", "drawbot.cli.exec", str(tree), "--seed", str(seed), "--out", str(out),
           "--quiet", "--overwrite"]
    for override in overrides:
        cmd += ["--set", override]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                          check=False)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if not (out / "metrics.json").is_file():
        last = (proc.stderr.decode("utf-8", "replace").strip().splitlines() or ["no metrics written"])[-1]
        raise ConfigError(f"{tree}: the run wrote no metrics.json (exit {proc.returncode}): {last}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"exit": proc.returncode, "wall_s": wall, "cpu_s": cpu}


def leaf_ids(nodes: list[dict[str, Any]]) -> set[str]:
    """The ids of the leaves (skills) among a snapshot's ``nodes``: no other node's path is under theirs."""
    paths = [n["path"] for n in nodes]
    return {n["id"] for n in nodes if not any(p.startswith(n["path"] + "/") for p in paths)}


def timeline_skill_times(timeline: dict[str, Any]) -> dict[str, dict[str, float]]:
    """Per skill class, from the snapshots: the sim and wall seconds [s] it was running. Each
    interval between two snapshots goes to the leaves RUNNING in the earlier one (shared equally),
    or, when none was, to the leaves whose status changed in the later one (a skill done in one tick)."""
    snaps = timeline.get("snapshots", [])
    out: dict[str, dict[str, float]] = {}
    if not snaps:
        return out
    leaves = leaf_ids(snaps[0]["nodes"])
    for a, b in zip(snaps, snaps[1:], strict=False):
        owners = [n for n in a["nodes"] if n["id"] in leaves and n["status"] == "RUNNING"]
        if not owners:
            was = {n["id"]: n["status"] for n in a["nodes"]}
            owners = [n for n in b["nodes"] if n["id"] in leaves and n["status"] != was.get(n["id"])
                      and n["status"] in ("SUCCESS", "FAILURE", "RUNNING")]
        if not owners:
            continue
        share_sim = (b["sim_time"] - a["sim_time"]) / len(owners)
        share_wall = (b["wall_time"] - a["wall_time"]) / len(owners)
        for n in owners:
            row = out.setdefault(n["type"], {"sim_s": 0.0, "wall_s": 0.0})
            row["sim_s"] += share_sim
            row["wall_s"] += share_wall
    return out


def phase_rows(metrics: dict[str, Any], process: dict[str, float] | None) -> list[dict[str, Any]]:
    """The run's wall time as rows ``{"phase", "wall_s", "cpu_s"}`` (CPU None where not measured):
    planning and executing of the skills, py_trees' tick work, each overhead phase, what no phase
    holds, the run's total and, with ``process``, the process's start-up and its whole."""
    timing = metrics.get("timing", {})
    phases = timing.get("phases", {})
    skills = timing.get("by_skill", {})
    total = float(timing.get("total_s", metrics.get("wall_time_s", 0.0)))
    planning, executing = float(timing.get("planning_s", 0.0)), float(timing.get("executing_s", 0.0))
    rows: list[dict[str, Any]] = [{"phase": "skills: planning", "wall_s": planning, "cpu_s": None},
            {"phase": "skills: executing", "wall_s": executing, "cpu_s": None}]
    if skills:
        rows.append({"phase": "skills: CPU of both", "wall_s": None,
                     "cpu_s": sum(float(s["cpu_s"]) for s in skills.values())})
    if "ticks" in phases:
        rows.append({"phase": "tree ticks (py_trees)",
                     "wall_s": max(0.0, phases["ticks"]["wall_s"] - planning - executing),
                     "cpu_s": None})
    booked = float(sum(r["wall_s"] or 0.0 for r in rows))
    for name in OVERHEAD_PHASES:
        if name in phases:
            rows.append({"phase": name, "wall_s": phases[name]["wall_s"], "cpu_s": phases[name]["cpu_s"]})
            booked += phases[name]["wall_s"] if name != "report" else 0.0
    if phases:
        rows.append({"phase": "other (progress, events, loop)", "wall_s": max(0.0, total - booked), "cpu_s": None})
    rows.append({"phase": "run total (drawbot-exec's execute)", "wall_s": total, "cpu_s": None})
    if process is not None:
        report = float(phases.get("report", {}).get("wall_s", 0.0))
        rows.append({"phase": "process start-up, imports, exit", "wall_s": max(0.0, process["wall_s"] - total - report),
                     "cpu_s": None})
        rows.append({"phase": "process total", "wall_s": process["wall_s"], "cpu_s": process["cpu_s"]})
    return rows


def skill_rows(metrics: dict[str, Any], timeline: dict[str, Any] | None) -> list[dict[str, Any]]:
    """Per skill class, most wall time first: updates, planning, executing, CPU and sim seconds;
    ``"source"`` says whether wall times come from ``metrics.json`` or the timeline."""
    by_skill = metrics.get("timing", {}).get("by_skill", {})
    from_timeline = timeline_skill_times(timeline) if timeline is not None else {}
    rows = []
    for name in sorted(set(by_skill) | set(from_timeline)):
        t, s = by_skill.get(name), from_timeline.get(name, {})
        if t is not None:
            rows.append({"skill": name, "updates": t["updates"], "planning_s": t["planning_s"],
                         "executing_s": t["executing_s"], "wall_s": t["planning_s"] + t["executing_s"],
                         "cpu_s": t["cpu_s"], "sim_s": s.get("sim_s"), "source": "metrics"})
        else:
            rows.append({"skill": name, "updates": None, "planning_s": None, "executing_s": None,
                         "wall_s": s.get("wall_s", 0.0), "cpu_s": None, "sim_s": s.get("sim_s"),
                         "source": "timeline"})
    return sorted(rows, key=lambda r: -(r["wall_s"] or 0.0))


def _cell(value: float | int | None, fmt: str = ".2f") -> str:
    return "-" if value is None else format(value, fmt)


def print_tables(name: str, phases: list[dict[str, Any]], skills: list[dict[str, Any]], total: float) -> None:
    """Print the phase table and the skill table; shares are of the run's total wall ``total`` [s]."""
    print(f"profile of {name}")
    print(f"{'phase':<36} {'wall s':>8} {'share':>6} {'CPU s':>8}")
    for r in phases:
        share = f"{100 * r['wall_s'] / total:5.1f}%" if r["wall_s"] is not None and total > 0 else "     -"
        print(f"{r['phase']:<36} {_cell(r['wall_s']):>8} {share:>6} {_cell(r['cpu_s']):>8}")
    print()
    print(f"{'skill':<24} {'updates':>7} {'plan s':>8} {'exec s':>8} {'wall s':>8} {'share':>6} {'CPU s':>8} "
          f"{'sim s':>8}")
    for r in skills:
        share = f"{100 * r['wall_s'] / total:5.1f}%" if total > 0 else "     -"
        mark = "" if r["source"] == "metrics" else "  (from the timeline)"
        print(f"{r['skill']:<24} {_cell(r['updates'], 'd'):>7} {_cell(r['planning_s']):>8} "
              f"{_cell(r['executing_s']):>8} {_cell(r['wall_s']):>8} {share:>6} {_cell(r['cpu_s']):>8} "
              f"{_cell(r['sim_s'], '.1f'):>8}{mark}")


def _read_json(path: Path) -> dict[str, Any] | None:
    try:
        return dict(json.loads(path.read_text()))
    except OSError:
        return None
    except ValueError as exc:
        raise ConfigError(f"{path}: not JSON ({exc})") from exc


def run(args: argparse.Namespace) -> int:
    target: Path = args.target
    process = None
    if target.is_file():
        folder = args.out or Path("runs/profile") / target.stem
        process = run_tree_process(target, folder, args.seed, list(args.overrides))
    elif target.is_dir():
        folder = target
    else:
        raise ConfigError(f"'{target}' is neither a run folder nor a tree file")
    metrics = _read_json(folder / "metrics.json")
    if metrics is None:
        raise ConfigError(f"{folder}: no metrics.json (not a run folder, or a run cut short)")
    timeline = _read_json(folder / "timeline.json")
    phases = phase_rows(metrics, process)
    skills = skill_rows(metrics, timeline)
    total = float(metrics.get("timing", {}).get("total_s", metrics.get("wall_time_s", 0.0)))
    print_tables(str(folder), phases, skills, total)
    if args.json is not None:
        args.json.write_text(json.dumps({"run": str(folder), "process": process, "phases": phases,
                                         "skills": skills}, indent=1))
    return 0
