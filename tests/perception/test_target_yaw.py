"""The target's yaw: how well a synthetic view fixes it, and when the scene's yaw is kept."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from perception_synthetic import depth_view

from drawbot.geometry.pose import Pose
from drawbot.geometry.rotation import quat_about_z
from drawbot.pen_model import TriangleMesh
from drawbot.perception.register import ModelCloud, roll_about_z
from drawbot.perception.segment import Plane, Segment
from drawbot.perception.target import YAW_SLIDE_MAX_M, register_target, yaw_information

EYE = np.array([0.50, 0.05, 1.00])
TABLE = Plane(np.array([0.0, 0.0, 1.0]), 0.0)
NOMINAL = Pose((0.55, -0.12, 0.0), quat_about_z(0.0))


def _standing(tm: trimesh.Trimesh) -> TriangleMesh:
    """``tm`` moved so its footprint centre is the origin and it rests on z = 0."""
    lo, hi = tm.bounds
    tm.apply_translation([-0.5 * (lo[0] + hi[0]), -0.5 * (lo[1] + hi[1]), -lo[2]])
    return TriangleMesh(tm.vertices, tm.faces)


def _bumpy_cylinder(bump_m: float) -> TriangleMesh:
    """A 40 mm radius, 90 mm tall cylinder whose radius varies by ``bump_m`` · (cos 2θ + 0.6 sin 3θ)."""
    tm = trimesh.creation.cylinder(radius=0.04, height=0.09, sections=96)
    v = tm.vertices.copy()
    theta = np.arctan2(v[:, 1], v[:, 0])
    r = np.hypot(v[:, 0], v[:, 1])
    side = r > 1e-6
    scale = np.where(side, (r + bump_m * (np.cos(2 * theta) + 0.6 * np.sin(3 * theta))) / np.maximum(r, 1e-9), 1.0)
    v[:, :2] *= scale[:, None]
    return _standing(trimesh.Trimesh(v, tm.faces, process=False))


def _box() -> TriangleMesh:
    return _standing(trimesh.creation.box(extents=(0.08, 0.05, 0.06)))


def _view(mesh: TriangleMesh, yaw_deg: float) -> tuple[Segment, Pose]:
    truth = NOMINAL @ Pose((0.0, 0.0, 0.0), quat_about_z(np.radians(yaw_deg)))
    pts = depth_view(mesh, truth, EYE, spacing_m=0.001, noise_m=0.0003, seed=1)
    pts = pts[pts[:, 2] > 0.003]
    return Segment(pts, np.zeros_like(pts)), truth


def test_yaw_information_is_nil_for_a_body_of_revolution_and_strong_for_a_box() -> None:
    for mesh, free in ((_bumpy_cylinder(0.0), True), (_box(), False)):
        seg, truth = _view(mesh, 0.0)
        info = yaw_information(seg.points, ModelCloud.from_mesh(mesh, 20000), truth)
        if free:
            assert info.slide_m > 5 * YAW_SLIDE_MAX_M  # the 96 facets only
            assert not info.observable
        else:
            assert np.degrees(info.bound_rad) < 1.0
            assert info.observable


def test_a_barely_observable_yaw_within_its_bound_keeps_the_scenes_yaw() -> None:
    mesh = _bumpy_cylinder(0.0005)  # 0.5 mm lobes: the yaw is there, but weak
    seg, truth = _view(mesh, 1.0)
    info = yaw_information(seg.points, ModelCloud.from_mesh(mesh, 20000), truth)
    assert np.degrees(info.bound_rad) > 1.0 and not info.observable
    reg = register_target(seg, mesh, EYE, NOMINAL, TABLE)
    assert roll_about_z(reg.T_world_obj, NOMINAL) == pytest.approx(0.0, abs=1e-9)
    assert not reg.roll_observable
    assert np.linalg.norm(reg.T_world_obj.position - truth.position) < 0.001


def test_a_turn_beyond_the_bound_is_reported_as_measured() -> None:
    mesh = _box()
    seg, truth = _view(mesh, 12.0)
    reg = register_target(seg, mesh, EYE, NOMINAL, TABLE)
    assert np.degrees(abs(roll_about_z(reg.T_world_obj, truth))) < 0.5
    assert np.linalg.norm(reg.T_world_obj.position - truth.position) < 0.001
