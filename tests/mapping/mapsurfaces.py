"""The procedural test surfaces, prepared once per process, and a point on top of each."""

from __future__ import annotations

from typing import Any

import numpy as np

from drawbot.surfaces import procedural

_PREPARED: dict[tuple[str, tuple[tuple[str, Any], ...]], Any] = {}


def surface(name: str, **kwargs: Any) -> Any:
    """``procedural.SURFACES[name](**kwargs)``, prepared, cached by name and arguments."""
    key = (name, tuple(sorted(kwargs.items())))
    if key not in _PREPARED:
        s = procedural.SURFACES[name](**kwargs)
        s.prepare()
        _PREPARED[key] = s
    return _PREPARED[key]


def top(s: Any) -> np.ndarray:
    """The surface point under a point 1 cm above the top of its bounds at x = y = 0."""
    _, hi = s.bounds_m
    return s.project(np.array([[0.0, 0.0, hi[2] + 0.01]])).points_m[0]
