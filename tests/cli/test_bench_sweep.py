"""drawbot-bench sweep: one process per seed, one JSON row per seed."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def bench(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "drawbot.cli.bench", "sweep", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)


def test_sweep_writes_one_row_per_seed(tmp_path: Path) -> None:
    rows_file = tmp_path / "rows.json"
    out = bench("trees/pick_place.yaml", "--seeds", "2", "--first-seed", "3", "--max-sim-time", "2",
                "--out", str(tmp_path / "runs"), "--json", str(rows_file))
    assert out.returncode == 1, out.stderr  # runs stopped by the sim-time limit are failures
    rows = json.loads(rows_file.read_text())
    assert [r["seed"] for r in rows] == [3, 4]
    assert all(set(r) >= {"seed", "success", "coverage_min", "mean_dev_mm", "wall_s", "invalidated_grasps",
                          "recoveries", "reason", "given_up", "pens_put_back_unfinished", "exit"} for r in rows)
    assert all(r["reason"].startswith("sim-time limit of 2 s reached") for r in rows), rows
    assert not any(r["success"] for r in rows)
    assert all((tmp_path / "runs" / r["run"] / "metrics.json").is_file() for r in rows)
    assert "success 0/2" in out.stdout


def test_sweep_of_a_missing_tree_is_one_line_and_exit_2(tmp_path: Path) -> None:
    out = bench("trees/none.yaml", "--seeds", "1", "--out", str(tmp_path))
    assert out.returncode == 2
    assert "none.yaml" in out.stderr and "Traceback" not in out.stderr
