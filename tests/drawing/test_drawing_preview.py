"""The preview's pure parts: densified strokes for the images, strokes.json rows."""

from __future__ import annotations

import numpy as np
import pytest

from drawbot.drawing.pens import PenChoice
from drawbot.drawing.preview import densify, strokes_document
from drawbot.strokes.model import Drawing, Layer, Stroke


def test_densify_keeps_the_polyline_and_bounds_the_step() -> None:
    pts = np.array([[0.0, 0.0, 0.0], [1e-3, 0.0, 0.0], [1e-3, 2.5e-3, 0.0]])
    out = densify(pts, 0.2e-3)
    assert out[0] == pytest.approx(pts[0]) and out[-1] == pytest.approx(pts[-1])
    assert np.linalg.norm(np.diff(out, axis=0), axis=1).max() <= 0.2e-3 + 1e-12
    assert any(np.allclose(p, pts[1]) for p in out)  # the corner kept
    length = np.linalg.norm(np.diff(out, axis=0), axis=1).sum()
    assert length == pytest.approx(3.5e-3, rel=1e-9)  # on the polyline, nothing cut
    assert len(densify(pts[:1], 1e-3)) == 1


def test_strokes_document_in_mm_with_pen_and_how() -> None:
    drawing = Drawing((Layer("a", "#ff0000", (Stroke([[0.0, 0.0], [0.01, 0.0]]),)),
                       Layer("b", "#000000", (Stroke([[0.0, 0.005], [0.0, 0.0125]]),))))
    choices = [PenChoice("a", "#ff0000", "red", "listed"), PenChoice("b", "#000000", "black", "named")]
    doc = strokes_document(drawing, choices, {"red": (1.0, 0.0, 0.0), "black": (0.0, 0.0, 0.0)})
    assert doc["size_mm"] == pytest.approx([10.0, 12.5])
    assert [(x["name"], x["colour"], x["pen"], x["how"], x["pen_colour"]) for x in doc["layers"]] == [
        ("a", "#ff0000", "red", "listed", "#ff0000"), ("b", "#000000", "black", "named", "#000000")]
    assert doc["layers"][1]["strokes"] == [[[0.0, 5.0], [0.0, 12.5]]]
    with pytest.raises(ValueError, match="2 layers but 1"):
        strokes_document(drawing, choices[:1], {"red": (1.0, 0.0, 0.0)})
