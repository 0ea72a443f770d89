"""The faster search of the in-hand and rack configurations: the roll scan, RANSAC on demand,
the fine ICP on a subsample, and the robot-point mask measured only inside the links' boxes."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from perception_synthetic import depth_view
from test_register import EYE, SPEC, _lying, _perturbed

import drawbot.perception.pens as pens
from drawbot.geometry.pose import Pose
from drawbot.pen_model import TriangleMesh, pen_mesh
from drawbot.perception.inhand import InHandConfig, RobotGeometry
from drawbot.perception.pens import register_pen
from drawbot.perception.rack import RACK_REGISTRATION
from drawbot.perception.register import axis_angle_between, roll_about_z

IN_HAND = InHandConfig().registration


@pytest.mark.parametrize("roll_error_deg", [100.0, -160.0])
def test_the_roll_scan_finds_a_clip_far_from_the_prior_roll(roll_error_deg: float) -> None:
    T_true = _lying(roll_deg=20.0)
    pts = depth_view(pen_mesh(SPEC), T_true, EYE, noise_m=0.0005, seed=1)
    prior = _perturbed(T_true, 0.004, 3.0, roll_error_deg)
    reg = register_pen(pts, SPEC, EYE, prior, IN_HAND)
    assert reg.T_world_obj.distance_to(T_true) < 0.15e-3  # the apex
    assert axis_angle_between(reg.T_world_obj, T_true) < np.radians(0.1)
    assert reg.roll_observable
    assert abs(roll_about_z(T_true, reg.T_world_obj)) <= reg.roll_spread_rad + np.radians(1.0)
    # three coarse starts (one per axial offset) scored at 16 turns each
    assert reg.n_hypotheses == 3 * IN_HAND.roll_scan


def test_ransac_joins_only_when_the_prior_based_fit_is_poor(monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[int] = []
    real = pens.ransac_hypothesis

    def counted(*args, **kwargs):  # type: ignore[no-untyped-def]
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(pens, "ransac_hypothesis", counted)
    T_true = Pose((0.40, 0.32, 0.01))
    eye = np.array([0.5, 0.05, 1.0])
    pts = depth_view(pen_mesh(SPEC), T_true, eye, noise_m=0.0005, seed=3)
    pts = pts[pts[:, 2] > 0.08]
    visible = lambda pw: pw[:, 2] > 0.08  # noqa: E731

    good = register_pen(pts, SPEC, eye, T_true, RACK_REGISTRATION, visible=visible)
    assert not calls and good.source == "prior" and good.cost < RACK_REGISTRATION.global_above_cost
    # A prior 25 mm off, beyond the coarse gates: the prior-based fit is poor, so the global
    # estimate is asked for.
    poor = register_pen(pts, SPEC, eye, Pose((0.425, 0.32, 0.01)), RACK_REGISTRATION, visible=visible)
    assert len(calls) == 1 and poor.cost > RACK_REGISTRATION.global_above_cost


def test_the_robot_mask_inside_the_boxes_is_the_exact_distance_test() -> None:
    rng = np.random.default_rng(0)
    boxes = [trimesh.creation.box(extents=(0.04, 0.02, 0.06)), trimesh.creation.icosphere(radius=0.02)]
    meshes = [
        TriangleMesh(np.asarray(b.vertices) + off, np.asarray(b.faces))
        for b, off in zip(boxes, [(0.0, 0.0, 0.0), (0.05, 0.01, 0.02)], strict=True)
    ]
    geometry = RobotGeometry(meshes)
    pts = rng.uniform((-0.05, -0.04, -0.06), (0.1, 0.05, 0.07), (4000, 3))
    for margin in (0.001, 0.003, 0.01):
        want = geometry.distance(pts) < margin
        assert 20 < want.sum() < 3900  # both kinds are present
        assert np.array_equal(geometry.within(pts, margin), want)
    assert not RobotGeometry([]).within(pts, 0.003).any()
