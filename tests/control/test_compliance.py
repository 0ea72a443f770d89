"""The held pen's yield in the hand (pure): the model's directions, scaling and signs."""

from __future__ import annotations

import numpy as np

from drawbot.control.compliance import MEASURED_LEVER_M, GripCompliance


def test_a_push_along_the_axis_moves_the_apex_into_the_hand_only() -> None:
    grip = GripCompliance()
    axis = np.array([0.0, 0.0, 1.0])
    d = grip.deflection([0.0, 0.0, 3.0], axis, MEASURED_LEVER_M)
    assert np.allclose(d[:2], 0.0)
    assert np.isclose(d[2], 3.0 * grip.axial_m_per_n)


def test_a_push_across_the_axis_turns_the_pen_more_on_a_longer_lever() -> None:
    grip = GripCompliance()
    axis = np.array([0.0, 0.0, 1.0])
    at = grip.deflection([1.0, 0.0, 0.0], axis, MEASURED_LEVER_M)
    # the measured figure back at the measured lever: 0.68 mm per newton across the axis
    assert np.isclose(at[0], 0.68e-3) and np.allclose(at[1:], 0.0)
    twice = grip.deflection([1.0, 0.0, 0.0], axis, 2 * MEASURED_LEVER_M)
    assert np.isclose(twice[0], 4 * at[0])  # torque and arm both double


def test_a_leaning_pen_pressed_along_the_normal_yields_back_from_its_lean() -> None:
    lean = np.radians(25.0)
    n = np.array([0.0, 0.0, 1.0])
    axis = np.array([np.sin(lean), 0.0, np.cos(lean)])  # the cap leans toward +x
    d = GripCompliance().deflection(3.0 * n, axis, MEASURED_LEVER_M)
    assert d[0] < -0.5e-3  # across the surface, away from the lean: where the ink went
    assert np.allclose(GripCompliance(0.0, 0.0).deflection(3.0 * n, axis, MEASURED_LEVER_M), 0.0)
    assert GripCompliance(0.0, 0.0).rigid and not GripCompliance().rigid

