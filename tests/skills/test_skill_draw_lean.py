"""DrawWithImpedance leaning the pen: a small circle low on the cylinder, next to the table,
where no roll draws along the normal. Judged from the plant's ground truth: the ink against
the plan, the true tip force, and the true pen axis against the surface normal."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import py_trees
import pytest
from skilltest import Status, blackboard, context, tick_tree

from drawbot.bt.loader import load_tree_file
from drawbot.config.scene import FaultsConfig, GraspFault, SceneConfig
from drawbot.drawing.metrics import force_in_band, ink_metrics
from drawbot.errors import ConfigError, PlanningFailed
from drawbot.planning.lean import choose_leaned_roll
from sim.session import Session
from skills import keys
from skills.draw import DrawParams, DrawWithImpedance
from skills.mapstrokes import MapStrokes, MapStrokesParams
from skills.pick import Pick, PickParams

PEN = "black"
HEIGHT_M = 0.016  # the circle's centre above the table (the cylinder stands on it)
SIZE_M = 0.012


def test_a_circle_by_the_table_is_drawn_leaning_inked_at_the_target_force() -> None:
    with Session(SceneConfig(), FaultsConfig(grasp=GraspFault(axial=0.0, tilt=0.0)), seed=2) as session:
        ctx = context(session)
        draw = DrawWithImpedance("draw", DrawParams(pen=PEN))
        tree = py_trees.composites.Sequence("job", memory=True, children=[
            MapStrokes("map", MapStrokesParams(artwork="circle", size=SIZE_M, height=HEIGHT_M, pens=(PEN,))),
            Pick("pick", PickParams(pen=PEN)), draw])
        history = tick_tree(tree, ctx)
        assert history[-1]["job"] == Status.SUCCESS
        started = next(i for i, h in enumerate(history) if h["draw"] == Status.RUNNING)
        assert all(h["draw"] == Status.RUNNING for h in history[started:-1])
        assert blackboard(keys.DRAW_PROGRESS)[PEN]["done"] is True  # type: ignore[index]
        plan = blackboard(keys.DRAWING)[PEN]  # type: ignore[index]
        stroke = plan.strokes[0]

        # Along the normal no roll can draw it (asked of the belief from where the arm is now).
        belief = session.belief
        T_pen_tcp = belief.attachment.T_tcp_pen.inverse()  # type: ignore[union-attr]
        checks = (stroke.poses, 0, T_pen_tcp, session.robot.joint_positions(), belief.ik, belief.ik_local,
                  lambda q: belief.collisions(q, ignore_pens=(PEN,)), belief.panda.lower, belief.panda.upper, PEN)
        try:
            choose_leaned_roll(*checks, max_lean_rad=0.0)
            raise AssertionError("the circle is drawable along the normal: the test does not test leaning")
        except PlanningFailed as exc:
            assert "vs table" in exc.reason, exc.reason

        leans = [e for e in ctx.events if e["kind"] == "stroke_lean"]
        assert len(leans) == 1 and 5.0 <= leans[0]["max_deg"] <= 30.0, leans
        ink = session.plant.ink.traces[PEN].array()
        m = ink_metrics(plan.points_surface(), ink)
        contacts = [(e["t_start"], e["t_end"]) for e in ctx.events if e["kind"] == "contact"]
        log = session.plant.ink.force_log
        in_band = force_in_band([t for t, _, _ in log], [f for _, _, f in log], contacts, 3.0, 1.0)
        assert m.coverage >= 0.98 and m.mean_dev_mm <= 0.5 and in_band >= 0.95, (m.coverage, m.mean_dev_mm, in_band)
        forces = np.array(session.plant.ink.traces[PEN].force)
        assert len(forces) > 50 and forces.min() >= session.scene.plant.ink_threshold


@pytest.mark.parametrize(("skill", "value", "limit"), [("DrawWithImpedance", "70deg", "over the limit of 60 deg"),
                                                       ("RefineReplan", "-5deg", "under the limit of 0 deg")])
def test_max_lean_is_checked_when_the_tree_loads(tmp_path: Path, skill: str, value: str, limit: str) -> None:
    tree = tmp_path / "lean.yaml"
    tree.write_text(f"tree:\n  {skill}: {{pen: black, max_lean: {value}}}\n")
    with pytest.raises(ConfigError, match=f"lean.yaml:2:.*{skill}.max_lean: .* is {limit} for the pen's lean"):
        load_tree_file(tree)
