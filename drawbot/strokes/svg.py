"""Read an SVG file into a :class:`Drawing` through ``svgelements``.

Paths, basic shapes, Béziers, arcs, transforms and groups are supported.
Layers: one per Inkscape layer group (``inkscape:groupmode="layer"``, named by
``inkscape:label``); with no layers, one per stroke colour, as vpype reads
``-a stroke``. Shapes without a stroke are skipped with a warning naming them.

The boundary converts once: SVG user units are resolved to CSS pixels
(96 per inch) by svgelements and converted to metres; the SVG y axis points
down, the page y axis up (y_page = -y_svg).
"""

from __future__ import annotations

import io
import logging
import os
from xml.etree.ElementTree import ParseError

import numpy as np
import svgelements as se

from drawbot.errors import ConfigError
from drawbot.strokes.model import Drawing, Layer, Stroke

_log = logging.getLogger(__name__)

M_PER_PX = 0.0254 / 96.0
_INKSCAPE = "{http://www.inkscape.org/namespaces/inkscape}"


def _sample_path(path: se.Path, spacing_m: float) -> list[np.ndarray]:
    """Flatten a path into polylines [m], curves sampled at about ``spacing_m``."""
    polylines: list[np.ndarray] = []
    current: list[np.ndarray] = []

    def flush() -> None:
        if len(current) >= 2:
            pts = np.vstack(current)
            polylines.append(pts)
        current.clear()

    for seg in path:
        if isinstance(seg, se.Move):
            flush()
            current.append(np.array([[seg.end.x, seg.end.y]]))
            continue
        if seg.start is None or seg.end is None:
            continue
        if not current:
            current.append(np.array([[seg.start.x, seg.start.y]]))
        if isinstance(seg, (se.Line, se.Close)):
            if seg.start != seg.end:
                current.append(np.array([[seg.end.x, seg.end.y]]))
            continue
        length_m = float(seg.length()) * M_PER_PX
        n = max(2, int(np.ceil(length_m / spacing_m)) + 1)
        pts = np.asarray(seg.npoint(np.linspace(0.0, 1.0, n)), dtype=float)
        current.append(pts[1:])
    flush()
    return [np.column_stack([p[:, 0], -p[:, 1]]) * M_PER_PX for p in polylines]


def _layer_key(element: se.Shape) -> str | None:
    values = element.values
    if values.get(_INKSCAPE + "groupmode") == "layer":
        return str(values.get(_INKSCAPE + "label") or values.get("id") or "layer")
    return None


def load_svg(source: str | os.PathLike[str], curve_spacing_m: float = 0.5e-3) -> Drawing:
    """Load an SVG file (a path) or SVG text (a string starting with ``<``).

    curve_spacing_m: sampling step of curved segments [m]. Raises ConfigError
    naming the file when it cannot be parsed or holds no stroked shape.
    """
    text_input = isinstance(source, str) and source.lstrip().startswith("<")
    name = "<svg text>" if text_input else os.fspath(source)
    if not text_input and not os.path.isfile(name):
        raise ConfigError("SVG file not found", file=name)
    try:
        data = io.StringIO(str(source)) if text_input else name
        svg = se.SVG.parse(data, reify=True)
    except (ParseError, ValueError, TypeError) as exc:
        raise ConfigError(f"cannot parse SVG: {exc}", file=name) from exc

    by_key: dict[str, list[Stroke]] = {}
    colors: dict[str, str] = {}
    fill_only: list[str] = []
    for element in svg.elements():
        if not isinstance(element, se.Shape) or isinstance(element, se.SVG):
            continue
        label = element.id or type(element).__name__.lower()
        has_stroke = element.stroke is not None and element.stroke.value is not None
        if not has_stroke:
            if element.fill is not None and element.fill.value is not None:
                fill_only.append(label)
            continue
        polylines = _sample_path(se.Path(element), curve_spacing_m)
        if not polylines:
            continue
        color = str(element.stroke.hexrgb)
        layer = _layer_key(element)
        key = layer if layer is not None else color
        by_key.setdefault(key, []).extend(Stroke(p) for p in polylines)
        colors.setdefault(key, color)
    if fill_only:
        _log.warning("%s: skipped %d fill-only shape(s) with no stroke: %s", name,
                     len(fill_only), ", ".join(fill_only))
    if not by_key:
        why = f" ({len(fill_only)} fill-only shape(s): {', '.join(fill_only)})" if fill_only else ""
        raise ConfigError(f"SVG has no stroked paths to draw{why}", file=name)
    return Drawing(tuple(Layer(key, colors[key], tuple(strokes)) for key, strokes in by_key.items()))
