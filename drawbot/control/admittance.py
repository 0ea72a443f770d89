"""Admittance along the surface normal on top of joint position control.

The commanded tip sits ``depth`` below the nominal surface point (along -n).
Each control step moves it toward the target force:
``depth += clip(gain * (F_target - F) * dt, ±max_speed * dt)`` — a first-order
admittance (Hogan's impedance with the mass and stiffness terms dropped, the
arm's position loop providing the stiffness). PROBES.md measured this law at
240 Hz: 100 % in a ±0.5 N band at 2 cm/s on flat, displaced and rising
surfaces with gain 0.01 m/(N·s) and 10 mm/s; it needs gain ≥ surface speed /
0.5 N and oscillates at 0.2.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class AdmittanceGains:
    """Target force [N], gain [m/(N·s)], speed limit [m/s], depth range [m]."""

    target_n: float = 3.0
    gain: float = 0.01
    max_speed: float = 0.010
    min_depth: float = -0.015
    max_depth: float = 0.012


class NormalAdmittance:
    """The depth [m] of the commanded tip below the nominal surface, driven by force error."""

    def __init__(self, gains: AdmittanceGains, depth: float = 0.0) -> None:
        self.gains = gains
        self.depth = depth

    def update(self, force_n: float, dt: float, target_n: float | None = None) -> float:
        g = self.gains
        goal = g.target_n if target_n is None else target_n
        step = g.gain * (goal - force_n) * dt
        limit = g.max_speed * dt
        self.depth = min(g.max_depth, max(g.min_depth, self.depth + max(-limit, min(limit, step))))
        return self.depth

    @property
    def saturated(self) -> bool:
        """True at the deepest allowed depth (the surface is not where it should be)."""
        return self.depth >= self.gains.max_depth - 1e-9
