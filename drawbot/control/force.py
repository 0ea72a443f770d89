"""Contact force from the wrist force/torque sensor, filtered with a Kalman filter.

The sensor (pybullet's hand-joint reaction, plus modelled Gaussian noise)
reports, in the hand frame, the force it exerts on the hand: minus the external
load. The tip's contact force along the pen axis is therefore
``f = -(F - F_tare) · axis_hand`` with the tare taken at the working pose just
before contact (it removes the hand's and pen's weight, PROBES.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from filterpy.kalman import KalmanFilter


def axial_contact_force(wrench: npt.ArrayLike, tare: npt.ArrayLike, axis_hand: npt.ArrayLike) -> float:
    """Contact force [N] pushing the pen back along its axis (positive when pressing)."""
    dF = np.asarray(wrench, dtype=float)[:3] - np.asarray(tare, dtype=float)[:3]
    return float(-dF @ np.asarray(axis_hand, dtype=float))


def turned_tare(tare: npt.ArrayLike, R_world_hand_tare: npt.ArrayLike, R_world_hand_now: npt.ArrayLike
                ) -> np.ndarray:
    """The tare force (3,) re-expressed for the hand's orientation now: the load it holds (the
    hand's and pen's weight) is fixed in the world, so when the hand turns along a curved
    stroke the tare must turn with it — else the weight's changing share along the pen axis
    reads as contact force (about 3 N at a 20 deg turn)."""
    F = np.asarray(tare, dtype=float)[:3]
    return np.asarray(R_world_hand_now, dtype=float).T @ (np.asarray(R_world_hand_tare, dtype=float) @ F)


@dataclass(frozen=True)
class ForceFilterConfig:
    """Noise model: measurement sigma [N] (the sensor's), process jerk [N/s^2] (contact dynamics)."""

    measurement_sigma: float = 0.05
    process_sigma: float = 400.0


STEADY_GAIN_TOL = 1e-9


def _inverse_1x1(S: np.ndarray) -> np.ndarray:
    return 1.0 / S


class ForceFilter:
    """A constant-rate Kalman filter on the axial force: state [f, df/dt]."""

    def __init__(self, dt: float, config: ForceFilterConfig = ForceFilterConfig()) -> None:
        if dt <= 0:
            raise ValueError(f"dt must be positive, got {dt}")
        kf = KalmanFilter(dim_x=2, dim_z=1)
        kf.F = np.array([[1.0, dt], [0.0, 1.0]])
        kf.H = np.array([[1.0, 0.0]])
        kf.R = np.array([[config.measurement_sigma ** 2]])
        q = config.process_sigma ** 2
        kf.Q = q * np.array([[dt ** 4 / 4, dt ** 3 / 2], [dt ** 3 / 2, dt ** 2]])
        kf.P = np.diag([1.0, 100.0])
        kf.inv = _inverse_1x1  # filterpy's hook for the innovation inverse; S is 1x1 here
        self._kf = kf
        self._steady = False

    def reset(self, force: float = 0.0) -> None:
        self._kf.x = np.array([[force], [0.0]])
        self._kf.P = np.diag([0.01, 100.0])
        self._steady = False

    def update(self, measured: float) -> float:
        """Fold in one measurement [N]; return the filtered force [N].

        The model is time-invariant, so the gain converges; once it changes by less than
        ``STEADY_GAIN_TOL`` between steps, filterpy's steady-state predict/update take over
        (the same estimate without the covariance algebra, a third of the cost)."""
        kf = self._kf
        z = np.array([[measured]])
        if self._steady:
            kf.predict_steadystate()
            kf.update_steadystate(z)
        else:
            K_before = kf.K.copy()
            kf.predict()
            kf.update(z)
            self._steady = bool(np.max(np.abs(kf.K - K_before)) < STEADY_GAIN_TOL)
        return float(kf.x[0, 0])

    @property
    def force(self) -> float:
        return float(self._kf.x[0, 0])
