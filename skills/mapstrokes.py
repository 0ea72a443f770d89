"""MapStrokes: turn the tree's artwork into per-pen 3D drawing plans on the believed target."""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import py_trees

from drawbot.bt.loader import register_tree_check
from drawbot.bt.params import SceneContext
from drawbot.bt.registry import (
    ParamError,
    did_you_mean,
    file_path,
    pen_name,
    quantity,
    register_skill,
)
from drawbot.config.scene import MAX_TARGET_M
from drawbot.drawing import LayerPlan, layer_plans
from drawbot.drawing.fit import facing_anchor
from drawbot.drawing.pens import PenChoice, assign_pens
from drawbot.errors import ConfigError, DrawbotError, MappingError
from drawbot.geometry import Pose
from drawbot.mapping import MappedDrawing, map_drawing
from drawbot.mapping.creases import sharpen_creases
from drawbot.pen_model import TriangleMesh
from drawbot.strokes.model import Drawing
from drawbot.surfaces.base import Surface
from skills import keys
from skills.base import Skill, SkillRun

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class MapStrokesParams:
    artwork: Literal["circle", "star", "text", "svg", "face"] = "circle"
    text: str = "DRAW"
    font: str = file_path("futural", kind="font", or_name=True)  # a Hershey font name or .jhf file
    svg: str = file_path(kind="SVG")
    size: float = quantity("length", 0.03, low=0.002, high=MAX_TARGET_M,
                           what="an artwork's size")  # the artwork's larger side on the page
    height: float = quantity("length", 0.05)  # anchor height above the table
    azimuth: float | None = quantity("angle", None)  # side of the target (world yaw); None: facing the robot
    method: str = ""  # a drawbot.mapping method name; empty: the library's default
    # Which pen draws which layer (drawbot.drawing.pens): omitted, the rack pen nearest each
    # layer's colour; a list, layer i by the i-th pen; a mapping, layers by name or colour.
    pens: tuple[str, ...] | dict[str, str] | None = pen_name(None)
    spacing: float = quantity("length", 0.001, low=1e-4, high=0.01,
                              what="the point spacing along strokes")

    def validate(self, context: SceneContext | None) -> None:
        """The artwork readable and drawable before anything runs: the mapping method
        known, an SVG file for ``artwork: svg``, every character in the font; in the tree
        loader also a pen per layer and an artwork the target can hold. Raises ParamError."""
        from drawbot.mapping import MAPPERS

        if self.method and self.method not in MAPPERS:
            raise ParamError("method", f"unknown mapping method '{self.method}'"
                                       f"{did_you_mean(self.method, sorted(MAPPERS))} (known: "
                                       f"{', '.join(sorted(MAPPERS))})")
        if self.artwork == "svg" and not self.svg:
            raise ParamError("svg", "artwork 'svg' needs an SVG file ('svg: FILE', relative to the tree file)")
        if self.artwork == "text":
            from drawbot.strokes.text import describe_chars, missing_glyphs

            try:
                missing = missing_glyphs(self.text, self.font)
            except DrawbotError as exc:
                raise ParamError("font", str(exc)) from exc
            if missing:
                raise ParamError("text", f"font {self.font} has no glyph for {describe_chars(missing)}")
        if context is None:
            return
        try:
            drawing = build_artwork(self)
        except DrawbotError as exc:
            raise ParamError("svg" if self.artwork == "svg" else "artwork", str(exc)) from exc
        try:
            _, warnings = choose_pens(drawing, context.scene, self.pens)
        except ValueError as exc:
            raise ParamError("pens", str(exc)) from exc
        for warning in warnings:
            log.warning("MapStrokes: %s", warning)
        from drawbot.drawing.fit import artwork_fit_problem
        from sim.bodies import BUNNY_FILE

        problem = artwork_fit_problem(drawing, context.scene.target, self.height, self.azimuth, BUNNY_FILE)
        if problem:  # the anchor's own problems at ``height``, the artwork's at ``size``
            raise ParamError("height" if problem.startswith("anchor height") or "at the anchor height" in problem
                             else "size", problem)


    def pen_choices(self, scene: Any) -> list[PenChoice]:
        """Which pen draws which layer in ``scene`` (for ``drawbot-exec --check``)."""
        return choose_pens(build_artwork(self), scene, self.pens)[0]


@register_tree_check
def check_layer_pens(tree_file: Any) -> None:
    """Every pen a skill draws with (a parameter class with ``reads_drawing``) gets a layer
    from the tree's MapStrokes; a pen given a layer that no skill draws with is a warning."""
    specs = [s for s in tree_file.root.walk() if s.kind == "skill"]
    mappers = [s for s in specs if isinstance(s.options, MapStrokesParams)]
    if not mappers:
        return
    given: dict[str, list[str]] = {}
    for spec in mappers:
        for choice in spec.options.pen_choices(tree_file.scene):
            given.setdefault(choice.pen, []).append(choice.layer)
    drawn = set()
    for spec in specs:
        if not getattr(spec.options, "reads_drawing", False):
            continue
        pen = spec.options.pen
        drawn.add(pen)
        if pen not in given:
            mark = spec.mark
            listing = "; ".join(f"{p}: {', '.join(layers)}" for p, layers in given.items())
            raise ConfigError(f"{spec.skill} works on pen '{pen}', but MapStrokes gives it no layer "
                              f"(layers by pen: {listing})", file=mark.file if mark else None,
                              line=mark.line if mark else None, col=mark.col if mark else None,
                              key_path=f"{spec.key_path}.{spec.skill}.pen")
    for pen, layers in given.items():
        if drawn and pen not in drawn:
            log.warning("MapStrokes: layer(s) %s go to pen '%s', which no skill of the tree draws with",
                        ", ".join(layers), pen)


@register_tree_check
def check_reach(tree_file: Any) -> None:
    """Every MapStrokes anchor of a tree that draws has a footprint its pens reach: no normal
    over it faces further below horizontal than the widest lean cone of the tree's drawing
    skills (``max_lean``) allows, and the pens' bodies fit over it
    (:func:`drawbot.drawing.reach.reach_problem`)."""
    from drawbot.drawing.reach import reach_problem
    from drawbot.planning.lean import MAX_LEAN_RAD
    from sim.bodies import BUNNY_FILE

    specs = [s for s in tree_file.root.walk() if s.kind == "skill"]
    drawing = [s.options for s in specs if getattr(s.options, "reads_drawing", False)]
    if not drawing:
        return
    lean = max((float(o.max_lean) for o in drawing if getattr(o, "max_lean", None) is not None),
               default=MAX_LEAN_RAD)
    for spec in specs:
        if not isinstance(spec.options, MapStrokesParams):
            continue
        prm = spec.options
        chosen = {c.pen for c in prm.pen_choices(tree_file.scene)}
        pens = tuple(p for p in tree_file.scene.pens if p.name in chosen)
        problem = reach_problem(build_artwork(prm), tree_file.scene.target, prm.height, prm.azimuth, lean,
                                BUNNY_FILE, pens)
        if problem:
            mark = spec.mark
            raise ConfigError(f"MapStrokes: anchor {prm.height * 1e3:.0f} mm: {problem}",
                              file=mark.file if mark else None, line=mark.line if mark else None,
                              col=mark.col if mark else None, key_path=f"{spec.key_path}.{spec.skill}.height")


def choose_pens(drawing: Drawing, scene: Any, pens: tuple[str, ...] | dict[str, str] | None
                ) -> tuple[list[PenChoice], list[str]]:
    """Each layer's pen from the scene's rack (:func:`drawbot.drawing.pens.assign_pens`)."""
    rack = {p.name: tuple(p.colour[:3]) for p in scene.pens}
    layers = [(layer.name, layer.color) for layer in drawing.layers]
    return assign_pens(layers, rack, pens)


def build_artwork(prm: MapStrokesParams) -> Drawing:
    """The 2D drawing the parameters describe, fitted to ``size``."""
    from drawbot.strokes import ops, shapes, svg, text

    if prm.artwork == "circle":
        drawing = Drawing.single([shapes.circle(0.5 * prm.size, n_points=72)], name="circle")
    elif prm.artwork == "star":
        drawing = Drawing.single([shapes.star(0.5 * prm.size)], name="star")
    elif prm.artwork == "text":
        drawing = text.text_drawing(prm.text, cap_height_m=prm.size, font=prm.font, layer_per_letter=True)
    elif prm.artwork == "face":
        drawing = shapes.pig_face(prm.size)
    else:
        if not prm.svg:
            raise MappingError("artwork 'svg' needs an svg file")
        drawing = svg.load_svg(prm.svg)
    drawing = ops.fit(drawing, prm.size)
    return ops.resample_drawing(drawing, prm.spacing)


#: Mapped points this close [m] to the target's lowest point lie on the face it stands on.
TABLE_FACE_M = 0.5e-3


def _refuse_table_face(mapped: Any, bottom_z: float) -> None:
    """MappingError when the mapped drawing reaches the face the target stands on (a drawing
    too large for the side it is on, clamped round the bottom edge): no pen can reach it."""
    lowest = min((float(np.min(np.asarray(path.points_m)[:, 2])) for layer in mapped.layers
                  for path in layer.paths), default=np.inf)
    if lowest < bottom_z + TABLE_FACE_M:
        raise MappingError("the mapped drawing runs onto the face the target stands on (it is too "
                           "large for its side, or anchored too low): make it smaller or higher")


@dataclass(frozen=True, eq=False)
class MappedArtwork:
    """What MapStrokes maps: the 2D drawing (page frame [m], y up, after fitting), each layer's
    pen and the warnings of choosing them, the mapping method and the surface it mapped on
    (object frame of ``T_world_target``), the mapped drawing and the per-pen plans (world)."""

    drawing: Drawing
    choices: tuple[PenChoice, ...]
    warnings: tuple[str, ...]
    method: str
    surface: Any
    mapped: MappedDrawing
    plans: dict[str, LayerPlan]
    T_world_target: Pose

    @property
    def length_m(self) -> float:
        return float(sum(p.length_m for p in self.plans.values()))


def map_artwork(prm: MapStrokesParams, scene: Any, target_mesh: TriangleMesh, T_world_target: Pose,
                surface: Surface | None = None) -> MappedArtwork:
    """Map the artwork of ``prm`` onto the target, facing the robot (or ``prm.azimuth``), page
    up along world +z, anchored ``prm.height`` above the target's lowest point.

    target_mesh: the target in its object frame [m] (for a scanned target, the scan's mesh in
    the world frame, with ``T_world_target`` the identity); it places the anchor. surface: the
    surface to map on (a scanned target's smooth surface), by default ``target_mesh`` itself.
    Raises MappingError: anchor off the target, pens not one per layer, strokes off the surface
    or on the face the target stands on."""
    from drawbot.mapping import DEFAULT_METHOD
    from drawbot.surfaces import MeshSurface

    T = T_world_target
    mesh_surface = MeshSurface(target_mesh.vertices, target_mesh.faces, name="target")
    yaw = prm.azimuth
    if yaw is None:  # the side of the target that faces the robot base
        yaw = float(np.arctan2(-T.position[1], -T.position[0]))
    d_world = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    d_obj = T.rotation.inv().apply(d_world)
    # The target's vertical axis: the footprint centre (the origin of a modelled target,
    # the middle of a scanned surface's bounds).
    lo, hi = target_mesh.bounds
    base = np.array([0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), lo[2] + prm.height])
    if not (lo[2] <= base[2] <= hi[2]):
        raise MappingError(f"anchor height {prm.height * 1e3:.0f} mm is outside the target "
                           f"(it is {(hi[2] - lo[2]) * 1e3:.0f} mm tall)")
    anchor = facing_anchor(mesh_surface, base, d_obj, float(np.linalg.norm(hi - lo)))
    if anchor is None:
        raise MappingError(f"no target surface at height {prm.height * 1e3:.0f} mm facing yaw "
                           f"{np.degrees(yaw):.0f} deg")
    # A scanned target maps on the scan's smooth surface; a mesh on its side facing the robot.
    on = surface if surface is not None else surface_facing(mesh_surface, anchor, d_obj)
    on_surface = on.project(anchor[None])
    anchor, normal = on_surface.points_m[0], on_surface.normals[0]
    up = T.rotation.inv().apply([0.0, 0.0, 1.0])
    page_x = np.cross(up, normal)
    if np.linalg.norm(page_x) < 1e-6:  # a horizontal face: page x along the world yaw tangent
        page_x = np.cross(normal, d_obj)
    drawing = build_artwork(prm)
    method = prm.method or DEFAULT_METHOD
    try:
        choices, warnings = choose_pens(drawing, scene, prm.pens)
    except ValueError as exc:
        raise MappingError(str(exc)) from exc
    for warning in warnings:
        log.warning("MapStrokes: %s", warning)
    mapped = sharpen_creases(map_drawing(drawing, on, anchor, page_x, method=method), on)
    _refuse_table_face(mapped, lo[2])
    plans = layer_plans(mapped, tuple(c.pen for c in choices), T)
    return MappedArtwork(drawing, tuple(choices), tuple(warnings), method, on, mapped, plans, T)


def scanned_surface(detected: Any) -> Surface | None:
    """The smooth surface of a scanned target (``/target`` of kind "cloud"), else None."""
    if isinstance(detected, dict) and detected.get("kind") == "cloud":
        surface: Surface | None = detected.get("surface")
        return surface
    return None


def surface_facing(surface: Any, anchor: np.ndarray, toward: np.ndarray) -> Any:
    """The mesh ``surface`` with its normals at ``anchor`` (object frame) on the side ``toward``
    the robot. Only an open mesh (a shell, a scan) has two sides to choose from: seen from its
    inside, it is drawn on that side, the pen held against it; a closed mesh's normals point
    out (the loader made them so)."""
    from drawbot.surfaces import MeshSurface

    if not surface.boundary_edges.any():
        return surface
    normal = surface.project(anchor[None]).normals[0]
    if float(normal @ toward) >= 0.0:
        return surface
    return MeshSurface(surface.vertices_m, surface.faces[:, ::-1], name=surface.name)


@register_skill("MapStrokes", params=MapStrokesParams)
class MapStrokes(Skill):
    """Map the artwork onto the target as the belief has it (:func:`map_artwork`): on its
    model at the believed pose, or on the scan's smooth surface when ``/target`` is a scan.

    Writes ``/drawing`` = {pen: LayerPlan} (world frame, with pen-pose sequences).
    FAILURE with the mapping error (artwork off the surface, bad SVG, anchor missing the
    target) — nothing is written then.
    """

    def __init__(self, name: str, params: MapStrokesParams) -> None:
        params.validate(None)
        super().__init__(name, params)
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(keys.DRAWING, access=py_trees.common.Access.WRITE)
        self.bb.register_key(keys.TARGET, access=py_trees.common.Access.READ)

    def run(self) -> SkillRun:
        prm = self.params
        belief = self.ctx.belief
        target = belief.target
        T = belief.target_pose() if hasattr(belief, "target_pose") else target.T_world_object
        detected = self.bb.get(keys.TARGET) if self.bb.exists(keys.TARGET) else None
        art = map_artwork(prm, self.ctx.scene, target.mesh, T, surface=scanned_surface(detected))
        plans = art.plans
        self.bb.set(keys.DRAWING, plans)
        total = art.length_m
        for choice in art.choices:
            log.info("%s: %s", self.name, choice.describe())
        self.ctx.log_event("pens_assigned", layers=[dataclasses.asdict(c) for c in art.choices])
        self.ctx.log_event("mapped", method=art.method, pens=list(plans), length_mm=round(total * 1e3, 1),
                           time_s=round(art.mapped.time_s, 4))
        self.feedback_message = (f"{prm.artwork} mapped with {art.method}: "
                                 f"{sum(len(p.strokes) for p in plans.values())} strokes, {total * 1e3:.0f} mm")
        return
        yield
