"""drawbot-bench profile: where a run's time goes, per phase and per skill."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from drawbot.bench.profile import leaf_ids, phase_rows, skill_rows, timeline_skill_times

ROOT = Path(__file__).resolve().parents[2]


def bench(*args: str, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "drawbot.cli.bench", "profile", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout)


def _node(i: int, path: str, kind: str, status: str) -> dict[str, str]:
    return {"id": str(i), "name": path.rsplit("/", 1)[-1], "path": path, "type": kind, "status": status,
            "feedback": ""}


def _snap(sim: float, wall: float, pick: str, draw: str) -> dict[str, Any]:
    nodes = [_node(0, "root", "Sequence", "RUNNING"), _node(1, "root/Pick", "Pick", pick),
             _node(2, "root/Draw", "DrawWithImpedance", draw)]
    return {"sim_time": sim, "wall_time": wall, "nodes": nodes}


TIMELINE = {"snapshots": [_snap(0.0, 0.0, "RUNNING", "INVALID"), _snap(4.0, 1.0, "SUCCESS", "INVALID"),
                          _snap(4.0, 1.5, "SUCCESS", "RUNNING"), _snap(10.0, 4.0, "SUCCESS", "SUCCESS")]}
METRICS = {"wall_time_s": 10.0, "timing": {
    "planning_s": 3.0, "executing_s": 4.0, "overhead_s": 3.0, "total_s": 10.0,
    "phases": {"set-up": {"wall_s": 1.0, "cpu_s": 0.9}, "renders": {"wall_s": 0.5, "cpu_s": 0.5},
               "ticks": {"wall_s": 7.5, "cpu_s": 7.0}, "snapshots": {"wall_s": 0.2, "cpu_s": 0.2},
               "report": {"wall_s": 0.4, "cpu_s": 0.4}},
    "by_skill": {"Pick": {"updates": 10, "planning_s": 1.0, "executing_s": 1.5, "cpu_s": 2.4},
                 "DrawWithImpedance": {"updates": 20, "planning_s": 2.0, "executing_s": 2.5, "cpu_s": 4.4}}}}


def test_leaves_are_the_nodes_with_nothing_under_them() -> None:
    assert leaf_ids(TIMELINE["snapshots"][0]["nodes"]) == {"1", "2"}


def test_timeline_times_go_to_the_running_skills_or_the_one_that_finished() -> None:
    times = timeline_skill_times(TIMELINE)
    # Pick runs 0-4 s sim (1 s wall); Draw did its first tick's work in (1.0, 1.5] and ran 4-10 s.
    assert times["Pick"] == pytest.approx({"sim_s": 4.0, "wall_s": 1.0})
    assert times["DrawWithImpedance"] == pytest.approx({"sim_s": 6.0, "wall_s": 3.0})
    assert timeline_skill_times({"snapshots": []}) == {}


def test_phase_rows_split_the_run_and_leave_the_rest_as_other() -> None:
    rows = {r["phase"]: r for r in phase_rows(METRICS, {"wall_s": 12.0, "cpu_s": 11.0})}
    assert rows["skills: planning"]["wall_s"] == 3.0 and rows["skills: executing"]["wall_s"] == 4.0
    assert rows["skills: CPU of both"]["cpu_s"] == pytest.approx(6.8)
    assert rows["tree ticks (py_trees)"]["wall_s"] == pytest.approx(0.5)  # ticks 7.5 less the skills' 7.0
    assert rows["set-up"]["cpu_s"] == 0.9 and rows["report"]["wall_s"] == 0.4
    # 10 s total: 7.5 in ticks, 1.0 set-up, 0.5 renders, 0.2 snapshots (the report is after the run)
    assert rows["other (progress, events, loop)"]["wall_s"] == pytest.approx(0.8)
    assert rows["process start-up, imports, exit"]["wall_s"] == pytest.approx(12.0 - 10.0 - 0.4)
    assert rows["process total"]["cpu_s"] == 11.0


def test_skill_rows_put_the_costliest_first_and_say_where_times_came_from() -> None:
    rows = skill_rows(METRICS, TIMELINE)
    assert [r["skill"] for r in rows] == ["DrawWithImpedance", "Pick"]
    assert rows[0]["wall_s"] == pytest.approx(4.5) and rows[0]["sim_s"] == pytest.approx(6.0)
    assert all(r["source"] == "metrics" for r in rows)
    old = skill_rows({"wall_time_s": 10.0}, TIMELINE)  # a run folder from before per-skill timing
    assert [r["source"] for r in old] == ["timeline", "timeline"] and old[0]["updates"] is None


def test_profile_of_a_run_folder_prints_both_tables(tmp_path: Path) -> None:
    (tmp_path / "metrics.json").write_text(json.dumps(METRICS))
    (tmp_path / "timeline.json").write_text(json.dumps(TIMELINE))
    out = bench(str(tmp_path), "--json", str(tmp_path / "p.json"))
    assert out.returncode == 0, out.stderr
    assert "tree ticks (py_trees)" in out.stdout and "DrawWithImpedance" in out.stdout
    rows = json.loads((tmp_path / "p.json").read_text())
    assert rows["process"] is None and rows["skills"][0]["skill"] == "DrawWithImpedance"


def test_profile_of_a_tree_runs_it_first(tmp_path: Path) -> None:
    """A short run of pick_place (1.5 s of sim time): the run's own phases and skills are timed."""
    out = bench("trees/pick_place.yaml", "--out", str(tmp_path / "run"), "--set", "run.max_sim_time=1.5s",
                "--json", str(tmp_path / "p.json"))
    assert out.returncode == 0, out.stderr
    rows = json.loads((tmp_path / "p.json").read_text())
    phases = {r["phase"]: r for r in rows["phases"]}
    assert phases["set-up"]["wall_s"] > 0 and phases["renders"]["wall_s"] > 0 and phases["report"]["wall_s"] > 0
    assert rows["process"]["wall_s"] > phases["run total (drawbot-exec's execute)"]["wall_s"]
    assert rows["skills"] and all(r["source"] == "metrics" and r["updates"] >= 1 for r in rows["skills"])


def test_a_missing_target_is_one_line_and_exit_2(tmp_path: Path) -> None:
    out = bench(str(tmp_path / "nothing"))
    assert out.returncode == 2 and "neither a run folder nor a tree file" in out.stderr
    out = bench(str(tmp_path))
    assert out.returncode == 2 and "no metrics.json" in out.stderr and "Traceback" not in out.stderr
