"""Stroke operations: resample to a point spacing, fit to a size, merge touching strokes."""

from __future__ import annotations

import numpy as np

from drawbot.strokes.model import Drawing, Layer, Stroke


def resample(stroke: Stroke, spacing_m: float) -> Stroke:
    """Resample a polyline at (nearly) even arc-length spacing.

    The segment count is ``ceil(length / spacing_m)`` so the actual spacing is
    at most ``spacing_m``; both end points and the shape's corners within a
    spacing are kept. A dot (zero length) is returned unchanged.
    """
    if spacing_m <= 0:
        raise ValueError(f"resample: spacing_m must be > 0, got {spacing_m}")
    pts = stroke.points_m
    seg = stroke.segment_lengths_m
    keep = np.concatenate([[True], seg > 0])
    pts, total = pts[keep], float(seg.sum())
    if total == 0.0 or len(pts) < 2:
        return Stroke(pts[:1])
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    n_seg = max(1, int(np.ceil(total / spacing_m - 1e-9)))
    target = np.linspace(0.0, s[-1], n_seg + 1)
    return Stroke(np.column_stack([np.interp(target, s, pts[:, 0]), np.interp(target, s, pts[:, 1])]))


def resample_drawing(drawing: Drawing, spacing_m: float) -> Drawing:
    return drawing.map_strokes(lambda strokes: [resample(s, spacing_m) for s in strokes])


def fit(drawing: Drawing, size_m: float | tuple[float, float],
        center_m: tuple[float, float] = (0.0, 0.0)) -> Drawing:
    """Scale uniformly (aspect kept) to fit inside ``size_m`` and centre on ``center_m``.

    size_m: the largest side [m], or (width, height) [m] of the box to fit into.
    """
    if drawing.is_empty():
        raise ValueError("fit: the drawing has no strokes")
    box = np.broadcast_to(np.asarray(size_m, dtype=float), (2,))
    if np.any(box <= 0):
        raise ValueError(f"fit: size must be > 0, got {size_m}")
    lo, hi = drawing.bounds_m()
    extent = hi - lo
    with np.errstate(divide="ignore"):
        ratios = np.where(extent > 0, box / np.where(extent > 0, extent, 1.0), np.inf)
    scale = float(ratios.min()) if np.isfinite(ratios.min()) else 1.0
    offset = np.asarray(center_m, dtype=float) - scale * (lo + hi) / 2.0
    return drawing.map_strokes(lambda strokes: [s.transformed(scale, offset) for s in strokes])


def merge_touching(strokes: tuple[Stroke, ...] | list[Stroke], tolerance_m: float = 1e-5
                   ) -> list[Stroke]:
    """Join strokes whose ends touch (within ``tolerance_m``), reversing where needed.

    Order is kept where possible: each stroke is extended at its end, then at
    its start, by any later stroke with a touching end. The shared point is
    kept once.
    """
    pending = list(strokes)
    merged: list[Stroke] = []
    while pending:
        current = pending.pop(0).points_m
        grown = True
        while grown:
            grown = False
            for i, other in enumerate(pending):
                o = other.points_m
                if np.linalg.norm(o[0] - current[-1]) <= tolerance_m:
                    current = np.vstack([current, o[1:]])
                elif np.linalg.norm(o[-1] - current[-1]) <= tolerance_m:
                    current = np.vstack([current, o[::-1][1:]])
                elif np.linalg.norm(o[-1] - current[0]) <= tolerance_m:
                    current = np.vstack([o[:-1], current])
                elif np.linalg.norm(o[0] - current[0]) <= tolerance_m:
                    current = np.vstack([o[::-1][:-1], current])
                else:
                    continue
                pending.pop(i)
                grown = True
                break
        merged.append(Stroke(current))
    return merged


def merge_drawing(drawing: Drawing, tolerance_m: float = 1e-5) -> Drawing:
    return Drawing(tuple(Layer(layer.name, layer.color, tuple(merge_touching(layer.strokes,
                                                                             tolerance_m)))
                         for layer in drawing.layers))
