"""Read an SVG file into a :class:`Drawing` through ``svgelements``.

The strokes lie where a browser puts the ink (tests/strokes checks them
against resvg's raster): every shape kind (path, rect with rx/ry, circle,
ellipse, line, polyline, polygon) under any nesting of transforms, the
viewBox with its preserveAspectRatio, width/height in any unit, nested
``<svg>``, ``<use>`` and ``<symbol>``, stroke colour from attributes,
``style`` and ``<style>`` sheets. The XML tree is first fixed where
svgelements reads it differently from a browser (:mod:`svg_tree`, :mod:`svg_css`).

Layers: one per Inkscape layer group (``inkscape:groupmode="layer"``, named by
``inkscape:label``); with no layers, one per stroke colour, as vpype reads
``-a stroke``. Hidden content (``display:none``, ``visibility:hidden``,
``opacity:0``, hidden Inkscape layers, a transparent or zero-width stroke) is
left out silently. Logged as warnings: shapes with only a fill, elements with no
stroke geometry (``<text>``, ``<image>``, ``<foreignObject>``), and what the
strokes leave out of the ink (markers, clip paths, masks, unknown CSS).
Browsers clip at the root viewport; the strokes are not clipped.

The boundary converts once: SVG user units are resolved to CSS pixels
(96 per inch) by svgelements and converted to metres; the SVG y axis points
down, the page y axis up (y_page = -y_svg).
"""

from __future__ import annotations

import io
import logging
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np
import svgelements as se

from drawbot.errors import ConfigError
from drawbot.strokes.model import Drawing, Layer, Stroke
from drawbot.strokes.svg_tree import prepare_tree

_log = logging.getLogger(__name__)

M_PER_PX = 0.0254 / 96.0
_INKSCAPE = "{http://www.inkscape.org/namespaces/inkscape}"


def _affine(matrix: se.Matrix) -> tuple[np.ndarray, np.ndarray]:
    """(2, 2) linear part and (2,) offset of an svgelements matrix: p' = A p + t."""
    return (np.array([[matrix.a, matrix.c], [matrix.b, matrix.d]], dtype=float),
            np.array([matrix.e, matrix.f], dtype=float))


def _sample_path(path: se.Path, matrix: se.Matrix, spacing_m: float) -> list[np.ndarray]:
    """Flatten a path into polylines [m], page frame, curves sampled at about ``spacing_m``.

    path: segments in the element's own user units; matrix: its full transform
    to the document's CSS px. Points are sampled in the element's frame and then
    mapped: an affine map of points is exact, while svgelements' arcs come out
    wrong under a skew or a non-uniform scale (reified, a circle of r 5 mm
    under skewX(25) was up to 1.4 mm off, the path case's arc under
    scale(1.6 0.7) 0.4 mm).
    """
    A, t = _affine(matrix)
    scale = float(np.linalg.norm(A, 2)) * M_PER_PX  # [m] per local unit, at most
    polylines: list[np.ndarray] = []
    current: list[np.ndarray] = []

    def flush() -> None:
        if len(current) >= 2:
            polylines.append(np.vstack(current))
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
        n = max(2, int(np.ceil(float(seg.length()) * scale / spacing_m)) + 1)
        pts = np.asarray(seg.npoint(np.linspace(0.0, 1.0, n)), dtype=float)
        current.append(pts[1:])
    flush()
    out = []
    for local in polylines:
        px = local @ A.T + t
        out.append(np.column_stack([px[:, 0], -px[:, 1]]) * M_PER_PX)
    return out


def _layer_key(element: se.Shape) -> str | None:
    values = element.values
    if values.get(_INKSCAPE + "groupmode") == "layer":
        return str(values.get(_INKSCAPE + "label") or values.get("id") or "layer")
    return None


def _hidden(element: se.SVGElement) -> bool:
    """``visibility: hidden`` or ``collapse`` (inherited; a child may set ``visible``).

    ``display: none`` never reaches here: svgelements drops such subtrees.
    """
    visibility = str(element.values.get("visibility", "visible")).strip().lower()
    return visibility in ("hidden", "collapse")


def _inked(paint: se.Color | None) -> bool:
    """A paint that leaves ink: not ``none``, not fully transparent."""
    return paint is not None and paint.value is not None and paint.alpha != 0


def _no_geometry(element: se.SVGElement) -> str | None:
    """``"text 't1'"`` for an element with ink but no stroke geometry, else None."""
    tag = str(element.values.get("tag", ""))
    if not (isinstance(element, se.Text | se.Image) or tag == "foreignObject") or tag == "tspan":
        return None
    return f"{tag} {element.id!r}" if element.id else tag


@dataclass
class _Collected:
    """What the shapes of a document give: strokes and colour per layer key, and what was left."""

    strokes: dict[str, list[Stroke]] = field(default_factory=dict)
    colors: dict[str, str] = field(default_factory=dict)
    fill_only: list[str] = field(default_factory=list)
    no_geometry: list[str] = field(default_factory=list)


def _collect(svg: se.SVG, spacing_m: float) -> _Collected:
    out = _Collected()
    for element in svg.elements():
        if isinstance(element, se.SVG) or _hidden(element):
            continue
        skipped = _no_geometry(element)
        if skipped is not None:
            out.no_geometry.append(skipped)
        if not isinstance(element, se.Shape):
            continue
        if not _inked(element.stroke) or element.stroke_width == 0:
            if _inked(element.fill):
                out.fill_only.append(element.id or type(element).__name__.lower())
            continue
        polylines = _sample_path(se.Path(element), element.transform, spacing_m)
        if not polylines:
            continue
        color = str(element.stroke.hexrgb)
        layer = _layer_key(element)
        key = layer if layer is not None else color
        out.strokes.setdefault(key, []).extend(Stroke(p) for p in polylines)
        out.colors.setdefault(key, color)
    return out


def _parse(source: str | os.PathLike[str], name: str, text_input: bool) -> tuple[se.SVG, list[str]]:
    """svgelements' reading of the file after :func:`prepare_tree`; the tree's notes."""
    try:
        root = ET.fromstring(str(source)) if text_input else ET.parse(name).getroot()
        notes = prepare_tree(root)
        svg = se.SVG.parse(io.StringIO(ET.tostring(root, encoding="unicode")), reify=False)
    except (ET.ParseError, ValueError, TypeError) as exc:
        raise ConfigError(f"cannot parse SVG: {exc}", file=name) from exc
    if not isinstance(svg, se.SVG):
        raise ConfigError("cannot parse SVG: the root element is not <svg>", file=name)
    return svg, notes


def load_svg(source: str | os.PathLike[str], curve_spacing_m: float = 0.5e-3) -> Drawing:
    """Load an SVG file (a path) or SVG text (a string starting with ``<``).

    curve_spacing_m: sampling step of curved segments [m]. Every shape is
    placed by its full transform (the viewBox's, its groups', its own), so the
    strokes lie where a browser puts the ink. Raises ConfigError naming the
    file when it cannot be parsed or holds no stroked shape.
    """
    text_input = isinstance(source, str) and source.lstrip().startswith("<")
    name = "<svg text>" if text_input else os.fspath(source)
    if not text_input and not os.path.isfile(name):
        raise ConfigError("SVG file not found", file=name)
    svg, notes = _parse(source, name, text_input)
    found = _collect(svg, curve_spacing_m)
    for note in notes:
        _log.warning("%s: %s", name, note)
    if found.no_geometry:
        _log.warning("%s: skipped %d element(s) with no stroke geometry: %s", name,
                     len(found.no_geometry), ", ".join(found.no_geometry))
    fill_only = found.fill_only
    if fill_only:
        _log.warning("%s: skipped %d fill-only shape(s) with no stroke: %s", name,
                     len(fill_only), ", ".join(fill_only))
    if not found.strokes:
        why = f" ({len(fill_only)} fill-only shape(s): {', '.join(fill_only)})" if fill_only else ""
        raise ConfigError(f"SVG has no stroked paths to draw{why}", file=name)
    return Drawing(tuple(Layer(key, found.colors[key], tuple(strokes))
                         for key, strokes in found.strokes.items()))
