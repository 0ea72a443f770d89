import logging

import numpy as np
import pytest

from drawbot.errors import ConfigError, DrawbotError
from drawbot.strokes.svg import load_svg

HEAD = ('<svg xmlns="http://www.w3.org/2000/svg" '
        'xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape" '
        'width="100mm" height="100mm" viewBox="0 0 100 100">')


def write(tmp_path, body, name="a.svg"):
    p = tmp_path / name
    p.write_text(HEAD + body + "</svg>")
    return p


def test_layers_transforms_and_arcs(tmp_path):
    p = write(tmp_path, """
      <g inkscape:groupmode="layer" inkscape:label="red pen">
        <path id="l" d="M 10 10 L 30 10" stroke="red" fill="none" transform="translate(5,0)"/>
        <path id="arc" d="M 40 50 A 10 10 0 0 1 60 50" stroke="red" fill="none"/>
      </g>
      <g inkscape:groupmode="layer" inkscape:label="blue pen">
        <g transform="scale(2)"><circle cx="20" cy="20" r="5" stroke="#0000ff" fill="none"/></g>
      </g>""")
    d = load_svg(p)
    assert [layer.name for layer in d.layers] == ["red pen", "blue pen"]
    line = d.layers[0].strokes[0]
    assert np.allclose(line.points_m, [[0.015, -0.010], [0.035, -0.010]], atol=1e-9)
    arc = d.layers[0].strokes[1]
    assert arc.length_m == pytest.approx(np.pi * 0.010, rel=1e-3)  # half circle, r 10 mm
    circle = d.layers[1].strokes[0]
    assert circle.length_m == pytest.approx(2 * np.pi * 0.010, rel=1e-3)  # r 5 mm scaled 2x
    assert d.layers[1].color == "#0000ff"


def test_layers_by_colour_without_inkscape_layers(tmp_path):
    p = write(tmp_path, """
      <path d="M 0 0 C 10 0 10 10 20 10" stroke="#00ff00" fill="none"/>
      <line x1="0" y1="0" x2="10" y2="0" stroke="black"/>
      <line x1="0" y1="5" x2="10" y2="5" stroke="#00ff00"/>""")
    d = load_svg(p)
    assert sorted(layer.name for layer in d.layers) == ["#000000", "#00ff00"]
    green = next(layer for layer in d.layers if layer.name == "#00ff00")
    assert len(green) == 2


def test_fill_only_shapes_skipped_with_warning(tmp_path, caplog):
    p = write(tmp_path, """<rect id="blob" x="1" y="1" width="5" height="5" fill="blue"/>
      <line x1="0" y1="0" x2="10" y2="0" stroke="black"/>""")
    with caplog.at_level(logging.WARNING):
        d = load_svg(p)
    assert d.n_strokes == 1
    assert "blob" in caplog.text


@pytest.mark.parametrize("body,match", [
    ("", "no stroked paths"),
    ('<rect id="onlyfill" x="1" y="1" width="5" height="5" fill="blue"/>', "onlyfill"),
])
def test_empty_or_fill_only_svg_is_a_clear_error(tmp_path, body, match):
    with pytest.raises(ConfigError, match=match):
        load_svg(write(tmp_path, body))


def test_missing_and_malformed_files(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load_svg(tmp_path / "nope.svg")
    bad = tmp_path / "bad.svg"
    bad.write_text("<svg><path d='M 0 0 L")
    with pytest.raises(DrawbotError):
        load_svg(bad)


def test_what_the_strokes_leave_out_is_warned(tmp_path, caplog):
    p = write(tmp_path, """
      <style>path:hover { stroke: red } @media print { .a { stroke: blue } }</style>
      <text id="title" x="1" y="5">Hi <tspan>there</tspan></text>
      <text x="1" y="9" visibility="hidden">hidden, not warned</text>
      <g display="none"><text id="off">not warned either</text></g>
      <path id="arrow" d="M 0 0 L 10 10" stroke="black" marker-end="url(#m)"/>
      <path id="clipped" d="M 0 10 L 10 0" stroke="black" clip-path="url(#c)"/>""")
    with caplog.at_level(logging.WARNING, logger="drawbot.strokes.svg"):
        d = load_svg(p)
    assert d.n_strokes == 2
    text = caplog.text
    assert "skipped 1 element(s) with no stroke geometry: text 'title'" in text
    assert "markers not drawn: path 'arrow'" in text
    assert "clip paths not applied: path 'clipped'" in text
    assert "'path:hover'" in text and "@media" in text
    assert "off" not in text and "hidden, not warned" not in text


def test_circular_and_dangling_use_are_skipped_with_a_warning(tmp_path, caplog):
    p = write(tmp_path, """
      <g id="loop"><line x1="0" y1="0" x2="10" y2="0" stroke="black"/><use href="#loop"/></g>
      <use id="dangling" href="#nothing"/>""")
    with caplog.at_level(logging.WARNING, logger="drawbot.strokes.svg"):
        d = load_svg(p)
    assert d.n_strokes == 1
    assert "circular reference '#loop'" in caplog.text
    assert "use 'dangling': reference '#nothing' not found" in caplog.text


def test_layers_come_from_inkscape_labels_through_use(tmp_path):
    p = write(tmp_path, """
      <defs><circle id="dot" r="3" stroke="#112233" fill="none"/></defs>
      <g inkscape:groupmode="layer" inkscape:label="A"><use href="#dot" x="10" y="10"/></g>
      <g inkscape:groupmode="layer" inkscape:label="B"><use href="#dot" x="30" y="10"/></g>
      <g inkscape:groupmode="layer" inkscape:label="C" style="display:none">
        <use href="#dot" x="50" y="10"/></g>""")
    d = load_svg(p)
    assert [(layer.name, layer.color, len(layer)) for layer in d.layers] == [
        ("A", "#112233", 1), ("B", "#112233", 1)]
    points = d.layers[1].strokes[0].points_m
    centre = (points.min(axis=0) + points.max(axis=0)) / 2
    assert np.allclose(centre, [0.030, -0.010], atol=1e-6)


def test_a_zero_sized_nested_svg_hides_only_itself(tmp_path):
    # svgelements stops reading the file at a nested <svg> of zero width; browsers draw
    # nothing of it (resvg takes width 0 as 100%, so the conformance test leaves it out).
    p = write(tmp_path, """<svg width="0" height="30"><circle cx="30" cy="15" r="8" stroke="black"
      fill="none"/></svg><line x1="0" y1="0" x2="10" y2="0" stroke="black"/>""")
    d = load_svg(p)
    assert d.n_strokes == 1
    assert d.layers[0].strokes[0].length_m == pytest.approx(0.010, rel=1e-6)


def test_a_root_that_is_not_svg_is_a_clear_error(tmp_path):
    bad = tmp_path / "page.svg"
    bad.write_text("<html><body/></html>")
    with pytest.raises(ConfigError, match="page.svg.*not <svg>"):
        load_svg(bad)
