"""2D -> 3D stroke mappings behind one interface, and their quality metrics.

``MAPPERS`` maps a method name to a factory of its default configuration.

The default method is ``geodesic`` (the exponential-map decal). It was chosen
on the artwork figures of ``drawbot-bench mapping`` - the Table I lattice
turned by 30 degrees, a circle and a star, each filling the drawn area -
rather than on the axis-aligned lattice alone:

* The walks (``ei``, ``arcwalk``) keep every segment length but let shapes
  drift: a 60 mm circle on the 50 mm sphere does not close by 1.3 mm, the
  turned lattice's crossings miss by 0.57 mm. Only one-function-of-the-page
  maps (the decals ``geodesic``, ``chebyshev``, ``ii``) close every shape.
* Among those, on doubly curved surfaces no map keeps lengths (Gauss); the
  mean local error over the three figures is 2.62e-2 (geodesic) vs 2.72e-2
  (chebyshev) vs 3.27e-2 (ii) on the sphere and 8.8e-3 vs 9.0e-3 vs 1.03e-2 on
  the helmet. The star, whose edges run across the page axes, is 3x better
  with ``geodesic`` (5.6e-3 vs 1.6e-2 on the sphere); the circle is worse
  (5.9e-2 vs 4.6e-2: the exponential map keeps radii, so circles shrink by
  sin(r/R)/(r/R)).
* ``geodesic`` maps a lattice in 23-42 ms of processor time on one core on
  every Table I surface (the 50 ms target), ``chebyshev`` in 28-46 ms. ``ii``
  (LSCM, area-scaled) is the most accurate decal on the noisy cylinder cloud
  (1.4e-4 to 1.6e-4) and on circles, but needs 0.2-0.7 s.
* ``geodesic`` keeps distances from the anchor and angles at it exactly and
  has no breakdown short of the cut locus, while the Chebyshev net's shear
  grows with the product of the page coordinates and folds on large drawings.

Its costs: on the axis-aligned lattice ``chebyshev`` is exact (local error
~1e-14 on every surface) and ``geodesic`` is not on the sphere (2.6e-2); on
the noisy cylinder cloud the geodesics are bent by the residual ripples of
the smoothed scan (local error 3e-4 to 1.8e-3 against chebyshev's 4e-4).
Pass ``method="chebyshev"`` for hatching and lattices.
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
from drawbot.mapping.geodesic import GeodesicDecal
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
    "geodesic": GeodesicDecal,
}

DEFAULT_METHOD = "geodesic"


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
