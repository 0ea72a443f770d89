"""Reproduce Table II: time and errors of every mapping on the five Table I surfaces.

Each surface is built procedurally and loaded once (its set-up - samples,
KD-trees, cloud patches, ball pivoting - is timed apart); then each method
maps the Table I lattice. Its time is the processor time of the mapping on
one core (``time.process_time``; the queries run single-threaded), best of
``--repeat`` runs: on a shared machine, wall-clock time mostly measures the
other processes (it ran at 1.3-2x the processor time under a load of 3-6 on
two cores). SI and II include cutting the patch and LSCM in their time.

The axis-aligned lattice flatters methods that keep lengths along page x and
y, so three more figures, each filling the Table I drawn area (80 mm square,
60 mm on the sphere) at 1 mm point spacing, are mapped once per method:

* ``lattice30``: the lattice turned by 30 degrees, scaled by
  1 / (cos 30 + sin 30) so that its bounding box is the drawn area;
* ``circle``: a closed circle, diameter the drawn area's side;
* ``star``: a closed five-pointed star, tips on that circle.

For the closed figures the global error (eq. 4) is the gap between the mapped
first and last points, which are one point on the page.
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
from drawbot.mapping import MAPPERS, MappedDrawing, Mapper
from drawbot.mapping.metrics import evaluate, local_errors
from drawbot.strokes.model import Drawing, Stroke
from drawbot.strokes.shapes import circle, lattice_drawing, star
from drawbot.surfaces.base import Surface
from drawbot.surfaces.procedural import SURFACES

_log = logging.getLogger(__name__)

METHODS = ("baseline", "di", "di_sparse", "ei", "si", "ii", "arcwalk", "chebyshev", "geodesic")
FIGURES = ("lattice", "lattice30", "circle", "star")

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
    figure: str = "lattice"

    def as_json(self) -> dict[str, object]:
        def num(x: float) -> float | None:
            return None if not math.isfinite(x) else float(x)

        return {"surface": self.surface, "method": self.method, "time_s": num(self.time_s),
                "local_mean": num(self.local_mean), "local_max": num(self.local_max),
                "global_mean": num(self.global_mean),
                "max_off_surface_mm": num(self.max_off_surface_mm), "figure": self.figure}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", default="bench_out/mapping",
                        help="directory for the error-chart PNGs (default: %(default)s)")
    parser.add_argument("--json", metavar="FILE", help="also write the rows as JSON")
    parser.add_argument("--surfaces", default=",".join(SURFACES),
                        help="comma-separated surfaces (default: all five)")
    parser.add_argument("--methods", default=",".join(METHODS),
                        help="comma-separated methods (default: %(default)s)")
    parser.add_argument("--figures", default=",".join(FIGURES),
                        help="comma-separated figures (default: %(default)s)")
    parser.add_argument("--repeat", type=int, default=3, help="timed runs per lattice mapping")
    parser.add_argument("--no-charts", action="store_true", help="skip the PNG charts")


def table_i_lattice(surface_name: str) -> Drawing:
    """Table I: 60 mm, 7 + 7 strokes of 61 points on the sphere; 80 mm, 9 + 9 x 81 elsewhere."""
    if surface_name == "sphere_mesh":
        return lattice_drawing(0.060, 7, 61)
    return lattice_drawing(0.080, 9, 81)


def drawn_area_m(surface_name: str) -> float:
    """Side of Table I's drawn area [m]."""
    return 0.060 if surface_name == "sphere_mesh" else 0.080


def figure_drawing(figure: str, surface_name: str, spacing_m: float = 1e-3) -> Drawing:
    """One bench figure sized to the surface's drawn area (see module docstring)."""
    side = drawn_area_m(surface_name)
    if figure == "lattice":
        return table_i_lattice(surface_name)
    if figure == "lattice30":
        a = math.radians(30.0)
        rot = np.array([[math.cos(a), math.sin(a)], [-math.sin(a), math.cos(a)]])
        scale = 1.0 / (math.cos(a) + math.sin(a))
        strokes = [Stroke(st.points_m @ rot * scale)
                   for _, _, st in table_i_lattice(surface_name).strokes()]
        return Drawing.single(strokes, name="lattice30")
    radius = side / 2
    if figure == "circle":
        n = int(round(2 * math.pi * radius / spacing_m))
        return Drawing.single([circle(radius, n)], name="circle")
    if figure == "star":
        inner = 0.382 * radius
        edge = math.sqrt(radius**2 + inner**2 - 2 * radius * inner * math.cos(math.pi / 5))
        return Drawing.single([star(radius, inner, 5, int(round(edge / spacing_m)))],
                              name="star")
    raise DrawbotError(f"unknown figure {figure!r}; known: {', '.join(FIGURES)}")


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


def _measure(surface: Surface, name: str, method: str, mapper: Mapper, drawing: Drawing,
             figure: str, repeat: int, setup_s: float) -> tuple[Row, MappedDrawing | None]:
    anchor, orientation = top_anchor(surface), np.array([1.0, 0.0, 0.0])
    try:
        times = []
        for _ in range(max(1, repeat)):
            t0 = time.process_time()
            mapped = mapper.map(drawing, surface, anchor, orientation)
            times.append(time.process_time() - t0)
    except MappingError as exc:
        nan = float("nan")
        return Row(name, method, nan, setup_s, nan, nan, nan, nan, str(exc), figure), None
    m = evaluate(mapped, surface)
    return Row(name, method, float(np.min(times)), setup_s, m.local_mean, m.local_max,
               m.global_mean_m * 1e3, m.off_surface_max_m * 1e3, figure=figure), mapped


def bench_surface(name: str, methods: list[str], repeat: int,
                  figures: tuple[str, ...] | list[str] = ("lattice",)
                  ) -> tuple[list[Row], dict[str, MappedDrawing], float]:
    """Rows per method and figure (the lattice timed ``repeat`` times, the others once),
    the lattice results per method, and the surface load time [s]."""
    t0 = time.perf_counter()
    surface = SURFACES[name]()
    surface.prepare()
    load_s = time.perf_counter() - t0
    rows, results = [], {}
    for method in methods:
        mapper = MAPPERS[method]()
        t0 = time.perf_counter()
        mapper.prepare(surface)
        setup_s = time.perf_counter() - t0
        for figure in figures:
            row, mapped = _measure(surface, name, method, mapper, figure_drawing(figure, name),
                                   figure, repeat if figure == "lattice" else 1, setup_s)
            rows.append(row)
            if figure == "lattice" and mapped is not None:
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
    """The lattice rows, side by side with Table II."""
    head = (f"{'surface':15s} {'method':10s} {'time_s':>10s} {'local':>10s} {'local_max':>10s} "
            f"{'global_mm':>10s} {'off_mm':>10s} | {'paper_t_s':>10s} {'paper_loc':>10s} "
            f"{'paper_glb':>10s}")
    lines = [head, "-" * len(head)]
    last = None
    for r in (r for r in rows if r.figure == "lattice"):
        if last is not None and r.surface != last:
            lines.append("")
        last = r.surface
        paper = PAPER.get(r.surface, {}).get(r.method)
        p = paper if paper is not None else (None, None, None)
        lines.append(f"{r.surface:15s} {r.method:10s} {_fmt(r.time_s)} {_fmt(r.local_mean)} "
                     f"{_fmt(r.local_max)} {_fmt(r.global_mean)} {_fmt(r.max_off_surface_mm)} | "
                     f"{_fmt(p[0])} {_fmt(p[1])} {_fmt(p[2])}")
    return "\n".join(lines)


def format_figures_table(rows: list[Row]) -> str:
    """Average local error and average global error [mm] per figure other than the lattice."""
    figures = list(dict.fromkeys(r.figure for r in rows if r.figure != "lattice"))
    if not figures:
        return ""
    by_key = {(r.surface, r.method, r.figure): r for r in rows}
    head = f"{'surface':15s} {'method':10s} " + " ".join(
        f"{f + ' loc':>12s} {f + ' glb':>12s}" for f in figures)
    lines = [head, "-" * len(head)]
    last = None
    for surface, method in dict.fromkeys((r.surface, r.method) for r in rows):
        if last is not None and surface != last:
            lines.append("")
        last = surface
        cells = []
        for f in figures:
            r = by_key.get((surface, method, f))
            loc, glb = (r.local_mean, r.global_mean) if r is not None else (None, None)
            cells.append(f"{_fmt(loc, 12)} {_fmt(glb, 12)}")
        lines.append(f"{surface:15s} {method:10s} " + " ".join(cells))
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
    figures = _parse_list(args.figures, FIGURES, "figure(s)")
    if args.repeat < 1:
        raise DrawbotError(f"--repeat must be >= 1, got {args.repeat}")
    if not args.no_charts:
        os.makedirs(args.out, exist_ok=True)
    rows: list[Row] = []
    setup_lines = []
    for name in surfaces:
        surface_rows, results, load_s = bench_surface(name, methods, args.repeat, figures)
        rows.extend(surface_rows)
        setup_lines.append(f"{name:15s} load+prepare {load_s:6.2f} s; per method: " + ", ".join(
            f"{m} {r.setup_s:.2f} s" for m, r in
            {r.method: r for r in surface_rows}.items()))
        if not args.no_charts:
            write_chart(os.path.join(args.out, f"{name}_local_error.png"), name, results)
    print("Table II (this machine, lattice of Table I; time_s: processor time on one core, "
          f"best of {args.repeat}; paper numbers on the right)")
    if "lattice" in figures:
        print(format_table(rows))
    extra = format_figures_table(rows)
    if extra:
        print("\nOther figures (average local error; average global error in mm - for the "
              "closed circle and star, the closing gap)")
        print(extra)
    print("\nSet-up, not counted in time_s (surface build + query structures; method prepare:"
          " samples, KD-trees, ball pivoting):")
    print("\n".join(setup_lines))
    failures = [r for r in rows if r.error]
    for r in failures:
        print(f"failed: {r.surface} {r.method} {r.figure}: {r.error}")
    if not args.no_charts:
        print(f"\nerror charts written to {args.out}/")
    if args.json:
        tmp = args.json + ".tmp"
        with open(tmp, "w", encoding="utf-8") as fh:
            json.dump([r.as_json() for r in rows], fh, indent=2)
        os.replace(tmp, args.json)
        print(f"rows written to {args.json}")
    return 0
