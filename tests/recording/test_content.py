"""The recording's pure parts, without a simulator: the scene record's file, the run folder's
snapshot texts, the ink's batches, the Panda's URDF visuals, and that a run without a
recording never imports rerun."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from drawbot.cli.rerun_log import recording_path
from drawbot.recording.content import (
    POSE_PERIOD_S,
    BeliefRecord,
    CameraModel,
    MeshPart,
    PoseTrack,
    RobotVisual,
    SceneGeometry,
    SceneRecord,
    pose7,
    thin_capture,
)
from drawbot.recording.folder import running_skill, snapshot_texts, strokes_from_rows
from drawbot.recording.urdf import load_mesh, urdf_visuals
from drawbot.recording.writer import ink_batches, vertex_normals

ROOT = Path(__file__).resolve().parents[2]


def _record() -> SceneRecord:
    tri = MeshPart(np.eye(3, dtype=np.float32), np.array([[0, 1, 2]], dtype=np.uint32), (0.1, 0.2, 0.3, 1.0))
    geometry = SceneGeometry(
        robot=(RobotVisual("panda_link1", "/nowhere/link1.obj", pose7([0, 0, 0.1], [0, 0, 0, 1]), (1, 1, 1),
                           (0.85, 0.85, 0.85, 1.0)),),
        pens={"red": tri}, pen_lengths={"red": 0.14}, target=tri,
        rack_boxes=np.ones((2, 2, 3)), rack_colour=(0.3, 0.3, 0.3, 1.0), T_world_rack=pose7([0.5, 0.3, 0], [0, 0, 0, 1]),
        table_box=np.ones((2, 3)), camera=CameraModel(pose7([1, 0, 1], [0, 0, 0, 1]), 500, 500, 320, 240, 640, 480))
    track = PoseTrack(["panda_link1"], ["red"])
    for k in range(3):
        track.append(0.5 + k * POSE_PERIOD_S, k, np.full((1, 7), k), 0.08, np.zeros(7), np.full((1, 7), -k),
                     np.ones(7))
    depth = np.full((4, 6), np.inf)
    depth[1, 2] = 0.5
    capture = thin_capture(1.0, 2, depth, np.random.default_rng(0).random((10, 3)), np.full((10, 3), 0.5))
    belief = BeliefRecord()
    belief.add(0.5, 0, "pen", pen="red", pose=[0, 0, 0, 0, 0, 0, 1])
    belief.add(0.6, 1, "target", pose=[0, 0, 0, 0, 0, 0, 1], cloud=belief.add_array(np.ones((5, 3))))
    return SceneRecord(geometry, track, [capture], belief)


def test_a_scene_record_reads_back_as_written(tmp_path: Path) -> None:
    record = _record()
    again = SceneRecord.load(record.save(tmp_path / "scene.npz"))
    for key, value in record.poses.arrays().items():
        np.testing.assert_array_equal(again.poses.arrays()[key], value, err_msg=key)
    assert again.poses.link_names == ["panda_link1"] and again.poses.pen_names == ["red"]
    assert again.geometry.robot[0].link == "panda_link1"
    np.testing.assert_array_equal(again.geometry.robot[0].T_link_visual, record.geometry.robot[0].T_link_visual)
    np.testing.assert_array_equal(again.geometry.pens["red"].faces, [[0, 1, 2]])
    np.testing.assert_array_equal(again.geometry.T_world_rack, record.geometry.T_world_rack)
    a, b = again.geometry.camera, record.geometry.camera
    np.testing.assert_array_equal(a.T_world_camera, b.T_world_camera)
    assert (a.fx, a.fy, a.cx, a.cy, a.width, a.height) == (b.fx, b.fy, b.cx, b.cy, b.width, b.height)
    assert again.belief.items == record.belief.items
    np.testing.assert_array_equal(again.belief.arrays["a0"], np.ones((5, 3)))
    np.testing.assert_array_equal(again.captures[0].depth_mm, record.captures[0].depth_mm)


def test_a_capture_is_thinned_in_mm_with_nothing_seen_as_zero() -> None:
    depth = np.full((5, 5), np.inf)
    depth[0, 0], depth[2, 2] = 0.4321, 0.7
    capture = thin_capture(0.0, 0, depth, np.zeros((40_000, 3)), np.zeros((40_000, 3)))
    assert capture.depth_mm.shape == (3, 3) and capture.depth_mm.dtype == np.uint16
    assert capture.depth_mm[0, 0] == 432 and capture.depth_mm[1, 1] == 700 and capture.depth_mm[0, 1] == 0
    assert len(capture.points) == 30_000


def test_snapshot_texts_come_back_as_the_recorder_wrote_them(tmp_path: Path) -> None:
    texts = ["root [o]\n    --> a [*]", "root [✓]\n    --> a [✓] -- done"]
    path = tmp_path / "snapshots.txt"
    path.write_text("".join(f"=== snapshot {i}  tick {5 * i + 1}  sim {0.1 * i:.3f} s  wall 0.010 s ===\n{t}\n"
                            for i, t in enumerate(texts)), encoding="utf-8")
    assert snapshot_texts(path) == dict(enumerate(texts))


def test_the_running_skill_is_the_last_running_leaf() -> None:
    nodes = [{"path": "r", "name": "r", "status": "RUNNING", "feedback": ""},
             {"path": "r/a", "name": "a", "status": "SUCCESS", "feedback": "done"},
             {"path": "r/b", "name": "b", "status": "RUNNING", "feedback": ""},
             {"path": "r/b/c", "name": "c", "status": "RUNNING", "feedback": "stroke 2"},
             {"path": "r/d", "name": "d", "status": "INVALID", "feedback": ""}]
    assert running_skill(nodes) == ("c", "stroke 2")
    assert running_skill([{**n, "status": "SUCCESS"} for n in nodes]) == ("-", "")


def test_plan_rows_become_strokes_in_metres() -> None:
    strokes = strokes_from_rows([[1, 2, 3], [4, 5, 6], [7, 8, 9]], [0, 0, 1])
    assert [len(s) for s in strokes] == [2, 1]
    np.testing.assert_allclose(strokes[1], [[0.007, 0.008, 0.009]])


def test_ink_is_shown_in_batches_of_one_pose_period() -> None:
    t = np.array([0.501, 0.52, 0.55, 0.551, 1.0])
    times, counts = ink_batches(t)
    np.testing.assert_allclose(times, [0.55, 0.6, 1.0])
    assert counts.tolist() == [3, 1, 1] and counts.sum() == len(t)


def test_vertex_normals_of_a_flat_square_point_up() -> None:
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=float)
    n = vertex_normals(v, np.array([[0, 1, 2], [0, 2, 3]]))
    np.testing.assert_allclose(n, [[0, 0, 1]] * 4)


def test_the_panda_urdf_visuals_and_meshes() -> None:
    pybullet_data = pytest.importorskip("pybullet_data")
    urdf = Path(pybullet_data.getDataPath()) / "franka_panda" / "panda.urdf"
    visuals = urdf_visuals(urdf)
    links = [v.link for v in visuals]
    assert links == [f"panda_link{i}" for i in range(8)] + ["panda_hand", "panda_leftfinger", "panda_rightfinger"]
    right = visuals[-1]
    np.testing.assert_allclose(abs(right.T_link_visual[5]), 1.0, atol=1e-9)  # turned 180 deg about z
    import trimesh

    for v in visuals[:2]:
        vertices, faces = load_mesh(v.file)
        reference = trimesh.load(v.file, force="mesh", process=False)
        assert len(faces) == len(reference.faces)
        np.testing.assert_allclose(np.sort(vertices[faces].reshape(-1, 3), axis=0),
                                   np.sort(np.asarray(reference.vertices)[reference.faces].reshape(-1, 3), axis=0),
                                   atol=1e-6)


def test_recording_paths() -> None:
    out = Path("/runs/a")
    assert recording_path(None, out) is None and recording_path(False, out) is None
    assert recording_path(True, out) == out / "run.rrd"
    assert recording_path("b.rrd", out) == out / "b.rrd"
    assert recording_path("/tmp/c.rrd", out) == Path("/tmp/c.rrd")


def test_the_tree_key_run_rerun_is_read() -> None:
    import skills  # noqa: F401  (registers the skills the tree names)
    from drawbot.bt.loader import load_tree_file
    from drawbot.bt.overrides import Override

    tree = ROOT / "trees" / "circle_cylinder.yaml"
    assert load_tree_file(tree).run.rerun is False
    assert load_tree_file(tree, (Override.parse("run.rerun=true"),)).run.rerun is True
    assert load_tree_file(tree, (Override.parse("run.rerun=mine.rrd"),)).run.rerun == "mine.rrd"


PROBE = r"""
import sys
import drawbot.cli.exec, drawbot.cli.runner, drawbot.cli.rerun_log, drawbot.recording.folder
import drawbot.recording.content, sim.plant, sim.camera, sim.scene_track
assert "rerun" not in sys.modules, "a run without --rerun must not import rerun"
print("ok")
"""


def test_a_run_without_a_recording_does_not_import_rerun() -> None:
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"
