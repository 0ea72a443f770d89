"""The artwork as a run would draw it, before any motion: its strokes, a 2D picture, its figures.

``drawbot-exec --preview`` writes these: :func:`strokes_document` (``strokes.json``: per layer
its name, colour, pen and 2D strokes in mm, page frame, y up), :func:`preview_svg`
(``preview.svg``: the page in pen colours, pen-up travel dotted, in mm, y down as SVG has it)
and :func:`mapping_figures` (the mapping's distortion per layer, per pen and overall).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any
from xml.sax.saxutils import quoteattr

import numpy as np
import numpy.typing as npt

from drawbot.drawing.pens import PenChoice, hex_colour
from drawbot.mapping.base import MappedDrawing
from drawbot.mapping.metrics import MappingMetrics, evaluate
from drawbot.strokes.model import Drawing
from drawbot.surfaces.base import Surface

#: Decimals of the millimetre coordinates written (0.1 um).
MM_DECIMALS = 4
#: preview.svg: the margin round the artwork, the width of a stroke and of a pen-up move [mm].
MARGIN_MM = 2.0
STROKE_MM = 0.35
TRAVEL_MM = 0.15


def strokes_mm(drawing: Drawing) -> list[list[list[list[float]]]]:
    """Per layer, per stroke, the page points [x_mm, y_mm] (page frame, y up)."""
    return [[np.round(s.points_m * 1e3, MM_DECIMALS).tolist() for s in layer.strokes]
            for layer in drawing.layers]


def strokes_document(drawing: Drawing, choices: Sequence[PenChoice],
                     pen_rgb: Mapping[str, Sequence[float]]) -> dict[str, Any]:
    """``{"size_mm": [w, h], "layers": [{"name", "colour", "pen", "how", "pen_colour",
    "length_mm", "strokes": [[[x_mm, y_mm], ...], ...]}]}``: layer i drawn by ``choices[i]``;
    ``pen_rgb``: pen name -> sRGB in [0, 1]."""
    if len(choices) != len(drawing.layers):
        raise ValueError(f"{len(drawing.layers)} layers but {len(choices)} pen choices")
    lo, hi = drawing.bounds_m()
    layers = []
    for layer, choice, strokes in zip(drawing.layers, choices, strokes_mm(drawing), strict=True):
        layers.append({"name": layer.name, "colour": layer.color, "pen": choice.pen, "how": choice.how,
                       "pen_colour": hex_colour(pen_rgb[choice.pen]),
                       "length_mm": round(layer.length_m * 1e3, 2), "strokes": strokes})
    return {"size_mm": np.round((hi - lo) * 1e3, 3).tolist(), "layers": layers}


def _svg_points(points_mm: np.ndarray) -> str:
    """``x,y x,y ...`` in SVG user units (mm), y down."""
    return " ".join(f"{x:.3f},{-y:.3f}" for x, y in points_mm)


def preview_svg(drawing: Drawing, pens: Sequence[str], pen_rgb: Mapping[str, Sequence[float]],
                title: str = "") -> str:
    """The page as an SVG document in mm: layer i's strokes in the colour of ``pens[i]``
    (one polyline per stroke), and the pen-up moves between consecutive strokes of a layer
    dotted in the same colour, thinner. The page y axis (up) is flipped to SVG's (down)."""
    if len(pens) != len(drawing.layers):
        raise ValueError(f"{len(drawing.layers)} layers but {len(pens)} pens")
    lo, hi = drawing.bounds_m()
    x0, y0 = lo[0] * 1e3 - MARGIN_MM, -hi[1] * 1e3 - MARGIN_MM
    w, h = (hi - lo) * 1e3 + 2 * MARGIN_MM
    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           f'<svg xmlns="http://www.w3.org/2000/svg" width="{w:.3f}mm" height="{h:.3f}mm" '
           f'viewBox="{x0:.3f} {y0:.3f} {w:.3f} {h:.3f}">']
    if title:
        out.append(f"<title>{_text(title)}</title>")
    for i, (layer, pen) in enumerate(zip(drawing.layers, pens, strict=True)):
        colour = hex_colour(pen_rgb[pen])
        out.append(f'<g id="layer-{i + 1}" class="strokes" data-layer={quoteattr(layer.name)} '
                   f'data-pen={quoteattr(pen)} fill="none" stroke="{colour}" stroke-width="{STROKE_MM}" '
                   'stroke-linecap="round" stroke-linejoin="round">')
        for stroke in layer.strokes:
            pts = stroke.points_m * 1e3
            if len(pts) == 1:  # a dot: a zero-length line shows as a round cap
                pts = np.vstack([pts, pts])
            out.append(f'<polyline points="{_svg_points(pts)}"/>')
        out.append("</g>")
        moves = [(a.end_m * 1e3, b.start_m * 1e3) for a, b in zip(layer.strokes[:-1], layer.strokes[1:],
                                                                  strict=True)]
        if moves:
            out.append(f'<g id="travel-{i + 1}" class="travel" data-layer={quoteattr(layer.name)} '
                       f'fill="none" stroke="{colour}" stroke-opacity="0.7" stroke-width="{TRAVEL_MM}" '
                       f'stroke-dasharray="{3 * TRAVEL_MM:.2f} {3 * TRAVEL_MM:.2f}">')
            for a, b in moves:
                out.append(f'<line x1="{a[0]:.3f}" y1="{-a[1]:.3f}" x2="{b[0]:.3f}" y2="{-b[1]:.3f}"/>')
            out.append("</g>")
    out.append("</svg>")
    return "\n".join(out) + "\n"


def _text(value: str) -> str:
    return value.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def figures(m: MappingMetrics) -> dict[str, Any]:
    """The metrics in the units a person reads: relative local error, mm, degrees."""
    return {"local_mean": float(f"{m.local_mean:.4g}"), "local_max": float(f"{m.local_max:.4g}"),
            "global_mean_mm": round(m.global_mean_m * 1e3, 4), "global_max_mm": round(m.global_max_m * 1e3, 4),
            "crossings": m.n_crossings, "off_surface_max_mm": round(m.off_surface_max_m * 1e3, 4),
            "turning_rms_deg": round(float(np.degrees(m.turning_rms_rad)), 3)}


def _subset(mapped: MappedDrawing, indices: Sequence[int]) -> MappedDrawing:
    """The mapped drawing of the layers ``indices`` only."""
    return MappedDrawing(mapped.method, Drawing(tuple(mapped.drawing.layers[i] for i in indices)),
                         tuple(mapped.layers[i] for i in indices), mapped.time_s)


def mapping_figures(mapped: MappedDrawing, surface: Surface, pens: Sequence[str]) -> dict[str, Any]:
    """The mapping's distortion (:func:`drawbot.mapping.metrics.evaluate`, see :func:`figures`)
    of each layer (``"layers"``, in order), of each pen's layers together (``"pens"``: layer i
    is drawn by ``pens[i]``) and of the whole drawing (``"all"``, which counts crossings
    between layers too)."""
    if len(pens) != len(mapped.layers):
        raise ValueError(f"{len(mapped.layers)} layers but {len(pens)} pens")
    by_pen: dict[str, list[int]] = {}
    for i, pen in enumerate(pens):
        by_pen.setdefault(pen, []).append(i)
    return {"layers": [figures(evaluate(_subset(mapped, [i]), surface)) for i in range(len(pens))],
            "pens": {pen: figures(evaluate(_subset(mapped, idx), surface)) for pen, idx in by_pen.items()},
            "all": figures(evaluate(mapped, surface))}


def densify(points: npt.ArrayLike, step_m: float) -> np.ndarray:
    """A polyline (N, D) with points inserted so that no segment is longer than ``step_m``
    (for drawing a stroke as a continuous line of dots)."""
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2:
        raise ValueError(f"densify: points must be (N, D), got {pts.shape}")
    if len(pts) < 2:
        return pts
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    parts = [pts[:1]]
    for a, b, n in zip(pts[:-1], pts[1:], np.maximum(1, np.ceil(seg / step_m)).astype(int), strict=True):
        t = np.arange(1, n + 1)[:, None] / n
        parts.append(a + t * (b - a))
    return np.concatenate(parts)
