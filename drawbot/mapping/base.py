"""The one mapping interface: map(drawing, surface, anchor, orientation) -> mapped strokes.

The page frame is placed in the tangent plane at the anchor: the page origin
goes to the anchor, page +x along ``orientation`` (projected into the tangent
plane), page +y = normal x page +x. Every method keeps the strokes' relative
placement; walking methods walk the pen-up moves from the page origin to each
stroke's start (without drawing them).
"""

from __future__ import annotations

import logging
import time
from abc import ABC, abstractmethod
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from drawbot.errors import MappingError
from drawbot.strokes.model import Drawing, Stroke
from drawbot.surfaces.base import Surface

_log = logging.getLogger(__name__)

ANCHOR_TOLERANCE_M = 2e-3


@dataclass(frozen=True, eq=False)
class SurfacePath:
    """A stroke on the surface.

    points_m: (N, 3) [m], surface object frame; normals: (N, 3) unit, outward;
    arc_length_m: (N,) [m] cumulative polyline length from the first point.
    """

    points_m: np.ndarray
    normals: np.ndarray
    arc_length_m: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        pts = np.array(self.points_m, dtype=float)
        nrm = np.array(self.normals, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3 or nrm.shape != pts.shape:
            raise ValueError(f"SurfacePath: points {pts.shape} and normals {nrm.shape} must both "
                             "be (N, 3)")
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        arc = np.concatenate([[0.0], np.cumsum(seg)])
        for a in (pts, nrm, arc):
            a.setflags(write=False)
        object.__setattr__(self, "points_m", pts)
        object.__setattr__(self, "normals", nrm)
        object.__setattr__(self, "arc_length_m", arc)

    def __len__(self) -> int:
        return len(self.points_m)

    @property
    def length_m(self) -> float:
        return float(self.arc_length_m[-1])


@dataclass(frozen=True)
class MappedLayer:
    name: str
    color: str
    paths: tuple[SurfacePath, ...]


@dataclass(frozen=True)
class MappedDrawing:
    """The result of a mapping: one SurfacePath per source stroke, same layer structure."""

    method: str
    drawing: Drawing
    layers: tuple[MappedLayer, ...]
    time_s: float = 0.0

    def paths(self) -> Iterator[tuple[Stroke, SurfacePath]]:
        """Yield (page stroke, mapped path) pairs in drawing order."""
        for layer, mapped in zip(self.drawing.layers, self.layers, strict=True):
            yield from zip(layer.strokes, mapped.paths, strict=True)


@dataclass(frozen=True)
class TangentFrame:
    """The page frame at the anchor: origin_m (3,) [m] on the surface, unit x, y, normal."""

    origin_m: np.ndarray
    x: np.ndarray
    y: np.ndarray
    normal: np.ndarray

    def page_to_tangent(self, page_m: np.ndarray) -> np.ndarray:
        """(N, 2) page points [m] -> (N, 3) points of the tangent plane [m]."""
        return self.origin_m + page_m[:, :1] * self.x + page_m[:, 1:2] * self.y


def tangent_frame(surface: Surface, anchor_m: npt.ArrayLike, orientation: npt.ArrayLike,
                  tolerance_m: float = ANCHOR_TOLERANCE_M) -> TangentFrame:
    """Snap the anchor to the surface and build the page frame there.

    Raises MappingError when the anchor is farther than ``tolerance_m`` from
    the surface or beyond its edge, or when ``orientation`` is along the normal.
    """
    anchor = np.asarray(anchor_m, dtype=float).reshape(-1)
    direction = np.asarray(orientation, dtype=float).reshape(-1)
    if anchor.shape != (3,) or direction.shape != (3,):
        raise ValueError(f"anchor and orientation must have shape (3,), got {anchor.shape} "
                         f"and {direction.shape}")
    if not (np.all(np.isfinite(anchor)) and np.all(np.isfinite(direction))):
        raise MappingError("anchor or orientation is NaN or infinite")
    proj = surface.project(anchor[None])
    off = float(proj.distance_m[0])
    if off > tolerance_m or not proj.on_surface[0]:
        raise MappingError(f"anchor {np.round(anchor * 1e3, 2).tolist()} mm is {off * 1e3:.2f} mm "
                           f"off surface {surface.name!r} (tolerance {tolerance_m * 1e3:.2f} mm)")
    n = proj.normals[0]
    x = direction - n * float(direction @ n)
    if np.linalg.norm(x) < 1e-6 * max(float(np.linalg.norm(direction)), 1e-300):
        raise MappingError("orientation is parallel to the surface normal at the anchor")
    x /= np.linalg.norm(x)
    return TangentFrame(proj.points_m[0], x, np.cross(n, x), n)


class Mapper(ABC):
    """A 2D -> 3D stroke mapping method."""

    name: str = "mapper"

    def prepare(self, surface: Surface) -> None:  # noqa: B027 (an optional hook, not abstract)
        """Build the per-surface structures (samples, trees) ahead of ``map``; by default,
        none: a method with nothing to build need not override it."""

    def map(self, drawing: Drawing, surface: Surface, anchor_m: npt.ArrayLike,
            orientation: npt.ArrayLike) -> MappedDrawing:
        """Map every stroke of ``drawing`` onto ``surface`` (see module docstring)."""
        if drawing.is_empty():
            raise MappingError("the drawing has no strokes to map")
        t0 = time.perf_counter()
        frame = tangent_frame(surface, anchor_m, orientation)
        strokes = [s for _, _, s in drawing.strokes()]
        mapped = self.map_strokes(strokes, surface, frame)
        labels = [drawing.stroke_label(li, si) for li, si, _ in drawing.strokes()]
        check_on_surface(mapped, strokes, labels, surface.name)
        elapsed = time.perf_counter() - t0
        layers, k = [], 0
        for layer in drawing.layers:
            paths = tuple(SurfacePath(p, n) for p, n, _ in mapped[k:k + len(layer)])
            layers.append(MappedLayer(layer.name, layer.color, paths))
            k += len(layer)
        _log.debug("%s mapped %d strokes in %.1f ms", self.name, len(strokes), elapsed * 1e3)
        return MappedDrawing(self.name, drawing, tuple(layers), elapsed)

    @abstractmethod
    def map_strokes(self, strokes: list[Stroke], surface: Surface, frame: TangentFrame
                    ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """Per stroke: (points (N, 3) [m], normals (N, 3), on_surface (N,) bool)."""


def check_on_surface(mapped: list[tuple[np.ndarray, np.ndarray, np.ndarray]],
                     strokes: list[Stroke], labels: list[str], surface_name: str) -> None:
    """Raise MappingError naming the first stroke that runs off the surface, and by how much."""
    for (_, _, ok), stroke, label in zip(mapped, strokes, labels, strict=True):
        if ok.all():
            continue
        bad = np.flatnonzero(~ok)
        seg = stroke.segment_lengths_m
        off_len = float(sum(seg[max(i - 1, 0)] for i in bad.tolist())) if len(seg) else 0.0
        raise MappingError(
            f"{label} runs off surface {surface_name!r}: points {bad[0]}..{bad[-1]} of "
            f"{len(stroke)} ({len(bad)} points, {off_len * 1e3:.1f} mm of "
            f"{stroke.length_m * 1e3:.1f} mm) fall beyond its edge")


def concat_pages(strokes: list[Stroke]) -> tuple[np.ndarray, np.ndarray]:
    """All page points (P, 2) [m] and the stroke start offsets (S + 1,)."""
    offsets = np.concatenate([[0], np.cumsum([len(s) for s in strokes])])
    return np.concatenate([s.points_m for s in strokes]), offsets


def split(values: np.ndarray, offsets: np.ndarray) -> list[np.ndarray]:
    return [values[a:b] for a, b in zip(offsets[:-1], offsets[1:], strict=True)]
