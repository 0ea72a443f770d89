"""``drawbot-exec --preview``: the artwork as parsed and mapped, before any robot motion.

Each MapStrokes of the tree is mapped as a run maps it (:func:`skills.mapstrokes.map_artwork`):
on the target's model where the scene puts it, or, when the tree scans the target
(``DetectScene: {target_model: cloud}``), on the surface of one scan by the camera, as
DetectScene makes it. A modelled target is previewed at its nominal pose; a run maps on the
pose DetectScene registers, which differs by the registration's error (0.3-0.4 mm and 0.1 deg
on circle_cylinder and circle_bunny; a scanned target's preview maps what its run maps).
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from drawbot.bt.loader import TreeFile
from drawbot.errors import ConfigError, MappingError

#: Spacing [m] of the dots that draw a mapped stroke in the images (0.4 mm a pixel at 0.3 m).
RENDER_STEP_M = 0.2e-3


@dataclass(frozen=True)
class PreviewTarget:
    """What the artwork is mapped on: the target mesh (object frame, or the scan's in the
    world), T_world_target, the scan's surface (None for a modelled target), and the
    PyBullet client the images are rendered from (with the target where it was mapped)."""

    mesh: Any
    T_world_target: Any
    surface: Any
    client: int
    kind: str  # "model" or "scan"
    position: np.ndarray  # where the target stands (world) [m], for the views


def mappers(tree_file: TreeFile) -> list[Any]:
    """The tree's MapStrokes nodes (their specs), in tree order."""
    from skills.mapstrokes import MapStrokesParams

    return [s for s in tree_file.root.walk() if s.kind == "skill" and isinstance(s.options, MapStrokesParams)]


def _scanner(tree_file: TreeFile) -> Any:
    """The tree's first DetectScene that scans the target as a cloud, or None."""
    from skills.detect import DetectSceneParams

    for spec in tree_file.root.walk():
        opts = spec.options
        if spec.kind == "skill" and isinstance(opts, DetectSceneParams) and opts.target \
                and opts.target_model == "cloud":
            return spec
    return None


@contextmanager
def preview_target(tree_file: TreeFile, seed: int) -> Iterator[PreviewTarget]:
    """The target the tree's MapStrokes would map on. A scanned target is scanned once by the
    camera (a plant and belief session); a modelled one needs the belief only."""
    from sim.belief import Belief
    from sim.session import Session
    from skills.detect import scan_target
    from skills.mapstrokes import scanned_surface

    scanner = _scanner(tree_file)
    if scanner is None:
        belief = Belief(tree_file.scene, seed=seed)
        try:
            T = belief.target_pose()
            yield PreviewTarget(belief.target.mesh, T, None, belief.world.client, "model", T.position)
        finally:
            belief.close()
        return
    with Session(tree_file.scene, tree_file.faults, seed=seed) as session:
        detected = scan_target(session.camera, session.belief, seed, scanner.options.target_radius)
        yield PreviewTarget(session.belief.target.mesh, session.belief.target_pose(), scanned_surface(detected),
                            session.plant.client, "scan", session.plant.T_world_target.position)


def _where(spec: Any) -> str:
    mark = spec.mark
    return f"{mark.file}:{mark.line}" if mark is not None else spec.key_path


def _suffix(index: int, count: int) -> str:
    return f"_{index + 1}" if count > 1 else ""


def preview(tree_file: TreeFile, out: Path, seed: int = 0) -> list[str]:
    """Map every MapStrokes of ``tree_file`` and write its files into ``out``: strokes.json,
    preview.svg and two images (suffixed _1, _2, ... when the tree maps more than once).
    Returns the lines to print. Raises MappingError or PerceptionError when the artwork cannot
    be mapped; ConfigError when the tree maps nothing."""
    from skills.mapstrokes import map_artwork

    nodes = mappers(tree_file)
    if not nodes:
        raise ConfigError("the tree has no MapStrokes: there is no artwork to preview",
                          file=str(tree_file.path))
    t0 = time.perf_counter()
    lines: list[str] = []
    with preview_target(tree_file, seed) as target:
        if len(nodes) > 1:
            lines.append(f"{len(nodes)} MapStrokes in the tree, each previewed: "
                         + ", ".join(f"_{i + 1} {spec.name} ({_where(spec)})" for i, spec in enumerate(nodes)))
        arts = []
        for spec in nodes:
            try:
                arts.append(map_artwork(spec.options, tree_file.scene, target.mesh, target.T_world_target,
                                        target.surface))
            except MappingError as exc:
                raise MappingError(f"{spec.name}: {exc}") from exc
        written: list[Path] = []
        for i, (spec, art) in enumerate(zip(nodes, arts, strict=True)):
            lines += _write_one(tree_file, spec, art, target, out, _suffix(i, len(nodes)), written)
    lines.append(f"written in {time.perf_counter() - t0:.1f} s:")
    lines += [f"  {path}" for path in written]
    return lines


def _write_one(tree_file: TreeFile, spec: Any, art: Any, target: PreviewTarget, out: Path, suffix: str,
               written: list[Path]) -> list[str]:
    """Write one MapStrokes' files; returns its lines (pens, figures)."""
    from drawbot.drawing.preview import mapping_figures, preview_svg, strokes_document

    prm = spec.options
    pen_rgb = {p.name: tuple(p.colour[:3]) for p in tree_file.scene.pens}
    pens = [c.pen for c in art.choices]
    fig = mapping_figures(art.mapped, art.surface, pens)
    doc: dict[str, Any] = {"tree": tree_file.name, "tree_file": str(tree_file.path), "node": spec.name,
                           "artwork": prm.artwork}
    doc.update(strokes_document(art.drawing, art.choices, pen_rgb))
    for row, layer_fig in zip(doc["layers"], fig["layers"], strict=True):
        row["mapping"] = layer_fig
    doc["mapping"] = {"method": art.method, "on": "scan" if target.kind == "scan" else "target model",
                      **fig["all"], "pens": fig["pens"]}
    doc["warnings"] = list(art.warnings)
    lines = [f"{spec.name}: {c.describe()}" for c in art.choices]
    lines.append(f"{spec.name}: {prm.artwork} {doc['size_mm'][0]:.1f} x {doc['size_mm'][1]:.1f} mm, "
                 f"{_count(art.drawing.n_strokes, 'stroke')}, {art.length_m * 1e3:.0f} mm, mapped with {art.method} "
                 f"on the {doc['mapping']['on']}")
    lines.append(f"  {'':14s} {'local mean':>10s} {'local max':>10s} {'global mean':>12s} {'global max':>11s} "
                 f"{'crossings':>9s} {'off surface':>11s} {'turning rms':>11s}")
    rows = [(f"layer {layer['name']}", layer["mapping"]) for layer in doc["layers"]]
    if len(fig["pens"]) < len(doc["layers"]):
        rows += [(f"pen {pen}", f) for pen, f in fig["pens"].items()]
    rows.append(("all", fig["all"]))
    lines += [_figure_line(name, f) for name, f in rows]
    path = out / f"strokes{suffix}.json"
    path.write_text(json.dumps(doc, indent=1))
    written.append(path)
    path = out / f"preview{suffix}.svg"
    path.write_text(preview_svg(art.drawing, pens, pen_rgb, title=f"{tree_file.name}: {spec.name}"))
    written.append(path)
    written += _render(art, target, pen_rgb, out, suffix)
    return lines


def _count(n: int, what: str) -> str:
    return f"{n} {what}" + ("" if n == 1 else "s")


def _figure_line(name: str, f: dict[str, Any]) -> str:
    label = name if len(name) <= 14 else name[:13] + "~"
    return (f"  {label:14s} {f['local_mean']:10.2e} {f['local_max']:10.2e} {f['global_mean_mm']:9.3f} mm "
            f"{f['global_max_mm']:8.3f} mm {f['crossings']:9d} {f['off_surface_max_mm']:8.3f} mm "
            f"{f['turning_rms_deg']:7.2f} deg")


def _render(art: Any, target: PreviewTarget, pen_rgb: dict[str, Any], out: Path, suffix: str) -> list[Path]:
    """The mapped strokes (world frame, as the robot would draw them) on the target, from
    two close views of its side facing the robot."""
    from drawbot.cli.runner import target_views
    from drawbot.drawing.preview import densify
    from sim.render import render_image

    ink = []
    for pen, plan in art.plans.items():
        pts = [densify(s.points_m, RENDER_STEP_M) for s in plan.strokes]
        ink.append((np.concatenate(pts) if pts else np.zeros((0, 3)), pen_rgb[pen]))
    paths = []
    for view, (eye, look) in target_views(target.position, prefix="preview").items():
        name = view.replace("preview", f"preview{suffix}", 1)
        paths.append(render_image(target.client, out / f"{name}.png", eye, look, ink=ink))
    return paths
