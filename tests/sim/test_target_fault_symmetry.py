"""The target fault's yaw on targets it turns into themselves (an upright cylinder, a sphere)
and on one it does not (a box, a lying cylinder)."""

from __future__ import annotations

import numpy as np
import pytest

from drawbot.config.scene import FaultsConfig, SceneConfig, TargetFault, TargetSpec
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
