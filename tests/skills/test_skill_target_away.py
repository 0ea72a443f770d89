"""A first contact far past the believed surface, after the pen's grip was measured: the
target moved, not the pen. DrawWithImpedance in a small tree on a real plant, judged from
the plant's ground truth (where the target stands, the ink it recorded)."""

from __future__ import annotations

import numpy as np
import py_trees
from skilltest import Status, blackboard, context, tick_tree

from drawbot.config.scene import FaultsConfig, GraspFault, SceneConfig, TargetFault
from drawbot.drawing.metrics import ink_metrics
from sim.session import Session
from skills import keys
from skills.draw import DrawParams, DrawWithImpedance
from skills.inhand import InHandEstimate, InHandEstimateParams
from skills.mapstrokes import MapStrokes, MapStrokesParams
from skills.pick import Pick, PickParams


def test_a_target_6_mm_further_than_believed_is_found_by_touch_and_drawn_on() -> None:
    """The target moves 6 mm away from the robot when the pen is grasped (after perception
    looked), past the 5 mm a pen moved in the hand is told by. The in-hand estimate says the
    pen sits where the belief has it, so the probe's contact, 6 mm past the believed surface,
    is the target's offset: no 'moved in the hand' failure, the drawing is shifted onto the
    real surface and inked where planned."""
    c = np.array(SceneConfig().target.position)
    away = 0.006 * c / np.linalg.norm(c)
    faults = FaultsConfig(grasp=GraspFault(axial=0.0, tilt=0.0),
                          target=TargetFault(offset=(float(away[0]), float(away[1]), 0.0)))
    with Session(SceneConfig(), faults, seed=2) as session:
        ctx = context(session)
        draw = DrawWithImpedance("draw", DrawParams(pen="red"))
        root = py_trees.composites.Sequence("job", memory=True, children=[
            MapStrokes("map", MapStrokesParams(artwork="circle", size=0.03, height=0.05, pens=("red",))),
            Pick("pick", PickParams(pen="red")), InHandEstimate("in hand", InHandEstimateParams(pen="red")), draw])
        history = tick_tree(root, ctx)
        assert history[-1]["job"] == Status.SUCCESS
        started = next(i for i, h in enumerate(history) if h["draw"] == Status.RUNNING)
        assert all(h["draw"] == Status.RUNNING for h in history[started:-1])
        assert history[-1]["draw"] == Status.SUCCESS
        assert blackboard(keys.IN_HAND)["red"]["applied"] is True  # type: ignore[index]
        kinds = [e["kind"] for e in ctx.events]  # type: ignore[attr-defined]
        assert "draw_error" not in kinds and "unrecoverable" not in kinds
        # The first contact on the target was the probe's, read as the target's offset.
        first_touch = next(e for e in ctx.events if e["kind"] in ("target_away", "touch"))  # type: ignore[attr-defined]
        assert first_touch["kind"] == "target_away" and 5.0 < first_touch["depth_mm"] < 7.5, first_touch
        # Ground truth: the target's real offset from the belief, and the estimate of it.
        truth = session.plant.T_world_target.position - session.belief.target.T_world_object.position
        estimate = np.array(blackboard(keys.TOUCH)["offset_m"])  # type: ignore[index]
        assert np.linalg.norm(estimate[:2] - truth[:2]) < 0.0008, (estimate, truth)
        progress = blackboard(keys.DRAW_PROGRESS)["red"]  # type: ignore[index]
        assert progress["done"] is True and progress["recoveries"] == 0
        plan = blackboard(keys.DRAWING)["red"]  # type: ignore[index]
        m = ink_metrics(plan.points_surface(), session.plant.ink.traces["red"].array())
        assert m.coverage >= 0.98 and m.mean_dev_mm <= 0.4, (m.coverage, m.mean_dev_mm)
