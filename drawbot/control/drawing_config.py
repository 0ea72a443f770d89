"""The drawing controller's parameters: speeds, forces, thresholds and the edge hop.

SI units throughout. The skill that steps the controller fills them from its YAML
parameters (whose defaults are these).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

import numpy as np


@dataclass(frozen=True)
class DrawingConfig:
    """How the pen is moved along a stroke and pressed onto the surface.

    The tip moves along the stroke at ``speed_mps``, its pen turning at most
    ``max_turn_rate_rad_s``; along the normal an admittance drives the contact force to
    ``force_n`` (``gain`` [m/(N s)]), counted in band within ``band_n``. The approach starts
    ``approach_m`` above the surface at ``approach_speed_mps``; lifts go at ``lift_speed_mps``.
    ``impedance`` false: pure position control onto the believed surface. One control step
    spans ``control_every`` plant steps.

    Error detection (``detect_errors``): a force above ``max_force_n``, a force below a
    quarter of the target for ``loss_time_s``, or a tip ``max_deviation_m`` off the command
    across the surface stops the stroke; so does a first contact deeper than
    ``max_contact_depth_m`` past the believed surface (the pen has moved in the hand).

    At a sharp edge (the pen turns more than ``edge_turn_rad`` within ``edge_span_m`` of tip
    travel) the pen is lifted ``edge_clearance_m`` off the surface, swung round in the air and
    set down again ``edge_landing_m`` beyond the edge (``lift_at_edges`` false: rotated about
    the tip in contact). The tip's contact shell (about 1 mm round, see PROBES.md) landing
    nearer would sit on the edge line itself and ride along it. Before setting down it holds
    still in the air ``edge_settle_s`` and tares the wrist sensor again: the swing leaves the
    reading off by up to 1.5 N (the pen's weight seen from a new hand orientation, and the
    swing's own accelerations), enough to pass for contact 3 mm above the surface.

    Touch localisation (:mod:`drawbot.control.touch`): each contact in the force band says
    how far the real surface is from the believed one along the normal; the target's offset
    estimated from them shifts the drawing. In contact the shift moves the tip across the
    surface at most ``localize_rate_mps``; a first contact that moves it across the surface
    by more than ``relocate_above_m`` lifts the pen, shifts it in the air and sets it down
    again. A probe holds ``probe_dwell_s`` at the target force before its one reading.

    At a stop (a stroke's end, an edge) the arm's set-point is there before the tip is: it
    lags about 1 mm at 20 mm/s. The pen stays down, in force control, until the tip is within
    ``end_tolerance_m`` of the stop across the surface (at most ``end_catch_up_s``), then
    lifts; lifting at once left the last millimetre of every stroke without ink.
    """

    speed_mps: float = 0.02
    force_n: float = 3.0
    band_n: float = 1.0
    gain: float = 0.01
    approach_m: float = 0.012
    approach_speed_mps: float = 0.004
    lift_speed_mps: float = 0.02
    impedance: bool = True
    detect_errors: bool = True
    max_deviation_m: float = 0.003
    max_turn_rate_rad_s: float = 0.5
    max_force_n: float = 12.0
    loss_time_s: float = 0.3
    control_every: int = 4  # 60 Hz at the plant's 240 Hz (less than 1 counts as 1)
    max_contact_depth_m: float = 0.005
    lift_at_edges: bool = True
    edge_turn_rad: float = np.radians(25.0)
    edge_span_m: float = 0.002
    edge_clearance_m: float = 0.003
    edge_landing_m: float = 0.001
    edge_settle_s: float = 0.15
    localize_rate_mps: float = 0.002
    relocate_above_m: float = 0.0003
    probe_dwell_s: float = 0.25
    end_tolerance_m: float = 0.0001
    end_catch_up_s: float = 0.3

    @classmethod
    def from_unitless(cls, params: Any) -> DrawingConfig:
        """The config from an object whose attributes carry each field's name without its unit
        suffix (``speed`` for ``speed_mps``, ``edge_turn`` for ``edge_turn_rad``), already in SI:
        a tree's parameters, which name quantities the way YAML writes them (``speed: 20mm/s``)."""
        return cls(**{f.name: getattr(params, unitless_name(f.name)) for f in fields(cls)})


#: Unit suffixes of the config's field names, longest first.
UNIT_SUFFIXES = ("_rad_s", "_mps", "_rad", "_n", "_m", "_s")


def unitless_name(field_name: str) -> str:
    """``field_name`` without its unit suffix: ``max_turn_rate_rad_s`` -> ``max_turn_rate``."""
    for suffix in UNIT_SUFFIXES:
        if field_name.endswith(suffix):
            return field_name[: -len(suffix)]
    return field_name
