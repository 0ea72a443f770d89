"""MapStrokes, DrawWithImpedance and RecoverError in small trees on a real plant.

Quality is judged from the plant's ground truth: the ink it recorded against
the planned strokes, and the true tip force.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import py_trees
import pytest
import trimesh
from skilltest import Status, blackboard, context, tick_tree

from drawbot.config.scene import FaultsConfig, GraspFault, SceneConfig, TargetFault
from drawbot.control.detection import ErrorDetector
from drawbot.drawing.metrics import force_in_band, ink_metrics
from sim.evaluate import landed_plan
from sim.session import Session
from skills import keys
from skills.draw import DrawParams, DrawWithImpedance
from skills.mapstrokes import MapStrokes, MapStrokesParams
from skills.pick import Pick, PickParams
from skills.recover import RecoverError, RecoverParams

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


def _draw_tree(pen: str, draw: DrawWithImpedance, height: float = 0.05, size: float = 0.02
               ) -> py_trees.behaviour.Behaviour:
    recover = py_trees.decorators.SuccessIsFailure("recover then retry", RecoverError("recover", RecoverParams(pen=pen)))
    loop = py_trees.decorators.Retry("draw loop", py_trees.composites.Selector(
        "draw or recover", memory=True, children=[draw, recover]), num_failures=4)
    return py_trees.composites.Sequence("job", memory=True, children=[
        MapStrokes("map", MapStrokesParams(artwork="circle", size=size, height=height, pens=(pen,))),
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


def test_a_target_displaced_after_perception_is_still_inked_where_planned() -> None:
    """3 mm farther from the robot than the belief has it: the force loop finds the surface,
    and touch finds the offset, from the two probes on. A 40 mm circle spans 56 degrees of
    the 40 mm cylinder, so the offset would move its sides 1.4 mm across the surface (62 % coverage on the object
    without touch localization, 87 % without the probes before the first stroke)."""
    c = np.array(SceneConfig().target.position)
    away = 0.003 * c / np.linalg.norm(c)
    with _session(TargetFault(offset=(float(away[0]), float(away[1]), 0.0))) as session:
        ctx = context(session)
        draw = DrawWithImpedance("draw", DrawParams(pen="red"))
        history = tick_tree(_draw_tree("red", draw, size=0.04), ctx)
        assert history[-1]["job"] == Status.SUCCESS
        moved = session.plant.T_world_target.distance_to(session.belief.target.T_world_object)
        assert abs(moved - 0.003) < 1e-6
        coverage, dev, in_band = _layer_quality(session, ctx, "red")  # on the object, where planned
        assert coverage >= 0.98 and dev <= 0.3 and in_band >= 0.95, (coverage, dev, in_band)
        touch = blackboard(keys.TOUCH)
        estimate = np.array(touch["offset_m"])  # type: ignore[index]
        assert touch["readings"] > 30 and touch["near_weight"] < 0.01  # type: ignore[index]
        assert np.linalg.norm(estimate[:2] - away) < 0.0006, (estimate, away)
        assert abs(estimate[2]) < 1e-4  # the side of a cylinder says nothing about height
        # Two probes before the first stroke find the offset: the drawing starts shifted by it
        # (nothing left to move in the air at the first contact).
        events = [e for e in ctx.events if e["kind"] in ("touch", "relocate")]  # type: ignore[attr-defined]
        assert [(e["kind"], e.get("after")) for e in events] == [("touch", "probe"), ("touch", "stroke")]
        assert events[0]["readings"] == 2
        assert np.linalg.norm(np.array(events[0]["offset_mm"][:2]) * 1e-3 - away) < 0.0006, events[0]
        assert blackboard(keys.DRAW_PROGRESS)["red"]["recoveries"] == 0  # type: ignore[index]


def test_an_error_lifts_skips_the_point_and_continues(monkeypatch: pytest.MonkeyPatch) -> None:
    original = ErrorDetector.check
    fired: list[int] = []

    def failing_check(self: ErrorDetector, k: int, force_n: float, t_s: float,
                      deviation_m: Callable[[], float]) -> str | None:
        if k >= 30 and not fired:
            fired.append(k)
            return f"injected deviation at stroke {self.stroke} point {k}"
        return original(self, k, force_n, t_s, deviation_m)

    monkeypatch.setattr(ErrorDetector, "check", failing_check)
    with _session() as session:
        ctx = context(session)
        draw = DrawWithImpedance("draw", DrawParams(pen="blue"))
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


def test_the_pen_is_lifted_over_a_sharp_edge_and_set_down_beyond_it() -> None:
    """A circle across a box edge: at each crossing the pen leaves the surface, swings round
    in the air and lands on the other face; the ink covers both faces without a recovery."""
    from drawbot.config.scene import TargetSpec

    scene = SceneConfig(target=TargetSpec(shape="box", size=(0.1, 0.1, 0.1), position=(0.56, -0.12),
                                          yaw=np.radians(45.0)))
    with Session(scene, FaultsConfig(grasp=NO_GRASP_FAULT), seed=2) as session:
        ctx = context(session)
        draw = DrawWithImpedance("draw", DrawParams(pen="black"))
        tree = py_trees.composites.Sequence("job", memory=True, children=[
            MapStrokes("map", MapStrokesParams(artwork="circle", size=0.04, height=0.076, pens=("black",))),
            Pick("pick", PickParams(pen="black")), draw])
        history = tick_tree(tree, ctx)
        assert history[-1]["job"] == Status.SUCCESS and history[-1]["draw"] == Status.SUCCESS
        rows = ctx.samples["draw"]
        swing = [r for r in rows if r["phase"] == "swing"]
        assert swing, ("no swing over the edge", sorted({r["phase"] for r in rows}), [e for e in ctx.events if e["kind"] == "contact"])
        assert max(r["force_n"] for r in swing) < 0.6 * 3.0  # in the air, not pressing
        assert max(r["depth_mm"] for r in swing) <= -2.9  # held off the surface by the clearance
        turned = [r["turn_deg"] for r in swing]
        assert max(turned) - min(turned) > 60.0  # the pen turned round the edge while off it
        contacts = [e for e in ctx.events if e["kind"] == "contact"]
        assert len(contacts) == 3  # face, other face, first face again: two crossings
        assert not [e for e in ctx.events if e["kind"] in ("draw_error", "recovery")]
        coverage, mean_dev, share = _layer_quality(session, ctx, "black")
        assert coverage >= 0.97 and mean_dev <= 0.5 and share >= 0.95, (coverage, mean_dev, share)


def test_a_stroke_across_the_facets_of_a_mesh_target_keeps_the_tip_force_in_band(tmp_path: Path) -> None:
    """A 20 mm circle on a cylinder given as a 64-section mesh file (3.9 mm facets) at the
    default 20 mm/s: the plant's true tip force stays in band across every facet edge it
    crosses (2.2-3.4 N). Before the plant's contact breaking threshold was narrowed for
    triangle meshes (sim/contact_surface.py) the force fell to 0 N at facet edges (a fifth of
    the time) and came back at up to 8.4 N: 62 % in band, 92 % coverage."""
    from drawbot.config.scene import TargetSpec

    path = tmp_path / "cylinder64.ply"
    mesh = trimesh.creation.cylinder(radius=0.04, height=0.1, sections=64)
    v = np.array(mesh.vertices)
    v[int(np.argmax(v[:, 0] - 10.0 * (v[:, 2] > 0))), 0] -= 0.005  # a dent at the back: not convex, so
    mesh.vertices = v  # the plant collides with it as a triangle mesh, not as its hull
    mesh.export(path)
    scene = SceneConfig(target=TargetSpec(shape="mesh", mesh=str(path)))
    with Session(scene, FaultsConfig(grasp=NO_GRASP_FAULT), seed=2) as session:
        assert session.plant.target.triangle_mesh
        ctx = context(session)
        draw = DrawWithImpedance("draw", DrawParams(pen="black"))
        tree = py_trees.composites.Sequence("job", memory=True, children=[
            MapStrokes("map", MapStrokesParams(artwork="circle", size=0.02, height=0.05, pens=("black",))),
            Pick("pick", PickParams(pen="black")), draw])
        history = tick_tree(tree, ctx)
        assert history[-1]["job"] == Status.SUCCESS
        (contact,) = [e for e in ctx.events if e["kind"] == "contact"]
        trace = [(t, f) for t, pen, f in session.plant.ink.force_log
                 if pen == "black" and contact["t_start"] + 0.2 <= t <= contact["t_end"] - 0.2]
        forces = np.array([f for _, f in trace])
        assert forces.min() >= 1.5 and forces.max() <= 4.5, (forces.min(), forces.max())  # no drop-out, no spike
        # The ink crossed facet edges: its points lie on the sides of at least 5 facets.
        ink = session.plant.ink.traces["black"].array()
        facet = np.floor(np.arctan2(ink[:, 1], ink[:, 0]) / (2 * np.pi / 64))
        assert len(np.unique(facet)) >= 5
        coverage, mean_dev, share = _layer_quality(session, ctx, "black")
        assert coverage >= 0.98 and mean_dev <= 0.3 and share >= 0.98, (coverage, mean_dev, share)


def test_the_pen_stays_down_at_a_stroke_end_until_the_tip_has_reached_it() -> None:
    """An open stroke (the letter I, 20 mm) at 40 mm/s: the arm's set-point reaches the end
    before the tip does (the ink stopped 0.95 mm short when the pen lifted at once); the pen is
    lifted only once the tip has caught up, and the ink reaches within 0.55 mm of the last
    point (the in-hand and contact offsets seen along the whole stroke)."""
    with _session() as session:
        ctx = context(session)
        draw = DrawWithImpedance("draw", DrawParams(pen="black", speed=0.04))
        tree = py_trees.composites.Sequence("job", memory=True, children=[
            MapStrokes("map", MapStrokesParams(artwork="text", text="I", size=0.02, height=0.05, pens=("black",))),
            Pick("pick", PickParams(pen="black")), draw])
        history = tick_tree(tree, ctx)
        assert history[-1]["job"] == Status.SUCCESS and history[-1]["draw"] == Status.SUCCESS
        plan = blackboard(keys.DRAWING)["black"]  # type: ignore[index]
        ink = session.plant.ink.traces["black"].array()
        for stroke in plan.points_surface():
            assert float(np.linalg.norm(stroke[-1] - stroke[0])) > 0.015  # open: the end is not the start
            end_gap = float(np.min(np.linalg.norm(ink - stroke[-1], axis=1)))
            assert end_gap < 0.7e-3, end_gap
        rows = ctx.samples["draw"]
        caught = [r for r in rows if r["phase"] == "catch_up"]
        assert caught and min(r["force_n"] for r in caught) > 0.6 * 3.0  # held down, in force control
        coverage, dev, in_band = _layer_quality(session, ctx, "black")
        assert coverage >= 0.99 and dev <= 0.5 and in_band >= 0.95, (coverage, dev, in_band)


def test_the_skill_parameters_fill_every_controller_field_by_its_unitless_name() -> None:
    from dataclasses import replace

    from drawbot.control.drawing_config import DrawingConfig
    from skills.draw import DrawParams

    assert DrawParams(pen="black").control() == DrawingConfig()
    tuned = replace(DrawParams(pen="black"), speed=0.01, edge_turn=0.5, max_turn_rate=0.2, loss_time=0.4)
    control = tuned.control()
    assert (control.speed_mps, control.edge_turn_rad, control.max_turn_rate_rad_s, control.loss_time_s) == \
        (0.01, 0.5, 0.2, 0.4)


def test_mapstrokes_gives_each_layer_the_pen_nearest_its_colour_and_says_so() -> None:
    """The pig face (pink outline, black eyes, red cheek) with no pens given: the outline and
    the cheek go to the red pen, the eyes to the black; the choice is an event."""
    with _session() as session:
        ctx = context(session)
        mapper = MapStrokes("map", MapStrokesParams(artwork="face", size=0.03, height=0.05))
        history = tick_tree(py_trees.composites.Sequence("job", memory=True, children=[mapper]), ctx)
        assert [h["map"] for h in history] == [Status.SUCCESS]
        plans = blackboard(keys.DRAWING)
        assert sorted(plans) == ["black", "red"]  # type: ignore[arg-type]
        (event,) = [e for e in ctx.events if e["kind"] == "pens_assigned"]
        assert [(c["layer"], c["pen"], c["how"]) for c in event["layers"]] == [
            ("outline", "red", "nearest colour"), ("eyes", "black", "nearest colour"),
            ("cheek", "red", "nearest colour")]


def test_mapstrokes_refuses_a_drawing_that_runs_onto_the_face_the_target_stands_on() -> None:
    """A 70 mm circle anchored 30 mm up the cylinder reaches round its bottom edge (a
    drawing the tree loader would refuse is built here directly): FAILURE, nothing written."""
    with _session() as session:
        ctx = context(session)
        mapper = MapStrokes("map", MapStrokesParams(artwork="circle", size=0.07, height=0.03, pens=("black",)))
        history = tick_tree(py_trees.composites.Sequence("job", memory=True, children=[mapper]), ctx)
        assert history[-1]["map"] == Status.FAILURE
        assert "runs onto the face the target stands on" in mapper.feedback_message
        assert blackboard(keys.DRAWING) is None
