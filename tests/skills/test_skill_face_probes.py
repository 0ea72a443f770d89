"""The target moved after perception, a drawing that sees it along one direction only: the pen
probes where a reading adds most (the grip measured), the face beside a flat one or farther
round a cylinder, so touch finds the offset across the drawing too. DrawWithImpedance in a
small tree on a real plant, judged from the plant's ground truth."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import py_trees
import trimesh
from skilltest import Status, blackboard, context, tick_tree

from drawbot.config.scene import FaultsConfig, GraspFault, SceneConfig, TargetFault, TargetSpec
from drawbot.drawing.metrics import ink_metrics
from drawbot.planning.probes import PROBE_SIGMA_M
from sim.session import Session
from skills import keys
from skills.context import SkillContext
from skills.draw import DrawParams, DrawWithImpedance
from skills.inhand import InHandEstimate, InHandEstimateParams
from skills.mapstrokes import MapStrokes, MapStrokesParams
from skills.pick import Pick, PickParams


def test_a_drawing_on_one_face_is_placed_across_it_by_probing_the_faces_beside_it(tmp_path: Path) -> None:
    """A hexagonal prism (90 mm across its corners) yawed 20 deg, moved [-2, 3] mm when the pen
    is grasped; a 20 mm circle on the face toward the robot. Its own contacts see one normal
    and pin the offset only along it (2.6 mm of the move lies across the face); the two
    probes on the faces beside it pin the rest before any ink."""
    path = tmp_path / "hex.stl"
    trimesh.creation.cylinder(radius=0.045, height=0.09, sections=6).export(path)
    scene = SceneConfig(target=TargetSpec(shape="mesh", mesh=str(path), yaw=float(np.radians(20.0))))
    faults = FaultsConfig(grasp=GraspFault(axial=0.0, tilt=0.0), target=TargetFault(offset=(-0.002, 0.003, 0.0)))
    with Session(scene, faults, seed=1) as session:
        ctx = _map_pick_estimate_draw(session, height_m=0.045)
        assert blackboard(keys.IN_HAND)["black"]["applied"] is True  # type: ignore[index]
        plan = blackboard(keys.DRAWING)["black"]  # type: ignore[index]
        normals = np.vstack([st.normals for st in plan.strokes])
        assert np.all(normals @ normals[0] > 0.9999)  # the drawing is on one face
        truth = session.plant.T_world_target.position - session.belief.target.T_world_object.position
        across = np.cross([0.0, 0.0, 1.0], normals[0])
        assert abs(float(truth @ across)) > 0.002  # what the drawing's own contacts cannot see
        # The probes (stroke numbers after the drawing's: other faces) came first and found it.
        probe = next(e for e in ctx.events if e["kind"] == "touch")
        assert probe["after"] == "probe" and probe["readings"] == 2, probe  # both faces beside it
        assert abs(float(np.array(probe["offset_mm"]) * 1e-3 @ across - truth @ across)) < 0.0006, (probe, truth)
        estimate = np.array(blackboard(keys.TOUCH)["offset_m"])  # type: ignore[index]
        assert np.linalg.norm(estimate[:2] - truth[:2]) < 0.0005, (estimate, truth)
        progress = blackboard(keys.DRAW_PROGRESS)["black"]  # type: ignore[index]
        assert progress["done"] is True and progress["recoveries"] == 0
        m = ink_metrics(plan.points_surface(), session.plant.ink.traces["black"].array())
        assert m.coverage >= 0.98 and m.mean_dev_mm <= 0.4, (m.coverage, m.mean_dev_mm)


def test_a_drawing_on_a_cylinder_is_placed_along_its_tangent_by_probing_farther_round_it() -> None:
    """The 40 mm cylinder moved 3 mm along its tangent (as the robot sees it) when the pen is
    grasped; a 20 mm circle on the side toward the robot. Its own two probes, at normals 28 deg
    apart, leave the tangential offset known to 1.7 mm, and read so little (0.7 mm) that they
    look like perception's error: without more, the estimate after them was 3.0 mm off along the
    tangent and the first stroke relocated 2.1 mm at its first contact. The probe added farther
    round the cylinder brings the sigma below PROBE_SIGMA_M before any ink (0.41 mm), and the
    offset found along the tangent is the plant's within 0.4 mm (0.28 mm)."""
    centre = np.array([0.55, -0.12, 0.0])
    tangent = np.cross([0.0, 0.0, 1.0], -centre / np.linalg.norm(centre))
    faults = FaultsConfig(grasp=GraspFault(axial=0.0, tilt=0.0), target=TargetFault(offset=tuple(0.003 * tangent)))
    with Session(SceneConfig(), faults, seed=2) as session:
        ctx = _map_pick_estimate_draw(session, height_m=0.05)
        events = ctx.events
        plan = next(e for e in events if e["kind"] == "probe_plan")
        assert plan["added"] >= 1 and plan["sigma_after_mm"] < PROBE_SIGMA_M * 1e3 < plan["sigma_before_mm"], plan
        probe = next(e for e in events if e["kind"] == "touch")
        assert probe["after"] == "probe" and probe["readings"] == plan["readings"] + plan["added"], (probe, plan)
        truth = session.plant.T_world_target.position - session.belief.target.T_world_object.position
        found = np.array(probe["offset_mm"]) * 1e-3
        assert abs(float((found - truth) @ tangent)) < 0.0004, (probe, truth)
        progress = blackboard(keys.DRAW_PROGRESS)["black"]  # type: ignore[index]
        assert progress["done"] is True and progress["recoveries"] == 0
        strokes = blackboard(keys.DRAWING)["black"]  # type: ignore[index]
        m = ink_metrics(strokes.points_surface(), session.plant.ink.traces["black"].array())
        assert m.coverage >= 0.98 and m.mean_dev_mm <= 0.4, (m.coverage, m.mean_dev_mm)


def _map_pick_estimate_draw(session: Session, height_m: float) -> SkillContext:
    """Tick map a 20 mm circle at ``height_m``, pick black, estimate it in the hand, draw; assert
    the job succeeds and the draw is RUNNING on every tick from its first until the last."""
    ctx = context(session)
    draw = DrawWithImpedance("draw", DrawParams(pen="black"))
    root = py_trees.composites.Sequence("job", memory=True, children=[
        MapStrokes("map", MapStrokesParams(artwork="circle", size=0.02, height=height_m, pens=("black",))),
        Pick("pick", PickParams(pen="black")), InHandEstimate("in hand", InHandEstimateParams(pen="black")),
        draw])
    history = tick_tree(root, ctx)
    assert history[-1]["job"] == Status.SUCCESS
    started = next(i for i, h in enumerate(history) if h["draw"] == Status.RUNNING)
    assert all(h["draw"] == Status.RUNNING for h in history[started:-1])
    return ctx
