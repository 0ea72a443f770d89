"""Ink metrics against planned strokes, on synthetic ink with known answers."""

import numpy as np
import pytest

from drawbot.drawing.metrics import force_in_band, ink_metrics


def _line(n: int = 201, length: float = 0.05) -> np.ndarray:
    x = np.linspace(0.0, length, n)
    return np.stack([x, np.zeros(n), np.zeros(n)], axis=1)


def test_perfect_ink_covers_everything() -> None:
    plan = _line()
    m = ink_metrics([plan], plan)
    assert m.coverage == pytest.approx(1.0)
    assert m.mean_dev_mm < 1e-6 and m.spurious_mm == 0.0 and m.gaps_mm == ()
    assert m.planned_mm == pytest.approx(50.0)


def test_offset_ink_reports_its_deviation() -> None:
    plan = _line()
    ink = plan + [0.0, 0.0005, 0.0]
    m = ink_metrics([plan], ink)
    assert m.coverage == pytest.approx(1.0)
    assert m.mean_dev_mm == pytest.approx(0.5, abs=1e-3)
    assert m.max_dev_mm == pytest.approx(0.5, abs=1e-3)


def test_half_drawn_stroke_has_one_gap() -> None:
    plan = _line()
    m = ink_metrics([plan], plan[:101])
    assert m.coverage == pytest.approx(0.5, abs=0.02)
    assert len(m.gaps_mm) == 1 and m.gaps_mm[0] == pytest.approx(25.0, abs=1.0)


def test_ink_far_from_the_plan_is_spurious() -> None:
    plan = _line()
    stray = _line(51, 0.01) + [0.0, 0.01, 0.0]  # 10 mm of ink 10 mm away
    m = ink_metrics([plan], np.concatenate([plan, stray]))
    assert m.coverage == pytest.approx(1.0)
    assert m.spurious_mm == pytest.approx(10.0, rel=0.1) and m.spurious_points == 51
    assert m.max_dev_mm < 1e-6  # deviation counts only ink near the plan


def test_a_dot_of_stray_ink_is_not_a_trace() -> None:
    """A pen dwelling 11 mm off the plan while its contact flickers between two spots 0.62 mm
    apart (115 samples, a probe's dot on a triangle mesh) leaves under a millimetre of
    spurious ink; 10 mm of line stays 10 mm."""
    plan = _line()
    rng = np.random.default_rng(0)
    spots = np.array([[0.0, 0.011, 0.0], [0.00062, 0.011, 0.0]])
    dot = spots[np.arange(115) % 2] + rng.uniform(-0.0001, 0.0001, size=(115, 3))
    m = ink_metrics([plan], np.concatenate([plan, dot]))
    assert m.spurious_points == 115 and m.spurious_mm < 1.0
    line = _line(201, 0.01) + [0.0, 0.01, 0.0] + rng.uniform(-0.0001, 0.0001, size=(201, 3))
    assert ink_metrics([plan], np.concatenate([plan, line])).spurious_mm == pytest.approx(10.0, rel=0.1)


def test_no_ink_is_zero_coverage() -> None:
    m = ink_metrics([_line()], np.zeros((0, 3)))
    assert m.coverage == 0.0 and m.ink_points == 0


def test_force_in_band_counts_only_contact_intervals() -> None:
    t = np.arange(0.0, 10.0, 0.01)
    f = np.where(t < 5.0, 3.0, 0.0)  # pressing for 5 s, then off
    f[(t > 2.0) & (t < 2.5)] = 6.0  # a spike
    share = force_in_band(t, f, [(1.0, 4.0)], target_n=3.0, band_n=0.5)
    assert share == pytest.approx(2.5 / 3.0, abs=0.01)
    assert force_in_band(t, f, [], 3.0, 0.5) == 1.0
