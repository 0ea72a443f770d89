"""drawbot-bench sweep as a study: trees x grid values x seeds, kept rows, resume, time limits,
Ctrl-C, the Ray engine. The cases that run are pick_place failing at its first move (a goal
outside the joint limits), about 10 s each."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from drawbot.bench.study.cases import Case, GridAxis, build_cases, parse_grid, split_values
from drawbot.errors import ConfigError

ROOT = Path(__file__).resolve().parents[2]
HOME_Q = "tree.sequence.children[0].MoveToJoints.q"
#: Two goals outside the joint limits: each run fails at once, naming the joint.
GRID = f"{HOME_Q}=[9,0,0,0,0,0,0],[0,9,0,0,0,0,0]"


def bench(*args: str, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "drawbot.cli.bench", "sweep", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout)


def test_grid_values_split_at_the_commas_outside_brackets_braces_and_quotes() -> None:
    assert split_values("0mm,1mm, 2mm") == ["0mm", "1mm", "2mm"]
    assert split_values("[1mm,0mm,0mm],[2mm,0mm,0mm]") == ["[1mm,0mm,0mm]", "[2mm,0mm,0mm]"]
    assert split_values("{axial: 1mm, tilt: 2deg},{axial: 0mm}") == ["{axial: 1mm, tilt: 2deg}", "{axial: 0mm}"]
    assert split_values("'a,b',\"c,\\\"d\",[[1,2],[3]]") == ["'a,b'", '"c,\\"d"', "[[1,2],[3]]"]
    for bad, why in (("[1mm,2mm", "unclosed"), ("1mm]", "closes nothing"), ("1mm,,2mm", "empty value"),
                     ("'1mm", "unclosed '"), ("[1mm}", "closes nothing")):
        with pytest.raises(ConfigError, match=why):
            split_values(bad)


def test_cases_are_the_product_of_trees_grid_and_seeds_with_stable_identities() -> None:
    axes = parse_grid(["faults.grasp.axial=0mm,1mm,2mm", "faults.grasp.tilt=0deg,2deg"], ["run.steps_per_tick=24"])
    assert axes[0] == GridAxis("faults.grasp.axial", ("0mm", "1mm", "2mm"))
    cases = build_cases(["trees/a.yaml", "trees/b.yaml"], axes, [0, 1], ["run.steps_per_tick=24"])
    assert len(cases) == 2 * 3 * 2 * 2
    assert [c.seed for c in cases[:4]] == [0, 1, 0, 1]  # seeds vary fastest
    assert cases[0].all_overrides == ("run.steps_per_tick=24", "faults.grasp.axial=0mm", "faults.grasp.tilt=0deg")
    assert len({c.case_id for c in cases}) == len(cases)
    again = Case("trees/./a.yaml", (("faults.grasp.axial", "0mm"), ("faults.grasp.tilt", "0deg")), 0,
                 ("run.steps_per_tick=24",))
    assert again.case_id == cases[0].case_id
    assert again.case_id.startswith("a-") and again.case_id.endswith("-seed-000")
    assert Case(again.tree, again.point, 0).case_id != again.case_id  # the overrides are part of it
    assert Case(again.tree, again.point, 0, again.overrides, 2.0).case_id != again.case_id  # and the sim-time limit
    with pytest.raises(ConfigError, match="both --set and --grid"):
        parse_grid(["faults.grasp.axial=0mm,1mm"], ["faults.grasp.axial=2mm"])
    with pytest.raises(ConfigError, match="given twice"):
        parse_grid(["faults.grasp.axial=0mm", "faults.grasp.axial=1mm"], [])


def test_a_bad_grid_value_fails_the_study_at_once(tmp_path: Path) -> None:
    out = bench("trees/pick_place.yaml", "--grid", "faults.grasp.axail=0mm,1mm", "--out", str(tmp_path / "s"))
    assert out.returncode == 2, out.stderr
    assert out.stderr.count("\n") == 1 and "axail" in out.stderr and "Traceback" not in out.stderr
    assert not (tmp_path / "s" / "runs").exists()


def test_grid_rows_are_kept_and_resume_runs_nothing_twice(tmp_path: Path) -> None:
    study = tmp_path / "study"
    out = bench("trees/pick_place.yaml", "--seeds", "1", "--grid", GRID, "--out", str(study), "--quiet")
    assert out.returncode == 1, out.stderr  # both runs fail
    rows = json.loads((study / "sweep.json").read_text())
    assert [r[HOME_Q] for r in rows] == ["[9,0,0,0,0,0,0]", "[0,9,0,0,0,0,0]"]
    assert all(r["tree"] == "trees/pick_place.yaml" and r["seed"] == 0 and not r["success"] for r in rows)
    assert [r["reason"].split(":")[2].split("=")[0].strip() for r in rows] == ["joint 1", "joint 2"]
    for r in rows:
        assert set(r) >= {"case", "run", "timed_out", "exit", "coverage_min", "mean_dev_mm", "wall_s", "given_up"}
        assert (study / "cases" / f"{r['case']}.json").is_file()
        assert (study / r["run"] / "metrics.json").is_file()
    csv_lines = (study / "sweep.csv").read_text().splitlines()
    assert len(csv_lines) == 3 and HOME_Q in csv_lines[0]
    html = (study / "sweep.html").read_text()
    assert f'href="{rows[0]["run"]}/report.html"' in html

    stamps = [(study / r["run"] / "metrics.json").stat().st_mtime_ns for r in rows]
    again = bench("trees/pick_place.yaml", "--seeds", "1", "--grid", GRID, "--out", str(study), "--resume")
    assert again.returncode == 1, again.stderr
    assert "(0 run now, 2 kept from before)" in again.stdout
    assert json.loads((study / "sweep.json").read_text()) == rows
    assert [(study / r["run"] / "metrics.json").stat().st_mtime_ns for r in rows] == stamps  # not run again

    (study / "sweep.html").unlink()
    rebuilt = bench("--report", str(study))
    assert rebuilt.returncode == 0, rebuilt.stderr
    assert (study / "sweep.html").read_text() == html


def test_a_case_past_its_time_limit_is_a_row_and_the_study_goes_on(tmp_path: Path) -> None:
    out = bench("trees/pick_place.yaml", "--seeds", "2", "--case-timeout", "0.5", "--out", str(tmp_path), "--quiet")
    assert out.returncode == 1, out.stderr
    rows = json.loads((tmp_path / "sweep.json").read_text())
    assert [r["seed"] for r in rows] == [0, 1]
    for r in rows:
        assert r["timed_out"] and not r["success"]
        assert r["reason"] == "case timeout: killed after 0.5 s wall"
        assert r["exit"] != 0 and r["wall_s"] < 5


def test_ctrl_c_ends_the_running_cases_and_exits_130(tmp_path: Path) -> None:
    proc = subprocess.Popen([sys.executable, "-m", "drawbot.cli.bench", "sweep", "trees/pick_place.yaml", "--seeds",
                             "3", "--out", str(tmp_path), "--quiet"], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 60
    while not (tmp_path / "runs").is_dir() and time.monotonic() < deadline:
        time.sleep(0.2)
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=20)
    assert proc.returncode == 130, stderr
    assert "interrupted: 0 of 3 cases finished" in stderr
    assert json.loads((tmp_path / "sweep.json").read_text()) == []
    assert not list((tmp_path / "cases").glob("*.json"))


def test_without_ray_the_ray_engine_is_one_line(monkeypatch: pytest.MonkeyPatch) -> None:
    from drawbot.bench.study.engines import import_ray

    monkeypatch.setitem(sys.modules, "ray", None)
    with pytest.raises(ConfigError, match=r"--engine ray needs Ray, which is not installed: pip install"):
        import_ray()


def test_the_ray_engine_runs_a_four_case_study_on_a_local_cluster(tmp_path: Path) -> None:
    pytest.importorskip("ray")
    out = bench("trees/pick_place.yaml", "--seeds", "2", "--grid", GRID, "--engine", "ray", "--jobs", "2",
                "--ship-runs", "--out", str(tmp_path), "--quiet")
    assert out.returncode == 1, out.stderr
    assert "engine ray (started in" in out.stdout
    rows = json.loads((tmp_path / "sweep.json").read_text())
    assert [(r[HOME_Q], r["seed"]) for r in rows] == [("[9,0,0,0,0,0,0]", 0), ("[9,0,0,0,0,0,0]", 1),
                                                      ("[0,9,0,0,0,0,0]", 0), ("[0,9,0,0,0,0,0]", 1)]
    assert all("goal outside the joint limits" in r["reason"] and r["exit"] == 1 for r in rows)
    for r in rows:  # shipped back: the run's small files
        assert {p.name for p in (tmp_path / r["run"]).iterdir()} >= {"metrics.json", "report.html", "run.log"}
        assert (tmp_path / "cases" / f"{r['case']}.json").is_file()


def test_a_worker_that_does_not_see_the_study_folder_ships_the_run_back(tmp_path: Path,
                                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    from drawbot.bench.study.engines import RunSpec, ray_case, unpack_run

    monkeypatch.chdir(ROOT)
    case = Case("trees/pick_place.yaml", (), 0)
    spec = RunSpec.here(tmp_path / "study", 0.5, ship_runs=False)
    row, blob = ray_case(case, spec)  # the token matches: run in place, nothing shipped
    assert blob is None and row is not None and row["timed_out"]
    elsewhere = RunSpec(spec.out, spec.cwd, spec.project, 0.5, False, token="another machine's")
    row, blob = ray_case(Case("trees/pick_place.yaml", (), 1), elsewhere)
    assert blob is not None and row is not None and row["timed_out"]  # run in a folder of its own, shipped
    assert not (tmp_path / "study" / row["run"]).exists()
    unpack_run(blob, tmp_path / "study" / row["run"])
    assert (tmp_path / "study" / row["run"]).is_dir()
