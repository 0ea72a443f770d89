"""Grasp frames: the pen axis lies across the finger pads, the approach points at the axis."""

import numpy as np

from drawbot.config.scene import PenSpec
from drawbot.geometry import Pose
from drawbot.grasping.grasp import grasp_pose, rank_grasps_for_pick, small_grasp_set

SPEC = PenSpec(name="red")


def test_grasp_frames_are_right_handed_and_on_the_axis() -> None:
    for g in small_grasp_set(SPEC):
        R = g.T_pen_tcp.R
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) > 0.999
        # TCP x along the pen axis (±), TCP z horizontal in the pen frame, origin on the axis.
        assert abs(abs(R[2, 0]) - 1.0) < 1e-12
        assert abs(R[2, 2]) < 1e-12
        np.testing.assert_allclose(g.T_pen_tcp.position[:2], 0.0, atol=1e-12)
        assert 0.0 < g.height_m < SPEC.length - SPEC.cap_length


def test_grasp_heights_stay_on_the_barrel_below_the_cap() -> None:
    heights = {round(g.height_m, 6) for g in small_grasp_set(SPEC)}
    assert len(heights) == 2
    assert max(heights) <= SPEC.length - SPEC.cap_length - 0.012  # finger pads clear the cap step


def test_palm_side_matches_azimuth() -> None:
    T = grasp_pose(0.08, np.pi / 2, flip=False)
    palm = -T.R[:, 2]  # the palm is behind the approach direction
    np.testing.assert_allclose(palm, [0.0, 1.0, 0.0], atol=1e-12)


def test_pick_ranking_puts_the_palm_toward_the_robot() -> None:
    T_world_pen = Pose((0.5, 0.0, 0.0))
    best = rank_grasps_for_pick(small_grasp_set(SPEC), T_world_pen)[0]
    palm_world = -(T_world_pen @ best.T_pen_tcp).R[:, 2]
    assert palm_world[0] < -0.99  # the robot base is at -x from the pen
