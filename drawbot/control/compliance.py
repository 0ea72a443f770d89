"""How far the held pen yields in the hand under the drawing force, and the tip's correction.

The in-hand estimate measures the pen's pose with no load on it. Drawing loads the apex with
the contact force, and the grip gives: measured in the plant (the torus_standing corpus case,
grasp 82.5 mm above the apex, 2,700 plant steps in contact, force from the plant's contact
points against the pen's true pose in the hand), the apex moved

- 0.12 mm/N along the pen axis (pushed into the hand; fit r = 0.87), and
- 0.68 mm/N across it, per newton of the force's part across the axis (fit r = 0.99): the pen
  turns about the grasp, 0.49 deg at 3 N with the pen leaning 25 deg.

At the 3 N target that is 0.35 mm along the axis and, leaning 25 deg (1.3 N across the axis
from the normal force, plus the friction), 0.85 mm across it: toward the side the cap leans
from. The ink landed there, 0.43 mm off the stroke on average at 22-26 deg of lean against
0.01 mm with no lean, which left the corpus's torus_standing at 97.5 % coverage.

The model: a spring along the axis, and a turn about the grasp point whose stiffness is a
torque per radian, so the apex's yield across the axis grows with the square of its lever
(the distance from the grasp to the apex). :meth:`GripCompliance.deflection` gives the yield
for a force at the apex. The drawing controller takes it at its target force along the
surface normal with the pen along its planned axis (a feedforward: a set-point moved by the
wrist's reading moves the hand, whose inertia the wrist reads, and fed back that diverged in
the air) and moves its set-point back by the yield's part across the surface (the force loop
owns the part along the normal), so the apex that actually touches lands on the stroke.
The friction's share (the fit's remainder, about 0.1 mm at 3 N) is not modelled.

The yield is not the grip's alone: a force pushed onto the held pen in free space
(``applyExternalForce`` at the apex) moves it by less than 1 um; it appears with the pen in
contact, where the solver (50 iterations) shares the contact's push between the grip and the
arm. At 200 iterations it was 0.21 mm across the axis at 3 N instead of 0.85 mm.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

#: The lever at which the grip's compliance was measured [m] (grasp to apex).
MEASURED_LEVER_M = 0.0825


@dataclass(frozen=True)
class GripCompliance:
    """The held pen's yield under a force at its apex: ``axial_m_per_n`` [m/N] along the pen
    axis, ``turn_rad_per_nm`` [rad/(N m)] of turn about the grasp point per unit of torque
    there. Both zero: a rigid grip (no correction)."""

    axial_m_per_n: float = 1.2e-4
    turn_rad_per_nm: float = 0.68e-3 / MEASURED_LEVER_M ** 2

    def deflection(self, force_world: npt.ArrayLike, axis_world: npt.ArrayLike, lever_m: float) -> np.ndarray:
        """(3,) [m, world] how far the apex moves from its unloaded place in the hand under
        ``force_world`` (3,) [N], the force the surface puts on the apex; ``axis_world`` (3,)
        the pen's unit axis (apex toward cap), ``lever_m`` [m] the grasp point's distance from
        the apex along it. Small-angle: the turn moves the apex across the axis by
        turn * lever, the torque being lever times the force across the axis."""
        f = np.asarray(force_world, dtype=float)
        a = np.asarray(axis_world, dtype=float)
        f_axial = float(f @ a)
        f_across = f - f_axial * a
        return self.axial_m_per_n * f_axial * a + self.turn_rad_per_nm * lever_m ** 2 * f_across

    @property
    def rigid(self) -> bool:
        """True when the grip does not yield (both compliances zero)."""
        return self.axial_m_per_n == 0.0 and self.turn_rad_per_nm == 0.0

