"""Where the target really is, from where the pen touched it.

While the pen draws under force control, each contact says how far past (or
short of) the believed surface the real one is, along the believed normal n:
``z = n · (tip_measured − tip_planned)``. Two things make z non-zero:

- the target is translated by t from where the belief has it (perception's
  error, or the object moved after perception looked): for a locally flat
  surface that adds ``n · t``;
- the pen sits in the hand by c further along its axis a than the in-hand
  estimate says: that adds ``c (n · a)``, with c one unknown per pen and
  in-hand estimate.

With the pen held along the normal (n · a ≈ 1) the two look alike to touch:
on a box, an in-hand error of 0.6 mm reads exactly like the box 0.6 mm off
along both face normals. Which explanation is right matters, because only t
moves the drawing across the surface (on a curved target, by |t| sin(angle
between the normals)). The model decides it the way the priors say:

- c is small (``hand_sigma``: the in-hand estimate's axial accuracy);
- t is, most likely (``near_weight``), as small as perception's error
  (``near_sigma``); otherwise it can be anything up to ``far_sigma``.

For each of those two priors on t the posterior is Gaussian (a linear-Gaussian
model in information form, the c's integrated out); the two are weighted by
how well each explains the readings (their marginal likelihoods). A direction
no contact observes (across one flat face's normal) keeps the prior, the pose
perception saw; a weakly observed one moves the drawing only as far as its
evidence outweighs that prior, smoothly as readings come (no cut that makes the
estimate jump when a direction becomes known). A reading of 0.6 mm
is then the pen's, or perception's error, which the force loop absorbs along
the normal and which cannot be told apart: the estimate moves the drawing by
the 'far' explanation only, weighted by how likely it is. A reading of 3 mm is
the target's.

On the impedance experiment (a 40 mm cylinder 3 mm further than perception saw
it, a 35 mm star) the lateral shift the estimate removes reaches 1.3 mm at the
star's tips, more than the 1 mm coverage radius.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import numpy.typing as npt


@dataclass(frozen=True)
class TouchConfig:
    """Priors [m] (see the module), the noise of one contact reading [m], the least tip travel
    between readings [m] and the gate [m].

    The noise of a reading is mostly the belief's own surface error (a mesh fitted to a
    point cloud is off by a few tenths of a millimetre, differently from place to place),
    and readings a millimetre apart see the same error: they are taken ``spacing`` apart
    (at 0.5 mm the circle on the cloud-built helmet gave so many that a 'far' offset of
    3.8 mm, fitted to the surface's bumps, won over the 'near' one). A reading further than
    ``gate`` (plus three standard deviations of the prediction) from what the estimate
    predicts is not a rigid offset (an edge, a fold, a pen that slid) and is left out. Of
    the pen's share c, ``hand_sigma`` is the in-hand estimate's axial accuracy."""

    near_sigma: float = 0.0003
    near_weight: float = 0.8
    far_sigma: float = 0.005
    hand_sigma: float = 0.0005
    reading_sigma: float = 0.0003
    spacing: float = 0.003
    gate: float = 0.002


@dataclass
class _Source:
    """Sufficient statistics of one source's readings (a pen, with the in-hand pose ``key``
    they were measured with): state (t, c), reading h · (t, c) with h = (n, n · a)."""

    key: Any
    tt: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))
    tc: np.ndarray = field(default_factory=lambda: np.zeros(3))
    cc: float = 0.0
    bt: np.ndarray = field(default_factory=lambda: np.zeros(3))
    bc: float = 0.0
    readings: int = 0

    def fold(self, n: np.ndarray, a: np.ndarray, w: float, reading_m: float) -> None:
        """Add one reading ``reading_m`` [m] at the unit normal ``n`` (3,) with the pen along the
        unit ``a`` (3,), of information ``w`` [1/m²]."""
        na = float(n @ a)
        self.tt = self.tt + w * np.outer(n, n)
        self.tc = self.tc + w * na * n
        self.cc += w * na * na
        self.bt = self.bt + w * reading_m * n
        self.bc += w * reading_m * na
        self.readings += 1


class TouchEstimate:
    """The posterior of the target's offset t [m, world frame] from contact readings.

    Readings are kept per source (the pen that touched, and the in-hand pose it was
    believed to sit at): when a pen's in-hand pose is estimated again its old readings
    are dropped (:meth:`forget_unless`), and the others stay."""

    def __init__(self, config: TouchConfig | None = None) -> None:
        self.config = config or TouchConfig()
        self.sources: dict[str, _Source] = {}
        self.rejected = 0
        self._cache: tuple[np.ndarray, np.ndarray, float] | None = None

    @property
    def readings(self) -> int:
        return sum(src.readings for src in self.sources.values())

    def _system(self) -> tuple[np.ndarray, np.ndarray]:
        """Information matrix and vector of the readings over (t, c_1 .. c_S)."""
        srcs = list(self.sources.values())
        dim = 3 + len(srcs)
        H, b = np.zeros((dim, dim)), np.zeros(dim)
        for i, src in enumerate(srcs):
            j = 3 + i
            H[:3, :3] += src.tt
            H[:3, j] = H[j, :3] = src.tc
            H[j, j] = src.cc
            b[:3] += src.bt
            b[j] = src.bc
        return H, b

    def _marginal(self, H: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The readings' information matrix A (3, 3) and vector a (3,) about t alone, from the
        joint system (H, b) of :meth:`_system`, each pen's share c integrated out under its
        prior (``hand_sigma``)."""
        if len(b) == 3:
            return H, b
        Hcc = H[3:, 3:] + np.eye(len(b) - 3) * self.config.hand_sigma ** -2
        Htc = H[:3, 3:]
        return H[:3, :3] - Htc @ np.linalg.solve(Hcc, Htc.T), b[:3] - Htc @ np.linalg.solve(Hcc, b[3:])

    def _solve(self) -> tuple[np.ndarray, np.ndarray, float]:
        """(the offset that moves the drawing (3,), the posterior covariance of t (3, 3), the
        weight of the 'near' prior) [m, m², 1].

        For each prior on t (isotropic, ``near_sigma`` or ``far_sigma``) the posterior is
        Gaussian, from the readings' information about t (:meth:`_marginal`); the two are
        weighed by their marginal likelihoods, and their mixture's covariance is what a next
        reading is judged by (:meth:`explains`). The drawing moves by the 'far' explanation
        only, times its weight (under 'near' how the readings split between perception's
        error and the pen's cannot be told, and the force loop absorbs both), and of that,
        only along the directions the contacts observe: its mean is taken under the prior
        ``near_sigma² I + far_sigma² G``, ``G = H (H + near_sigma⁻² I)⁻¹`` with H the
        contacts' information about t (as if the pens' shares were known), the share of what
        is known along a direction that the contacts, not perception, know. A direction no
        contact observes keeps perception's prior (no offset along it), one they observe
        better than perception takes the move's, and between the two the offset moves
        smoothly as readings come (no cut that makes it jump)."""
        if self._cache is None:
            cfg = self.config
            H_all, b_all = self._system()
            A, a = self._marginal(H_all, b_all)
            eye = np.eye(3)
            fits = []
            for sigma_t, prior_w in ((cfg.near_sigma, cfg.near_weight), (cfg.far_sigma, 1.0 - cfg.near_weight)):
                info = A + eye * sigma_t ** -2
                mean = np.linalg.solve(info, a)
                _, logdet = np.linalg.slogdet(info * sigma_t ** 2)  # log marginal likelihood, up to shared terms
                fits.append((math.log(prior_w) + 0.5 * float(a @ mean) - 0.5 * logdet, mean, np.linalg.inv(info)))
            top = max(f[0] for f in fits)
            w = np.array([math.exp(f[0] - top) for f in fits])
            w /= w.sum()
            mean_t = w[0] * fits[0][1] + w[1] * fits[1][1]
            cov = sum((wk * (f[2] + np.outer(f[1] - mean_t, f[1] - mean_t)) for wk, f in zip(w, fits, strict=True)),
                      np.zeros((3, 3)))
            H = H_all[:3, :3]
            observed = H @ np.linalg.inv(H + eye * cfg.near_sigma ** -2)
            prior = cfg.near_sigma ** 2 * eye + cfg.far_sigma ** 2 * 0.5 * (observed + observed.T)
            moved = np.linalg.solve(A + np.linalg.inv(prior), a)
            self._cache = (w[1] * moved, cov, float(w[0]))
        return self._cache

    @property
    def offset(self) -> np.ndarray:
        """The posterior mean of the target's offset [m]."""
        return self._solve()[0].copy()

    @property
    def sigma(self) -> np.ndarray:
        """Posterior standard deviation of the offset [m] along world x, y, z."""
        return np.sqrt(np.diag(self._solve()[1]))

    @property
    def near_weight(self) -> float:
        """How likely it is now that the target is where perception saw it (within its error)."""
        return self._solve()[2]

    def predict(self, normal: npt.ArrayLike) -> float:
        """The reading the estimate expects at a contact with this normal [m] (the pen's
        own share, c, is not in it)."""
        return float(np.asarray(normal, dtype=float) @ self._solve()[0])

    def explains(self, normal: npt.ArrayLike, reading_m: float) -> bool:
        """Whether a reading ``reading_m`` [m] along the unit ``normal`` (3,) can be a rigid
        offset of the target as the estimate has it: within ``gate`` plus three standard
        deviations of what it predicts (the offset's spread along the normal and the pen's
        ``hand_sigma``). Before any reading the spread is the priors' (near and far mixed,
        about 2.3 mm), so a first contact up to about 9 mm off the belief is the target's."""
        cfg = self.config
        n = np.asarray(normal, dtype=float)
        spread = float(np.sqrt(n @ self._solve()[1] @ n + cfg.hand_sigma ** 2))
        return abs(reading_m - self.predict(n)) <= cfg.gate + 3.0 * spread

    def forget_unless(self, source: str, key: Any) -> None:
        """Drop ``source``'s readings if they were taken with another ``key`` (in-hand pose)."""
        src = self.sources.get(source)
        if src is not None and src.key != key:
            del self.sources[source]
            self._cache = None

    def add(self, source: str, key: Any, normal: npt.ArrayLike, reading_m: float,
            pen_axis: npt.ArrayLike | None = None) -> bool:
        """Fold in one reading ``z = n · (tip_measured − tip_planned)`` taken by ``source``
        with in-hand pose ``key`` and the pen along ``pen_axis`` (default: along n); False
        when gated out."""
        cfg = self.config
        n = np.asarray(normal, dtype=float)
        n = n / np.linalg.norm(n)
        a = n if pen_axis is None else np.asarray(pen_axis, dtype=float) / np.linalg.norm(pen_axis)
        self.forget_unless(source, key)
        if not self.explains(n, reading_m):
            self.rejected += 1
            return False
        self.sources.setdefault(source, _Source(key)).fold(n, a, cfg.reading_sigma ** -2, reading_m)
        self._cache = None
        return True

    def move_covariance(self, source: str, normals: npt.ArrayLike = (),
                        pen_axes: npt.ArrayLike | None = None) -> np.ndarray:
        """The covariance (3, 3) [m², world frame] of the target's offset if it moved (the
        ``far_sigma`` prior), from the readings so far and, as if taken, one more by ``source``
        at each of ``normals`` (K, 3) with the pen along ``pen_axes`` (K, 3; default: along the
        normals), joining that source's readings. What a reading adds depends on where it is
        taken, not on what it reads, so this is how well a contact plan would know the offset
        before it is touched; the pens' shares are integrated out as in the estimate."""
        cfg = self.config
        trial = TouchEstimate(cfg)
        trial.sources = {name: replace(src) for name, src in self.sources.items()}
        nrm = np.asarray(normals, dtype=float).reshape(-1, 3)
        axes = nrm if pen_axes is None else np.asarray(pen_axes, dtype=float).reshape(-1, 3)
        if len(nrm):
            src = trial.sources.setdefault(source, _Source(None))
            for n, a in zip(nrm, axes, strict=True):
                src.fold(n / np.linalg.norm(n), a / np.linalg.norm(a), cfg.reading_sigma ** -2, 0.0)
        A, _ = trial._marginal(*trial._system())
        return np.asarray(np.linalg.inv(A + np.eye(3) * cfg.far_sigma ** -2))

    def to_dict(self) -> dict[str, Any]:
        """Plain data for the blackboard and the run's events."""
        return {"offset_m": [round(float(v), 6) for v in self.offset],
                "sigma_m": [round(float(v), 6) for v in self.sigma],
                "near_weight": round(self.near_weight, 4),
                "readings": self.readings, "rejected": self.rejected,
                "sources": {name: {"key": src.key, "readings": src.readings, "tt": src.tt.tolist(),
                                   "tc": src.tc.tolist(), "cc": src.cc, "bt": src.bt.tolist(), "bc": src.bc}
                            for name, src in self.sources.items()}}

    @classmethod
    def from_dict(cls, data: dict[str, Any] | None, config: TouchConfig | None = None) -> TouchEstimate:
        est = cls(config)
        if data:
            est.rejected = int(data.get("rejected", 0))
            for name, s in data.get("sources", {}).items():
                est.sources[name] = _Source(s["key"], np.array(s["tt"], dtype=float), np.array(s["tc"], dtype=float),
                                            float(s["cc"]), np.array(s["bt"], dtype=float), float(s["bc"]),
                                            int(s["readings"]))
        return est


def rate_limited(applied: np.ndarray, goal: np.ndarray, max_step: float) -> np.ndarray:
    """``applied`` moved toward ``goal`` by at most ``max_step`` [m] (in 3D)."""
    d = goal - applied
    dist = float(np.linalg.norm(d))
    return goal.copy() if dist <= max_step else applied + d * (max_step / dist)
