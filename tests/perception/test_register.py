"""Registration of synthetic depth views with known poses; the roll ambiguity; eq. 2."""

from __future__ import annotations

import numpy as np
import pytest
from perception_synthetic import depth_view
from scipy.spatial.transform import Rotation

from drawbot.config.scene import PenSpec
from drawbot.errors import PerceptionError
from drawbot.geometry.pose import Pose
from drawbot.pen_model import pen_mesh
from drawbot.perception.inhand import corrected_grasp
from drawbot.perception.pens import RegistrationConfig, register_pen
from drawbot.perception.register import axis_angle_between, roll_about_z

SPEC = PenSpec(name="p")
EYE = np.array([0.45, 0.05, 1.0])


def _lying(roll_deg: float, centre=(0.45, 0.05, 0.40)) -> Pose:  # type: ignore[no-untyped-def]
    """A pen lying along world y, its clip turned ``roll_deg`` from straight up."""
    R = Rotation.align_vectors(
        [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]
    )[0]
    R = R * Rotation.from_euler("z", roll_deg, degrees=True)
    return Pose(np.asarray(centre) - R.apply([0.0, 0.0, 0.07]), R.as_quat())


def _perturbed(T: Pose, axial_m: float, tilt_deg: float, roll_deg: float) -> Pose:
    d = Pose(
        (0.0, 0.0, axial_m),
        (
            Rotation.from_euler("x", tilt_deg, degrees=True)
            * Rotation.from_euler("z", roll_deg, degrees=True)
        ).as_quat(),
    )
    return T @ d


@pytest.mark.parametrize("template", ["uneven", "even"])
def test_a_lying_pen_is_registered_to_a_tenth_of_a_millimetre(template: str) -> None:
    T_true = _lying(roll_deg=20.0)
    pts = depth_view(pen_mesh(SPEC), T_true, EYE, noise_m=0.0005, seed=1)
    prior = _perturbed(T_true, 0.004, 3.0, 25.0)
    reg = register_pen(
        pts,
        SPEC,
        EYE,
        prior,
        RegistrationConfig(
            template=template,  # type: ignore[arg-type]
            axial_offsets_m=(-0.004, 0.0, 0.004),
        ),
    )
    assert reg.T_world_obj.distance_to(T_true) < 0.15e-3  # the apex
    assert axis_angle_between(reg.T_world_obj, T_true) < np.radians(0.1)
    # The clip is in view: the roll is measured, within the interval the data leave open.
    assert reg.roll_observable and reg.roll_spread_rad <= np.radians(10.0)
    assert abs(roll_about_z(T_true, reg.T_world_obj)) <= reg.roll_spread_rad + np.radians(1.0)
    assert reg.score > 0.9 and reg.rmse_m < 0.7e-3


def test_the_roll_of_a_pen_whose_clip_is_hidden_is_reported_unobservable() -> None:
    T_true = _lying(roll_deg=180.0)  # the clip points straight down, away from the camera
    pts = depth_view(pen_mesh(SPEC), T_true, EYE, noise_m=0.0005, seed=2)
    prior = _perturbed(T_true, 0.002, 1.0, 70.0)
    reg = register_pen(pts, SPEC, EYE, prior, RegistrationConfig())
    assert not reg.roll_observable and reg.roll_spread_rad > np.radians(30.0)
    # The axis and the tip are still measured; the roll is the prior's, not a guess.
    assert reg.T_world_obj.distance_to(T_true) < 0.3e-3
    assert axis_angle_between(reg.T_world_obj, T_true) < np.radians(0.2)
    assert abs(roll_about_z(prior, reg.T_world_obj)) < np.radians(1.0)


def test_an_upright_pen_seen_from_above_keeps_its_cap_up() -> None:
    T_true = Pose((0.40, 0.32, 0.01), Rotation.from_euler("z", 40, degrees=True).as_quat())
    pts = depth_view(pen_mesh(SPEC), T_true, np.array([0.5, 0.05, 1.0]), noise_m=0.0005, seed=3)
    pts = pts[pts[:, 2] > 0.08]  # the part above a rack's sleeves
    prior = Pose((0.40, 0.32, 0.01), Rotation.from_euler("z", -90, degrees=True).as_quat())
    reg = register_pen(
        pts,
        SPEC,
        np.array([0.5, 0.05, 1.0]),
        prior,
        RegistrationConfig(),
        visible=lambda pw: pw[:, 2] > 0.08,
    )
    assert reg.T_world_obj.distance_to(T_true) < 1e-3
    assert axis_angle_between(reg.T_world_obj, T_true) < np.radians(1.0)


def test_too_few_or_bad_points_raise_a_perception_error_naming_the_pen() -> None:
    with pytest.raises(PerceptionError, match="pen 'p': 3 points"):
        register_pen(np.zeros((3, 3)), SPEC, EYE, Pose())
    with pytest.raises(PerceptionError, match="pen 'p': 0 points"):
        register_pen(np.full((500, 3), np.nan), SPEC, EYE, Pose())
    with pytest.raises(ValueError, match=r"shape \(N, 3\)"):
        register_pen(np.zeros((5, 2)), SPEC, EYE, Pose())


def test_eq2_maps_the_assumed_grasp_to_the_measured_one() -> None:
    rng = np.random.default_rng(0)
    T_world_tcp = Pose(rng.normal(size=3), Rotation.random(random_state=1).as_quat())
    T_tcp_pen_sim = Pose((0.0, 0.0, -0.08), Rotation.random(random_state=2).as_quat())
    T_tcp_pen_real = T_tcp_pen_sim @ Pose(
        (0.0, 0.0, 0.003), Rotation.from_euler("x", 2, degrees=True).as_quat()
    )
    T_pen_tcp = corrected_grasp(
        T_world_tcp @ T_tcp_pen_real, T_world_tcp @ T_tcp_pen_sim, T_tcp_pen_sim.inverse()
    )
    assert T_pen_tcp.inverse().distance_to(T_tcp_pen_real) < 1e-12
    assert T_pen_tcp.inverse().angle_to(T_tcp_pen_real) < 1e-9


def test_a_box_yaw_is_found_modulo_its_quarter_turns_nearest_the_prior() -> None:
    import trimesh

    from drawbot.pen_model import TriangleMesh
    from drawbot.perception.pens import register_model
    from drawbot.perception.register import ModelCloud

    box = trimesh.creation.box(extents=(0.06, 0.06, 0.04))
    mesh = TriangleMesh(np.asarray(box.vertices) + (0.0, 0.0, 0.02), np.asarray(box.faces))
    T_true = Pose((0.55, -0.1, 0.0), Rotation.from_euler("z", 10, degrees=True).as_quat())
    eye = np.array([0.5, 0.05, 1.0])
    pts = depth_view(mesh, T_true, eye, spacing_m=0.001, noise_m=0.0005, seed=4)
    pts = pts[pts[:, 2] > 0.002]  # no table here, but keep to the object
    cfg = RegistrationConfig(roll_hypotheses=8, global_search=False, inlier_m=0.002,
                             coarse_schedule_m=(0.02, 0.01, 0.005), fine_schedule_m=(0.003, 0.0015))
    prior = Pose((0.553, -0.104, 0.0))  # the nominal pose: 10 deg and a few mm off
    reg = register_model(pts, mesh, ModelCloud.from_mesh(mesh), eye, prior, cfg, what="box")
    assert not reg.roll_observable  # four equally good quarter turns
    assert abs(np.degrees(roll_about_z(T_true, reg.T_world_obj))) < 1.0  # the one nearest the prior
    assert reg.T_world_obj.distance_to(T_true) < 1e-3


def test_a_resting_target_registered_upright_keeps_its_tilt_and_finds_its_place() -> None:
    import trimesh

    from drawbot.pen_model import TriangleMesh
    from drawbot.perception.pens import register_model
    from drawbot.perception.register import ModelCloud
    from drawbot.perception.target import TARGET_REGISTRATION

    # A lumpy ball resting on the table (its lowest point at z = 0), as scans of blobs show.
    ball = trimesh.creation.icosphere(subdivisions=4, radius=0.05)
    v = np.asarray(ball.vertices)
    lumps = 1.0 + 0.08 * np.sin(7 * v[:, 0] / 0.05) * np.cos(5 * v[:, 1] / 0.05) * np.sin(3 * v[:, 2] / 0.05)
    v = v * lumps[:, None]
    mesh = TriangleMesh(v - (0.0, 0.0, v[:, 2].min()), np.asarray(ball.faces))
    T_true = Pose((0.553, -0.122, 0.0), Rotation.from_euler("z", 4, degrees=True).as_quat())
    eye = np.array([0.2, 0.3, 0.6])
    pts = depth_view(mesh, T_true, eye, spacing_m=0.0015, noise_m=0.0005, seed=2)
    pts = pts[pts[:, 2] > 0.003]
    start = Pose((float(pts[:, 0].mean()), float(pts[:, 1].mean()), 0.0))
    reg = register_model(pts, mesh, ModelCloud.from_mesh(mesh, n=10000), eye, start, TARGET_REGISTRATION,
                         what="target")
    R = reg.T_world_obj.R
    assert np.degrees(np.arccos(min(1.0, R[2, 2]))) < 1e-6  # upright: no tilt at all
    assert abs(reg.T_world_obj.position[2]) < 1e-9  # still resting on the table
    assert abs(np.degrees(roll_about_z(T_true, reg.T_world_obj))) < 0.3
    assert np.linalg.norm(reg.T_world_obj.position - T_true.position) < 3e-4


@pytest.mark.parametrize("polish_best", [False, True])
def test_polish_best_polishes_one_fine_pose_on_all_points(polish_best: bool, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """With ``polish_best`` only the best of the ``keep_best`` fine poses is polished on all the
    scene's points (else each is); either way the pen is found to 0.15 mm and 0.1 deg."""
    import drawbot.perception.pens as pens

    T_true = _lying(roll_deg=20.0)
    pts = depth_view(pen_mesh(SPEC), T_true, EYE, noise_m=0.0005, seed=1)
    polished = []
    fine_icp = pens._Search._fine_icp

    def counting(self, scene, tpl, T0, schedule_m, n):  # type: ignore[no-untyped-def]
        if scene is self.scene:
            polished.append(n)
        return fine_icp(self, scene, tpl, T0, schedule_m, n)

    monkeypatch.setattr(pens._Search, "_fine_icp", counting)
    cfg = RegistrationConfig(global_search=False, roll_scan=16, keep_best=3, fine_points=1500,
                             polish_iterations=2, polish_best=polish_best)
    reg = register_pen(pts, SPEC, EYE, _perturbed(T_true, 0.003, 2.0, 15.0), cfg)
    assert len(pts) > 1500
    assert polished == ([2] if polish_best else [2, 2, 2])
    assert reg.T_world_obj.distance_to(T_true) < 0.15e-3
    assert axis_angle_between(reg.T_world_obj, T_true) < np.radians(0.1)
