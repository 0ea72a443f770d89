"""load_svg against an independent renderer: the strokes lie where resvg puts the ink.

Each case is an SVG document; resvg (Rust, via resvg-py) rasterises it at
PX_PER_MM and the strokes load_svg returns, in metres, page frame, are mapped
back to pixels (y flipped). Both ways are checked, so missing and misplaced
geometry both fail:

- every stroke point lies on ink: within ON_INK_PX of an inked pixel;
- every inked pixel lies within half the widest stroke plus EDGE_PX of a
  stroke (the strokes resampled every 0.25 px, queried in a KD-tree);
- each layer's colour is the colour of the ink under its strokes.

The shapes' strokes are 0.3 mm wide in their own units and no case scales
them by more than MAX_SCALE, which bounds the ink's half width. Content stays
inside the page: resvg clips at the viewport, load_svg does not.
"""

from __future__ import annotations

import io
from dataclasses import dataclass

import numpy as np
import pytest
import resvg_py
from PIL import Image
from scipy import ndimage
from scipy.spatial import cKDTree

from drawbot.strokes.svg import load_svg

PX_PER_MM = 8.0
CSS_PX_PER_MM = 96.0 / 25.4
ZOOM = PX_PER_MM / CSS_PX_PER_MM
STROKE_MM = 0.3
MAX_SCALE = 2.0
ON_INK_PX = 1.5
EDGE_PX = 1.5
HALF_WIDTH_PX = STROKE_MM * MAX_SCALE / 2 * PX_PER_MM
COLOUR_TOLERANCE = 3  # of 255, antialiasing left aside: only fully opaque pixels are read

HEAD = ('<svg xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink" '
        'xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape" {size}>')
PAGE = 'width="60mm" height="40mm" viewBox="0 0 60 40"'
INK = f'fill="none" stroke="#1a2b3c" stroke-width="{STROKE_MM}"'

# Shapes about the origin, at most 9 mm from it; the transforms bring them to the page centre.
SHAPES = {
    "path": '<path d="M -8 -4 C -4 -9 2 1 6 -5 Q 9 0 4 4 A 3 2 20 0 1 -2 5 L -8 2 Z"/>',
    "rect": '<rect x="-7" y="-4" width="14" height="8"/>',
    "rect_rx_ry": '<rect x="-7" y="-4" width="14" height="8" rx="3" ry="1.5"/>',
    "rect_rx": '<rect x="-7" y="-4" width="14" height="8" rx="2"/>',
    "circle": '<circle cx="1" cy="-1" r="5"/>',
    "ellipse": '<ellipse cx="1" cy="-1" rx="7" ry="3"/>',
    "line": '<line x1="-7" y1="-3" x2="6" y2="4"/>',
    "polyline": '<polyline points="-7,4 -3,-4 1,3 5,-3 8,2"/>',
    "polygon": '<polygon points="-6,-4 7,-2 2,5 -5,3"/>',
}

# (group transform, shape transform): largest linear scale 1.6 (scale(1.6 0.7)).
TRANSFORMS = {
    "translate": ("translate(30 20)", ""),
    "rotate": ("translate(30 20) rotate(35)", ""),
    "rotate_about": ("rotate(-50 30 20) translate(30 20)", ""),
    "scale": ("translate(30,20) scale(1.6 0.7)", ""),
    "skewX": ("translate(30 20) skewX(25)", ""),
    "skewY": ("translate(30 20) skewY(-20)", ""),
    "matrix": ("matrix(0.9 0.35 -0.4 1.1 30 20)", ""),
    "on_shape": ("", "translate(30 20) rotate(60) scale(1.2)"),
    "nested": ("translate(30 20) rotate(-25)", "rotate(15) skewX(10)"),
}


def _shape_doc(shape: str, transform: str) -> str:
    group_t, shape_t = TRANSFORMS[transform]
    element = SHAPES[shape]
    if shape_t:
        element = element.replace("/>", f' transform="{shape_t}"/>')
    if transform == "nested":
        element = f'<g transform="scale(1.3 0.8)">{element}</g>'
    return (HEAD.format(size=PAGE) + f'<g transform="{group_t}" {INK}>{element}</g></svg>')


MIXED = (f'<g {INK}><rect x="12" y="12" width="16" height="6" rx="1"/>'
         '<circle cx="20" cy="15" r="2"/><path d="M 13 13 L 27 17"/></g>')


def _doc(size: str, body: str = MIXED) -> str:
    return HEAD.format(size=size) + body + "</svg>"


# Without a viewBox a user unit is a CSS px: MIXED scaled to stay in millimetres.
MIXED_IN_PX = f'<g transform="scale({CSS_PX_PER_MM})">{MIXED}</g>'


# Document frame: units of width/height, viewBox origin and preserveAspectRatio. The viewBox
# is 10 10 20 10 around MIXED; slice crops it, so those cases keep to the part in view.
SLICED = (f'<g {INK}><circle cx="20" cy="15" r="2.5"/><path d="M 17 13 L 23 17"/></g>')
DOCUMENTS = {
    "mm": _doc('width="40mm" height="20mm" viewBox="10 10 20 10"'),
    "cm": _doc('width="4cm" height="2cm" viewBox="10 10 20 10"'),
    "in": _doc('width="1.5in" height="0.75in" viewBox="10 10 20 10"'),
    "pt": _doc('width="120pt" height="60pt" viewBox="10 10 20 10"'),
    "px": _doc('width="160px" height="80px" viewBox="10 10 20 10"'),
    "unitless": _doc('width="160" height="80" viewBox="10 10 20 10"'),
    "viewbox_only": _doc('viewBox="0 0 160 120"', MIXED_IN_PX),
    "no_viewbox_mm": _doc('width="40mm" height="30mm"', MIXED_IN_PX),
    "no_viewbox_unitless": _doc('width="160" height="120"', MIXED_IN_PX),
    "meet_default_wide": _doc('width="60mm" height="20mm" viewBox="10 10 20 10"'),
    "meet_default_tall": _doc('width="30mm" height="40mm" viewBox="10 10 20 10"'),
    "xMinYMin_meet": _doc('width="60mm" height="20mm" viewBox="10 10 20 10" '
                          'preserveAspectRatio="xMinYMin meet"'),
    "xMaxYMax_meet": _doc('width="30mm" height="40mm" viewBox="10 10 20 10" '
                          'preserveAspectRatio="xMaxYMax meet"'),
    "xMaxYMin": _doc('width="60mm" height="20mm" viewBox="10 10 20 10" '
                     'preserveAspectRatio="xMaxYMin"'),
    "xMidYMid_slice": _doc('width="20mm" height="20mm" viewBox="10 10 20 10" '
                           'preserveAspectRatio="xMidYMid slice"', SLICED),
    "xMinYMax_slice": _doc('width="20mm" height="15mm" viewBox="10 10 20 10" '
                           'preserveAspectRatio="xMinYMax slice"',
                           f'<g {INK}><circle cx="17" cy="15" r="2.5"/></g>'),
    "none": _doc('width="30mm" height="30mm" viewBox="10 10 20 10" preserveAspectRatio="none"'),
}

# Reuse and nesting of viewports.
STRUCTURE = {
    "nested_svg_viewbox": _doc(PAGE, f'<svg x="10" y="5" width="30" height="20" '
                               f'viewBox="0 0 10 10" {INK}><circle cx="5" cy="5" r="3"/></svg>'),
    "nested_svg_xy": _doc(PAGE, f'<svg x="12" y="6" width="30" height="20" {INK}>'
                          '<rect x="2" y="3" width="10" height="5"/></svg>'),
    "use_path": _doc(PAGE, f'<defs><path id="p" d="M 0 0 L 10 5 L 4 9" {INK}/></defs>'
                     '<use href="#p" x="5" y="5" transform="rotate(20 10 10)"/>'
                     '<use xlink:href="#p" x="35" y="20"/>'),
    "use_group": _doc(PAGE, f'<defs><g id="g" {INK}><rect x="0" y="0" width="6" height="4" '
                      'transform="rotate(30)"/><ellipse cx="3" cy="8" rx="4" ry="2"/></g></defs>'
                      '<use href="#g" x="10" y="8" transform="rotate(-15 30 20)"/>'
                      '<use href="#g" x="40" y="22"/>'),
    "use_symbol_viewbox": _doc(PAGE, f'<defs><symbol id="s" viewBox="0 0 10 10">'
                               f'<circle cx="5" cy="5" r="4" {INK}/></symbol></defs>'
                               '<use href="#s" x="10" y="10" width="20" height="20"/>'),
    "use_symbol_no_viewbox": _doc(PAGE, f'<symbol id="s"><rect x="0" y="0" width="8" '
                                  f'height="5" {INK}/></symbol><use href="#s" x="25" y="15"/>'),
    "use_of_use": _doc(PAGE, f'<defs><line id="l" x1="0" y1="0" x2="8" y2="0" {INK}/>'
                       '<g id="two"><use href="#l"/><use href="#l" y="3" transform="skewX(30)"/>'
                       '</g></defs><use href="#two" x="10" y="10"/>'
                       '<use href="#two" transform="translate(30 20) rotate(90)"/>'),
}


def _colour_doc(body: str, style: str = "") -> str:
    return (HEAD.format(size=PAGE) + (f"<style>{style}</style>" if style else "")
            + f'<g fill="none" stroke-width="{STROKE_MM}">{body}</g></svg>')


A = '<path {attrs} d="M 5 5 L 25 10"/>'
B = '<circle {attrs} cx="40" cy="25" r="8"/>'


def _ab(a_attrs: str, b_attrs: str) -> str:
    return A.format(attrs=a_attrs) + B.format(attrs=b_attrs)


# Stroke colour from attributes, style and sheets: (document, colours of the layers).
COLOURS = {
    "attribute": (_colour_doc(_ab('stroke="#ff0000"', 'stroke="blue"')), ["#ff0000", "#0000ff"]),
    "style_attribute": (_colour_doc(_ab('style="stroke: #00aa00"', 'style="stroke:rgb(0,0,200)"')),
                        ["#00aa00", "#0000c8"]),
    "class": (_colour_doc(_ab('class="a"', 'class="b"'),
                          ".a { stroke: #cc0000 } .b{stroke:#0000cc}"), ["#cc0000", "#0000cc"]),
    "sheet_after_content": (
        _colour_doc(_ab('class="a"', 'stroke="#00cc00"')).replace(
            "</svg>", "<style>.a{stroke:#cc0000}</style></svg>"), ["#cc0000", "#00cc00"]),
    "id_beats_class": (_colour_doc(_ab('id="i" class="a"', 'class="a"'),
                                   "#i { stroke: #0000ff } .a { stroke: #ff0000 }"),
                       ["#0000ff", "#ff0000"]),
    "class_beats_attribute": (_colour_doc(_ab('class="a" stroke="#00ff00"', 'stroke="#00ff00"'),
                                          ".a{stroke:#ff0000}"), ["#ff0000", "#00ff00"]),
    "style_beats_class": (_colour_doc(_ab('class="a" style="stroke:#0000ff"', 'class="a"'),
                                      ".a{stroke:#ff0000}"), ["#0000ff", "#ff0000"]),
    "important_beats_style": (_colour_doc(_ab('class="a" style="stroke:#0000ff"', 'stroke="#000"'),
                                          ".a{stroke:#ff0000 !important}"), ["#ff0000", "#000000"]),
    "compound_and_descendant": (
        _colour_doc('<g class="pen">' + _ab('class="x y"', 'class="x"') + "</g>",
                    ".pen .x.y { stroke: #aa5500 } g > .x { stroke: #0055aa }"),
        ["#aa5500", "#0055aa"]),
    "group_class_inherited": (_colour_doc('<g class="a">' + _ab("", 'stroke="#00ff00"') + "</g>",
                                          ".a{stroke:#ff00ff}"), ["#ff00ff", "#00ff00"]),
    "current_color": (_colour_doc('<g color="#008080">'
                                  + _ab('stroke="currentColor"', 'stroke="#800080"') + "</g>"),
                      ["#008080", "#800080"]),
}

SHOWN = f'<path d="M 5 35 L 55 35" {INK}/>'

# Hidden content: no ink, and no strokes; SHOWN is the one thing drawn.
HIDDEN = {
    "display_attribute": f'<g display="none"><circle cx="30" cy="15" r="8" {INK}/></g>',
    "display_style": f'<rect x="10" y="5" width="20" height="10" {INK} style="display: none"/>',
    "display_class": ('<style>.off{display:none}</style>'
                      f'<g class="off"><g><path d="M 5 5 L 50 20" {INK}/></g></g>'),
    "inkscape_hidden_layer": ('<g inkscape:groupmode="layer" inkscape:label="off" '
                              f'style="display:none"><circle cx="30" cy="15" r="8" {INK}/></g>'),
    "visibility_hidden": f'<g visibility="hidden"><line x1="5" y1="5" x2="50" y2="20" {INK}/></g>',
    "visibility_style": f'<ellipse cx="30" cy="15" rx="9" ry="4" {INK} style="visibility:hidden"/>',
    "opacity_zero": f'<g opacity="0"><circle cx="30" cy="15" r="8" {INK}/></g>',
    "stroke_none_in_stroked_group": f'<g {INK}><rect x="10" y="5" width="20" height="10" '
                                    'stroke="none"/></g>',
    "stroke_transparent": f'<circle cx="30" cy="15" r="8" {INK} stroke-opacity="0"/>',
    "symbol_unused": f'<symbol id="s"><circle cx="30" cy="15" r="8" {INK}/></symbol>',
    "mask_content": ('<mask id="m"><rect x="0" y="0" width="60" height="40" stroke="white" '
                     'stroke-width="1"/></mask>'),
    "switch_second_child": (f'<switch><g/><path d="M 5 5 L 50 20" {INK}/></switch>'),
    "defs_content": f'<defs><circle cx="30" cy="15" r="8" {INK}/></defs>',
}
HIDDEN_WITH_VISIBLE_CHILD = (
    f'<g visibility="hidden"><path d="M 5 35 L 55 35" {INK} visibility="visible"/>'
    f'<circle cx="30" cy="15" r="8" {INK}/></g>')


@dataclass(frozen=True)
class Render:
    """A resvg raster: ink (H, W) bool where alpha > half, rgba (H, W, 4) uint8."""

    ink: np.ndarray
    rgba: np.ndarray


def _render(svg: str) -> Render:
    png = resvg_py.svg_to_bytes(svg_string=svg, zoom=ZOOM, dpi=96.0, skip_system_fonts=True)
    rgba = np.asarray(Image.open(io.BytesIO(bytes(png))).convert("RGBA"))
    return Render(rgba[..., 3] > 127, rgba)


def _to_px(points_m: np.ndarray) -> np.ndarray:
    """(N, 2) [m] page frame -> (N, 2) raster pixels (x right, y down)."""
    return np.column_stack([points_m[:, 0], -points_m[:, 1]]) * 1000.0 * PX_PER_MM


def _resampled(px: np.ndarray, step: float = 0.25) -> np.ndarray:
    """A polyline (N, 2) [px] with a point at least every ``step`` px."""
    if len(px) < 2:
        return px
    pieces = [px[:1]]
    for a, b in zip(px[:-1], px[1:], strict=True):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / step)))
        pieces.append(a + (b - a) * (np.arange(1, n + 1) / n)[:, None])
    return np.vstack(pieces)


def assert_drawn_as_rendered(svg: str) -> None:
    render = _render(svg)
    drawing = load_svg(svg)
    h, w = render.ink.shape
    assert render.ink.any(), "the reference render has no ink: the case tests nothing"
    strokes = [_to_px(s.points_m) for _, _, s in drawing.strokes()]
    points = np.vstack(strokes)
    inside = (points[:, 0] >= 0) & (points[:, 0] < w) & (points[:, 1] >= 0) & (points[:, 1] < h)
    assert inside.all(), f"{(~inside).sum()} stroke points off the {w}x{h} px page"
    off_ink = ndimage.distance_transform_edt(~render.ink)
    cols, rows = points[:, 0].astype(int), points[:, 1].astype(int)
    worst = float(off_ink[rows, cols].max())
    assert worst <= ON_INK_PX, f"a stroke point lies {worst:.1f} px from any ink"
    tree = cKDTree(np.vstack([_resampled(p) for p in strokes]))
    rows_i, cols_i = np.nonzero(render.ink)
    distance, _ = tree.query(np.column_stack([cols_i + 0.5, rows_i + 0.5]))
    limit = HALF_WIDTH_PX + EDGE_PX
    assert distance.max() <= limit, (f"ink {distance.max():.1f} px from any stroke (allowed "
                                     f"{limit:.1f}), at pixel {cols_i[distance.argmax()]}, "
                                     f"{rows_i[distance.argmax()]}")


def _ink_colour(render: Render, points_px: np.ndarray) -> np.ndarray:
    """(3,) median RGB of the fully opaque pixels under the points."""
    cols, rows = points_px[:, 0].astype(int), points_px[:, 1].astype(int)
    pixels = render.rgba[rows, cols]
    opaque = pixels[pixels[:, 3] == 255, :3]
    assert len(opaque), "no opaque ink under the stroke"
    return np.median(opaque, axis=0)


@pytest.mark.parametrize("transform", list(TRANSFORMS))
@pytest.mark.parametrize("shape", list(SHAPES))
def test_shape_under_transform_lies_on_the_ink(shape, transform):
    assert_drawn_as_rendered(_shape_doc(shape, transform))


@pytest.mark.parametrize("case", list(DOCUMENTS))
def test_document_units_and_viewbox(case):
    assert_drawn_as_rendered(DOCUMENTS[case])


@pytest.mark.parametrize("case", list(STRUCTURE))
def test_nested_viewports_and_use(case):
    assert_drawn_as_rendered(STRUCTURE[case])


@pytest.mark.parametrize("case", list(COLOURS))
def test_stroke_colour_as_rendered(case):
    svg, colours = COLOURS[case]
    assert_drawn_as_rendered(svg)
    drawing = load_svg(svg)
    assert [layer.color for layer in drawing.layers] == colours
    render = _render(svg)
    for layer in drawing.layers:
        expected = np.array([int(layer.color[i:i + 2], 16) for i in (1, 3, 5)])
        ink = _ink_colour(render, np.vstack([_to_px(s.points_m) for s in layer.strokes]))
        assert np.abs(ink - expected).max() <= COLOUR_TOLERANCE, (layer.name, ink, expected)


@pytest.mark.parametrize("case", list(HIDDEN))
def test_hidden_content_gives_no_strokes(case):
    hidden_only = HEAD.format(size=PAGE) + HIDDEN[case] + "</svg>"
    assert not _render(hidden_only).ink.any(), "the reference render shows the hidden content"
    svg = HEAD.format(size=PAGE) + HIDDEN[case] + SHOWN + "</svg>"
    assert_drawn_as_rendered(svg)
    assert load_svg(svg).n_strokes == 1


def test_visible_child_of_a_hidden_group_is_drawn():
    svg = HEAD.format(size=PAGE) + HIDDEN_WITH_VISIBLE_CHILD + "</svg>"
    assert_drawn_as_rendered(svg)
    assert load_svg(svg).n_strokes == 1
