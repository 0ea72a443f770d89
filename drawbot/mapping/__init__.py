"""2D -> 3D stroke mappings behind one interface, and their quality metrics.

``MAPPERS`` maps a method name to a factory of its default configuration.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy.typing as npt

from drawbot.errors import MappingError
from drawbot.mapping.arcwalk import ArcLengthWalk
from drawbot.mapping.base import MappedDrawing, MappedLayer, Mapper, SurfacePath, tangent_frame
from drawbot.mapping.baseline import OrthogonalProjection
from drawbot.mapping.chebyshev import ChebyshevNet
from drawbot.mapping.di import DirectWalk
from drawbot.mapping.ei import EstimatedWalk
from drawbot.mapping.ii import Interpolated
from drawbot.mapping.si import SinglePoint
from drawbot.strokes.model import Drawing
from drawbot.surfaces.base import Surface

MAPPERS: dict[str, Callable[[], Mapper]] = {
    "baseline": OrthogonalProjection,
    "di": lambda: DirectWalk(1_000_000, name="di"),
    "di_sparse": lambda: DirectWalk(100_000, name="di_sparse"),
    "ei": EstimatedWalk,
    "si": SinglePoint,
    "ii": Interpolated,
    "arcwalk": ArcLengthWalk,
    "chebyshev": ChebyshevNet,
}

DEFAULT_METHOD = "chebyshev"


def get_mapper(name: str) -> Mapper:
    """A mapper by name; MappingError listing the known names otherwise."""
    try:
        return MAPPERS[name]()
    except KeyError:
        raise MappingError(f"unknown mapping method {name!r}; known: "
                           f"{', '.join(MAPPERS)}") from None


def map_drawing(drawing: Drawing, surface: Surface, anchor_m: npt.ArrayLike,
                orientation: npt.ArrayLike, method: str = DEFAULT_METHOD) -> MappedDrawing:
    """Map ``drawing`` onto ``surface`` with the named method (see drawbot.mapping.base)."""
    return get_mapper(method).map(drawing, surface, anchor_m, orientation)


__all__ = ["MAPPERS", "MappedDrawing", "MappedLayer", "Mapper", "SurfacePath", "get_mapper",
           "map_drawing", "tangent_frame"]
