"""DetectScene ticked inside small trees in a real DIRECT world.

Pens and the target are estimated from one capture; the estimates are checked
against the plant's ground truth (which the skill never reads), and the faults
of the issue — a missing pen, an occluded pen, two pens touching — give a
FAILURE naming the pen (or a SUCCESS that skips it, when asked to).
"""

from __future__ import annotations

import numpy as np
import py_trees
import pytest
from scipy.spatial.transform import Rotation
from skilltest import Scripted, Status, blackboard, context, tick_tree

from drawbot.geometry import Pose
from drawbot.perception.register import axis_angle_between
from sim.session import Session
from skills import keys
from skills.detect import DetectScene, DetectSceneParams

SESSION_ARGS = dict(seed=4)



def _tree(params: DetectSceneParams) -> tuple[py_trees.behaviour.Behaviour, DetectScene]:
    before = Scripted("before", [Status.SUCCESS])
    detect = DetectScene("detect", params)
    after = Scripted("after", [Status.SUCCESS])
    return py_trees.composites.Sequence(
        "seq", memory=True, children=[before, detect, after]
    ), detect


def _move_pen(session: Session, pen: str, T: Pose) -> None:
    plant = session.plant
    plant.set_pen_pose(pen, T)


def _restore(session: Session) -> None:
    for i, spec in enumerate(session.scene.pens):
        _move_pen(session, spec.name, session.plant.rack.slot_poses[i])


def test_detects_every_pen_and_the_target_within_tolerance(session: Session) -> None:
    root, detect = _tree(DetectSceneParams())
    history = tick_tree(root, context(session))
    # tick 1: capture (RUNNING), tick 2: pens, tick 3: target and SUCCESS, then the next leaf.
    assert [h["detect"] for h in history] == [Status.RUNNING, Status.RUNNING, Status.SUCCESS]
    assert history[-1]["after"] == Status.SUCCESS and root.status == Status.SUCCESS
    pens = blackboard(keys.PENS)
    assert isinstance(pens, dict) and sorted(pens) == sorted(p.name for p in session.scene.pens)
    for name, entry in pens.items():
        T_est = Pose(*entry["T_world_pen"])
        T_true = session.plant.true_pen_pose(name)
        assert T_est.distance_to(T_true) < 1e-3, name  # the apex within 1 mm
        assert axis_angle_between(T_est, T_true) < np.radians(1.0), name
        assert entry["fitness"] > 0.8 and entry["slot"] == [
            p.name for p in session.scene.pens
        ].index(name)
        assert session.belief.pen_estimates[name].distance_to(T_est) < 1e-9
    target = blackboard(keys.TARGET)
    assert isinstance(target, dict) and target["kind"] == "mesh"
    T_target = Pose(*target["T_world_object"])
    T_true = session.plant.T_world_target
    assert T_target.distance_to(T_true) < 2e-3
    assert target["yaw_observable"] is False  # a cylinder's yaw is not a measurement
    assert target["yaw_bound_deg"] is None or target["yaw_bound_deg"] > 5.0
    assert session.belief.target_pose().distance_to(T_target) < 1e-9
    assert blackboard(keys.PERCEPTION_FAILURES) == {}


def test_a_missing_pen_fails_naming_it_unless_missing_pens_are_allowed(session: Session) -> None:
    _move_pen(session, "green", Pose((1.0, 0.45, 0.2)))  # off the rack, on the table's far corner
    try:
        root, detect = _tree(DetectSceneParams(target=False))
        history = tick_tree(root, context(session))
        assert history[-1]["detect"] == Status.FAILURE and root.status == Status.FAILURE
        assert "pen 'green' in slot 1: missing" in detect.feedback_message
        assert "green" in blackboard(keys.PERCEPTION_FAILURES)  # type: ignore[operator]
        assert sorted(blackboard(keys.PENS)) == ["black", "blue", "red"]  # type: ignore[arg-type]
        py_trees.blackboard.Blackboard.clear()
        root, detect = _tree(DetectSceneParams(target=False, allow_missing=True))
        history = tick_tree(root, context(session))
        assert history[-1]["detect"] == Status.SUCCESS and history[-1]["after"] == Status.SUCCESS
        assert "1 skipped" in detect.feedback_message
    finally:
        _restore(session)


def test_a_pen_hidden_by_the_hand_is_reported_occluded(session: Session) -> None:
    # The hand hangs in the camera's view of the red pen, at z = 0.3 m.
    eye = session.camera.T_world_camera.position
    red_mid = session.plant.rack.slot_poses[0].apply([0.0, 0.0, 0.11])
    over = red_mid + (0.3 - red_mid[2]) / (eye[2] - red_mid[2]) * (eye - red_mid)
    down = Rotation.from_euler("x", 180, degrees=True).as_quat()
    q_home = session.plant.panda.q()
    session.plant.panda.set_q(session.belief.ik(Pose(over, down), q_home))
    try:
        root, detect = _tree(DetectSceneParams(pens=("red",), target=False))
        history = tick_tree(root, context(session))
        assert history[-1]["detect"] == Status.FAILURE
        assert "pen 'red' in slot 0: occluded" in detect.feedback_message
        assert list(blackboard(keys.PERCEPTION_FAILURES)) == ["red"]  # type: ignore[arg-type]
    finally:
        session.plant.panda.set_q(q_home)


def test_two_touching_pens_fail_with_both_named(session: Session) -> None:
    # The blue pen lies on the sleeves along the row, against the standing green pen.
    rack = session.plant.rack
    blue, green = rack.slot_poses[2], rack.slot_poses[1]
    row = (green.position - blue.position) / np.linalg.norm(green.position - blue.position)
    side = np.cross([0.0, 0.0, 1.0], row)
    spec = session.plant.pen_specs["blue"]
    centre = 0.5 * (blue.position + green.position) + side * (spec.cap_radius + 0.0075)
    centre[2] = rack.seat_top + rack.spec.depth + spec.cap_radius
    x = np.cross(side, row)
    M = np.eye(4)
    M[:3, :3] = np.column_stack([x, np.cross(row, x), row])
    M[:3, 3] = centre - row * 0.5 * spec.length
    _move_pen(session, "blue", Pose.from_matrix(M))
    try:
        root, detect = _tree(DetectSceneParams(target=False))
        history = tick_tree(root, context(session))
        assert history[-1]["detect"] == Status.FAILURE
        failures = blackboard(keys.PERCEPTION_FAILURES)
        assert isinstance(failures, dict) and sorted(failures) == ["blue", "green"], failures
        assert "pens 'green' and 'blue' touch" in failures["blue"]
        assert sorted(blackboard(keys.PENS)) == ["black", "red"]  # type: ignore[arg-type]
    finally:
        _restore(session)


def test_a_target_outside_the_view_fails_naming_the_target_area(session: Session) -> None:
    import pybullet as p

    plant = session.plant
    T = plant.target.T_world_object
    p.resetBasePositionAndOrientation(
        plant.target.body_id, [3.0, 3.0, 0.0], [0, 0, 0, 1], physicsClientId=plant.client
    )
    try:
        root, detect = _tree(DetectSceneParams(pens=("red",)))
        history = tick_tree(root, context(session))
        assert history[-1]["detect"] == Status.FAILURE
        assert detect.feedback_message.startswith(
            "target area (within 250 mm of (0.550, -0.120) m): no object seen"
        )
        assert "outside the camera's view" in detect.feedback_message
        assert list(blackboard(keys.PENS)) == ["red"]  # type: ignore[arg-type]
    finally:
        p.resetBasePositionAndOrientation(
            plant.target.body_id, *T.as_tuple(), physicsClientId=plant.client
        )


def test_a_point_cloud_target_is_cropped_and_reconstructed(session: Session) -> None:
    root, detect = _tree(DetectSceneParams(pens=("red",), target_model="cloud"))
    history = tick_tree(root, context(session))
    assert history[-1]["detect"] == Status.SUCCESS
    target = blackboard(keys.TARGET)
    assert isinstance(target, dict) and target["kind"] == "cloud"
    pts = target["cloud"]
    spec = session.scene.target
    T_true = session.plant.T_world_target
    local = T_true.inverse().apply(pts)
    radial = np.linalg.norm(local[:, :2], axis=1)
    # The crop lies on the cylinder (side or top) within 2 mm = 4 sigma of the depth noise
    # (so a few in ten thousand may fall outside): no table, no rack.
    on_side = np.abs(radial - spec.radius) < 2e-3
    on_top = (np.abs(local[:, 2] - spec.height) < 2e-3) & (radial < spec.radius + 2e-3)
    assert np.mean(on_side | on_top) > 0.999 and len(pts) > 1000
    surface = target["surface"]
    lo, hi = surface.bounds_m
    assert hi[2] == pytest.approx(spec.height, abs=2e-3)
    # The belief now plans against the scan: its target is the reconstructed mesh, while the
    # strokes are mapped on the scan's own smooth surface.
    belief_target = session.belief.target
    assert belief_target.mesh.vertices.shape == target["mesh"].vertices_m.shape
    assert len(surface.points_m) == len(pts)
    assert session.belief.target_pose().distance_to(Pose()) == 0.0
