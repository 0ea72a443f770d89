"""Reproduce Table II: time and errors of every mapping on the five Table I surfaces.

Each surface is built procedurally and loaded once (its set-up - samples,
KD-trees, cloud patches, ball pivoting - is timed apart); then each method
maps the Table I lattice, timed as the median of ``--repeat`` runs. SI and II
include cutting the patch and LSCM in their time.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import time
from dataclasses import dataclass

import numpy as np

from drawbot.errors import DrawbotError, MappingError
from drawbot.mapping import MAPPERS, MappedDrawing
from drawbot.mapping.metrics import evaluate, local_errors
from drawbot.strokes.model import Drawing
from drawbot.strokes.shapes import lattice_drawing
from drawbot.surfaces.base import Surface
from drawbot.surfaces.procedural import SURFACES

_log = logging.getLogger(__name__)

METHODS = ("baseline", "di", "di_sparse", "ei", "si", "ii", "arcwalk", "chebyshev")

# Table II of the paper: (time s, average local error, average global error mm)
PAPER: dict[str, dict[str, tuple[float, float | None, float]]] = {
    "box_mesh": {"baseline": (2.040, None, 0.0), "di": (226.369, 0.0055, 2.7591),
                 "di_sparse": (1.331, 0.0147, 7.2060), "ei": (37.643, 0.0015, 0.1200),
                 "si": (2.759, 0.0, 0.0), "ii": (36.640, 0.0038, 0.0)},
    "cylinder_mesh": {"baseline": (7.195, 0.0795, 0.0), "di": (2.206, 0.0032, 1.0983),
                      "di_sparse": (0.667, 0.0152, 4.4346), "ei": (37.741, 7.358e-05, 0.0047),
                      "si": (24.983, 1.487e-05, 0.0), "ii": (68.732, 0.0028, 0.0)},
    "sphere_mesh": {"baseline": (532.931, 0.0952, 0.0), "di": (2.394, 0.0046, 2.5859),
                    "di_sparse": (1.003, 0.0881, 6.9255), "ei": (7.199, 0.0001, 2.4407),
                    "si": (156.232, 0.2138, 0.0), "ii": (68.311, 0.1176, 0.0)},
    "cylinder_cloud": {"baseline": (310.930, 0.0782, 0.0), "di": (2.122, 0.0033, 1.6907),
                       "di_sparse": (0.852, 0.0467, 6.6618), "ei": (4.957, 7.4999e-05, 0.3528),
                       "si": (38.454, 2.2308, 0.0), "ii": (34.422, 0.0489, 0.0)},
    "helmet_cloud": {"baseline": (1154.746, 0.0641, 0.0), "di": (2.843, 0.0090, 3.1040),
                     "di_sparse": (1.371, 0.2038, 20.3439), "ei": (14.817, 0.0003, 2.0121),
                     "si": (138.156, 2.0265, 0.0), "ii": (142.920, 0.2313, 0.0)},
}


@dataclass(frozen=True)
class Row:
    surface: str
    method: str
    time_s: float
    setup_s: float
    local_mean: float
    local_max: float
    global_mean: float  # [mm], as in the paper
    max_off_surface_mm: float
    error: str = ""

    def as_json(self) -> dict[str, object]:
        def num(x: float) -> float | None:
            return None if not math.isfinite(x) else float(x)

        return {"surface": self.surface, "method": self.method, "time_s": num(self.time_s),
                "local_mean": num(self.local_mean), "local_max": num(self.local_max),
                "global_mean": num(self.global_mean),
                "max_off_surface_mm": num(self.max_off_surface_mm)}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", default="bench_out/mapping",
                        help="directory for the error-chart PNGs (default: %(default)s)")
    parser.add_argument("--json", metavar="FILE", help="also write the rows as JSON")
    parser.add_argument("--surfaces", default=",".join(SURFACES),
                        help="comma-separated surfaces (default: all five)")
    parser.add_argument("--methods", default=",".join(METHODS),
                        help="comma-separated methods (default: %(default)s)")
    parser.add_argument("--repeat", type=int, default=3, help="timed runs per mapping")
    parser.add_argument("--no-charts", action="store_true", help="skip the PNG charts")


def table_i_lattice(surface_name: str) -> Drawing:
    """Table I: 60 mm, 7 + 7 strokes of 61 points on the sphere; 80 mm, 9 + 9 x 81 elsewhere."""
    if surface_name == "sphere_mesh":
        return lattice_drawing(0.060, 7, 61)
    return lattice_drawing(0.080, 9, 81)


def top_anchor(surface: Surface) -> np.ndarray:
    """The surface point above the object-frame origin (the top of every Table I surface)."""
    _, hi = surface.bounds_m
    return surface.project(np.array([[0.0, 0.0, hi[2] + 0.01]])).points_m[0]


def _parse_list(text: str, known: tuple[str, ...] | list[str], what: str) -> list[str]:
    items = [t.strip() for t in text.split(",") if t.strip()]
    unknown = [t for t in items if t not in known]
    if unknown or not items:
        raise DrawbotError(f"unknown {what} {', '.join(unknown) or '(none given)'}; known: "
                           f"{', '.join(known)}")
    return items


def bench_surface(name: str, methods: list[str], repeat: int
                  ) -> tuple[list[Row], dict[str, MappedDrawing], float]:
    t0 = time.perf_counter()
    surface = SURFACES[name]()
    surface.prepare()
    load_s = time.perf_counter() - t0
    drawing = table_i_lattice(name)
    anchor, orientation = top_anchor(surface), np.array([1.0, 0.0, 0.0])
    rows, results = [], {}
    for method in methods:
        mapper = MAPPERS[method]()
        t0 = time.perf_counter()
        mapper.prepare(surface)
        setup_s = time.perf_counter() - t0
        try:
            times = []
            for _ in range(max(1, repeat)):
                t0 = time.perf_counter()
                mapped = mapper.map(drawing, surface, anchor, orientation)
                times.append(time.perf_counter() - t0)
        except MappingError as exc:
            nan = float("nan")
            rows.append(Row(name, method, nan, setup_s, nan, nan, nan, nan, str(exc)))
            continue
        m = evaluate(mapped, surface)
        rows.append(Row(name, method, float(np.median(times)), setup_s, m.local_mean,
                        m.local_max, m.global_mean_m * 1e3, m.off_surface_max_m * 1e3))
        results[method] = mapped
    return rows, results, load_s


def _fmt(x: float | None, width: int = 10) -> str:
    if x is None:
        return "–".rjust(width)
    if not math.isfinite(x):
        return "failed".rjust(width)
    if x == 0:
        return "0".rjust(width)
    return (f"{x:.3e}" if abs(x) < 1e-2 or abs(x) >= 1e3 else f"{x:.4f}").rjust(width)


def format_table(rows: list[Row]) -> str:
    head = (f"{'surface':15s} {'method':10s} {'time_s':>10s} {'local':>10s} {'local_max':>10s} "
            f"{'global_mm':>10s} {'off_mm':>10s} | {'paper_t_s':>10s} {'paper_loc':>10s} "
            f"{'paper_glb':>10s}")
    lines = [head, "-" * len(head)]
    last = None
    for r in rows:
        if last is not None and r.surface != last:
            lines.append("")
        last = r.surface
        paper = PAPER.get(r.surface, {}).get(r.method)
        p = paper if paper is not None else (None, None, None)
        lines.append(f"{r.surface:15s} {r.method:10s} {_fmt(r.time_s)} {_fmt(r.local_mean)} "
                     f"{_fmt(r.local_max)} {_fmt(r.global_mean)} {_fmt(r.max_off_surface_mm)} | "
                     f"{_fmt(p[0])} {_fmt(p[1])} {_fmt(p[2])}")
    return "\n".join(lines)


def write_chart(path: str, surface: str, results: dict[str, MappedDrawing]) -> None:
    """Local error per point id: each method in blue against the baseline in orange."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    others = [m for m in results if m != "baseline"]
    if not others:
        return
    base = local_errors(results["baseline"]) if "baseline" in results else None
    fig, axes = plt.subplots(len(others), 1, figsize=(8, 1.8 * len(others)), sharex=True,
                             squeeze=False)
    for ax, method in zip(axes[:, 0], others, strict=True):
        if base is not None:
            ax.plot(base, color="tab:orange", lw=0.8, label="baseline")
        ax.plot(local_errors(results[method]), color="tab:blue", lw=0.8, label=method)
        ax.set_ylabel("local error")
        ax.legend(loc="upper right", fontsize=7)
    axes[-1, 0].set_xlabel("point id")
    fig.suptitle(f"{surface}: local error (eq. 3) per point")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(args: argparse.Namespace) -> int:
    surfaces = _parse_list(args.surfaces, list(SURFACES), "surface(s)")
    methods = _parse_list(args.methods, list(MAPPERS), "method(s)")
    if args.repeat < 1:
        raise DrawbotError(f"--repeat must be >= 1, got {args.repeat}")
    if not args.no_charts:
        os.makedirs(args.out, exist_ok=True)
    rows: list[Row] = []
    setup_lines = []
    for name in surfaces:
        surface_rows, results, load_s = bench_surface(name, methods, args.repeat)
        rows.extend(surface_rows)
        setup_lines.append(f"{name:15s} load+prepare {load_s:6.2f} s; per method: " + ", ".join(
            f"{r.method} {r.setup_s:.2f} s" for r in surface_rows))
        if not args.no_charts:
            write_chart(os.path.join(args.out, f"{name}_local_error.png"), name, results)
    print("Table II (this machine, lattice of Table I; paper numbers on the right)")
    print(format_table(rows))
    print("\nSet-up, not counted in time_s (surface build + query structures; method prepare:"
          " samples, KD-trees, ball pivoting):")
    print("\n".join(setup_lines))
    failures = [r for r in rows if r.error]
    for r in failures:
        print(f"failed: {r.surface} {r.method}: {r.error}")
    if not args.no_charts:
        print(f"\nerror charts written to {args.out}/")
    if args.json:
        tmp = args.json + ".tmp"
        with open(tmp, "w", encoding="utf-8") as fh:
            json.dump([r.as_json() for r in rows], fh, indent=2)
        os.replace(tmp, args.json)
        print(f"rows written to {args.json}")
    return 0
