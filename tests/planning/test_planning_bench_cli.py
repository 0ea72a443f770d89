"""``drawbot-bench planning``: the Table III rows side by side with the paper, and its JSON rows."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from drawbot.cli.bench import SUBCOMMANDS, main


def test_planning_is_registered() -> None:
    assert SUBCOMMANDS["planning"] == "drawbot.bench.planning"


def test_one_task_prints_the_rows_and_writes_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    js = tmp_path / "rows.json"
    code = main(["planning", "--tasks", "c", "--json", str(js)])
    assert code == 0
    printed = capsys.readouterr().out
    assert "(c) cylinder cloud" in printed and "94.66" in printed  # the paper's all-common time
    assert "collision checks per second" in printed and "targets:" in printed
    rows = json.loads(js.read_text())
    assert [r["task"] for r in rows] == ["c"]
    assert list(rows[0]) == ["task", "n_pen_poses", "n_grasps", "first_common_index", "n_common",
                             "first_solvable_index", "n_solvable", "t_first_common_s", "t_all_common_s",
                             "t_first_solvable_s", "t_all_solvable_s"]
    r = rows[0]
    assert r["n_grasps"] == 64 and r["n_pen_poses"] >= 73 and 1 <= r["n_solvable"] <= r["n_common"]
    assert 0 < r["t_first_common_s"] <= r["t_all_common_s"] <= r["t_all_solvable_s"]


def test_an_unknown_task_is_exit_status_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["planning", "--tasks", "e"]) == 2
    err = capsys.readouterr().err
    assert "unknown task(s) e" in err and err.count("\n") == 1
