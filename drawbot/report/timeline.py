"""The snapshot timeline in the compact form the report's script reads.

``timeline.json`` repeats every node's name, path and type in every snapshot.
The report stores the nodes once and, per snapshot, one status character per
node and one index per node into a table of distinct feedback messages, so a
500-snapshot timeline of a 60-node tree takes a few hundred kB.

Per snapshot it also derives what a reader asks first: which pen the robot
works with (the last ``/current_pen`` write, and ``/held_pen``) and where in
the drawing it is (the drawing sample at that sim time, else the last
``/draw_progress`` write for that pen).
"""

from __future__ import annotations

import ast
import bisect
from collections.abc import Sequence
from typing import Any

STATUS_CODES = {"SUCCESS": "S", "FAILURE": "F", "RUNNING": "R", "INVALID": "I"}
ABSENT_CODE = "-"
#: A drawing sample older than this [s] at a snapshot's sim time means "not drawing now".
SAMPLE_RECENT_S = 0.25
#: Blackboard values are shown up to this many characters.
VALUE_CHARS = 160


def literal(text: object) -> Any:
    """The Python literal a blackboard repr stands for, or ``None`` when it is not one."""
    if not isinstance(text, str):
        return None
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError, MemoryError, RecursionError):
        return None


def _parents(paths: Sequence[str]) -> list[int]:
    """Parent index per node of a pre-order list of ``root/child/...`` paths (-1 for the root).

    A node's parent is the nearest earlier node whose path is its path's prefix,
    which stays right when siblings share a name.
    """
    parents = []
    for i, path in enumerate(paths):
        parent = -1
        for j in range(i - 1, -1, -1):
            if path.startswith(paths[j] + "/"):
                parent = j
                break
        parents.append(parent)
    return parents


def _node_table(snapshots: Sequence[dict[str, Any]]) -> tuple[list[dict[str, Any]], dict[str, int]]:
    order: dict[str, int] = {}
    rows: list[dict[str, Any]] = []
    for snap in snapshots:
        for node in snap.get("nodes", []):
            if node["id"] not in order:
                order[node["id"]] = len(rows)
                rows.append(node)
    parents = _parents([str(r.get("path", r.get("name", ""))) for r in rows])
    depth: list[int] = []
    for p in parents:
        depth.append(0 if p < 0 else depth[p] + 1)
    leaf = [True] * len(rows)
    for p in parents:
        if p >= 0:
            leaf[p] = False
    nodes = [{"name": str(r.get("name", "")), "type": str(r.get("type", "")), "depth": depth[i],
              "parent": parents[i], "leaf": leaf[i]} for i, r in enumerate(rows)]
    return nodes, order


class _Progress:
    """Pen and drawing progress replayed from blackboard writes and drawing samples."""

    def __init__(self, samples: Sequence[dict[str, Any]]) -> None:
        self.samples = samples
        self.sample_t = [float(s["t"]) for s in samples]
        self.pen: str | None = None
        self.held: str | None = None
        self.draw: dict[str, dict[str, Any]] = {}

    def apply(self, write: dict[str, Any]) -> None:
        key, value = write.get("key"), literal(write.get("current"))
        if key == "/current_pen":
            self.pen = value if isinstance(value, str) else None
        elif key == "/held_pen":
            self.held = value if isinstance(value, str) else None
        elif key == "/draw_progress" and isinstance(value, dict):
            self.draw.update({str(k): v for k, v in value.items() if isinstance(v, dict)})

    def where(self, sim_time: float) -> tuple[str, str]:
        """(pen, "stroke s, index i ...") at ``sim_time`` [s]."""
        i = bisect.bisect_right(self.sample_t, sim_time) - 1
        if i >= 0 and sim_time - self.sample_t[i] <= SAMPLE_RECENT_S:
            s = self.samples[i]
            return str(s.get("pen", self.pen or "")), (
                f"stroke {s.get('stroke')}, index {s.get('index')} ({s.get('phase', '?')})")
        pen = self.pen or ""
        p = self.draw.get(pen)
        if p is None:
            return pen, ""
        text = f"stroke {p.get('stroke')}, index {p.get('index')}"
        if p.get("done"):
            text += ", done"
        if p.get("reason"):
            text += f", last error: {p['reason']}"
        return pen, text


def _short(value: object) -> str:
    text = str(value)
    return text if len(text) <= VALUE_CHARS else text[: VALUE_CHARS - 3] + "..."


def _writes(items: Sequence[dict[str, Any]]) -> list[list[Any]]:
    return [[w.get("tick"), str(w.get("key", "")), str(w.get("client", "")), str(w.get("activity", "")),
             _short(w.get("current", ""))] for w in items]


def timeline_payload(timeline: dict[str, Any], samples: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The compact timeline: ``nodes`` once, then one entry per snapshot in parallel lists.

    ``status[k]`` has one character per node (S, F, R, I, or ``-`` when the node
    is absent from snapshot k); ``fb[k][n]`` indexes ``feedback``; ``bb[k]`` lists
    the blackboard writes attached to snapshot k as [tick, key, client, activity,
    value]; ``pen``, ``held`` and ``where`` are derived as the module docstring says.
    """
    snapshots = list(timeline.get("snapshots", []))
    nodes, order = _node_table(snapshots)
    feedback: dict[str, int] = {"": 0}
    progress = _Progress(samples)
    out: dict[str, list[Any]] = {k: [] for k in
                                 ("tick", "sim", "wall", "status", "fb", "bb", "pen", "held", "where")}
    for snap in snapshots:
        codes = [ABSENT_CODE] * len(nodes)
        fb = [0] * len(nodes)
        for node in snap.get("nodes", []):
            i = order[node["id"]]
            codes[i] = STATUS_CODES.get(str(node.get("status")), "?")
            fb[i] = feedback.setdefault(str(node.get("feedback") or ""), len(feedback))
        writes = list(snap.get("blackboard", []))
        for w in writes:
            progress.apply(w)
        pen, where = progress.where(float(snap.get("sim_time", 0.0)))
        out["tick"].append(snap.get("tick"))
        out["sim"].append(round(float(snap.get("sim_time", 0.0)), 4))
        out["wall"].append(round(float(snap.get("wall_time", 0.0)), 3))
        out["status"].append("".join(codes))
        out["fb"].append(fb)
        out["bb"].append(_writes(writes))
        out["pen"].append(pen)
        out["held"].append(progress.held or "")
        out["where"].append(where)
    return {"tree": str(timeline.get("tree", "")), "nodes": nodes, "feedback": list(feedback), **out,
            "after_last": _writes(timeline.get("unattached_blackboard", []))}
