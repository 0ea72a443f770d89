"""``drawbot-bench perception`` prints its table and writes the issue's JSON rows."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from drawbot.cli.bench import main

KEYS = {
    "case",
    "template",
    "n",
    "success_rate",
    "pos_err_mm_p50",
    "pos_err_mm_p95",
    "axis_err_deg_p50",
    "axis_err_deg_p95",
    "time_s_p50",
}


def test_one_rack_case_gives_a_row_per_template(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "rows.json"
    code = main(
        [
            "perception",
            "--cases",
            "1",
            "--kinds",
            "rack_pose",
            "--templates",
            "uneven",
            "--json",
            str(out),
        ]
    )
    assert code == 0
    rows = json.loads(out.read_text())
    assert [(r["case"], r["template"]) for r in rows] == [("rack_pose", "uneven")]
    row = rows[0]
    assert KEYS <= set(row) and row["n"] == 4  # the four pens of one placement
    assert (
        row["success_rate"] == 1.0 and row["pos_err_mm_p95"] < 1.0 and row["axis_err_deg_p95"] < 1.0
    )
    assert "rack_pose  uneven" in capsys.readouterr().out


def test_an_unknown_template_is_an_error_line_and_status_2(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["perception", "--templates", "sparse"]) == 2
    err = capsys.readouterr().err
    assert "drawbot-bench perception: error: unknown kind or template 'sparse'" in err
