"""The summary table printed at the end of a run."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np

from drawbot.report.wording import touch_text


def print_summary(metrics: dict[str, Any], out: Path, report: Path | None = None) -> None:
    from rich.console import Console
    from rich.table import Table

    # Piped output (logs, CI) gets a fixed wide console: the tables do not fit 80 columns.
    console = Console() if sys.stdout.isatty() else Console(width=150)
    layers = {row["pen"]: row for row in metrics.get("layers", [])}
    main = Table(title=f"drawbot-exec: {metrics['tree']} (seed {metrics['seed']})")
    for col in ("pen", "grasps tried", "invalidated", "recoveries", "coverage %", "mean dev mm", "max dev mm",
                "force in band %", "plan s", "exec s", "total s"):
        main.add_column(col, justify="right" if col != "pen" else "left")
    for row in metrics["pens"]:
        layer = layers.get(row["pen"])
        spent = metrics.get("timing", {}).get("by_pen", {}).get(row["pen"], {})
        plan, run = spent.get("planning_s", 0.0), spent.get("executing_s", 0.0)
        main.add_row(
            row["pen"], " ".join(f"#{g}" for g in row["grasps"]) or "-", str(row.get("invalidated_grasps", 0)),
            "-" if layer is None else str(layer["recoveries"]),
            "-" if layer is None else f"{100 * layer['coverage']:.1f}",
            "-" if layer is None else f"{layer['mean_dev_mm']:.2f}",
            "-" if layer is None else f"{layer['max_dev_mm']:.2f}",
            "-" if layer is None else f"{100 * layer['force_in_band']:.1f}",
            f"{plan:.1f}", f"{run:.1f}", f"{plan + run:.1f}")
    console.print(main)
    detail = Table(title="pens and ink (ground truth)")
    for col in ("pen", "picks", "rejected", "seen pts", "in-hand fix mm", "slot err mm", "tilt deg",
                "strokes", "planned mm", "spurious mm"):
        detail.add_column(col, justify="right" if col != "pen" else "left")
    for row in metrics["pens"]:
        layer = layers.get(row["pen"])
        detail.add_row(row["pen"], str(row["picks"]), str(row["grasps_rejected"]),
                       "-" if row["inspection_points"] is None else str(row["inspection_points"]),
                       "-" if row.get("in_hand_correction_mm") is None else f"{row['in_hand_correction_mm']:.2f}",
                       f"{row['slot_pos_err_mm']:.2f}", f"{row['tilt_deg']:.2f}",
                       "-" if layer is None else str(layer["strokes"]),
                       "-" if layer is None else f"{layer['planned_mm']:.0f}",
                       "-" if layer is None else f"{layer['spurious_mm']:.1f}")
    console.print(detail)
    events = metrics.get("events", [])
    invalid = [e for e in events if e.get("kind") == "grasp_invalidated"]
    if invalid:
        console.print(f"invalidated grasps ({len(invalid)}):")
        for e in invalid:
            console.print(f"  t={e['sim_time']:.1f} s  {e['pen']}: grasp {e['grasp']}: {e['reason']}", overflow="fold")
    recoveries = [e for e in events if e.get("kind") in ("recovery", "unrecoverable")]
    if recoveries:
        console.print(f"recoveries ({len(recoveries)}):")
        for e in recoveries[:12]:
            what = "skipped to" if e["kind"] == "recovery" else "gave up at"
            console.print(f"  t={e['sim_time']:.1f} s  {e['pen']}: stroke {e.get('stroke')}, {what} point "
                          f"{e.get('index')}: {e['reason']}", overflow="fold")
        if len(recoveries) > 12:
            console.print(f"  ... {len(recoveries) - 12} more in metrics.json and report.html")
    pens = next((e for e in events if e.get("kind") == "pens_assigned"), None)
    if pens:
        console.print("pens: " + "; ".join(f"{c['layer']} ({c['colour']}) -> {c['pen']} ({c['how']})"
                                          for c in pens["layers"]), overflow="fold")
    for pen, reason in (metrics.get("given_up") or {}).items():
        console.print(f"[bold red]not drawn:[/] '{pen}': {reason}", overflow="fold", highlight=False)
    for message in metrics.get("warnings", []):
        console.print(f"[yellow]warning:[/] {message}", overflow="fold", markup=True, highlight=False)
    style = "bold green" if metrics["success"] else "bold red"
    verdict = "SUCCESS" if metrics["success"] else (
        "FAILED" if metrics["status"] == "SUCCESS" else metrics["status"])
    tree_note = "" if verdict == metrics["status"] else f" (tree {metrics['status']}, checks failed)"
    console.print(f"[{style}]{verdict}[/]{tree_note}  sim {metrics['sim_time_s']:.1f} s, "
                  f"wall {metrics['wall_time_s']:.1f} s, {metrics['ticks']} ticks, "
                  f"{metrics['snapshots']} snapshots  →  {out}")
    bad = [c for c in metrics.get("checks", []) if not c["ok"]]
    console.print(f"checks: {len(metrics.get('checks', [])) - len(bad)}/{len(metrics.get('checks', []))} passed"
                  + _drawing_note(metrics))
    timing = metrics.get("timing")
    if timing:
        console.print(f"time: planning {timing['planning_s']:.1f} s, executing {timing['executing_s']:.1f} s, "
                      f"run overhead {timing['overhead_s']:.1f} s (set-up, ticks, snapshots, renders), "
                      f"total {timing['total_s']:.1f} s wall")
    touch = touch_text(metrics.get("touch"))
    if touch:
        console.print(f"target offset found by touch: {touch}")
    if metrics.get("drawing_realtime_factor"):
        console.print(f"plant while drawing: {metrics['drawing_realtime_factor']:.1f}x real time")
    for line in (loop_note(metrics), estimates_note(metrics)):
        if line:
            console.print(line, overflow="fold", highlight=False)
    if metrics.get("failure_reason"):
        console.print(f"reason: {metrics['failure_reason']}")
    if report is not None:
        console.print(f"report: {report}")
    recording = metrics.get("recording") or {}
    if recording.get("error"):
        console.print(f"recording: not written: {recording['error']} (see run.log)")
    elif recording.get("file"):
        console.print(f"recording: {recording['file']} ({recording['bytes'] / 1e6:.1f} MB; open it with "
                      f"rerun {recording['file']})")


def _drawing_note(metrics: dict[str, Any]) -> str:
    """What the check count leaves out: a tree that draws nothing, or a drawing that never ran."""
    if metrics.get("drawing"):
        return ""
    if metrics.get("draws"):
        return "  (no drawing was made: the strokes were never mapped, so no drawing was checked)"
    return "  (this tree draws nothing)"


#: metrics.json ``counts`` keys and how the summary names them, in the order it prints them.
COUNT_NAMES = (("calibrations", "camera calibrations"), ("pick_misses", "pick misses"), ("rescans", "re-scans"),
               ("lost_pens", "lost pens"), ("pens_put_back_unfinished", "pens put back unfinished"))


def loop_note(metrics: dict[str, Any]) -> str:
    """One line of what the closed loops did (metrics ``counts``) and how far the pen leaned
    (the layers' ``max_lean_deg``), or "" when the run has neither."""
    counts = metrics.get("counts") or {}
    parts = [f"{name} {counts[key]}" for key, name in COUNT_NAMES if key in counts]
    leans = [(str(layer.get("pen")), float(layer["max_lean_deg"])) for layer in metrics.get("layers") or []
             if layer.get("max_lean_deg") is not None]
    if leans:
        most = max(leans, key=lambda pl: pl[1])
        parts.append(f"pen lean max {most[1]:.0f} deg ({most[0]})" if most[1] > 0 else "no pen lean")
    return "loop: " + ", ".join(parts) if parts else ""


def estimates_note(metrics: dict[str, Any]) -> str:
    """One line of how far the camera calibration, the target estimate and the pens' last in-hand
    estimates ended from the truth (the evaluator's numbers), or "" when the run has none."""
    parts = []
    cal = metrics.get("calibration") or {}
    if cal.get("error_mm") is not None and cal.get("error_deg") is not None:
        parts.append(f"camera {cal['error_mm']:.2f} mm, {cal['error_deg']:.3f} deg")
    target = metrics.get("target") or {}
    err = target.get("estimate_error_mm")
    if err is not None and target.get("estimate_error_deg") is not None:
        parts.append(f"target {float(np.linalg.norm(err)):.2f} mm, {target['estimate_error_deg']:.2f} deg")
    last = [(row["pen"], row["in_hand_errors"][-1]) for row in metrics.get("pens") or [] if row.get("in_hand_errors")]
    if last:
        pen, worst = max(last, key=lambda pe: pe[1]["tip_mm"])
        parts.append(f"in-hand tip {worst['tip_mm']:.2f} mm ({worst['axial_mm']:+.2f} along the axis), axis "
                     f"{worst['axis_deg']:.2f} deg ('{pen}', the worst of the pens' last estimates)")
    return "estimates vs truth: " + "; ".join(parts) if parts else ""
