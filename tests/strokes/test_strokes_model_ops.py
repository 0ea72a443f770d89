import numpy as np
import pytest

from drawbot.strokes import shapes
from drawbot.strokes.model import Drawing, Stroke
from drawbot.strokes.ops import fit, merge_touching, resample
from drawbot.strokes.ordering import order_drawing, order_strokes, pen_up_length_m
from drawbot.strokes.text import text_drawing


def test_stroke_is_frozen_and_validates_shape():
    s = Stroke([[0, 0], [1, 0]])
    with pytest.raises(ValueError):
        s.points_m[0, 0] = 5.0
    with pytest.raises(ValueError, match=r"\(N, 2\)"):
        Stroke(np.zeros((3, 3)))


def test_lattice_matches_table_one():
    strokes = shapes.lattice(0.080, 9, 81)
    assert len(strokes) == 18 and all(len(s) == 81 for s in strokes)
    assert np.allclose(strokes[0].segment_lengths_m, 1e-3)
    sphere = shapes.lattice(0.060, 7, 61)
    assert len(sphere) == 14 and len(sphere[0]) == 61


def test_resample_keeps_length_and_spacing():
    c = shapes.circle(0.02, 12)
    r = resample(c, 1e-3)
    assert r.segment_lengths_m.max() <= 1e-3 + 1e-12
    assert abs(r.length_m - c.length_m) / c.length_m < 0.01
    assert np.allclose(r.start_m, c.start_m) and np.allclose(r.end_m, c.end_m)


def test_fit_scales_into_box_and_centres():
    d = fit(shapes.pig_face(0.1), 0.04)
    lo, hi = d.bounds_m()
    assert max(hi - lo) == pytest.approx(0.04)
    assert np.allclose((lo + hi) / 2, 0.0, atol=1e-12)


def test_merge_touching_joins_and_reverses():
    a = Stroke([[0, 0], [1, 0]])
    b = Stroke([[2, 0], [1, 0]])  # touches a's end with its end
    c = Stroke([[5, 5], [6, 6]])
    merged = merge_touching([a, b, c])
    assert len(merged) == 2
    assert np.allclose(merged[0].points_m, [[0, 0], [1, 0], [2, 0]])


@pytest.mark.parametrize("seed", range(5))
def test_ordering_never_lengthens_pen_up(seed):
    rng = np.random.default_rng(seed)
    strokes = [Stroke(rng.random((3, 2)) * 0.1) for _ in range(40)]
    ordered, before, after = order_strokes(strokes)
    assert after <= before + 1e-12
    assert after == pytest.approx(pen_up_length_m(ordered))
    assert len(ordered) == len(strokes)
    assert sum(s.length_m for s in ordered) == pytest.approx(sum(s.length_m for s in strokes))


def test_ordering_stats_per_layer():
    drawing, stats = order_drawing(shapes.pig_face())
    assert [s.layer for s in stats] == ["outline", "eyes", "cheek"]
    assert all(s.pen_up_after_m <= s.pen_up_before_m + 1e-12 for s in stats)
    assert drawing.n_strokes == shapes.pig_face().n_strokes


def test_hershey_text_one_layer_per_letter():
    d = text_drawing("DRAW", cap_height_m=0.02, layer_per_letter=True)
    assert [layer.name for layer in d.layers] == ["0:D", "1:R", "2:A", "3:W"]
    assert len({layer.color for layer in d.layers}) == 4
    lo, hi = d.bounds_m()
    assert hi[1] - lo[1] == pytest.approx(0.02, rel=0.05)
    single = text_drawing("DRAW")
    assert len(single.layers) == 1 and isinstance(single, Drawing)
