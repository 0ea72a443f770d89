"""The report from the command line: drawbot-bench report, and drawbot-exec never failing on it."""

from __future__ import annotations

from pathlib import Path

import pytest

from drawbot.cli import bench
from drawbot.cli import exec as exec_cli


def test_bench_report_rewrites_the_report(run_folder: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert bench.main(["report", str(run_folder)]) == 0
    assert (run_folder / "report.html").stat().st_size > 10_000
    assert str(run_folder / "report.html") in capsys.readouterr().out


def test_bench_report_of_a_missing_folder_is_one_line_and_exit_2(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert bench.main(["report", str(tmp_path / "none")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "is not a folder" in err[0]


def test_a_report_error_is_logged_and_does_not_raise(
        run_folder: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    def broken(run_dir: Path) -> Path:
        raise ValueError("broken plot")

    monkeypatch.setattr("drawbot.report.write_report", broken)
    assert exec_cli._write_report(run_folder) is None
    assert "report.html not written: ValueError: broken plot" in capsys.readouterr().err
    monkeypatch.undo()
    assert exec_cli._write_report(run_folder) == run_folder / "report.html"
