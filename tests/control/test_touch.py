"""The target's offset from contact readings (drawbot.control.touch), on synthetic contacts."""

import math

import numpy as np

from drawbot.control.touch import TouchConfig, TouchEstimate, rate_limited


def _cylinder_normals(angles_deg: np.ndarray) -> np.ndarray:
    a = np.radians(angles_deg)
    return np.stack([-np.cos(a), np.sin(a), np.zeros_like(a)], axis=1)  # facing -x, like the robot


def _readings(est: TouchEstimate, t: np.ndarray, normals: np.ndarray, noise: float = 0.0, seed: int = 0,
              source: str = "blue", key: object = 1) -> None:
    rng = np.random.default_rng(seed)
    for n in normals:
        est.add(source, key, n, float(n @ t) + rng.normal(0.0, noise))


def test_a_translation_seen_from_spread_normals_is_recovered() -> None:
    t = np.array([0.0029, -0.0006, 0.0])
    est = TouchEstimate()
    _readings(est, t, _cylinder_normals(np.linspace(-25, 25, 200)), noise=0.0002)
    assert np.linalg.norm(est.offset - t) < 2.5e-4, est.offset  # the pen's share blurs it a little
    assert est.readings == 200 and est.rejected == 0 and est.near_weight < 0.01
    # The cylinder's side says nothing about height: that stays at zero, and says so.
    assert abs(est.offset[2]) < 1e-9 and est.sigma[2] > 0.004
    assert est.sigma[0] < 1e-3  # against 5 mm before any reading


def test_a_small_reading_is_the_pen_and_a_large_one_the_target() -> None:
    """On a box the pen sitting 0.6 mm deeper in the hand and the box 0.6 mm nearer read the
    same on both faces; the priors make it the pen's (the shift stays small), while 3 mm
    is more than an in-hand error could be and is the target's."""
    faces = [np.array([-1.0, 0.0, 0.0])] * 50 + [np.array([0.0, -1.0, 0.0])] * 50
    pen = TouchEstimate()
    for n in faces:
        pen.add("black", 1, n, 0.0006)
    assert pen.near_weight > 0.95 and np.linalg.norm(pen.offset) < 0.0002, pen.offset
    box = TouchEstimate()
    _readings(box, np.array([0.003, 0.0, 0.0]), faces)
    assert box.near_weight < 0.01 and np.linalg.norm(box.offset - [0.003, 0.0, 0.0]) < 1e-4, box.offset


def test_one_normal_gives_the_least_offset_that_explains_it() -> None:
    t = np.array([0.003, 0.001, 0.0])
    est = TouchEstimate()
    n = np.array([-1.0, 0.0, 0.0])
    _readings(est, t, [n] * 20)
    # Only the part along n is observable (less the pen's small share); across it the
    # estimate stays at zero.
    assert abs(est.offset[0] - 0.003) < 5e-5 and abs(est.offset[1]) < 1e-9


def test_a_reading_far_from_the_prediction_is_gated_out_but_an_unseen_direction_is_not() -> None:
    est = TouchEstimate(TouchConfig(gate=0.002))
    _readings(est, np.array([0.003, 0.0, 0.0]), [np.array([-1.0, 0.0, 0.0])] * 30)
    # The same normal reading 5 mm off: not a rigid offset (an edge, a pen that slid).
    assert not est.add("blue", 1, [-1.0, 0.0, 0.0], 0.002)
    assert est.rejected == 1
    # A normal at right angles to every reading so far: nothing predicts it, so it is taken.
    assert est.add("blue", 1, [0.0, 0.0, 1.0], 0.004)
    assert est.offset[2] > 0.002


def test_readings_taken_with_an_old_in_hand_pose_are_dropped() -> None:
    est = TouchEstimate()
    _readings(est, np.array([0.003, 0.0, 0.0]), [np.array([-1.0, 0.0, 0.0])] * 10, source="red", key="a")
    _readings(est, np.array([0.005, 0.0, 0.0]), [np.array([-1.0, 0.0, 0.0])] * 10, source="blue", key="a")
    assert 0.0035 < est.offset[0] < 0.0045  # the two pens disagree: each keeps its own share
    est.forget_unless("red", "b")  # red's in-hand pose was estimated again
    assert set(est.sources) == {"blue"}
    est.forget_unless("blue", "a")  # unchanged: kept
    assert est.readings == 10


def test_the_estimate_survives_the_blackboard() -> None:
    est = TouchEstimate()
    _readings(est, np.array([0.002, -0.001, 0.0]), _cylinder_normals(np.linspace(-30, 30, 40)))
    back = TouchEstimate.from_dict(est.to_dict())
    assert np.allclose(back.offset, est.offset) and back.readings == est.readings
    assert TouchEstimate.from_dict(None).readings == 0


def test_rate_limited_moves_at_most_the_step() -> None:
    a, b = np.zeros(3), np.array([0.003, 0.004, 0.0])
    step = rate_limited(a, b, 0.001)
    assert abs(np.linalg.norm(step) - 0.001) < 1e-12 and np.allclose(step / 0.001, b / 0.005)
    assert np.array_equal(rate_limited(a, b, 0.01), b)


def _face(deg: float) -> np.ndarray:
    """The outward normal of a vertical face turned ``deg`` about z from facing -x."""
    a = np.radians(deg)
    return np.array([-np.cos(a), -np.sin(a), 0.0])


def test_one_flat_face_moves_the_drawing_along_its_normal_only() -> None:
    """Every contact on one flat face: across its normal nothing is observed, so the offset
    across stays the prior's zero (the pose perception saw) however the readings scatter,
    and along it the reading is the target's."""
    n = _face(20.0)
    t = np.array([-0.004, 0.002, 0.0])  # 3.1 mm along n: more than the pen's share could be
    est = TouchEstimate()
    _readings(est, t, [n] * 40, noise=0.0002, seed=3)
    across = np.array([-n[1], n[0], 0.0])
    assert abs(float(est.offset @ across)) < 1e-9, est.offset
    assert abs(float(est.offset @ n) - float(n @ t)) < 1e-4, est.offset


def test_two_faces_give_the_full_offset_across_the_surface() -> None:
    """Contacts on two faces 60 deg apart, the grip measured: the offset in the plane of
    their normals within 0.3 mm of the truth."""
    t = np.array([-0.002, 0.003, 0.0])
    est = TouchEstimate()
    _readings(est, t, [_face(20.0)] * 25 + [_face(80.0)] * 6, noise=0.0002, seed=4)
    assert np.linalg.norm(est.offset[:2] - t[:2]) < 3e-4, est.offset
    assert abs(est.offset[2]) < 1e-9


def test_a_direction_becoming_observed_moves_the_offset_smoothly() -> None:
    """The contact normal turning 0.25 deg a reading up to 10 deg (a gently curved target):
    the direction across the first normal becomes known gradually, and so does the offset
    along it: no reading moves the offset by more than 0.4 mm (a cut at two standard
    deviations jumped by 1.5 to 2.5 mm here when the direction became significant), and it
    ends within 0.5 mm of the truth."""
    t = np.array([0.0035, -0.0015, 0.0])
    for seed in range(3):
        est = TouchEstimate()
        rng = np.random.default_rng(seed)
        last, steps = est.offset, []
        for k in range(60):
            n = _face(min(k, 40) * 0.25)
            est.add("blue", 1, n, float(n @ t) + rng.normal(0.0, 0.0002))
            if k:
                steps.append(float(np.linalg.norm(est.offset - last)))
            last = est.offset
        assert max(steps) < 4e-4, (seed, max(steps))
        assert np.linalg.norm(est.offset - t) < 5e-4, (seed, est.offset)


def test_a_planned_contact_counts_as_the_same_contact_read() -> None:
    """move_covariance with contacts planned gives the covariance an estimate holding those
    readings gives (what a reading adds does not depend on its value), and with none planned
    and none read it is the move's prior."""
    cfg = TouchConfig()
    normals = np.array([[1.0, 0.0, 0.0], [math.cos(0.5), math.sin(0.5), 0.0], [0.0, 0.0, 1.0]])
    read = TouchEstimate(cfg)
    for n, z in zip(normals, (0.003, -0.001, 0.0005), strict=True):
        assert read.add("red", "k", n, z)
    planned = TouchEstimate(cfg).move_covariance("red", normals)
    assert np.allclose(planned, read.move_covariance("red"), rtol=1e-9, atol=0.0)
    assert np.allclose(TouchEstimate(cfg).move_covariance("red"), np.eye(3) * cfg.far_sigma ** 2)
    # a contact along x leaves y as unknown as before, and pins x to better than a reading
    x_only = TouchEstimate(cfg).move_covariance("red", normals[:1])
    assert math.isclose(x_only[1, 1], cfg.far_sigma ** 2) and x_only[0, 0] < (cfg.hand_sigma + cfg.reading_sigma) ** 2
