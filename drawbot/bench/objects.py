"""The object corpus: one drawing on each of 25 generated objects no tree was tuned for.

``drawbot-bench objects [--json FILE] [--jobs N]`` builds the corpus
(:mod:`drawbot.bench.corpus`, seeded), writes one tree per object (the project's draw
cycle with one pen: detect, map, reason grasps, pick, estimate in the hand, draw, put
back), runs each with ``drawbot-exec`` in its own process, prints a table, writes one row
per case and a contact sheet of the final drawings (``contact_sheet.png``).
``--check`` only writes the trees and validates them (no simulation).
"""

from __future__ import annotations

import argparse
import json
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from drawbot.bench.corpus import ObjectCase, build_corpus, object_height
from drawbot.bench.placement import AZIMUTH_LADDER_RAD, MIN_ANCHOR_M, Placement, place_anchor
from drawbot.bench.sweep import run_tree
from drawbot.strokes.model import Drawing

DRAW_CYCLE = Path(__file__).resolve().parents[2] / "trees" / "common" / "draw_cycle.yaml"
ROW_KEYS = ("object", "artwork", "success", "coverage_min", "mean_dev_mm", "force_in_band", "wall_s", "reason")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, default=Path("runs/objects"), help="folder of the corpus and runs")
    parser.add_argument("--json", type=Path, default=None, metavar="FILE", help="write one row per case")
    parser.add_argument("--jobs", type=int, default=2, help="parallel processes (default 2)")
    parser.add_argument("--corpus-seed", type=int, default=0, help="seed of the generated corpus (default 0)")
    parser.add_argument("--seed", type=int, default=0, help="seed of every run (default 0)")
    parser.add_argument("--only", nargs="+", default=None, metavar="NAME", help="run these objects only")
    parser.add_argument("--check", action="store_true", help="write and validate the trees, no simulation")
    parser.add_argument("--as-drawn", action="store_true",
                        help="anchor every artwork at its drawn height, not moved to a reachable one")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="overrides",
                        help="passed to drawbot-exec: replace a value of every case's tree (repeatable)")


def drawn_height(case: ObjectCase) -> float:
    """The anchor height [m] the corpus drew for ``case``: its fraction of the object's height,
    at least MIN_ANCHOR_M."""
    return max(MIN_ANCHOR_M, case.artwork["height_fraction"] * object_height(case))


def placement(case: ObjectCase) -> Placement:
    """Where ``case``'s artwork is anchored (:mod:`drawbot.bench.placement`): on the target as
    the tree loads it, seen from the robot's side."""
    from drawbot.config.scene import TargetSpec
    from drawbot.surfaces import MeshSurface
    from drawbot.surfaces.targets import target_mesh

    x, y = case.target()["position"]
    spec = TargetSpec(shape="mesh", mesh=str(case.mesh), units=case.units, scale=case.scale,  # type: ignore[arg-type]
                      rpy=tuple(np.radians(case.rpy_deg)), position=(x, y))
    mesh = target_mesh(spec)
    toward = np.array([-x, -y, 0.0]) / float(np.hypot(x, y))
    from drawbot.config.scene import default_pens

    pen = next(p for p in default_pens() if p.name == "black")  # the pen every case draws with
    return place_anchor(MeshSurface(mesh.vertices, mesh.faces), drawn_height(case), toward,
                        corpus_drawing(case.artwork), pen=pen, azimuths_rad=AZIMUTH_LADDER_RAD)


def corpus_drawing(art: dict[str, Any]) -> Drawing:
    """A corpus artwork fitted to its size and resampled (page frame [m]), as MapStrokes builds it."""
    from drawbot.strokes import ops, shapes, text

    size = 1e-3 * art["size_mm"]
    if art["artwork"] == "text":
        drawing = text.text_drawing(art["text"], cap_height_m=size, layer_per_letter=True)
    else:
        make = shapes.circle if art["artwork"] == "circle" else shapes.star
        drawing = Drawing.single([make(0.5 * size)], name=art["artwork"])
    return ops.resample_drawing(ops.fit(drawing, size), 0.001)  # MapStrokes' default spacing


def case_tree(case: ObjectCase, height: float | None = None, azimuth_rad: float = 0.0) -> dict[str, Any]:
    """The tree file of ``case`` (as a mapping): the draw cycle with the black pen, the artwork
    anchored ``height`` [m] up (by default its drawn height) on the side facing the robot, or
    ``azimuth_rad`` off it (about the vertical)."""
    art = case.artwork
    height = drawn_height(case) if height is None else height
    layers = len(art.get("text", "x"))  # text: a layer per letter, all drawn by the one pen
    mapping: dict[str, Any] = {"artwork": art["artwork"], "size": f"{art['size_mm']}mm",
                               "height": f"{height * 1e3:.1f}mm", "pens": ["black"] * layers}
    if abs(azimuth_rad) > 1e-9:
        x, y = case.target()["position"]
        mapping["azimuth"] = f"{np.degrees(np.arctan2(-y, -x) + azimuth_rad):.2f}deg"
    if "text" in art:
        mapping["text"] = art["text"]
    return {
        "name": f"object_{case.name}",
        "description": f"{art['artwork']} on the corpus object '{case.name}' ({case.kind}; "
                       f"{', '.join(case.notes) or 'plain'})",
        "include": [str(DRAW_CYCLE)],
        "scene": {"target": case.target()},
        "faults": {"grasp": {"axial": "2mm", "tilt": "2deg"}},
        "run": {"max_sim_time": "300s"},
        "tree": {"sequence": {"name": f"draw on {case.name}", "memory": True, "children": [
            {"MoveToJoints": {"name": "home"}},
            {"DetectScene": {}},
            {"MapStrokes": mapping},
            {"subtree": "draw_cycle", "with": {"pen": "black"}},
            {"MoveToJoints": {"name": "home"}},
        ]}},
    }


def write_trees(out: Path, corpus_seed: int, only: list[str] | None = None, as_drawn: bool = False
                ) -> list[tuple[ObjectCase, Path]]:
    """Write one tree per case under ``out/trees``, each artwork anchored by the placement rule
    (or, ``as_drawn``, at its drawn height); print which anchors moved."""
    if only:
        from drawbot.bench.corpus import names
        from drawbot.errors import ConfigError

        unknown = sorted(set(only) - set(names()))
        if unknown:
            raise ConfigError(f"no object {', '.join(unknown)} in the corpus (it holds {', '.join(names())})")
    cases = build_corpus(out, corpus_seed, set(only) if only else None)
    trees = out / "trees"
    trees.mkdir(parents=True, exist_ok=True)
    written = []
    for case in cases:
        path = trees / f"{case.name}.yaml"
        height, azimuth = None, 0.0
        if not as_drawn:
            placed = placement(case)
            height, azimuth = placed.placed_m, placed.azimuth_rad
            if placed.moved or not placed.reachable:
                print(f"placement: {case.name}: {placed.describe()}")
        path.write_text(yaml.safe_dump(case_tree(case, height, azimuth), sort_keys=False))
        written.append((case, path))
    return written


def _row(case: ObjectCase, metrics: dict[str, Any] | None, status: int, wall: float, last: str) -> dict[str, Any]:
    row: dict[str, Any] = {"object": case.name, "artwork": case.artwork["artwork"], "success": False,
                           "coverage_min": 0.0, "mean_dev_mm": None, "force_in_band": None,
                           "wall_s": round(wall, 1), "reason": last if metrics is None else "",
                           "kind": case.kind, "notes": list(case.notes), "exit": status,
                           "drawing_realtime_factor": None}
    if metrics is None:
        return row
    layers = metrics.get("layers", [])
    row.update(
        success=bool(metrics["success"]),
        coverage_min=round(min((layer["coverage"] for layer in layers), default=0.0), 4),
        mean_dev_mm=round(float(np.mean([layer["mean_dev_mm"] for layer in layers])), 3) if layers else None,
        force_in_band=round(min(layer["force_in_band"] for layer in layers), 3) if layers else None,
        reason=metrics.get("failure_reason", ""),
        drawing_realtime_factor=metrics.get("drawing_realtime_factor"),
    )
    return row


def contact_sheet(rows: list[dict[str, Any]], runs: Path, path: Path) -> Path | None:
    """A grid of every case's final close view of the drawing, titled with its result."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not rows:
        return None
    cols = min(5, len(rows))
    n_rows = int(np.ceil(len(rows) / cols))
    fig, axes = plt.subplots(n_rows, cols, figsize=(3.2 * cols, 2.6 * n_rows), squeeze=False)
    for ax in axes.ravel():
        ax.axis("off")
    for ax, row in zip(axes.ravel(), rows, strict=False):
        image = runs / row["object"] / "final_drawing_left.png"
        if image.is_file():
            ax.imshow(plt.imread(image))
        mark = "ok" if row["success"] else "FAILED"
        ax.set_title(f"{row['object']} ({row['artwork']})\n{mark}, coverage {100 * row['coverage_min']:.0f} %",
                     fontsize=8, color="black" if row["success"] else "firebrick")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def run(args: argparse.Namespace) -> int:
    written = write_trees(args.out, args.corpus_seed, args.only, args.as_drawn)
    if args.check:
        from drawbot.cli.exec import main as exec_main

        bad = [path for _, path in written if exec_main(["--check", str(path)]) != 0]
        print(f"{len(written) - len(bad)}/{len(written)} corpus trees pass --check")
        return 0 if not bad else 1
    runs = args.out / "runs"

    def one(item: tuple[ObjectCase, Path]) -> dict[str, Any]:
        case, tree = item
        metrics, status, wall, last = run_tree(tree, args.seed, runs / case.name, overrides=args.overrides)
        return _row(case, metrics, status, wall, last)

    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        rows = list(pool.map(one, written))
    print(f"object corpus: {len(rows)} cases (corpus seed {args.corpus_seed}, run seed {args.seed})")
    print(f"{'object':22} {'artwork':7} {'ok':>3} {'cov min':>7} {'dev mm':>6} {'in band':>7} {'rt x':>5} "
          f"{'wall s':>6}  reason")
    for r in rows:
        dev = "-" if r["mean_dev_mm"] is None else f"{r['mean_dev_mm']:.2f}"
        band = "-" if r["force_in_band"] is None else f"{100 * r['force_in_band']:.0f}%"
        rt = "-" if not r["drawing_realtime_factor"] else f"{r['drawing_realtime_factor']:.0f}"
        print(f"{r['object']:22} {r['artwork']:7} {'yes' if r['success'] else 'no':>3} "
              f"{100 * r['coverage_min']:6.1f}% {dev:>6} {band:>7} {rt:>5} {r['wall_s']:6.1f}  {r['reason'][:70]}")
    ok = sum(r["success"] for r in rows)
    print(f"success {ok}/{len(rows)} ({100 * ok / max(1, len(rows)):.0f} %)")
    sheet = contact_sheet(rows, runs, args.out / "contact_sheet.png")
    if sheet is not None:
        print(f"contact sheet: {sheet}")
    (args.out / "objects.json").write_text(json.dumps(rows, indent=2))
    if args.json is not None:
        args.json.write_text(json.dumps(rows, indent=2))
    return 0 if ok == len(rows) else 1
