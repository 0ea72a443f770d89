"""The uneven template density (the paper's eq. 1): front faces dense, side faces sparse, back none."""

from __future__ import annotations

import numpy as np
import pytest

from drawbot.config.scene import PenSpec
from drawbot.geometry.pose import Pose
from drawbot.pen_model import TriangleMesh, pen_mesh
from drawbot.perception.templates import face_view_angles, uneven_density, view_template


def test_density_is_highest_facing_the_camera_and_zero_from_the_side_on() -> None:
    theta = np.radians([0.0, 30.0, 60.0, 80.0, 90.0, 120.0, 180.0])
    rho = uneven_density(theta)
    assert rho[0] == pytest.approx(1.0 / (1.0 + np.exp(-np.pi / 2)) - 0.5, abs=1e-12)  # 0.328
    assert np.all(np.diff(rho[:5]) < 0)  # strictly falling toward the side
    assert rho[4] == pytest.approx(0.0, abs=1e-12) and np.all(rho[5:] == 0.0)
    assert rho[3] < 0.3 * rho[0]  # a face seen at 80 deg gets under a third of a frontal one


def _cube() -> TriangleMesh:
    v = np.array([[x, y, z] for x in (-0.01, 0.01) for y in (-0.01, 0.01) for z in (-0.01, 0.01)])
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    faces = [f for a, b, c, d in quads for f in ((a, b, c), (a, c, d))]
    return TriangleMesh(v, faces)


def test_a_cube_seen_at_an_angle_is_sampled_by_face_angle() -> None:
    cube = _cube()
    assert cube.volume > 0
    # The camera sees +z at 20 deg and +x at 70 deg; -x, -z (and +-y at 90 deg) are not front faces.
    eye = 0.5 * np.array([np.sin(np.radians(20)), 0.0, np.cos(np.radians(20))])
    rng = np.random.default_rng(0)
    uneven = view_template(cube, Pose(), eye, 20000, rng, "uneven")
    even = view_template(cube, Pose(), eye, 20000, rng, "even")

    def share(t, axis: int, sign: float) -> float:  # type: ignore[no-untyped-def]
        return float(np.mean(t.normals[:, axis] * sign > 0.99))

    theta = face_view_angles(cube, eye)
    assert np.degrees(theta).min() == pytest.approx(20.0, abs=1e-6)
    assert share(uneven, 2, 1) == pytest.approx(
        uneven_density(np.radians(20))
        / (uneven_density(np.radians(20)) + uneven_density(np.radians(70))),
        abs=0.02,
    )
    assert share(even, 2, 1) == pytest.approx(0.5, abs=0.02)  # the same area, evenly
    for t in (uneven, even):
        assert share(t, 2, -1) == 0.0 and share(t, 0, -1) == 0.0  # back faces dropped
        assert share(t, 1, 1) == 0.0 and share(t, 1, -1) == 0.0  # grazing (90 deg) faces too


def test_pen_template_follows_the_pose_and_the_visibility_mask() -> None:
    mesh = pen_mesh(PenSpec(name="p"))
    T = Pose((0.4, 0.3, 0.01))
    eye = np.array([0.5, 0.05, 1.0])
    tpl = view_template(
        mesh, T, eye, 3000, np.random.default_rng(1), "uneven", visible=lambda pw: pw[:, 2] > 0.08
    )
    world = T.apply(tpl.points)
    assert 0 < len(tpl) < 3000 and np.all(world[:, 2] > 0.08)
    to_eye = eye - world
    facing = np.einsum("ij,ij->i", T.rotation.apply(tpl.normals), to_eye)
    assert np.mean(facing > 0) > 0.97  # nearly all samples face the camera
    with pytest.raises(ValueError, match="template mode"):
        view_template(mesh, T, eye, 10, np.random.default_rng(0), "sparse")  # type: ignore[arg-type]
