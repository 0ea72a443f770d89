"""The annotated grasp set: about 62 grasps, each clear of the pen and the fingers."""

from __future__ import annotations

import dataclasses
import json

import numpy as np

from drawbot.config.scene import PenSpec
from drawbot.grasping.annotate import DATA_FILE, annotate, check_candidate, radius_at
from drawbot.grasping.gripper import PANDA_GRIPPER
from drawbot.grasping.store import pen_grasps, read_grasp_file
from drawbot.pen_model import pen_mesh

SPEC = PenSpec(name="red")


def test_the_shipped_file_matches_the_generator() -> None:
    _, shipped = read_grasp_file()
    grasps, candidates = annotate(SPEC)
    assert 56 <= len(shipped) <= 68
    assert len(shipped) == len(grasps)
    for a, b in zip(shipped, grasps, strict=True):
        assert (a.index, a.flip) == (b.index, b.flip)
        assert abs(a.height_m - b.height_m) < 1e-12 and abs(a.azimuth_rad - b.azimuth_rad) < 1e-12
        assert a.T_pen_tcp.distance_to(b.T_pen_tcp) < 1e-12 and a.T_pen_tcp.angle_to(b.T_pen_tcp) < 1e-9
    data = json.loads(DATA_FILE.read_text())
    assert len(data["rejected"]) == len(candidates) - len(grasps) > 0


def test_no_pen_vertex_lies_inside_a_finger_or_the_palm() -> None:
    verts = pen_mesh(SPEC, segments=64).vertices  # an independent, finer sampling than the generator's
    for g in pen_grasps(SPEC):
        local = g.T_pen_tcp.inverse().apply(verts)
        opening = radius_at(SPEC, g.height_m)
        for name, lo, hi in PANDA_GRIPPER.boxes(opening):
            shrink = np.array([1e-6, 4e-4, 1e-6])
            inside = np.all((local > lo + shrink) & (local < hi - shrink), axis=1)
            assert not inside.any(), (g.describe(), name)


def test_grasps_close_on_the_pen_axis_with_the_pads_along_it() -> None:
    for g in pen_grasps(SPEC):
        R = g.T_pen_tcp.R
        assert abs(abs(R[2, 0]) - 1.0) < 1e-12  # TCP x along the pen axis
        np.testing.assert_allclose(g.T_pen_tcp.position[:2], 0.0, atol=1e-12)
        assert SPEC.tip_length < g.height_m < SPEC.length


def test_the_clip_blocks_fingers_closing_across_it() -> None:
    h = 0.118  # on the cap, where the clip is
    across = check_candidate(SPEC, h, np.pi / 2, False)
    along = check_candidate(SPEC, h, 0.0, False)
    assert "clip inside" in across.rejected and "finger" in across.rejected
    assert along.rejected == ""


def test_a_different_pen_is_annotated_on_the_fly() -> None:
    fat = dataclasses.replace(SPEC, barrel_radius=0.0065, cap_radius=0.0075)
    grasps = pen_grasps(fat)
    assert len(grasps) > 40
    assert grasps != pen_grasps(SPEC)
