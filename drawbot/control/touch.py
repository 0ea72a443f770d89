"""Where the target really is, from where the pen touched it.

While the pen draws under force control, each contact says how far past (or
short of) the believed surface the real one is, along the believed normal n:
``z = n · (tip_measured − tip_planned)``. If the target is translated by t
from where the belief has it (perception's error, or the object moved after
perception looked), then, for a locally flat surface, ``z = n · t``. Contacts
with different normals pin t down in more directions; a Gaussian prior on t
(zero, ``prior_sigma`` per axis) keeps the directions no contact has seen at
zero. The estimate is the posterior mean of that linear-Gaussian model, kept
in information form (Λ t = η), so it costs a 3×3 solve per update and merges
contacts from any number of strokes and pens.

Why it matters: along the normal the admittance loop finds the surface by
itself, but on a curved target a translation also moves the drawing across
the surface, by |t| sin(angle between the normals). On the impedance
experiment (a 40 mm cylinder 3 mm further than perception saw it, a 35 mm
star) that lateral shift reaches 1.3 mm at the star's tips, more than the
1 mm coverage radius. Shifting the rest of the drawing by the estimate puts
it where it was planned on the object.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt


@dataclass(frozen=True)
class TouchConfig:
    """Prior spread of the target's offset [m], noise of one contact reading [m], minimum
    tip travel between readings [m] (readings closer than that see the same patch of
    surface and are not independent), and the gate [m]: a reading further than that (plus
    three standard deviations of the prediction) from what the estimate predicts is not a
    rigid offset (an edge, a fold, a pen that moved in the hand) and is left out."""

    prior_sigma: float = 0.005
    reading_sigma: float = 0.0003
    spacing: float = 0.0005
    gate: float = 0.002


@dataclass
class _Source:
    """The readings of one source (a pen, with the in-hand pose they were measured with)."""

    key: Any
    information: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))
    vector: np.ndarray = field(default_factory=lambda: np.zeros(3))
    readings: int = 0


class TouchEstimate:
    """The posterior of the target's offset t [m, world frame] from contact readings.

    Readings are kept per source (the pen that touched, and the in-hand pose it was
    believed to sit at): a reading is only as good as the tip position it was taken
    with, so when a pen's in-hand pose is estimated again its old readings are dropped
    (:meth:`forget_unless`), and the others stay."""

    def __init__(self, config: TouchConfig | None = None) -> None:
        self.config = config or TouchConfig()
        self.sources: dict[str, _Source] = {}
        self.rejected = 0

    @property
    def readings(self) -> int:
        return sum(src.readings for src in self.sources.values())

    def _posterior(self) -> tuple[np.ndarray, np.ndarray]:
        info = np.eye(3) / self.config.prior_sigma ** 2
        vec = np.zeros(3)
        for src in self.sources.values():
            info = info + src.information
            vec = vec + src.vector
        return info, vec

    @property
    def offset(self) -> np.ndarray:
        """The posterior mean of the offset [m]."""
        info, vec = self._posterior()
        return np.linalg.solve(info, vec)

    @property
    def sigma(self) -> np.ndarray:
        """Posterior standard deviation [m] along world x, y, z."""
        return np.sqrt(np.diag(np.linalg.inv(self._posterior()[0])))

    def predict(self, normal: npt.ArrayLike) -> float:
        """The reading the estimate expects at a contact with this normal [m]."""
        return float(np.asarray(normal, dtype=float) @ self.offset)

    def forget_unless(self, source: str, key: Any) -> None:
        """Drop ``source``'s readings if they were taken with another ``key`` (in-hand pose)."""
        src = self.sources.get(source)
        if src is not None and src.key != key:
            del self.sources[source]

    def add(self, source: str, key: Any, normal: npt.ArrayLike, reading_m: float) -> bool:
        """Fold in one reading ``z = n · (tip_measured − tip_planned)`` taken by ``source``
        with in-hand pose ``key``; False when gated out."""
        n = np.asarray(normal, dtype=float)
        n = n / np.linalg.norm(n)
        self.forget_unless(source, key)
        info, vec = self._posterior()
        cov = np.linalg.inv(info)
        spread = float(np.sqrt(n @ cov @ n))  # how uncertain the prediction is along n
        if abs(reading_m - float(n @ (cov @ vec))) > self.config.gate + 3.0 * spread:
            self.rejected += 1
            return False
        src = self.sources.setdefault(source, _Source(key))
        w = 1.0 / self.config.reading_sigma ** 2
        src.information = src.information + w * np.outer(n, n)
        src.vector = src.vector + w * reading_m * n
        src.readings += 1
        return True

    def to_dict(self) -> dict[str, Any]:
        """Plain data for the blackboard and the run's events."""
        return {"offset_m": [round(float(v), 6) for v in self.offset],
                "sigma_m": [round(float(v), 6) for v in self.sigma],
                "readings": self.readings, "rejected": self.rejected,
                "sources": {name: {"key": src.key, "readings": src.readings,
                                   "information": src.information.tolist(), "vector": src.vector.tolist()}
                            for name, src in self.sources.items()}}

    @classmethod
    def from_dict(cls, data: dict[str, Any] | None, config: TouchConfig | None = None) -> "TouchEstimate":
        est = cls(config)
        if data:
            est.rejected = int(data.get("rejected", 0))
            for name, src in data.get("sources", {}).items():
                est.sources[name] = _Source(src["key"], np.array(src["information"], dtype=float),
                                            np.array(src["vector"], dtype=float), int(src["readings"]))
        return est


def rate_limited(applied: np.ndarray, goal: np.ndarray, max_step: float) -> np.ndarray:
    """``applied`` moved toward ``goal`` by at most ``max_step`` [m] (in 3D)."""
    d = goal - applied
    dist = float(np.linalg.norm(d))
    return goal.copy() if dist <= max_step else applied + d * (max_step / dist)
