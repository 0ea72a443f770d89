"""Drawing quality from ground truth: ink against the planned strokes.

Both are compared in the target's own frame (the plan in the frame the belief
had for the target, the ink in the target's true frame), so a target that was
displaced is judged by where the drawing landed on the object.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

COVER_RADIUS_M = 0.001
SPURIOUS_M = 0.002
SAMPLE_STEP_M = 0.0005
#: Spurious ink is measured at this resolution [m], about the line's width
#: (:func:`spurious_length`).
SPURIOUS_STEP_M = 0.0005


@dataclass(frozen=True)
class InkMetrics:
    """Coverage (fraction of planned length with ink within 1 mm), deviation of ink from the
    plan [mm] (mean, max, over ink within 2 mm), gaps (uncovered runs > 1 mm, [mm]) and
    spurious ink (ink farther than 2 mm from any planned stroke, [mm] of trace)."""

    coverage: float
    mean_dev_mm: float
    max_dev_mm: float
    gaps_mm: tuple[float, ...]
    spurious_mm: float
    spurious_points: int
    planned_mm: float
    ink_points: int


def _densify(stroke: np.ndarray, step: float) -> np.ndarray:
    out = [stroke[:1]]
    for a, b in zip(stroke[:-1], stroke[1:], strict=True):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / step)))
        out.append(a + (b - a) * (np.arange(1, n + 1)[:, None] / n))
    return np.concatenate(out)


def ink_metrics(planned: Sequence[npt.ArrayLike], ink: npt.ArrayLike) -> InkMetrics:
    """Compare ``ink`` (M, 3) with the ``planned`` polylines (each (N, 3)), same frame, [m]."""
    strokes = [np.asarray(s, dtype=float).reshape(-1, 3) for s in planned]
    strokes = [s for s in strokes if len(s) >= 2]
    pts = np.asarray(ink, dtype=float).reshape(-1, 3)
    planned_len = float(sum(np.sum(np.linalg.norm(np.diff(s, axis=0), axis=1)) for s in strokes))
    if not strokes:
        return InkMetrics(0.0, 0.0, 0.0, (), 0.0, len(pts), 0.0, len(pts))
    dense = [_densify(s, SAMPLE_STEP_M) for s in strokes]
    samples = np.concatenate(dense)
    if len(pts) == 0:
        return InkMetrics(0.0, 0.0, 0.0, (planned_len * 1e3,), 0.0, 0, planned_len * 1e3, 0)
    ink_tree = cKDTree(pts)
    covered_len, gaps = 0.0, []
    for d in dense:
        near = ink_tree.query(d, distance_upper_bound=COVER_RADIUS_M)[0] <= COVER_RADIUS_M
        seg = np.linalg.norm(np.diff(d, axis=0), axis=1)
        ok = near[:-1] & near[1:]
        covered_len += float(np.sum(seg[ok]))
        run = 0.0
        for good, length in zip(ok, seg, strict=True):
            if good:
                if run > COVER_RADIUS_M:
                    gaps.append(run * 1e3)
                run = 0.0
            else:
                run += float(length)
        if run > COVER_RADIUS_M:
            gaps.append(run * 1e3)
    dist = cKDTree(samples).query(pts)[0]
    on = dist <= SPURIOUS_M
    spurious = spurious_length(pts, ~on)
    dev = dist[on]
    return InkMetrics(
        coverage=covered_len / planned_len if planned_len > 0 else 0.0,
        mean_dev_mm=float(np.mean(dev) * 1e3) if len(dev) else 0.0,
        max_dev_mm=float(np.max(dev) * 1e3) if len(dev) else 0.0,
        gaps_mm=tuple(round(g, 2) for g in gaps),
        spurious_mm=spurious * 1e3,
        spurious_points=int(np.count_nonzero(~on)),
        planned_mm=planned_len * 1e3,
        ink_points=len(pts),
    )


def spurious_length(pts: np.ndarray, stray: np.ndarray) -> float:
    """The length [m] of the ink laid by the ``stray`` (M,) points of ``pts`` (M, 3), in their
    recording order, at :data:`SPURIOUS_STEP_M`: a point adds its distance to the nearest point
    already counted in its piece once that is at least SPURIOUS_STEP_M, and a jump of
    :data:`SPURIOUS_M` or more (the pen lifted, or ink near the plan between) starts a new
    piece. A dot stays a dot however long the pen dwells on it and however its contact
    flickers (a probe's dot on a triangle mesh: 115 samples 0.62 mm apart step to step, 28.7 mm
    when each step was summed); a line counts its length once."""
    total, last = 0.0, None
    kept = np.empty((len(pts), 3))  # the counted points of the current piece: kept[:n]
    n = 0
    for i in np.flatnonzero(stray):
        x = pts[i]
        if last is None or i != last + 1 or float(np.linalg.norm(x - pts[last])) >= SPURIOUS_M:
            kept[0], n = x, 1
        else:
            gap = float(np.sqrt(np.min(np.sum((kept[:n] - x) ** 2, axis=1))))
            if gap >= SPURIOUS_STEP_M:
                total += gap
                kept[n], n = x, n + 1
        last = i
    return total


def force_in_band(times: npt.ArrayLike, forces: npt.ArrayLike, intervals: list[tuple[float, float]],
                  target_n: float, band_n: float) -> float:
    """Fraction of samples inside the drawing-contact ``intervals`` whose force is in
    [target - band, target + band] (1.0 when there was no contact time)."""
    t = np.asarray(times, dtype=float)
    f = np.asarray(forces, dtype=float)
    mask = np.zeros(len(t), dtype=bool)
    for t0, t1 in intervals:
        mask |= (t >= t0) & (t <= t1)
    if not np.any(mask):
        return 1.0
    sel = f[mask]
    return float(np.mean((sel >= target_n - band_n) & (sel <= target_n + band_n)))
