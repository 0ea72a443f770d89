"""drawbot-exec as a user meets it: exit statuses, one-line errors, run folders."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
# Every runnable tree, the ablation arms included (trees/common holds include-only files).
TREES = sorted(t for t in (ROOT / "trees").rglob("*.yaml") if t.parent.name != "common")


def exec_(*args: str, cwd: Path = ROOT, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "drawbot.cli.exec", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("tree", TREES, ids=[str(t.relative_to(ROOT / "trees")) for t in TREES])
def test_every_tree_passes_check(tree: Path) -> None:
    out = exec_("--check", str(tree.relative_to(ROOT)))
    assert out.returncode == 0, out.stderr
    assert "OK" in out.stdout


@pytest.fixture
def trees_copy(tmp_path: Path) -> Path:
    shutil.copytree(ROOT / "trees", tmp_path / "trees")
    return tmp_path


def _one_line(stderr: str) -> str:
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert len(lines) == 1, stderr
    return lines[0]


def test_misspelled_skill_names_file_line_and_nearest_skill(trees_copy: Path) -> None:
    cycle = trees_copy / "trees" / "common" / "pen_cycle.yaml"
    text = cycle.read_text()
    line_no = next(i for i, line in enumerate(text.splitlines(), 1) if "Pick:" in line)
    cycle.write_text(text.replace("Pick:", "Pikc:"))
    out = exec_("--check", "trees/pick_place.yaml", cwd=trees_copy)
    assert out.returncode == 2
    line = _one_line(out.stderr)
    assert f"trees/common/pen_cycle.yaml:{line_no}:" in line
    assert "did you mean 'Pick'" in line
    assert "Traceback" not in out.stderr


def test_misspelled_skill_in_the_main_file(trees_copy: Path) -> None:
    tree = trees_copy / "trees" / "pick_place.yaml"
    text = tree.read_text()
    line_no = next(i for i, line in enumerate(text.splitlines(), 1) if "MoveToJoints" in line)
    tree.write_text(text.replace("MoveToJoints", "MoveToJoint", 1))
    out = exec_("--check", "trees/pick_place.yaml", cwd=trees_copy)
    assert out.returncode == 2
    line = _one_line(out.stderr)
    assert line.startswith(f"drawbot-exec: trees/pick_place.yaml:{line_no}:")
    assert "tree.sequence.children[0]" in line and "did you mean 'MoveToJoints'" in line


def test_bad_unit_and_missing_file_are_one_line_errors(trees_copy: Path) -> None:
    tree = trees_copy / "trees" / "pick_place.yaml"
    tree.write_text(tree.read_text().replace("axial: 2mm", "axial: 2 parsecs"))
    out = exec_("--check", "trees/pick_place.yaml", cwd=trees_copy)
    assert out.returncode == 2
    line = _one_line(out.stderr)
    assert "faults.grasp.axial" in line and "parsecs" in line
    out = exec_("--check", "trees/nothing_here.yaml", cwd=trees_copy)
    assert out.returncode == 2
    assert "nothing_here.yaml" in _one_line(out.stderr)


def test_render_writes_text_and_svg_without_simulating(tmp_path: Path) -> None:
    out = exec_("--render", "trees/pick_place.yaml", "--out", str(tmp_path / "r"))
    assert out.returncode == 0, out.stderr
    txt = (tmp_path / "r" / "pick_place.txt").read_text()
    assert "Pick" in txt and "PlacePen" in txt and "ShowToCamera" in txt
    if shutil.which("dot"):
        assert (tmp_path / "r" / "pick_place.svg").read_text().lstrip().startswith(("<?xml", "<svg"))


def test_running_out_of_sim_time_exits_1(tmp_path: Path) -> None:
    out = exec_("trees/pick_place.yaml", "--out", str(tmp_path / "run"), "--max-sim-time", "1.5",
                "--quiet", "--no-svg")
    assert out.returncode == 1, out.stderr
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["status"] == "TIMEOUT" and metrics["success"] is False
    assert "sim-time limit" in metrics["failure_reason"]


def test_pick_place_end_to_end(tmp_path: Path) -> None:
    """Every pen is picked, shown to the camera and returned: ground truth within 5 mm and 5 deg."""
    run = tmp_path / "run"
    out = exec_("trees/pick_place.yaml", "--out", str(run), "--quiet", "--seed", "1")
    assert out.returncode == 0, out.stdout + out.stderr
    for name in ("snapshots.txt", "timeline.json", "metrics.json", "run.log", "final_front.png",
                 "final_side.png", "report.html"):
        assert (run / name).is_file(), name
    svgs = list((run / "snapshots").glob("*.svg"))
    timeline = json.loads((run / "timeline.json").read_text())
    snaps = timeline["snapshots"]
    assert len(snaps) >= 10
    if shutil.which("dot"):
        assert len(svgs) == len(snaps)
    ticks = [s["tick"] for s in snaps]
    assert ticks == sorted(ticks) and len(set(ticks)) == len(ticks)
    times = [s["sim_time"] for s in snaps]
    assert times == sorted(times) and times[-1] > 10.0
    assert all({"name", "status", "feedback", "path"} <= set(n) for n in snaps[-1]["nodes"])
    writes = [w for s in snaps for w in s["blackboard"]]
    assert any(w["key"] == "/held_pen" for w in writes)
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["success"] is True and metrics["drawing"] is False and metrics["layers"] == []
    assert [p["pen"] for p in metrics["pens"]] == ["red", "green", "blue", "black"]
    for pen in metrics["pens"]:
        assert pen["picks"] >= 1
        assert pen["slot_pos_err_mm"] <= 5.0 and pen["tilt_deg"] <= 5.0, pen
        assert not pen["held"]
        assert pen["inspection_points"] and pen["inspection_points"] >= 150
    assert "SUCCESS" in out.stdout


def test_same_seed_same_run(tmp_path: Path) -> None:
    """Two runs with one seed give the same snapshots and the same ground truth."""
    results = []
    for k in range(2):
        run = tmp_path / f"run{k}"
        out = exec_("trees/pick_place.yaml", "--out", str(run), "--max-sim-time", "7", "--quiet",
                    "--no-svg", "--seed", "4")
        assert out.returncode == 1  # the sim-time limit ends it before the task is done
        timeline = json.loads((run / "timeline.json").read_text())
        metrics = json.loads((run / "metrics.json").read_text())
        snaps = [(s["tick"], round(s["sim_time"], 6), [(n["name"], n["status"], n["feedback"]) for n in s["nodes"]])
                 for s in timeline["snapshots"]]
        results.append((snaps, metrics["pens"], metrics["sim_time_s"]))
    assert results[0] == results[1]


def test_metrics_record_the_target_mesh_and_its_repairs(trees_copy: Path) -> None:
    """A mesh file target (the cylinder with inverted normals, in mm): metrics.json says what
    it is and what loading repaired; the run itself is cut short."""
    import trimesh

    cylinder = trimesh.creation.cylinder(radius=40.0, height=100.0, sections=64)
    cylinder.invert()
    cylinder.export(trees_copy / "trees" / "cylinder_mm.ply")
    tree = trees_copy / "trees" / "pick_place.yaml"
    tree.write_text(tree.read_text().replace(
        "target: {shape: cylinder, radius: 40mm, height: 100mm,", "target: {shape: mesh, mesh: cylinder_mm.ply, units: mm,"))
    out = exec_(str(tree), "--out", str(trees_copy / "run"), "--max-sim-time", "0.5", "--quiet", "--no-svg",
                cwd=trees_copy)
    assert out.returncode == 1, out.stderr
    target = json.loads((trees_copy / "run" / "metrics.json").read_text())["target"]
    assert target["shape"] == "mesh" and target["file"] == str(trees_copy / "trees" / "cylinder_mm.ply")
    assert target["faces"] == 256 and target["watertight"] is True and target["open_edges"] == 0
    assert target["extents_mm"] == pytest.approx([80.0, 80.0, 100.0], abs=0.01)
    assert target["units"] == "mm" and target["scale"] == 1.0 and target["rpy_deg"] == [0.0, 0.0, 0.0]
    assert target["repairs"] == ["turned outward the 256 faces of closed parts whose normals pointed in"]


def test_circle_on_the_cylinder_end_to_end(tmp_path: Path) -> None:
    """One pen draws a circle on the cylinder; coverage from the plant's ground truth."""
    run = tmp_path / "run"
    out = exec_("trees/circle_cylinder.yaml", "--out", str(run), "--quiet", "--no-svg",
                "--set", "run.max_sim_time=190s")  # the tree's 200 s, overridden: recorded in metrics
    assert out.returncode == 0, out.stdout + out.stderr
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["overrides"] == [{"key": "run.max_sim_time", "value": "190s"}]
    assert metrics["drawing"] is True and metrics["success"] is True
    (layer,) = metrics["layers"]
    assert layer["pen"] == "black"
    assert metrics["pen_assignment"] == [{"layer": "circle", "colour": "#000000", "pen": "black", "how": "listed"}]
    assert metrics["warnings"] == []  # a clean tree warns of nothing
    assert "pens: circle (#000000) -> black (listed)" in out.stdout
    assert layer["coverage"] >= 0.98 and layer["mean_dev_mm"] <= 0.5, layer
    assert layer["force_in_band"] >= 0.95 and layer["spurious_mm"] < 2.0, layer
    for name in ("final_drawing_left.png", "final_drawing_right.png", "ink.json", "ink.ply"):
        assert (run / name).is_file(), name
    ink = json.loads((run / "ink.json").read_text())
    assert len(ink["pens"]["black"]["points_obj_m"]) == layer["ink_points"] > 100
    # The time split: computation before motion vs the plant moving, per pen; the parts
    # and the run's overhead add up to the wall time.
    timing = metrics["timing"]
    assert timing["by_pen"]["black"]["planning_s"] > 0 and timing["by_pen"]["black"]["executing_s"] > 0
    parts = timing["planning_s"] + timing["executing_s"] + timing["overhead_s"]
    assert abs(parts - timing["total_s"]) < 0.05 and timing["total_s"] <= metrics["wall_time_s"] + 0.01
    assert "time: planning" in out.stdout and "plant while drawing" in out.stdout


def test_a_bad_option_value_is_one_line() -> None:
    out = exec_("trees/pick_place.yaml", "--seed", "abc")
    assert out.returncode == 2
    line = _one_line(out.stderr)
    assert "--seed" in line and "abc" in line and "drawbot-exec --help" in line


def test_out_at_a_non_empty_folder_is_refused_unless_overwrite_and_a_run(tmp_path: Path) -> None:
    run = tmp_path / "run"
    run.mkdir()
    (run / "notes.txt").write_text("mine")
    out = exec_("trees/pick_place.yaml", "--out", str(run), "--max-sim-time", "0.5", "--quiet", "--no-svg")
    assert out.returncode == 2 and "not empty" in _one_line(out.stderr) and "--overwrite" in out.stderr
    out = exec_("trees/pick_place.yaml", "--out", str(run), "--overwrite", "--max-sim-time", "0.5", "--quiet")
    assert out.returncode == 2 and "holds no run" in _one_line(out.stderr)
    assert (run / "notes.txt").read_text() == "mine"  # never cleared: not a run folder
    (run / "notes.txt").unlink()
    (run / "snapshots").mkdir()
    (run / "snapshots" / "9999_tick9999.svg").write_text("<svg/>")  # an earlier run's snapshot
    (run / "run.log").write_text("an earlier run")
    out = exec_("trees/pick_place.yaml", "--out", str(run), "--overwrite", "--max-sim-time", "0.5", "--quiet")
    assert out.returncode == 1, out.stderr  # the sim-time limit
    assert not (run / "snapshots" / "9999_tick9999.svg").exists()
    assert (run / "metrics.json").is_file()


@pytest.mark.parametrize(("signal_name", "status"), [("SIGINT", 130), ("SIGTERM", 143)])
def test_a_signal_stops_the_run_cleanly_with_its_folder(tmp_path: Path, signal_name: str, status: int) -> None:
    import signal
    import time

    run = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "drawbot.cli.exec", "trees/circle_cylinder.yaml", "--out", str(run),
                             "--quiet", "--no-svg"], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not (run / "start_side.png").is_file() and time.monotonic() < deadline:  # the tick loop begins
        time.sleep(0.1)
    time.sleep(1.0)
    proc.send_signal(getattr(signal, signal_name))
    sent = time.monotonic()
    _, stderr = proc.communicate(timeout=60)
    stopped_s = time.monotonic() - sent
    assert proc.returncode == status, stderr
    assert "Traceback" not in stderr
    assert f"interrupted by {signal_name}" in _one_line(stderr)
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["status"] == "interrupted" and metrics["success"] is False
    assert metrics["interrupted_by"] == signal_name
    assert metrics["failure_reason"].startswith(f"interrupted by {signal_name}")
    assert (run / "report.html").is_file() and (run / "timeline.json").is_file()
    assert stopped_s < 30, stopped_s  # a bound on hanging, not a timing claim
