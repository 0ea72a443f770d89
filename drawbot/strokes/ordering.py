"""Order strokes within a layer to shorten pen-up travel.

Greedy nearest neighbour (with stroke reversal) followed by 2-opt on the
oriented sequence, like vpype's ``linesort``. The pen-up length counts the
straight moves from each stroke's end to the next stroke's start, as vpype's
``stat`` reports it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drawbot.strokes.model import Drawing, Layer, Stroke


@dataclass(frozen=True)
class OrderingStats:
    """Pen-up travel [m] of a layer before and after ordering."""

    layer: str
    n_strokes: int
    pen_up_before_m: float
    pen_up_after_m: float
    pen_down_m: float

    def __str__(self) -> str:
        return (f"layer {self.layer!r}: {self.n_strokes} strokes, pen-down "
                f"{self.pen_down_m * 1e3:.1f} mm, pen-up {self.pen_up_before_m * 1e3:.1f} mm "
                f"-> {self.pen_up_after_m * 1e3:.1f} mm")


def pen_up_length_m(strokes: tuple[Stroke, ...] | list[Stroke]) -> float:
    """Sum of the straight moves between consecutive strokes [m]."""
    if len(strokes) < 2:
        return 0.0
    ends = np.array([s.end_m for s in strokes[:-1]])
    starts = np.array([s.start_m for s in strokes[1:]])
    return float(np.linalg.norm(starts - ends, axis=1).sum())


def _greedy(starts: np.ndarray, ends: np.ndarray) -> tuple[list[int], list[bool]]:
    n = len(starts)
    remaining = np.ones(n, dtype=bool)
    order, flipped = [0], [False]
    remaining[0] = False
    here = ends[0]
    for _ in range(n - 1):
        d_fwd = np.where(remaining, np.linalg.norm(starts - here, axis=1), np.inf)
        d_rev = np.where(remaining, np.linalg.norm(ends - here, axis=1), np.inf)
        i_f, i_r = int(np.argmin(d_fwd)), int(np.argmin(d_rev))
        if d_fwd[i_f] <= d_rev[i_r]:
            order.append(i_f)
            flipped.append(False)
            here = ends[i_f]
            remaining[i_f] = False
        else:
            order.append(i_r)
            flipped.append(True)
            here = starts[i_r]
            remaining[i_r] = False
    return order, flipped


def _two_opt(a: np.ndarray, b: np.ndarray, max_passes: int) -> tuple[np.ndarray, np.ndarray]:
    """Improve an oriented sequence; a[k], b[k] are the start and end of the k-th stroke.

    Reversing the block i..j (order and direction) replaces the moves
    b[i-1]->a[i] and b[j]->a[j+1] by b[i-1]->b[j] and a[i]->a[j+1].
    """
    n = len(a)
    idx = np.arange(n)
    flip = np.zeros(n, dtype=bool)
    for _ in range(max_passes):
        improved = False
        for i in range(1, n):
            j = np.arange(i, n)
            prev_end = b[i - 1]
            old = np.linalg.norm(a[i] - prev_end)
            new = np.linalg.norm(b[j] - prev_end, axis=1)
            has_next = j + 1 < n
            nxt = a[np.minimum(j + 1, n - 1)]
            old = old + np.where(has_next, np.linalg.norm(nxt - b[j], axis=1), 0.0)
            new = new + np.where(has_next, np.linalg.norm(nxt - a[i], axis=1), 0.0)
            gain = old - new
            k = int(np.argmax(gain))
            if gain[k] > 1e-12:
                jj = int(j[k])
                a[i:jj + 1], b[i:jj + 1] = b[i:jj + 1][::-1].copy(), a[i:jj + 1][::-1].copy()
                idx[i:jj + 1] = idx[i:jj + 1][::-1].copy()
                flip[i:jj + 1] = ~flip[i:jj + 1][::-1]
                improved = True
        if not improved:
            break
    return idx, flip


def order_strokes(strokes: tuple[Stroke, ...] | list[Stroke], max_passes: int = 20
                  ) -> tuple[list[Stroke], float, float]:
    """Return (ordered strokes, pen-up before [m], pen-up after [m]).

    The first stroke stays first (the pen starts there); strokes may be
    reversed. The result is never longer than the input order.
    """
    strokes = list(strokes)
    before = pen_up_length_m(strokes)
    if len(strokes) < 3:
        return strokes, before, before
    starts = np.array([s.start_m for s in strokes])
    ends = np.array([s.end_m for s in strokes])
    order, flipped = _greedy(starts, ends)
    a = np.where(np.array(flipped)[:, None], ends[order], starts[order])
    b = np.where(np.array(flipped)[:, None], starts[order], ends[order])
    idx, flip = _two_opt(a.copy(), b.copy(), max_passes)
    result = []
    for k, f in zip(idx, flip, strict=True):
        stroke = strokes[order[k]]
        if flipped[k] != bool(f):
            stroke = stroke.reversed()
        result.append(stroke)
    after = pen_up_length_m(result)
    if after > before:
        return strokes, before, before
    return result, before, after


def order_drawing(drawing: Drawing, max_passes: int = 20) -> tuple[Drawing, list[OrderingStats]]:
    """Order the strokes of every layer; layers keep their order (one pen each)."""
    layers, stats = [], []
    for layer in drawing.layers:
        ordered, before, after = order_strokes(layer.strokes, max_passes)
        layers.append(Layer(layer.name, layer.color, tuple(ordered)))
        stats.append(OrderingStats(layer.name, len(ordered), before, after, layer.length_m))
    return Drawing(tuple(layers)), stats
