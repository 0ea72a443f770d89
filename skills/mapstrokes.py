"""MapStrokes: turn the tree's artwork into per-pen 3D drawing plans on the believed target."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import py_trees

from drawbot.bt.registry import quantity, register_skill
from drawbot.drawing import layer_plans
from drawbot.errors import MappingError
from drawbot.mapping import map_drawing
from drawbot.strokes.model import Drawing
from skills import keys
from skills.base import Skill, SkillRun


@dataclass(frozen=True)
class MapStrokesParams:
    artwork: Literal["circle", "star", "text", "svg", "face"] = "circle"
    text: str = "DRAW"
    svg: str = ""
    size: float = quantity("length", 0.03)  # the artwork's larger side on the page
    height: float = quantity("length", 0.05)  # anchor height above the table
    azimuth: float | None = quantity("angle", None)  # side of the target (world yaw); None: facing the robot
    method: str = ""  # a drawbot.mapping method name; empty: the library's default
    pens: tuple[str, ...] = ("black",)  # layer i is drawn by pens[i % len(pens)]
    spacing: float = quantity("length", 0.001)  # point spacing along strokes


def build_artwork(prm: MapStrokesParams) -> Drawing:
    """The 2D drawing the parameters describe, fitted to ``size``."""
    from drawbot.strokes import ops, shapes, svg, text

    if prm.artwork == "circle":
        drawing = Drawing.single([shapes.circle(0.5 * prm.size, n_points=72)], name="circle")
    elif prm.artwork == "star":
        drawing = Drawing.single([shapes.star(0.5 * prm.size)], name="star")
    elif prm.artwork == "text":
        drawing = text.text_drawing(prm.text, cap_height_m=prm.size, layer_per_letter=True)
    elif prm.artwork == "face":
        drawing = shapes.pig_face(prm.size)
    else:
        if not prm.svg:
            raise MappingError("artwork 'svg' needs an svg file")
        drawing = svg.load_svg(prm.svg)
    drawing = ops.fit(drawing, prm.size)
    return ops.resample_drawing(drawing, prm.spacing)


@register_skill("MapStrokes", params=MapStrokesParams)
class MapStrokes(Skill):
    """Map the artwork onto the target as the belief has it, facing the robot (or ``azimuth``),
    page up along world +z, anchored ``height`` above the table.

    Writes ``/drawing`` = {pen: LayerPlan} (world frame, with pen-pose sequences).
    FAILURE with the mapping error (artwork off the surface, bad SVG, anchor missing the
    target) — nothing is written then.
    """

    def __init__(self, name: str, params: MapStrokesParams) -> None:
        from pathlib import Path

        from drawbot.mapping import MAPPERS

        if params.method and params.method not in MAPPERS:
            raise ValueError(f"unknown mapping method '{params.method}' (known: {', '.join(sorted(MAPPERS))})")
        if params.artwork == "svg" and params.svg and not Path(params.svg).is_file():
            raise ValueError(f"svg file '{params.svg}' not found (paths are relative to the working directory)")
        if params.size <= 0:
            raise ValueError(f"size must be positive, got {params.size} m")
        super().__init__(name, params)
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(keys.DRAWING, access=py_trees.common.Access.WRITE)
        self.bb.register_key(keys.TARGET, access=py_trees.common.Access.READ)

    def run(self) -> SkillRun:
        from drawbot.surfaces import MeshSurface

        prm = self.params
        belief = self.ctx.belief
        target = belief.target
        T = belief.target_pose() if hasattr(belief, "target_pose") else target.T_world_object
        surface = MeshSurface(target.mesh.vertices, target.mesh.faces, name="target")
        yaw = prm.azimuth
        if yaw is None:  # the side of the target that faces the robot base
            yaw = float(np.arctan2(-T.position[1], -T.position[0]))
        d_world = np.array([np.cos(yaw), np.sin(yaw), 0.0])
        d_obj = T.rotation.inv().apply(d_world)
        # The target's vertical axis: the footprint centre (the origin of a modelled target,
        # the middle of a scanned surface's bounds).
        lo, hi = target.mesh.bounds
        base = np.array([0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), lo[2] + prm.height])
        if not (lo[2] <= base[2] <= hi[2]):
            raise MappingError(f"anchor height {prm.height * 1e3:.0f} mm is outside the target "
                               f"(it is {(hi[2] - lo[2]) * 1e3:.0f} mm tall)")
        origin = base + 0.5 * d_obj
        hit = surface.cast_rays(origin[None], -d_obj[None])[0]
        if not np.isfinite(hit):
            raise MappingError(f"no target surface at height {prm.height * 1e3:.0f} mm facing yaw "
                               f"{np.degrees(yaw):.0f} deg")
        anchor = origin - hit * d_obj
        detected = self.bb.get(keys.TARGET) if self.bb.exists(keys.TARGET) else None
        if isinstance(detected, dict) and detected.get("kind") == "cloud" and detected.get("surface") is not None:
            # A scanned target: map on the scan's smooth surface, not on its faceted mesh.
            surface = detected["surface"]
        on_surface = surface.project(anchor[None])
        anchor, normal = on_surface.points_m[0], on_surface.normals[0]
        up = T.rotation.inv().apply([0.0, 0.0, 1.0])
        page_x = np.cross(up, normal)
        if np.linalg.norm(page_x) < 1e-6:  # a horizontal face: page x along the world yaw tangent
            page_x = np.cross(normal, d_obj)
        drawing = build_artwork(prm)
        from drawbot.mapping import DEFAULT_METHOD

        method = prm.method or DEFAULT_METHOD
        mapped = map_drawing(drawing, surface, anchor, page_x, method=method)
        plans = layer_plans(mapped, prm.pens, T)
        self.bb.set(keys.DRAWING, plans)
        total = sum(p.length_m for p in plans.values())
        self.ctx.log_event("mapped", method=method, pens=list(plans), length_mm=round(total * 1e3, 1),
                           time_s=round(mapped.time_s, 4))
        self.feedback_message = (f"{prm.artwork} mapped with {method}: "
                                 f"{sum(len(p.strokes) for p in plans.values())} strokes, {total * 1e3:.0f} mm")
        return
        yield
