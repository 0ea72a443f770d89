"""The target fault's yaw on targets it turns into themselves (an upright cylinder, a sphere)
and on one it does not (a box, a lying cylinder), given as primitives or as mesh files."""

from __future__ import annotations

import numpy as np
import pytest

from drawbot.config.scene import FaultsConfig, SceneConfig, TargetFault, TargetSpec
from drawbot.surfaces.targets import turns_into_itself
from sim.plant import Plant

YAW = np.radians(2.0)
OFFSET = (0.003, -0.002, 0.0)


@pytest.mark.parametrize(("spec", "turned"), [
    (TargetSpec(shape="cylinder"), False),
    (TargetSpec(shape="sphere", radius=0.05), False),
    (TargetSpec(shape="box"), True),
    (TargetSpec(shape="cylinder", lying=True), True),
], ids=["cylinder", "sphere", "box", "lying cylinder"])
def test_a_yaw_about_the_axis_of_a_body_of_revolution_is_left_out(spec: TargetSpec, turned: bool) -> None:
    faults = FaultsConfig(target=TargetFault(offset=OFFSET, yaw=float(YAW), when="start"))
    plant = Plant(SceneConfig(target=spec), faults)
    try:
        T0, T = plant.target.T_world_object, plant.T_world_target
        assert np.allclose(T.position - T0.position, OFFSET, atol=1e-9)  # the offset always applies
        assert T.angle_to(T0) == pytest.approx(YAW if turned else 0.0, abs=1e-9)
    finally:
        plant.close()


@pytest.mark.parametrize(("rpy", "turned"), [((0.0, 0.0, 0.0), False), ((np.pi / 2, 0.0, 0.0), True)],
                         ids=["standing", "lying"])
def test_a_cylinder_given_as_a_mesh_file_is_judged_by_its_surface(tmp_path, rpy, turned) -> None:  # type: ignore[no-untyped-def]
    import trimesh

    path = tmp_path / "cylinder.ply"
    trimesh.creation.cylinder(radius=0.04, height=0.1, sections=96).export(path)
    spec = TargetSpec(shape="mesh", mesh=str(path), rpy=rpy)
    faults = FaultsConfig(target=TargetFault(offset=OFFSET, yaw=float(YAW), when="start"))
    plant = Plant(SceneConfig(target=spec), faults)
    try:
        T0, T = plant.target.T_world_object, plant.T_world_target
        assert T.angle_to(T0) == pytest.approx(YAW if turned else 0.0, abs=1e-9)
    finally:
        plant.close()


def test_a_turn_that_moves_the_surface_is_told_from_one_that_does_not() -> None:
    import trimesh

    from drawbot.pen_model import TriangleMesh

    box = trimesh.creation.box(extents=(0.06, 0.06, 0.04))
    mesh = TriangleMesh(np.asarray(box.vertices), np.asarray(box.faces))
    z = np.array([0.0, 0.0, 1.0])
    assert turns_into_itself(mesh, z, np.pi / 2)  # a quarter turn maps a square box onto itself
    assert not turns_into_itself(mesh, z, YAW)  # 2 deg moves its corners 1.5 mm
