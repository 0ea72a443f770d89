"""The evaluator's in-hand error: after a pick with a grasp fault, the belief's assumed grasp
is off the pen's true pose in the hand by the fault (a real DIRECT plant, Pick ticked in a tree)."""

from __future__ import annotations

import numpy as np
from skilltest import Status, context, make_session, tick_tree

from sim.evaluate import in_hand_error
from skills.pick import Pick, PickParams


def test_the_in_hand_error_of_an_unmeasured_grip_is_the_grasp_fault() -> None:
    with make_session(seed=3, axial=0.004, tilt=np.radians(3.0)) as session:
        ctx = context(session)
        history = tick_tree(Pick("pick", PickParams(pen="black")), ctx)
        assert history[-1]["pick"] == Status.SUCCESS
        att = session.belief.attachment
        assert att is not None and att.pen == "black"
        fault = session.plant.true_displacement()
        assert fault is not None
        err = in_hand_error(session.plant, "black", att.T_tcp_pen)
        assert err is not None
        # The belief assumes the nominal grasp: the tip is off by the fault's slide along the
        # axis (and its tilt swings the tip sideways), the axis by the fault's tilt.
        assert abs(abs(err["axial_mm"]) - abs(fault.axial_m) * 1e3) < 0.5, (err, fault)
        assert err["tip_mm"] >= abs(err["axial_mm"]) - 1e-6
        assert abs(err["axis_deg"] - np.degrees(fault.tilt_rad)) < 0.3, (err, fault)
        assert in_hand_error(session.plant, "red", att.T_tcp_pen) is None
