"""The belief's tracking IK (Belief.ik_track_pose), as a drawing loop uses it: small steps along
a line, each from the last answer, with the pseudo-inverse reused between nearby steps."""

from __future__ import annotations

import numpy as np
import pytest

import sim.ik as ik_module
from drawbot.config.scene import SceneConfig
from drawbot.geometry import Pose
from sim.belief import Belief
from sim.panda import HOME_Q


def test_tracking_a_line_in_small_steps_stays_on_it_with_few_jacobians(monkeypatch: pytest.MonkeyPatch) -> None:
    b = Belief(SceneConfig())
    try:
        calls = []
        jacobian = ik_module.p.calculateJacobian

        def counted(*args, **kwargs):  # type: ignore[no-untyped-def]
            calls.append(1)
            return jacobian(*args, **kwargs)

        monkeypatch.setattr(ik_module.p, "calculateJacobian", counted)
        q = np.array(HOME_Q, dtype=float)
        start = b.fk(q)
        tcp = start
        steps = 100  # 0.33 mm each: 20 mm/s at 60 Hz
        worst = 0.0
        for k in range(1, steps + 1):
            target = Pose(start.position + np.array([0.0, 0.00033 * k, -0.0001 * k]), start.quaternion)
            q, tcp_new = b.ik_track_pose(target, q, tcp)
            tcp = tcp_new if tcp_new is not None else b.fk(q)
            worst = max(worst, b.fk(q).distance_to(target))
        assert worst < 1e-4, worst  # within the tracking tolerance at every step
        assert len(calls) < steps / 2, len(calls)  # the pseudo-inverse served several steps
    finally:
        b.close()
