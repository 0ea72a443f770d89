"""Small batched 3-vector helpers for (K, 3) arrays, cheaper than the general numpy calls."""

from __future__ import annotations

import numpy as np


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot products (K,) of (K, 3) arrays."""
    return (a * b).sum(axis=1)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross products (K, 3); ``a`` may also be a single (3,) vector."""
    a = np.broadcast_to(a, b.shape) if a.ndim == 1 else a
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def norm(a: np.ndarray) -> np.ndarray:
    """Row-wise Euclidean norms (K,)."""
    return np.sqrt((a * a).sum(axis=1))


def normalize(a: np.ndarray) -> np.ndarray:
    """Rows scaled to unit length (zero rows stay zero)."""
    n = norm(a)
    return a / np.where(n > 0, n, 1.0)[:, None]
