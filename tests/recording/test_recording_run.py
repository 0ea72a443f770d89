"""A run recorded with ``drawbot-exec --rerun``, read back with Rerun's own tools: the file
verifies, holds the entities a user looks for, spans the run's sim time and carries every
ink point of ``ink.json``; ``drawbot-bench rerun`` makes the same recording from the folder.

One run of trees/circle_cylinder.yaml serves every test of this module.
"""

from __future__ import annotations

import fcntl
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from drawbot.recording.readback import RecordingSummary, rerun_cli, summarise, verify

ROOT = Path(__file__).resolve().parents[2]
MAX_FILE_BYTES = 50e6
#: Entities every drawing run's recording holds (the tree draws with the black pen).
EXPECTED = [
    "world/robot/panda_link0", "world/robot/panda_link4", "world/robot/panda_hand",
    "world/robot/panda_leftfinger", "world/robot/panda_link4/visual_0", "world/robot/tcp",
    "world/table", "world/rack", "world/pens/black", "world/pens/red", "world/target", "world/camera",
    "world/camera/depth", "belief/pens/black", "belief/target", "belief/plans/black", "belief/transfers",
    "truth/pens/black", "truth/target", "ink", "ink/black", "ink/plan/black", "plots/black/force",
    "plots/black/depth", "plots/black/deviation", "plots/black/band_low", "plots/black/band_high",
    "plots/gripper/opening", "events", "tree/status", "tree/skill",
]


def _run(*args: str, module: str = "drawbot.cli.exec", timeout: float = 900) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", module, *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory, request: pytest.FixtureRequest) -> Path:
    """The recorded run, made once per test session: pytest-xdist's workers share it (the first
    makes it under a lock, in the session's folder that all workers' folders are in)."""
    base = tmp_path_factory.getbasetemp()
    if hasattr(request.config, "workerinput"):
        base = base.parent
    run = base / "recorded_circle_cylinder"
    with (base / "recorded_circle_cylinder.lock").open("w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not (run / "metrics.json").is_file():
            out = _run("trees/circle_cylinder.yaml", "--out", str(run), "--quiet", "--no-svg", "--rerun",
                       "--overwrite")
            assert out.returncode == 0, out.stderr
    return run


@pytest.fixture(scope="module")
def live(recorded: Path) -> RecordingSummary:
    return summarise(recorded / "run.rrd")


def test_the_recording_verifies_and_stays_small(recorded: Path) -> None:
    path = recorded / "run.rrd"
    assert 0 < path.stat().st_size < MAX_FILE_BYTES
    result = verify(path)
    assert result.returncode == 0, result.stdout + result.stderr
    metrics = json.loads((recorded / "metrics.json").read_text())
    assert metrics["recording"]["file"] == str(path)
    assert metrics["recording"]["pose_rows"] > 100
    assert (recorded / "scene.npz").is_file()


def test_rrd_print_lists_the_entity_paths(recorded: Path) -> None:
    cli = rerun_cli()
    assert cli is not None
    from drawbot.recording.readback import no_analytics_env

    out = subprocess.run([cli, "rrd", "print", str(recorded / "run.rrd")], capture_output=True, text=True,
                         timeout=120, env=no_analytics_env())
    assert out.returncode == 0, out.stderr
    for entity in ("/world/robot/panda_hand", "/ink/black", "/tree/status", "/belief/plans/black"):
        assert entity in out.stdout


def test_the_entities_a_user_looks_for(live: RecordingSummary) -> None:
    missing = [e for e in EXPECTED if e not in live.entities]
    assert not missing, f"not in the recording: {missing}"
    # the arm moved: one pose row per 0.05 s while it moves, a row only where a link moved
    assert live.entities["world/robot/panda_link4"].rows > 200
    assert live.entities["world/robot/panda_link0"].rows == 1  # the base never moves
    assert live.entities["world/pens/red"].rows == 1  # nor does a pen left in the rack
    assert live.entities["world/robot/panda_link4/visual_0"].instances["Mesh3D:vertex_positions"] > 1000


def test_the_timeline_spans_the_run(recorded: Path, live: RecordingSummary) -> None:
    sim_time = json.loads((recorded / "metrics.json").read_text())["sim_time_s"]
    lo, hi = live.timelines["sim_time"]
    assert lo <= 0.6  # the plant settles for 0.5 s before the first tick
    assert abs(hi - sim_time) < 0.06
    ticks = json.loads((recorded / "metrics.json").read_text())["ticks"]
    assert live.timelines["tick"][1] >= ticks - 1


def test_every_ink_point_and_sample_is_there(recorded: Path, live: RecordingSummary) -> None:
    ink = json.loads((recorded / "ink.json").read_text())["pens"]
    assert len(ink["black"]["points_obj_m"]) > 500
    for pen, trace in ink.items():
        count = live.entities[f"ink/{pen}"].instances.get("Points3D:positions", 0) if trace["points_obj_m"] else 0
        assert count == len(trace["points_obj_m"]), pen
    samples = json.loads((recorded / "samples.json").read_text())["draw"]
    assert live.entities["plots/black/force"].rows == len([r for r in samples if r["pen"] == "black"])
    timeline = json.loads((recorded / "timeline.json").read_text())
    assert live.entities["tree/status"].rows == len(timeline["snapshots"])


def test_a_recording_of_the_folder_equals_the_live_one(recorded: Path, live: RecordingSummary,
                                                        tmp_path: Path) -> None:
    out = _run("rerun", str(recorded), "--out", str(tmp_path / "again.rrd"), module="drawbot.cli.bench")
    assert out.returncode == 0, out.stderr
    assert "robot, camera and belief from scene.npz" in out.stdout
    again = summarise(tmp_path / "again.rrd")
    assert sorted(again.entities) == sorted(live.entities)
    for entity, row in live.entities.items():
        other = again.entities[entity]
        assert (other.rows, other.static_rows, other.instances) == (row.rows, row.static_rows, row.instances), entity
    assert again.timelines == live.timelines


def test_a_folder_without_scene_npz_gives_what_it_holds(recorded: Path, tmp_path: Path) -> None:
    bare = tmp_path / "bare"
    shutil.copytree(recorded, bare, ignore=shutil.ignore_patterns("scene.npz", "*.rrd", "*.png"))
    out = _run("rerun", str(bare), module="drawbot.cli.bench")
    assert out.returncode == 0, out.stderr
    assert "no scene.npz" in out.stdout
    summary = summarise(bare / "run.rrd")
    assert {"tree/status", "ink/black", "plots/black/force", "events"} <= set(summary.entities)
    assert not any(e.startswith(("world/", "belief/", "truth/")) for e in summary.entities)
