"""The drawing model: strokes (2D polylines on the page) grouped in layers (one per pen).

All coordinates are in metres, page frame: x to the right, y up. Sources that
think in other units (SVG user units, Hershey font units, millimetres) convert
once when they build a :class:`Stroke`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt


def _as_points_2d(points: npt.ArrayLike, what: str) -> np.ndarray:
    array = np.array(points, dtype=float)
    if array.ndim != 2 or array.shape[1] != 2:
        raise ValueError(f"{what}: expected points of shape (N, 2), got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{what}: points contain NaN or infinity")
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class Stroke:
    """One pen-down polyline.

    points_m: (N, 2) [m], page frame; N >= 1 (a single point is a dot).
    """

    points_m: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "points_m", _as_points_2d(self.points_m, "Stroke"))
        if len(self.points_m) == 0:
            raise ValueError("Stroke: needs at least one point, got shape (0, 2)")

    def __len__(self) -> int:
        return len(self.points_m)

    @property
    def segment_lengths_m(self) -> np.ndarray:
        """(N-1,) [m] lengths of the polyline segments."""
        return np.linalg.norm(np.diff(self.points_m, axis=0), axis=1)

    @property
    def length_m(self) -> float:
        """Total polyline length [m]."""
        return float(self.segment_lengths_m.sum())

    @property
    def start_m(self) -> np.ndarray:
        return self.points_m[0]

    @property
    def end_m(self) -> np.ndarray:
        return self.points_m[-1]

    def reversed(self) -> Stroke:
        return Stroke(self.points_m[::-1])

    def transformed(self, scale: float, offset_m: npt.ArrayLike = (0.0, 0.0)) -> Stroke:
        """Return ``scale * points + offset`` (offset in metres)."""
        return Stroke(self.points_m * scale + np.asarray(offset_m, dtype=float))


@dataclass(frozen=True)
class Layer:
    """The strokes drawn with one pen.

    name: layer name (an Inkscape layer label, a colour, a letter, ...);
    color: "#rrggbb".
    """

    name: str
    color: str = "#000000"
    strokes: tuple[Stroke, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        object.__setattr__(self, "strokes", tuple(self.strokes))
        for i, stroke in enumerate(self.strokes):
            if not isinstance(stroke, Stroke):
                raise TypeError(f"Layer {self.name!r}: stroke {i} is {type(stroke).__name__}")

    def __len__(self) -> int:
        return len(self.strokes)

    @property
    def length_m(self) -> float:
        return sum(s.length_m for s in self.strokes)

    def with_strokes(self, strokes: tuple[Stroke, ...] | list[Stroke]) -> Layer:
        return Layer(self.name, self.color, tuple(strokes))


@dataclass(frozen=True)
class Drawing:
    """Layers of strokes, drawn in order, one pen per layer."""

    layers: tuple[Layer, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "layers", tuple(self.layers))

    @classmethod
    def single(cls, strokes: list[Stroke] | tuple[Stroke, ...], name: str = "default",
               color: str = "#000000") -> Drawing:
        """A drawing with one layer."""
        return cls((Layer(name, color, tuple(strokes)),))

    def strokes(self) -> Iterator[tuple[int, int, Stroke]]:
        """Yield (layer index, stroke index within the layer, stroke)."""
        for li, layer in enumerate(self.layers):
            for si, stroke in enumerate(layer.strokes):
                yield li, si, stroke

    @property
    def n_strokes(self) -> int:
        return sum(len(layer) for layer in self.layers)

    @property
    def n_points(self) -> int:
        return sum(len(s) for _, _, s in self.strokes())

    def is_empty(self) -> bool:
        return self.n_strokes == 0

    def bounds_m(self) -> tuple[np.ndarray, np.ndarray]:
        """(min (2,), max (2,)) [m] over all points; ValueError when empty."""
        if self.is_empty():
            raise ValueError("Drawing.bounds_m: the drawing has no strokes")
        pts = np.concatenate([s.points_m for _, _, s in self.strokes()])
        return pts.min(axis=0), pts.max(axis=0)

    def size_m(self) -> np.ndarray:
        lo, hi = self.bounds_m()
        return hi - lo

    def stroke_label(self, layer_index: int, stroke_index: int) -> str:
        """Human-readable name of a stroke for error messages."""
        return f"stroke {stroke_index} of layer {self.layers[layer_index].name!r}"

    def map_strokes(self, fn: Callable[[tuple[Stroke, ...]], Sequence[Stroke]]) -> Drawing:
        """Return a drawing whose every layer's strokes are ``fn(strokes)``."""
        return Drawing(tuple(layer.with_strokes(tuple(fn(layer.strokes))) for layer in self.layers))
