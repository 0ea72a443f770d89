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
