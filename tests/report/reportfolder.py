"""Builds a synthetic run folder: four snapshots of a four-node tree, events with every kind of
reason, drawing samples, two tiny renders and one snapshot SVG (plus a stale one)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

NODES = [("root", "draw red", "Sequence"), ("pick", "draw red/Pick", "Pick"),
         ("draw", "draw red/DrawWithImpedance", "DrawWithImpedance"),
         ("recover", "draw red/RecoverError", "RecoverError")]
# (tick, sim time [s], statuses of NODES, feedback of NODES, blackboard writes)
SNAPSHOTS: list[tuple[int, float, str, list[str], list[tuple[str, str]]]] = [
    (1, 0.1, "RRII", ["", "grasp 4: approach", "", ""], [("/current_pen", "'red'")]),
    (20, 1.2, "RSRI", ["", "holding 'red'", "stroke 0", ""],
     [("/held_pen", "'red'"), ("/draw_progress", "{'red': {'done': False, 'index': 0, 'stroke': 0}}")]),
    (31, 2.3, "RSFR", ["", "holding 'red'", "tip deviation 3.1 mm > 2 mm", "lifting"], []),
    (40, 3.4, "SSSS", ["", "holding 'red'", "1 stroke drawn", "recovered"],
     [("/draw_progress", "{'red': {'done': True, 'index': 0, 'stroke': 1}}")]),
]
REASONS = {
    "grasp_invalidated": "grasp 4 slipped 4.2 mm in the hand",
    "refine_failed": "grasp 9: no IK at drawing pose 43 of 104",
    "draw_error": "tip deviation 3.1 mm > 2 mm",
    "recovery": "lift and re-approach at index 17",
}


def _timeline() -> dict[str, Any]:
    snaps = []
    for i, (tick, t, codes, feedback, writes) in enumerate(SNAPSHOTS):
        status = {"S": "SUCCESS", "F": "FAILURE", "R": "RUNNING", "I": "INVALID"}
        nodes = [{"id": nid, "name": path.rsplit("/", 1)[-1], "path": path, "type": kind,
                  "status": status[c], "feedback": fb}
                 for (nid, path, kind), c, fb in zip(NODES, codes, feedback, strict=True)]
        bb = [{"tick": tick, "key": k, "client": "Pick", "activity": "WRITE", "previous": "None", "current": v}
              for k, v in writes]
        snaps.append({"index": i, "tick": tick, "sim_time": t, "wall_time": 0.5 * t, "nodes": nodes,
                      "blackboard": bb})
    return {"tree": "draw red", "started": "2026-01-01T00:00:00+00:00", "snapshots": snaps,
            "unattached_blackboard": []}


def _metrics() -> dict[str, Any]:
    events = [
        {"kind": "grasp_chosen", "sim_time": 0.1, "pen": "red", "grasp": 4, "describe": "grasp 4 (h=81 mm)"},
        {"kind": "grasp_rejected", "sim_time": 0.1, "pen": "red", "grasp": 2, "reason": "no IK at the pick"},
        {"kind": "contact", "sim_time": 2.9, "pen": "red", "stroke": 0, "t_start": 1.5, "t_end": 2.9,
         "start_index": 0, "end_index": 30, "target_n": 3.0, "band_n": 1.0},
        {"kind": "draw_error", "sim_time": 2.2, "pen": "red", "stroke": 1, "index": 17,
         "reason": REASONS["draw_error"]},
        {"kind": "recovery", "sim_time": 2.3, "pen": "red", "stroke": 1, "index": 17,
         "reason": REASONS["recovery"]},
        {"kind": "grasp_invalidated", "sim_time": 2.4, "pen": "red", "grasp": 4,
         "reason": REASONS["grasp_invalidated"]},
        {"kind": "refine_failed", "sim_time": 2.5, "pen": "red", "grasp": 9, "reason": REASONS["refine_failed"]},
    ]
    return {
        "tree": "synthetic_red", "tree_file": "trees/synthetic_red.yaml", "seed": 3, "status": "FAILURE",
        "success": False, "failure_reason": "pen 'red' was dropped at 2.4 s", "sim_time_s": 3.4,
        "wall_time_s": 1.7, "ticks": 40, "snapshots": 4, "drawing": True,
        "layers": [{"pen": "red", "coverage": 0.8125, "mean_dev_mm": 0.437, "max_dev_mm": 3.14,
                    "spurious_mm": 1.5, "force_in_band": 0.9321, "recoveries": 1, "recovery_events": [17],
                    "gaps_mm": [2.5], "planned_mm": 48.0, "strokes": 2}],
        "checks": [{"name": "layer 'red' coverage", "ok": False, "handled": False,
                    "detail": "81.2 % of 48 mm inked", "limits": ">= 98 %"},
                   {"name": "pen 'red' back in its slot", "ok": True, "handled": True,
                    "detail": "0.1 mm from its slot", "limits": "<= 5.0 mm"}],
        "pens": [{"pen": "red", "slot_pos_err_mm": 0.123, "tilt_deg": 0.456, "held": False, "picks": 2,
                  "grasps": [4, 9], "grasps_rejected": 1, "inspection_points": None,
                  "in_hand_correction_mm": 0.789}],
        "events": events,
        "images": ["start_front.png", "after_red_drawing_left.png"],
    }


def _samples() -> dict[str, Any]:
    rows = []
    for k in range(41):
        t = 1.0 + 0.05 * k
        phase = "approach" if t < 1.5 else "trace"
        rows.append({"t": round(t, 4), "pen": "red", "stroke": 0 if t < 2.2 else 1, "index": k, "phase": phase,
                     "force_n": 0.0 if t < 1.5 else 3.0, "depth_mm": 0.1, "dev_mm": 0.2 + (1.0 if t > 2.1 else 0),
                     "turn_deg": 2.0 * k})
    return {"draw": rows}


def _png(path: Path, rgb: tuple[int, int, int]) -> None:
    from PIL import Image

    Image.new("RGB", (64, 48), rgb).save(path)


SVG = ('<?xml version="1.0" encoding="UTF-8" standalone="no"?>\n<!DOCTYPE svg PUBLIC "-//W3C//DTD SVG 1.1//EN"\n'
       ' "http://www.w3.org/Graphics/SVG/1.1/DTD/svg11.dtd">\n<!-- Generated by graphviz -->\n'
       '<svg width="100pt" height="40pt" viewBox="0 0 100 40" xmlns="http://www.w3.org/2000/svg">'
       '<g id="node1" class="node"><title>draw red</title><text x="10" y="20">draw red RUNNING</text></g></svg>\n')


def write_run_folder(path: Path) -> Path:
    """Fill ``path`` with the synthetic run folder; returns ``path``."""
    path.mkdir(parents=True, exist_ok=True)
    (path / "metrics.json").write_text(json.dumps(_metrics()))
    (path / "timeline.json").write_text(json.dumps(_timeline()))
    (path / "samples.json").write_text(json.dumps(_samples()))
    _png(path / "start_front.png", (200, 180, 150))
    _png(path / "after_red_drawing_left.png", (150, 150, 150))
    (path / "snapshots").mkdir(exist_ok=True)
    (path / "snapshots" / "0000_tick1.svg").write_text(SVG)
    (path / "snapshots" / "0001_tick999.svg").write_text(SVG.replace("RUNNING", "STALE"))
    return path

