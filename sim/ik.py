"""The belief arm's inverse kinematics, one pose at a time, on PyBullet's model of the Panda.

One family with the planners' batched :func:`drawbot.planning.kinematics.solve_ik`: damped
least squares on the TCP Jacobian, steps capped and clipped to the joint limits. Two uses:

* :meth:`BeliefIK.track` stays on the seed's branch (paths in small steps and the drawing
  loop): the TCP Jacobian from PyBullet, its position rows weighted 1 and rotation rows 0.3.
* :meth:`BeliefIK.solve` finds a solution from anywhere: PyBullet's own damped least squares
  (``calculateInverseKinematics``, 200 iterations) re-solved from its answer, with restarts
  from home and from seeded random configurations when the seed's branch fails.

Why two back ends of one method (measured here, seed-0 goals near home, with other runs on the
machine): one FK and Jacobian costs 13 us through PyBullet and 70 us through the numpy chain
for a single pose, so the drawing loop, one pose a control step, tracks through PyBullet;
over a batch the chain wins, 620 us a pose alone, 79 us in tens and 59 us in hundreds, against
190 us a pose for :meth:`BeliefIK.track` one at a time, so reasoning and planning solve
batches with :func:`~drawbot.planning.kinematics.solve_ik`. The two models of the arm agree
to 0.1 um, not bit for bit: swapping one for the other would change what a run commands.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pybullet as p

from drawbot.errors import PlanningFailed
from drawbot.geometry import Pose
from drawbot.geometry.rotation import rotvec_between
from sim.panda import ARM_JOINTS, HOME_Q, TCP_LINK, Panda

_IK_WEIGHTS = np.array([1.0, 1.0, 1.0, 0.3, 0.3, 0.3])  # position vs rotation error [m vs rad]
_DAMPING_EYE = np.eye(6)
TRACK_JACOBIAN_REUSE_RAD = 0.01  # track(reuse_rad=...) for control loops: a pseudo-inverse this close


class BeliefIK:
    """IK of ``panda`` (the belief's arm; every call leaves it at the last configuration tried).

    ``seed``: the random restarts of :meth:`solve` draw from a generator seeded with it.
    """

    def __init__(self, panda: Panda, seed: int = 0) -> None:
        self.panda = panda
        self._rng = np.random.default_rng(seed)
        self._dls_cache: tuple[np.ndarray, np.ndarray] | None = None  # (q, pseudo-inverse) of the last step

    def fk(self, q: npt.ArrayLike) -> Pose:
        """T_world_tcp at ``q`` (7,) [rad]."""
        self.panda.set_q(q)
        return self.panda.tcp_pose()

    # ---- from anywhere ---------------------------------------------------------
    def solve(self, T_world_tcp: Pose, seed: npt.ArrayLike, *, tol_m: float = 2e-4, tol_rad: float = 2e-3,
              restarts: int = 12) -> np.ndarray:
        """Joint configuration (7,) [rad] placing the TCP at ``T_world_tcp``, near ``seed``.

        PyBullet's damped-least-squares IK from the seed, refined by re-solving from its own
        answer until FK agrees within ``tol_m`` / ``tol_rad``; restarts from home, then from
        random configurations around the seed, when the seed's branch fails or leaves the
        joint limits. PlanningFailed with the best residual when no solution is found.
        """
        seed_q = np.asarray(seed, dtype=float)
        best: tuple[float, np.ndarray] | None = None
        for attempt in range(restarts + 1):
            if attempt == 0:
                start = seed_q
            elif attempt == 1:
                start = np.array(HOME_Q)
            else:
                start = self._random_q(seed_q, attempt)
            q = self._solve_from(T_world_tcp, start)
            if q is None:
                continue
            pose = self.fk(q)
            err_p = pose.distance_to(T_world_tcp)
            err_r = pose.angle_to(T_world_tcp)
            if err_p <= tol_m and err_r <= tol_rad:
                return q
            score = err_p + 0.05 * err_r
            if best is None or score < best[0]:
                best = (score, q)
        if best is None:
            raise PlanningFailed(f"no IK solution within joint limits for TCP at {np.round(T_world_tcp.position, 4)}")
        pose = self.fk(best[1])
        raise PlanningFailed(
            f"no IK solution for TCP at {np.round(T_world_tcp.position, 4)}: best residual "
            f"{pose.distance_to(T_world_tcp) * 1e3:.1f} mm, {np.degrees(pose.angle_to(T_world_tcp)):.1f} deg"
        )

    def _random_q(self, seed_q: np.ndarray, attempt: int) -> np.ndarray:
        spread = min(1.0, 0.3 * attempt)
        lo, hi = self.panda.lower, self.panda.upper
        return np.clip(seed_q + self._rng.uniform(-spread, spread, size=7) * (hi - lo) / 2, lo, hi)

    def _solve_from(self, T: Pose, start: np.ndarray) -> np.ndarray | None:
        panda = self.panda
        q = start.copy()
        for _ in range(4):
            panda.set_q(q)
            sol = p.calculateInverseKinematics(
                panda.body, TCP_LINK, T.position.tolist(), T.quaternion.tolist(),
                maxNumIterations=200, residualThreshold=1e-7, physicsClientId=panda.client)
            q = np.array(sol[: len(ARM_JOINTS)])
            pose = self.fk(q)
            if pose.distance_to(T) < 5e-5 and pose.angle_to(T) < 5e-4:
                break
        # Revolute joints may come back outside their range by a turn.
        for i in range(7):
            while q[i] > panda.upper[i] and q[i] - 2 * np.pi >= panda.lower[i]:
                q[i] -= 2 * np.pi
            while q[i] < panda.lower[i] and q[i] + 2 * np.pi <= panda.upper[i]:
                q[i] += 2 * np.pi
        if not panda.within_limits(q, margin=0.0):
            return None
        return q

    # ---- on the seed's branch ----------------------------------------------------
    def track(self, T_world_tcp: Pose, seed: npt.ArrayLike, seed_tcp: Pose | None = None, *, iterations: int,
              tol_m: float, tol_rad: float, damping: float, max_step_rad: float,
              reuse_rad: float = 0.0) -> tuple[np.ndarray, Pose | None]:
        """Damped least-squares steps from ``seed`` (7,) [rad] toward ``T_world_tcp`` until the
        TCP is within ``tol_m`` / ``tol_rad``, at most ``iterations``: (q, T_world_tcp at q) when
        it converged, (q after the last step, None) when not (that step is not re-checked).

        ``seed_tcp``, the TCP at ``seed`` when the caller knows it, saves one forward
        kinematics. Each step's largest joint change is capped at ``max_step_rad``. With
        ``reuse_rad``, a step's pseudo-inverse serves while no joint has moved further than
        that from where it was computed (a tracking loop moves a fraction of a milliradian a
        step; the residual is checked and corrected at the next step either way).
        """
        q = np.asarray(seed, dtype=float)
        target_p, target_q = T_world_tcp.position, T_world_tcp.quaternion
        fingers = self.panda.finger_positions().tolist()
        for i in range(iterations):
            if i == 0 and seed_tcp is not None:
                pos, quat = seed_tcp.position, seed_tcp.quaternion
            else:
                pos, quat = self._tcp_at(q)
            e_p, e_r = target_p - pos, rotvec_between(quat, target_q)
            if float(e_p @ e_p) < tol_m * tol_m and float(e_r @ e_r) < tol_rad * tol_rad:
                return q, (seed_tcp if i == 0 and seed_tcp is not None else Pose(pos, quat))
            q = self._dls_step(q, e_p, e_r, fingers, damping, max_step_rad, reuse_rad)
        return q, None

    def _tcp_at(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(position, quaternion) of the TCP with the arm set to ``q``."""
        self.panda.set_q(q)
        s = p.getLinkState(self.panda.body, TCP_LINK, computeForwardKinematics=True,
                           physicsClientId=self.panda.client)
        return np.asarray(s[4]), np.asarray(s[5])

    def _dls_step(self, q: np.ndarray, e_p: np.ndarray, e_r: np.ndarray, fingers: list[float],
                  damping: float, max_step_rad: float, reuse_rad: float) -> np.ndarray:
        """One damped least-squares step toward the TCP error (e_p [m], e_r [rad]), clipped to
        the joint limits (see :meth:`track`)."""
        cached = self._dls_cache
        if reuse_rad > 0.0 and cached is not None and float(np.max(np.abs(q - cached[0]))) < reuse_rad:
            pinv = cached[1]
        else:
            zeros = [0.0] * 9
            lin, ang = p.calculateJacobian(self.panda.body, TCP_LINK, [0.0, 0.0, 0.0], q.tolist() + fingers,
                                           zeros, zeros, physicsClientId=self.panda.client)
            Jw = _IK_WEIGHTS[:, None] * np.array(lin + ang)[:, :7]
            pinv = Jw.T @ np.linalg.inv(Jw @ Jw.T + _DAMPING_EYE * damping**2)
            self._dls_cache = (q.copy(), pinv) if reuse_rad > 0.0 else None
        dq = pinv @ (_IK_WEIGHTS * np.concatenate([e_p, e_r]))
        step = float(np.abs(dq).max())
        if step > max_step_rad:
            dq *= max_step_rad / step
        return np.minimum(np.maximum(q + dq, self.panda.lower), self.panda.upper)
