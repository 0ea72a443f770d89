"""MapStrokes, DrawWithImpedance and RecoverError in small trees on a real plant.

Quality is judged from the plant's ground truth: the ink it recorded against
the planned strokes, and the true tip force.
"""

from __future__ import annotations


import numpy as np
import py_trees
from skilltest import Status, blackboard, context, tick_tree

from drawbot.config.scene import FaultsConfig, GraspFault, SceneConfig, TargetFault
from drawbot.drawing.metrics import force_in_band, ink_metrics
from sim.evaluate import landed_plan
from sim.session import Session
from skills import keys
from skills.draw import DrawParams, DrawWithImpedance, RecoverError, RecoverParams
from skills.mapstrokes import MapStrokes, MapStrokesParams
from skills.pick import Pick, PickParams

NO_GRASP_FAULT = GraspFault(axial=0.0, tilt=0.0)


def _session(target_fault: TargetFault | None = None) -> Session:
    faults = FaultsConfig(grasp=NO_GRASP_FAULT, target=target_fault or TargetFault())
    return Session(SceneConfig(), faults, seed=2)


def _layer_quality(session: Session, ctx: object, pen: str, landed: bool = False) -> tuple[float, float, float]:
    plan = blackboard(keys.DRAWING)[pen]  # type: ignore[index]
    ink = session.plant.ink.traces[pen].array()
    if landed:
        strokes = landed_plan(session.plant, [s.points_m for s in plan.strokes], [s.normals for s in plan.strokes])
    else:
        strokes = plan.points_surface()
    m = ink_metrics(strokes, ink)
    contacts = [(e["t_start"], e["t_end"]) for e in ctx.events if e["kind"] == "contact"]  # type: ignore[attr-defined]
    log = session.plant.ink.force_log
    share = force_in_band([t for t, _, _ in log], [f for _, _, f in log], contacts, 3.0, 1.0)
    return m.coverage, m.mean_dev_mm, share


def _draw_tree(pen: str, draw: DrawWithImpedance, height: float = 0.05) -> py_trees.behaviour.Behaviour:
    recover = py_trees.decorators.SuccessIsFailure("recover then retry", RecoverError("recover", RecoverParams(pen=pen)))
    loop = py_trees.decorators.Retry("draw loop", py_trees.composites.Selector(
        "draw or recover", memory=True, children=[draw, recover]), num_failures=4)
    return py_trees.composites.Sequence("job", memory=True, children=[
        MapStrokes("map", MapStrokesParams(artwork="circle", size=0.02, height=height, pens=(pen,))),
        Pick("pick", PickParams(pen=pen)), loop])



def test_circle_on_the_cylinder_is_inked_at_the_target_force() -> None:
    with _session() as session:
        ctx = context(session)
        draw = DrawWithImpedance("draw", DrawParams(pen="black"))
        history = tick_tree(_draw_tree("black", draw), ctx)
        assert history[-1]["job"] == Status.SUCCESS
        started = next(i for i, h in enumerate(history) if h["draw"] == Status.RUNNING)
        assert all(h["draw"] == Status.RUNNING for h in history[started:-1])
        assert blackboard(keys.DRAW_PROGRESS)["black"]["done"] is True  # type: ignore[index]
        coverage, dev, in_band = _layer_quality(session, ctx, "black")
        assert coverage >= 0.98 and dev <= 0.5 and in_band >= 0.95, (coverage, dev, in_band)
        # Ink only where the tip pressed above the threshold.
        forces = np.array(session.plant.ink.traces["black"].force)
        assert len(forces) > 100 and forces.min() >= session.scene.plant.ink_threshold
        # ... and the threshold really filters: steps where the tip touched lightly (during the
        # approach and lift) left no ink.
        threshold = session.scene.plant.ink_threshold
        light = {round(t, 6) for t, pen, f in session.plant.ink.force_log if pen == "black" and 0.0 < f < threshold}
        inked = {round(t, 6) for t in session.plant.ink.traces["black"].time}
        assert light and not (light & inked)


def test_a_target_displaced_after_perception_is_still_inked() -> None:
    # 3 mm farther from the robot than the belief has it: impedance has to find it.
    c = np.array(SceneConfig().target.position)
    away = 0.003 * c / np.linalg.norm(c)
    with _session(TargetFault(offset=(float(away[0]), float(away[1]), 0.0))) as session:
        ctx = context(session)
        draw = DrawWithImpedance("draw", DrawParams(pen="red"))
        history = tick_tree(_draw_tree("red", draw), ctx)
        assert history[-1]["job"] == Status.SUCCESS
        moved = session.plant.T_world_target.distance_to(session.belief.target.T_world_object)
        assert abs(moved - 0.003) < 1e-6
        # Along the normal the force loop absorbs the error: the ink follows the plan as it
        # lands on the true surface. Laterally a curved target shifts the drawing by up to
        # offset * sin(angle from the anchor normal), which only new perception can fix.
        coverage, dev, in_band = _layer_quality(session, ctx, "red", landed=True)
        assert coverage >= 0.98 and in_band >= 0.95, (coverage, dev, in_band)
        strict, _, _ = _layer_quality(session, ctx, "red")
        assert strict > 0.5


def test_an_error_lifts_skips_the_point_and_continues() -> None:
    with _session() as session:
        ctx = context(session)
        draw = DrawWithImpedance("draw", DrawParams(pen="blue"))
        original = draw._check
        fired = []

        def failing_check(si, k, *args):  # type: ignore[no-untyped-def]
            if k >= 30 and not fired:
                fired.append(k)
                draw._fail(si, k + 1, args[-3], f"injected deviation at stroke {si} point {k}",
                           (args[-2], args[-1]))
            return original(si, k, *args)

        draw._check = failing_check  # type: ignore[method-assign]
        history = tick_tree(_draw_tree("blue", draw), ctx)
        assert history[-1]["job"] == Status.SUCCESS
        failed_at = fired[0]
        errors = [e for e in ctx.events if e["kind"] == "draw_error"]
        recoveries = [e for e in ctx.events if e["kind"] == "recovery"]
        contacts = [e for e in ctx.events if e["kind"] == "contact"]
        assert [e["index"] for e in errors] == [failed_at]
        assert len(recoveries) == 1 and recoveries[0]["index"] == failed_at
        assert contacts[0]["start_index"] == 0 and contacts[1]["start_index"] == failed_at + 1
        assert blackboard(keys.DRAW_PROGRESS)["blue"]["recoveries"] == 1  # type: ignore[index]
        coverage, _, _ = _layer_quality(session, ctx, "blue")
        assert coverage > 0.95  # skipping one 1 mm point costs at most that point


def test_contact_far_past_the_believed_surface_asks_for_a_new_in_hand_estimate() -> None:
    """The target 8 mm further than believed looks, to the pen, like a pen that has slid 8 mm
    into the hand: skipping points cannot help. Drawing fails saying so without advancing the
    index, and RecoverError lifts and reports it unrecoverable by skipping (the tree then
    re-estimates the pen in the hand)."""
    c = np.array(SceneConfig().target.position)
    away = 0.008 * c / np.linalg.norm(c)
    with _session(TargetFault(offset=(float(away[0]), float(away[1]), 0.0))) as session:
        ctx = context(session)
        draw = DrawWithImpedance("draw", DrawParams(pen="red"))
        recover = RecoverError("recover", RecoverParams(pen="red"))
        job = py_trees.composites.Sequence("job", memory=True, children=[
            MapStrokes("map", MapStrokesParams(artwork="circle", size=0.02, height=0.05, pens=("red",))),
            Pick("pick", PickParams(pen="red")),
            py_trees.composites.Selector("draw or recover", memory=True, children=[
                draw, py_trees.decorators.SuccessIsFailure("recover then retry", recover)])])
        history = tick_tree(job, ctx)
        assert any(h["draw"] == Status.FAILURE for h in history)
        assert history[-1]["recover"] == Status.FAILURE and history[-1]["job"] == Status.FAILURE
        assert "the pen has moved in the hand" in draw.feedback_message
        assert "unrecoverable by skipping points" in recover.feedback_message
        progress = blackboard(keys.DRAW_PROGRESS)["red"]  # type: ignore[index]
        assert progress["stroke"] == 0 and progress["index"] == 0  # nothing drawn, nothing skipped
        assert [e["kind"] for e in ctx.events if e["kind"] in ("draw_error", "unrecoverable")] == \
            ["draw_error", "unrecoverable"]
        assert len(session.plant.ink.traces["red"].points_obj) < 50  # barely touched before stopping
