"""drawbot-bench ablations: its experiments match the tree files, and bad input is one line."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from drawbot.bench.ablations import ARMS, EXPERIMENTS, TREES, _tree


def test_every_experiment_has_a_tree_per_arm() -> None:
    for experiment in EXPERIMENTS:
        for arm in ARMS:
            assert (TREES / f"{_tree(experiment, arm)}.yaml").is_file(), _tree(experiment, arm)


def test_missing_trees_are_one_line_and_exit_2(tmp_path: Path) -> None:
    out = subprocess.run([sys.executable, "-m", "drawbot.cli.bench", "ablations", "--trees", str(tmp_path),
                          "--only", "impedance", "--out", str(tmp_path / "runs")],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2
    lines = [line for line in out.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "impedance_on.yaml" in lines[0], out.stderr
