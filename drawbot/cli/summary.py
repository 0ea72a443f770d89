"""The summary table printed at the end of a run."""

from __future__ import annotations

from pathlib import Path
from typing import Any


def print_summary(metrics: dict[str, Any], out: Path, report: Path | None = None) -> None:
    from rich.console import Console
    from rich.table import Table

    console = Console()
    table = Table(title=f"drawbot-exec: {metrics['tree']} (seed {metrics['seed']})")
    for col in ("pen", "picks", "grasps", "rejected", "seen pts", "in-hand fix mm", "slot err mm", "tilt deg"):
        table.add_column(col, justify="right" if col != "pen" else "left")
    for row in metrics["pens"]:
        table.add_row(row["pen"], str(row["picks"]), ",".join(map(str, row["grasps"])) or "-",
                      str(row["grasps_rejected"]),
                      "-" if row["inspection_points"] is None else str(row["inspection_points"]),
                      "-" if row.get("in_hand_correction_mm") is None else f"{row['in_hand_correction_mm']:.2f}",
                      f"{row['slot_pos_err_mm']:.2f}", f"{row['tilt_deg']:.2f}")
    console.print(table)
    if metrics.get("layers"):
        drawn = Table(title="drawing (ground truth)")
        for col in ("pen", "strokes", "planned mm", "coverage %", "mean dev mm", "max dev mm",
                    "spurious mm", "force in band %", "recoveries"):
            drawn.add_column(col, justify="right" if col != "pen" else "left")
        for row in metrics["layers"]:
            drawn.add_row(row["pen"], str(row["strokes"]), f"{row['planned_mm']:.0f}",
                          f"{100 * row['coverage']:.1f}", f"{row['mean_dev_mm']:.2f}", f"{row['max_dev_mm']:.2f}",
                          f"{row['spurious_mm']:.1f}", f"{100 * row['force_in_band']:.1f}", str(row["recoveries"]))
        console.print(drawn)
    invalid = [e for e in metrics.get("events", []) if e.get("kind") == "grasp_invalidated"]
    if invalid:
        console.print(f"invalidated grasps ({len(invalid)}):")
        for e in invalid:
            console.print(f"  t={e['sim_time']:.1f} s  {e['pen']}: grasp {e['grasp']}: {e['reason']}", overflow="fold")
    style = "bold green" if metrics["success"] else "bold red"
    verdict = "SUCCESS" if metrics["success"] else (
        "FAILED" if metrics["status"] == "SUCCESS" else metrics["status"])
    tree_note = "" if verdict == metrics["status"] else f" (tree {metrics['status']}, checks failed)"
    console.print(f"[{style}]{verdict}[/]{tree_note}  sim {metrics['sim_time_s']:.1f} s, "
                  f"wall {metrics['wall_time_s']:.1f} s, {metrics['ticks']} ticks, "
                  f"{metrics['snapshots']} snapshots  →  {out}")
    bad = [c for c in metrics.get("checks", []) if not c["ok"]]
    console.print(f"checks: {len(metrics.get('checks', [])) - len(bad)}/{len(metrics.get('checks', []))} passed"
                  + ("" if metrics.get("drawing") else "  (this tree draws nothing)"))
    if metrics.get("drawing_realtime_factor"):
        console.print(f"plant while drawing: {metrics['drawing_realtime_factor']:.1f}x real time")
    if metrics.get("failure_reason"):
        console.print(f"reason: {metrics['failure_reason']}")
    if report is not None:
        console.print(f"report: {report}")
