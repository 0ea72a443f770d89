"""drawbot-bench digests: a tree's ink and samples as digests, compared with earlier rows."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from drawbot.bench.digests import differences

ROOT = Path(__file__).resolve().parents[2]


def bench(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "drawbot.cli.bench", "digests", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)


def _row(tree: str, ink: str | None, samples: str | None = "s", exit_status: int = 0) -> dict[str, object]:
    return {"tree": tree, "seed": 0, "ink": ink, "samples": samples, "exit": exit_status}


def test_differences_name_what_changed_per_tree() -> None:
    before = [_row("a.yaml", "i1"), _row("b.yaml", "i2"), _row("c.yaml", None, None, 1)]
    after = [_row("a.yaml", "i1"), _row("b.yaml", "i3", "t"), _row("c.yaml", None, None, 0), _row("d.yaml", "i4")]
    assert differences(before, after) == {"a.yaml": "", "b.yaml": "ink, samples", "c.yaml": "exit",
                                          "d.yaml": "not in the earlier rows at seed 0"}


def test_a_run_compared_with_its_own_rows_is_the_same_and_with_other_rows_is_not(tmp_path: Path) -> None:
    rows_file = tmp_path / "rows.json"
    first = bench("trees/circle_cylinder.yaml", "--out", str(tmp_path / "a"), "--json", str(rows_file))
    assert first.returncode == 0, first.stderr
    rows = json.loads(rows_file.read_text())
    assert len(rows) == 1 and rows[0]["ink"] and rows[0]["samples"] and rows[0]["layers"][0]["coverage"] > 0.9
    again = bench("trees/circle_cylinder.yaml", "--out", str(tmp_path / "b"), "--compare", str(rows_file))
    assert again.returncode == 0, again.stdout + again.stderr
    assert "same: 1/1" in again.stdout
    rows[0]["ink"] = "000000000000"
    rows_file.write_text(json.dumps(rows))
    third = bench("trees/circle_cylinder.yaml", "--out", str(tmp_path / "c"), "--compare", str(rows_file))
    assert third.returncode == 1 and "no: ink" in third.stdout and "same: 0/1" in third.stdout


def test_a_missing_compare_file_is_one_line_and_exit_2(tmp_path: Path) -> None:
    out = bench("trees/circle_cylinder.yaml", "--compare", str(tmp_path / "none.json"))
    assert out.returncode == 2
    assert "none.json" in out.stderr and "Traceback" not in out.stderr
