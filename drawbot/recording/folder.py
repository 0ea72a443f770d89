"""A :class:`~drawbot.recording.content.RunContent` from what a run folder holds:
``metrics.json`` (name, sim time, events), ``timeline.json`` with ``snapshots.txt`` (the tree
snapshots and their unicode renders), ``samples.json``, ``ink.json``, ``plan.json`` and, for
a run recorded with ``--rerun``, ``scene.npz`` (poses, captures, belief)."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import numpy as np

from drawbot.errors import ConfigError
from drawbot.recording.content import SCENE_FILE, InkTrace, RunContent, SceneRecord, Snapshot

_HEADER = re.compile(r"^=== snapshot (\d+)  tick (\d+)  sim [-0-9.]+ s  wall [-0-9.]+ s ===$")


def content_from_folder(run_dir: Path) -> RunContent:
    """Read ``run_dir``; ConfigError when it holds no run (no ``metrics.json``)."""
    run_dir = Path(run_dir)
    metrics_path = run_dir / "metrics.json"
    if not metrics_path.is_file():
        raise ConfigError(f"{run_dir}: not a run folder (no metrics.json)")
    metrics = json.loads(metrics_path.read_text())
    timeline = _json(run_dir / "timeline.json", {"snapshots": []})
    texts = snapshot_texts(run_dir / "snapshots.txt")
    snapshots = snapshots_from_timeline(timeline["snapshots"], texts)
    samples = _json(run_dir / "samples.json", {}).get("draw", [])
    ink = {pen: InkTrace(tuple(t["colour"]), np.asarray(t["points_obj_m"], dtype=float).reshape(-1, 3),
                         np.asarray(t["time_s"], dtype=float))
           for pen, t in _json(run_dir / "ink.json", {"pens": {}})["pens"].items()}
    plan = {pen: strokes_from_rows(row["points_mm"], row["stroke"])
            for pen, row in _json(run_dir / "plan.json", {}).items()}
    scene_path = run_dir / SCENE_FILE
    scene = SceneRecord.load(scene_path) if scene_path.is_file() else None
    return RunContent(name=str(metrics.get("tree", run_dir.name)), sim_time_s=float(metrics.get("sim_time_s", 0.0)),
                      snapshots=snapshots, samples=samples, events=list(metrics.get("events", [])),
                      ink=ink, plan_on_object=plan, scene=scene)


def _json(path: Path, default: Any) -> Any:
    return json.loads(path.read_text()) if path.is_file() else default


def snapshot_texts(path: Path) -> dict[int, str]:
    """Snapshot index -> its unicode render, from ``snapshots.txt`` (empty when absent)."""
    if not path.is_file():
        return {}
    texts: dict[int, list[str]] = {}
    current: list[str] | None = None
    for line in path.read_text(encoding="utf-8").split("\n"):
        match = _HEADER.match(line)
        if match:
            current = texts.setdefault(int(match[1]), [])
        elif current is not None:
            current.append(line)
    # each block is "text\n" followed by the next header: drop the separator line
    return {i: "\n".join(lines[:-1] if lines and lines[-1] == "" else lines) for i, lines in texts.items()}


def snapshots_from_timeline(entries: list[dict[str, Any]], texts: dict[int, str]) -> list[Snapshot]:
    """:class:`Snapshot` rows from the timeline's entries (``timeline.json`` or the recorder's)."""
    out = []
    for entry in entries:
        skill, feedback = running_skill(entry["nodes"])
        out.append(Snapshot(int(entry["tick"]), float(entry["sim_time"]), texts.get(int(entry["index"]), ""),
                            skill, feedback))
    return out


def running_skill(nodes: list[dict[str, Any]]) -> tuple[str, str]:
    """The running skill of a snapshot (the last running leaf, in tree order) and its feedback;
    ("-", "") when no leaf runs."""
    paths = [n["path"] for n in nodes]
    for node in reversed(nodes):
        if node["status"] != "RUNNING":
            continue
        prefix = node["path"] + "/"
        if not any(p.startswith(prefix) for p in paths):
            return node["name"], node["feedback"]
    return "-", ""


def strokes_from_rows(points_mm: list[list[float]], stroke: list[int]) -> list[np.ndarray]:
    """``plan.json``'s points [mm] and their stroke indices as one (K, 3) [m] array per stroke."""
    pts = np.asarray(points_mm, dtype=float).reshape(-1, 3) * 1e-3
    idx = np.asarray(stroke, dtype=int)
    return [pts[idx == s] for s in np.unique(idx)]
