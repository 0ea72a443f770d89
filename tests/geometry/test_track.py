"""The pose track: arc-length lookups, the turn-limited advance and the sharp edges it finds."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from drawbot.geometry.track import PoseTrack


def _track(angles_deg: np.ndarray, step_m: float) -> PoseTrack:
    """Poses step_m apart along world x, the pen tilted about y by angles_deg."""
    T = np.tile(np.eye(4), (len(angles_deg), 1, 1))
    T[:, :3, :3] = Rotation.from_euler("y", np.asarray(angles_deg)[:, None], degrees=True).as_matrix()
    T[:, 0, 3] = np.arange(len(angles_deg)) * step_m
    return PoseTrack(T)


def test_sharp_turns_are_found_and_gentle_curves_are_not() -> None:
    # 90 deg over 0.5 mm between 1 mm-spaced points: one edge, where it is.
    edge = np.concatenate([np.zeros(10), np.linspace(2, 90, 45), np.full(10, 90.0)])
    steps = np.concatenate([np.full(9, 1e-3), np.full(45, 0.5e-3 / 45), np.full(10, 1e-3)])
    T = np.tile(np.eye(4), (len(edge), 1, 1))
    T[:, :3, :3] = Rotation.from_euler("y", edge[:, None], degrees=True).as_matrix()
    T[:, 0, 3] = np.concatenate([[0.0], np.cumsum(steps)])
    (s_a, s_b), = PoseTrack(T).swings(np.radians(25.0), 0.002)
    assert abs(s_a - 9e-3) < 1e-6 and abs(s_b - 9.5e-3) < 1e-6
    # A 40 mm cylinder's curvature (1.4 deg/mm) and a 10 deg kink are drawn in contact.
    assert _track(np.degrees(np.arange(60) * 1e-3 / 0.04), 1e-3).swings(np.radians(25.0), 0.002) == []
    kink = np.concatenate([np.zeros(10), np.full(10, 10.0)])
    assert _track(kink, 1e-3).swings(np.radians(25.0), 0.002) == []
    # A 40 deg roll about the pen's own axis in 0.5 mm (the hand unwinding on a closed curve)
    # turns the pen in place: no edge.
    roll = np.tile(np.eye(4), (20, 1, 1))
    roll[:, :3, :3] = Rotation.from_euler("z", np.concatenate([np.zeros(10), np.full(10, 40.0)])[:, None],
                                          degrees=True).as_matrix()
    roll[:, 0, 3] = np.concatenate([np.arange(10) * 1e-3, 9e-3 + 0.5e-3 + np.arange(10) * 1e-3])
    assert PoseTrack(roll).swings(np.radians(25.0), 0.002) == []


def test_poses_are_interpolated_by_arc_length_and_held_past_the_end() -> None:
    """Halfway between two points 1 mm apart whose pens differ by 20 deg: the tip halfway (to
    1e-12 m) and the pen at 10 deg; past the end, the last pose."""
    track = _track(np.array([0.0, 20.0, 20.0]), 1e-3)
    mid = track.at(0.5e-3)
    assert np.allclose(mid.position, [0.5e-3, 0.0, 0.0], atol=1e-12)
    assert abs(np.degrees(track.start.angle_to(mid)) - 10.0) < 1e-9
    assert track.index(0.5e-3) == 0 and track.index(1.5e-3) == 1 and track.index(1.0) == 2
    assert np.allclose(track.at(1.0).position, [2e-3, 0.0, 0.0], atol=1e-12)


def test_the_advance_is_shortened_where_the_pen_turns_fast() -> None:
    """A 1 mm step across a 60 deg turn in 1 mm, with at most 6 deg a step: halved until the
    pen turns at most 6 deg (1/16 of a mm here); on a straight run the whole step."""
    track = _track(np.array([0.0, 60.0, 60.0]), 1e-3)
    s = track.advance(0.0, 1e-3, np.radians(6.0))
    assert np.degrees(track.start.angle_to(track.at(s))) <= 6.0 + 1e-9
    assert abs(s - 1e-3 / 16) < 1e-12
    assert track.advance(1e-3, 0.5e-3, np.radians(6.0)) == 1.5e-3


def test_a_groove_narrower_than_the_span_is_no_edge_but_two_close_edges_are_one() -> None:
    """A seam: the axis turns 47 deg one way over 0.1 mm, holds 0.7 mm, turns back 40 deg over
    0.1 mm (the axis after it 7 deg from before): no swing. A step 1 mm wide whose two 90 deg
    edges both turn the same way (a ledge's rim, the axis after it 180 deg round): one swing."""
    groove = np.concatenate([np.zeros(10), [47.0], np.full(7, 47.0), [7.0], np.full(10, 7.0)])
    steps = np.concatenate([np.full(9, 1e-3), [1e-4], np.full(7, 1e-4), [1e-4], np.full(10, 1e-3)])
    T = np.tile(np.eye(4), (len(groove), 1, 1))
    T[:, :3, :3] = Rotation.from_euler("y", groove[:, None], degrees=True).as_matrix()
    T[:, 0, 3] = np.concatenate([[0.0], np.cumsum(steps)])
    assert PoseTrack(T).swings(np.radians(25.0), 0.002) == []
    rim = np.concatenate([np.zeros(10), [90.0], np.full(10, 90.0), [180.0], np.full(10, 180.0)])
    steps = np.concatenate([np.full(9, 1e-3), [1e-5], np.full(10, 1e-4), [1e-5], np.full(10, 1e-3)])
    T = np.tile(np.eye(4), (len(rim), 1, 1))
    T[:, :3, :3] = Rotation.from_euler("y", rim[:, None], degrees=True).as_matrix()
    T[:, 0, 3] = np.concatenate([[0.0], np.cumsum(steps)])
    (s_a, s_b), = PoseTrack(T).swings(np.radians(25.0), 0.002)
    assert abs(s_a - 9e-3) < 1e-6 and abs(s_b - (9e-3 + 2e-5 + 1e-3)) < 1e-6
