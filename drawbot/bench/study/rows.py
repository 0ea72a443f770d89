"""A case's row, and where the rows are kept.

Each finished case is kept as ``cases/<case id>.json`` under the study's folder as soon as
it finishes (written to a temporary name and renamed, so a stopped study leaves no half
row); ``sweep.json`` (a list of rows) and ``sweep.csv`` hold the study's rows in case order.
"""

from __future__ import annotations

import csv
import io
import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from drawbot.bench.study.cases import Case
from drawbot.bench.study.process import ExecResult
from drawbot.report.envelope import FIXED_FIELDS, RUN_FIELDS, grid_keys

__all__ = ["FIXED_FIELDS", "RUN_FIELDS", "WALL_FIELDS", "case_row", "grid_keys", "keep_row", "kept_rows",
           "load_rows", "run_row", "write_rows"]

#: Fields that depend on the machine's load, not on the case.
WALL_FIELDS = ("wall_s",)
CASES_DIR = "cases"
RUNS_DIR = "runs"
SWEEP_JSON = "sweep.json"
SWEEP_CSV = "sweep.csv"


def run_row(result: ExecResult, seed: int) -> dict[str, Any]:
    """The run fields (RUN_FIELDS) of one ``drawbot-exec`` run at ``seed``."""
    row: dict[str, Any] = {"seed": seed, "success": False, "coverage_min": 0.0, "mean_dev_mm": None,
                           "wall_s": round(result.wall_s, 1), "invalidated_grasps": 0, "recoveries": 0,
                           "given_up": [], "pens_put_back_unfinished": 0, "calibrations": 0, "pick_misses": 0,
                           "rescans": 0, "lost_pens": 0, "warnings": 0,
                           "exit": result.status, "reason": ""}
    m = result.metrics
    if m is None:
        row["reason"] = result.last_line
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
    row.update({k: int(v) for k, v in (m.get("counts") or {}).items() if k in row})
    return row


def case_row(case: Case, result: ExecResult, timeout_s: float | None) -> dict[str, Any]:
    """The row of ``case`` from its run: its identity, tree and grid values, the run fields,
    whether it was killed at the time limit ``timeout_s`` [s] (the reason then says so; the
    other fields are what the run wrote before it stopped) and its folder under the study's."""
    row: dict[str, Any] = {"case": case.case_id, "tree": case.tree, **dict(case.point)}
    row.update(run_row(result, case.seed))
    if result.timed_out:
        row.update(success=False, reason=f"case timeout: killed after {timeout_s:g} s wall")
    row["timed_out"] = result.timed_out
    row["run"] = f"{RUNS_DIR}/{case.case_id}"
    return row


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def keep_row(out: Path, row: dict[str, Any]) -> None:
    """Keep one finished case's row as ``out/cases/<case id>.json``."""
    (out / CASES_DIR).mkdir(parents=True, exist_ok=True)
    _write_atomic(out / CASES_DIR / f"{row['case']}.json", json.dumps(row, indent=1))


def kept_rows(out: Path, cases: Sequence[Case]) -> dict[str, dict[str, Any]]:
    """The kept rows of those of ``cases`` that finished before, by case id."""
    rows = {}
    for case in cases:
        path = out / CASES_DIR / f"{case.case_id}.json"
        try:
            rows[case.case_id] = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
    return rows


def csv_text(rows: Sequence[dict[str, Any]]) -> str:
    """``rows`` as CSV: a column per field (in order of first appearance), lists joined by ';'."""
    fields = list(dict.fromkeys(k for r in rows for k in r))
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fields, lineterminator="\n")
    writer.writeheader()
    for r in rows:
        writer.writerow({k: ";".join(map(str, v)) if isinstance(v, list) else v for k, v in r.items()})
    return buf.getvalue()


def write_rows(out: Path, rows: Sequence[dict[str, Any]], json_file: Path | None = None) -> None:
    """``out/sweep.json`` and ``out/sweep.csv`` (and ``json_file`` when given) from ``rows``."""
    text = json.dumps(list(rows), indent=2)
    _write_atomic(out / SWEEP_JSON, text)
    _write_atomic(out / SWEEP_CSV, csv_text(rows))
    if json_file is not None:
        json_file.write_text(text, encoding="utf-8")


def load_rows(folder: Path) -> list[dict[str, Any]]:
    """The rows of ``folder/sweep.json``."""
    return list(json.loads((folder / SWEEP_JSON).read_text(encoding="utf-8")))
