"""DrawWithImpedance across the facets of a coarse triangle mesh, judged by the plant's truth.

The plant's true tip force (``Plant.ink.force_log``) is judged, not the wrist's reading: the
edges between small triangles give Bullet contacts whose normals are tens of degrees off the
surface (sim/contact_surface.py), and the tip force must stay in band across them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import py_trees
import trimesh
from skilltest import Status, blackboard, context, tick_tree

from drawbot.config.scene import FaultsConfig, GraspFault, SceneConfig, TargetSpec
from drawbot.drawing.metrics import force_in_band, ink_metrics
from sim.session import Session
from skills import keys
from skills.draw import DrawParams, DrawWithImpedance
from skills.mapstrokes import MapStrokes, MapStrokesParams
from skills.pick import Pick, PickParams

SCALE = 0.12  # the profile is 1 high: 120 mm
HEIGHT_M = 0.02
SECTIONS = 96
SIZE_M = 0.018


def _vase(path: Path) -> Path:
    """A vase 120 mm tall, a profile of 40 rings revolved in 96 sections (3-4 mm facets, about
    2 deg between neighbours, as the object corpus makes its vase), open at the top: a triangle
    mesh to the plant, not a hull."""
    z = np.linspace(0.0, 1.0, 40)
    r = 0.32 + 0.12 * np.sin(np.pi * 1.4 * z) + 0.05 * z
    mesh = trimesh.creation.revolve(np.column_stack([np.r_[0.0, r], np.r_[0.0, z]]), sections=SECTIONS)
    mesh.apply_scale(SCALE)
    mesh.export(path)
    return path


def test_a_circle_across_the_facets_of_a_coarse_vase_keeps_the_true_tip_force_in_band(tmp_path: Path) -> None:
    """An 18 mm circle low on the vase's bulge (where the surface faces 24 deg down) crosses the
    edges of its sections and rings: the tip, moving through the stroke (RUNNING every tick
    until it ends), inks it, and the plant's true tip force is within 3 +- 1 N for more than
    82 % of the contact time: 85.6 % with the mesh's stiff contact spring, 78.3 % with Bullet's
    rigid contact (seed 2; the corpus's vase: 95 % against 78 %). About 35 s."""
    scene = SceneConfig(target=TargetSpec(shape="mesh", mesh=str(_vase(tmp_path / "vase.ply"))))
    with Session(scene, FaultsConfig(grasp=GraspFault(axial=0.0, tilt=0.0)), seed=2) as session:
        assert session.plant.target.triangle_mesh
        ctx = context(session)
        draw = DrawWithImpedance("draw", DrawParams(pen="black"))
        tree = py_trees.composites.Sequence("job", memory=True, children=[
            MapStrokes("map", MapStrokesParams(artwork="circle", size=SIZE_M, height=HEIGHT_M, pens=("black",))),
            Pick("pick", PickParams(pen="black")), draw])
        history = tick_tree(tree, ctx)
        assert all(h["job"] == Status.RUNNING for h in history[:-1])
        assert history[-1]["job"] == Status.SUCCESS and history[-1]["draw"] == Status.SUCCESS
        assert set(blackboard(keys.DRAWING)) == {"black"}  # type: ignore[arg-type]
        (contact,) = [e for e in ctx.events if e["kind"] == "contact"]
        log = session.plant.ink.force_log
        share = force_in_band([t for t, _, _ in log], [f for _, _, f in log],
                              [(contact["t_start"], contact["t_end"])], 3.0, 1.0)
        ink = session.plant.ink.traces["black"].array()
        section = np.floor(np.arctan2(ink[:, 1], ink[:, 0]) / (2 * np.pi / SECTIONS))
        assert len(np.unique(section)) >= 5  # the ink crossed facet edges round the axis (and rings)
        m = ink_metrics(blackboard(keys.DRAWING)["black"].points_surface(), ink)  # type: ignore[index]
        assert m.coverage >= 0.98 and m.mean_dev_mm <= 0.4, (m.coverage, m.mean_dev_mm)
        assert share > 0.82, share
