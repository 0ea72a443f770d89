"""CalibrateCamera ticked inside a small tree in a real DIRECT world.

The plant's camera is miscalibrated by a known error (faults.camera); the skill shows the
hand to the camera, estimates the error and corrects the camera's pose. The corrected pose
is checked against the plant's true camera pose (which the skill never reads), later
captures against the table's known height, and a right camera is left alone.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import py_trees
import pytest
from skilltest import Scripted, Status, blackboard, context, tick_tree

from drawbot.config.scene import CameraFault, FaultsConfig, GraspFault, SceneConfig
from drawbot.geometry import Pose
from sim.evaluate import camera_pose_error
from sim.session import Session
from skills import keys
from skills.calibrate import CalibrateCamera, CalibrateCameraParams

FAULT = CameraFault(offset=(0.002, 0.001, 0.0), rotation=tuple(np.radians([0.3, 0.3, 0.0]).tolist()))


def _session(camera: CameraFault) -> Iterator[Session]:
    s = Session(SceneConfig(), FaultsConfig(grasp=GraspFault(axial=0.0, tilt=0.0), camera=camera), seed=3)
    yield s
    s.close()


@pytest.fixture(scope="module")
def faulty() -> Iterator[Session]:
    yield from _session(FAULT)


@pytest.fixture(scope="module")
def right() -> Iterator[Session]:
    yield from _session(CameraFault())


def _calibrate(session: Session) -> tuple[CalibrateCamera, list[dict[str, Status]]]:
    skill = CalibrateCamera("calibrate", CalibrateCameraParams())
    root = py_trees.composites.Sequence("seq", memory=True, children=[
        Scripted("before", [Status.SUCCESS]), skill, Scripted("after", [Status.SUCCESS])])
    return skill, tick_tree(root, context(session))


def _table_heights(session: Session) -> list[float]:
    """Median height [m] of the table's points in the capture at both ends of the image (world
    x 0.12-0.22 m and 0.78-0.88 m, y -0.30 to -0.20 m: bare table)."""
    pts = session.camera.capture().points
    out = []
    for x0 in (0.12, 0.78):
        box = (pts[:, 0] > x0) & (pts[:, 0] < x0 + 0.1) & (pts[:, 1] > -0.30) & (pts[:, 1] < -0.20)
        out.append(float(np.median(pts[box & (np.abs(pts[:, 2]) < 0.01), 2])))
    return out


def test_a_miscalibrated_camera_is_corrected(faulty: Session) -> None:
    before = _table_heights(faulty)
    assert max(abs(z) for z in before) > 0.001  # the fault puts the table a millimetre or more off
    q_start = faulty.robot.joint_positions()
    skill, history = _calibrate(faulty)
    statuses = [h["calibrate"] for h in history]
    assert statuses[-1] == Status.SUCCESS and set(statuses[:-1]) == {Status.RUNNING}
    assert len(statuses) > 50  # moves: RUNNING over many ticks
    assert history[-1]["after"] == Status.SUCCESS
    assert "camera corrected by" in skill.feedback_message and "6 views" in skill.feedback_message
    entry = blackboard(keys.CALIBRATION)
    assert isinstance(entry, dict) and entry["applied"] and entry["views"] == 6 and entry["reason"] == ""
    assert all(n >= 1000 for n in entry["points"])
    assert min(entry["rms_before_mm"]) > 1.0 and max(entry["rms_after_mm"]) < 0.6  # noise: 0.5 mm
    # Ground truth: the camera pose in use now is within 0.3 mm and 0.05 deg of the true one.
    err = camera_pose_error(faulty.plant, faulty.camera.T_world_camera)
    assert err["error_mm"] < 0.3 and err["error_deg"] < 0.05, err
    assert entry["offset_mm_norm"] == pytest.approx(np.hypot(2.0, 1.0), abs=0.3)
    assert entry["rotation_deg_norm"] == pytest.approx(np.hypot(0.3, 0.3), abs=0.05)
    total = Pose(*entry["T_camera_correction_total"])
    assert total.distance_to(faulty.camera.correction) < 1e-12  # the first correction: all of it
    assert np.max(np.abs(faulty.robot.joint_positions() - q_start)) < 0.01  # back where it started
    # Every later capture is back-projected with the corrected pose: the table is at z = 0.
    assert max(abs(z) for z in _table_heights(faulty)) < 1e-4


def test_a_camera_centimetres_and_degrees_off_is_corrected() -> None:
    """37 mm and 4.6 deg off, past the narrow fit's capture: the wide search finds it, and the
    camera in use is within 0.3 mm and 0.05 deg of the true one (plant ground truth)."""
    far = CameraFault(offset=(0.03, -0.02, 0.01), rotation=tuple(np.radians([-2.0, 4.0, 1.0]).tolist()))
    for session in _session(far):
        skill, history = _calibrate(session)
        statuses = [h["calibrate"] for h in history]
        assert statuses[-1] == Status.SUCCESS and set(statuses[:-1]) == {Status.RUNNING}
        entry = blackboard(keys.CALIBRATION)
        assert isinstance(entry, dict) and entry["applied"] and entry["reason"] == ""
        assert min(entry["rms_before_mm"]) > 10.0 and max(entry["rms_after_mm"]) < 0.6
        err = camera_pose_error(session.plant, session.camera.T_world_camera)
        assert err["error_mm"] < 0.3 and err["error_deg"] < 0.05, err
        assert max(abs(z) for z in _table_heights(session)) < 1e-4


def test_a_right_camera_is_left_alone(right: Session) -> None:
    skill, history = _calibrate(right)
    assert history[-1]["calibrate"] == Status.SUCCESS and history[-1]["after"] == Status.SUCCESS
    entry = blackboard(keys.CALIBRATION)
    assert isinstance(entry, dict) and entry["applied"]
    assert entry["offset_mm_norm"] < 0.3 and entry["rotation_deg_norm"] < 0.05
    err = camera_pose_error(right.plant, right.camera.T_world_camera)
    assert err["error_mm"] < 0.3 and err["error_deg"] < 0.05, err
    assert entry["rms_after_mm"] == pytest.approx(entry["rms_before_mm"], abs=0.02)


def test_a_held_pen_is_refused(right: Session) -> None:
    belief = right.belief
    belief.attach("red", belief.hand_tcp().inverse())
    try:
        skill, history = _calibrate(right)
    finally:
        belief.detach(belief.slot_pose("red"))
    assert [h["calibrate"] for h in history] == [Status.FAILURE]
    assert "holding 'red'" in skill.feedback_message
    assert blackboard(keys.CALIBRATION) is None
