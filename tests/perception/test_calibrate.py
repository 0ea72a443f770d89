"""Camera self-calibration on synthetic views of a known body: the joint ICP recovers a known
camera error, leaves a right camera alone, ignores excluded surfaces, and names a view that
shows too little."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import trimesh
from perception_synthetic import depth_view
from scipy.spatial.transform import Rotation

from drawbot.config.scene import PenSpec
from drawbot.errors import PerceptionError
from drawbot.geometry.pose import Pose
from drawbot.pen_model import TriangleMesh, pen_mesh
from drawbot.perception.calibrate import CalibrationConfig, CalibrationView, calibrate_camera

T_CAL = Pose((0.5, 0.05, 1.0), Rotation.from_euler("x", 180, degrees=True).as_quat())
#: A hand-like body: a block with a pen across it (the pen's tip and clip break its symmetry).
BLOCK = trimesh.creation.box(extents=(0.06, 0.20, 0.07))
PARTS = (TriangleMesh(np.asarray(BLOCK.vertices), np.asarray(BLOCK.faces)),
         pen_mesh(PenSpec(name="p")).transformed(Pose((0.0, -0.07, 0.035),
                                                      Rotation.from_euler("x", -90, degrees=True).as_quat())))
#: Four poses of the body under the camera, spread over the image and 0.2-0.45 m above the table.
BODY_POSES = (
    Pose((0.45, 0.05, 0.45), Rotation.from_euler("xyz", (20, 0, 45), degrees=True).as_quat()),
    Pose((0.35, -0.20, 0.30), Rotation.from_euler("xyz", (0, 40, 90), degrees=True).as_quat()),
    Pose((0.40, 0.28, 0.35), Rotation.from_euler("xyz", (-40, 0, 10), degrees=True).as_quat()),
    Pose((0.65, 0.12, 0.20), Rotation.from_euler("xyz", (30, -30, 0), degrees=True).as_quat()),
)


#: More points a view than the default: the synthetic body is small, and the test's tolerance tight.
CONFIG = CalibrationConfig(max_points_per_view=6000)


def _error(offset_mm: tuple[float, float, float], rpy_deg: tuple[float, float, float]) -> Pose:
    return Pose(np.asarray(offset_mm) * 1e-3, Rotation.from_euler("xyz", rpy_deg, degrees=True).as_quat())


def _views(E: Pose, extra: TriangleMesh | None = None, seed: int = 0) -> list[CalibrationView]:
    """Each pose's body seen from the true camera T_CAL · E (depth noise 0.5 mm), its points
    back-projected with T_CAL as a miscalibrated camera does."""
    T_true = T_CAL @ E
    wrong = T_CAL @ T_true.inverse()  # true world point -> where the calibrated camera puts it
    views = []
    for k, T in enumerate(BODY_POSES):
        model = [m.transformed(T) for m in PARTS]
        pts = np.concatenate([depth_view(m, T, T_true.position, noise_m=0.0005, seed=seed + k)
                              for m in PARTS])
        exclude = []
        if extra is not None:
            exclude = [extra.transformed(T)]
            pts = np.concatenate([pts, depth_view(extra, T, T_true.position, seed=seed + 10 + k)])
        views.append(CalibrationView(wrong.apply(pts), model, exclude))
    return views


@pytest.mark.parametrize("E", [_error((2.0, 1.0, 0.0), (0.3, 0.3, 0.0)),
                               _error((-1.0, 0.0, -2.0), (0.0, -0.3, 0.3))])
def test_a_known_camera_error_is_recovered(E: Pose) -> None:
    cal = calibrate_camera(_views(E), T_CAL, CONFIG)
    T_true = T_CAL @ E
    # The formal 1-sigma is 0.023 mm and 0.0027 deg here; the error of the fit is about that.
    assert cal.T_world_camera.distance_to(T_true) < 1e-4  # 0.1 mm
    assert np.degrees(cal.T_world_camera.angle_to(T_true)) < 0.01
    assert cal.T_camera_correction.distance_to(E) < 1e-4
    for view in cal.views:
        assert view.rms_before_m > 0.0008 and view.rms_after_m < 0.0006  # noise 0.5 mm along rays
        assert view.inliers_after > 0.99
    assert cal.sigma_translation_m < 5e-5 and cal.sigma_rotation_rad < np.radians(0.01)


@pytest.mark.parametrize("E", [_error((30.0, -20.0, 10.0), (0.0, 0.0, 4.0)), _error((0.0, 0.0, 0.0), (8.0, 0.0, 0.0)),
                               _error((50.0, 0.0, 0.0), (0.0, 0.0, 0.0))])
def test_an_error_past_the_narrow_fit_is_found_by_the_wide_search(E: Pose) -> None:
    """Centimetres and degrees off: the narrow fit alone is left millimetres off (or finds no
    points near the model), the wide search recovers E as well as a small error."""
    narrow_only = replace(CONFIG, capture_margins_m=())
    try:
        off = calibrate_camera(_views(E), T_CAL, narrow_only)
        assert max(v.rms_after_m for v in off.views) > 0.002
        assert off.T_camera_correction.distance_to(E) > 0.005
    except PerceptionError as exc:
        assert "points within 12 mm" in str(exc)
    cal = calibrate_camera(_views(E), T_CAL, CONFIG)
    assert cal.T_camera_correction.distance_to(E) < 1e-4
    assert np.degrees(cal.T_world_camera.angle_to(T_CAL @ E)) < 0.01
    assert all(v.rms_after_m < 0.0006 and v.inliers_after > 0.99 for v in cal.views)


def test_a_right_camera_is_left_where_it_is() -> None:
    cal = calibrate_camera(_views(Pose()), T_CAL, CONFIG)
    assert cal.offset_m < 1e-4 and np.degrees(cal.rotation_rad) < 0.01
    assert all(v.rms_after_m <= v.rms_before_m + 1e-6 for v in cal.views)


def test_points_of_excluded_surfaces_are_not_used() -> None:
    # A plate touching the block's end, where its points lie within the margin of the model.
    plate = trimesh.creation.box(extents=(0.08, 0.01, 0.08))
    plate.apply_translation((0.0, 0.106, 0.0))
    extra = TriangleMesh(np.asarray(plate.vertices), np.asarray(plate.faces))
    E = _error((2.0, 1.0, 0.0), (0.3, 0.3, 0.0))
    views = _views(E, extra)
    cal = calibrate_camera(views, T_CAL, CONFIG)
    assert cal.T_world_camera.distance_to(T_CAL @ E) < 1e-4
    # The same points with the plate unknown: they pull the fit by about 0.5 mm.
    unknown = [CalibrationView(v.points, v.model) for v in views]
    assert calibrate_camera(unknown, T_CAL, CONFIG).T_world_camera.distance_to(T_CAL @ E) > 2e-4


def test_a_view_without_the_body_fails_naming_it() -> None:
    views = _views(Pose())
    views[2] = CalibrationView(views[2].points + np.array([0.0, 0.0, 0.2]), views[2].model)
    with pytest.raises(PerceptionError, match="view 2 shows 0 points within 12 mm"):
        calibrate_camera(views, T_CAL)
