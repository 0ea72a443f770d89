"""Small batched 3-vector helpers for (K, 3) arrays, cheaper than the general numpy calls."""

from __future__ import annotations

import numpy as np


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot products (K,) of (K, 3) arrays."""
    return (a * b).sum(axis=1)


_NEXT = np.array([1, 2, 0])
_PREV = np.array([2, 0, 1])


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross products (K, 3); ``a`` may also be a single (3,) vector."""
    return a[..., _NEXT] * b[..., _PREV] - a[..., _PREV] * b[..., _NEXT]


def norm(a: np.ndarray) -> np.ndarray:
    """Row-wise Euclidean norms (K,)."""
    return np.sqrt((a * a).sum(axis=1))


def normalize(a: np.ndarray) -> np.ndarray:
    """Rows scaled to unit length (zero rows stay zero)."""
    n = norm(a)
    return a / np.where(n > 0, n, 1.0)[:, None]
