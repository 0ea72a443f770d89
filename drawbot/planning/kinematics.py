"""Batched forward kinematics, Jacobians and damped-least-squares IK of a serial arm.

The arm is a :class:`SerialChain` of revolute joints given as numbers (joint
origins and axes), built by ``sim`` from the simulator's own model, so this
module needs no simulator. Every function works on a batch: ``q`` is (B, n)
[rad], poses are (B, 4, 4) homogeneous matrices, world frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from drawbot.geometry.rotation import log_so3


@dataclass(frozen=True, eq=False)
class SerialChain:
    """Revolute joints in series, then a fixed tool frame.

    T_world_base: (4, 4) the base frame; origins: (n, 4, 4) T_parent_joint_i at
    q = 0 (joint i's frame in the previous joint's frame); axes: (n, 3) unit
    joint axes in their own frames; T_last_tool: (4, 4) the tool (TCP) in the
    last joint's frame; lower, upper: (n,) joint limits [rad].
    """

    T_world_base: np.ndarray
    origins: np.ndarray
    axes: np.ndarray
    T_last_tool: np.ndarray
    lower: np.ndarray
    upper: np.ndarray

    def __post_init__(self) -> None:
        axes = np.asarray(self.axes, dtype=float)
        if axes.ndim != 2 or axes.shape[1] != 3 or self.origins.shape != (len(axes), 4, 4):
            raise ValueError(f"axes must be (n, 3) and origins (n, 4, 4), got {axes.shape}, "
                             f"{self.origins.shape}")
        if not np.allclose(np.abs(axes[:, 2]), 1.0, atol=1e-9):
            raise ValueError("every joint axis must be its frame's +z or -z (URDF joint frames "
                             f"can be chosen so), got {axes.tolist()}")
        object.__setattr__(self, "_sign", np.sign(axes[:, 2]))

    @property
    def dof(self) -> int:
        return len(self.axes)

    def _frames(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World frames of every joint (B, n, 4, 4) and of the tool (B, 4, 4)."""
        B, n = q.shape
        qs = q * self._sign  # type: ignore[attr-defined]
        c, s = np.cos(qs)[:, :, None], np.sin(qs)[:, :, None]
        org = self.origins
        M = np.empty((B, n, 4, 4))  # T_parent_joint_i(q_i) = origin_i @ Rz(q_i): columns 0, 1 turn
        M[:, :, :, 0] = org[:, :, 0] * c + org[:, :, 1] * s
        M[:, :, :, 1] = org[:, :, 1] * c - org[:, :, 0] * s
        M[:, :, :, 2:] = org[:, :, 2:]
        M[:, 0] = self.T_world_base @ M[:, 0]
        for i in range(1, n):
            M[:, i] = M[:, i - 1] @ M[:, i]
        return M, M[:, -1] @ self.T_last_tool

    def fk(self, q: npt.ArrayLike) -> np.ndarray:
        """Tool poses (B, 4, 4) for joint vectors ``q`` (B, n) or one pose (4, 4) for (n,)."""
        qa = np.asarray(q, dtype=float)
        single = qa.ndim == 1
        _, tool = self._frames(np.atleast_2d(qa))
        return tool[0] if single else tool

    def link_frames(self, q: npt.ArrayLike) -> np.ndarray:
        """World frames (B, n, 4, 4) of every joint (the frame of the link it moves) for ``q`` (B, n).

        The same frames as :meth:`fk` composes; a large batch takes one matrix product per
        joint over the whole batch, then mixes the two columns the joint's rotation turns."""
        qa = np.asarray(q, dtype=float)
        if qa.ndim != 2 or qa.shape[1] != self.dof:
            raise ValueError(f"q must have shape (B, {self.dof}), got {qa.shape}")
        B, n = qa.shape
        if B < 128:
            return self._frames(qa)[0]
        qs = qa * self._sign  # type: ignore[attr-defined]
        c, s = np.cos(qs), np.sin(qs)
        M = np.empty((B, n, 4, 4))
        M[:, :, 3] = (0.0, 0.0, 0.0, 1.0)
        prev = np.broadcast_to(self.T_world_base[:3], (B, 3, 4))
        for i in range(n):
            A = (prev.reshape(-1, 4) @ self.origins[i]).reshape(B, 3, 4)  # T_world_parent @ origin_i
            ci, si = c[:, i, None], s[:, i, None]
            out = M[:, i, :3]
            out[:, :, 0] = A[:, :, 0] * ci + A[:, :, 1] * si
            out[:, :, 1] = A[:, :, 1] * ci - A[:, :, 0] * si
            out[:, :, 2:] = A[:, :, 2:]
            prev = out
        return M

    def fk_jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tool poses (B, 4, 4) and geometric Jacobians (B, 6, n): rows vx vy vz wx wy wz."""
        frames, tool = self._frames(q)
        w = frames[:, :, :3, 2] * self._sign[None, :, None]  # type: ignore[attr-defined]
        r = tool[:, None, :3, 3] - frames[:, :, :3, 3]
        J = np.empty((len(q), 6, self.dof))
        J[:, 0] = w[:, :, 1] * r[:, :, 2] - w[:, :, 2] * r[:, :, 1]
        J[:, 1] = w[:, :, 2] * r[:, :, 0] - w[:, :, 0] * r[:, :, 2]
        J[:, 2] = w[:, :, 0] * r[:, :, 1] - w[:, :, 1] * r[:, :, 0]
        J[:, 3:] = np.transpose(w, (0, 2, 1))
        return tool, J


def pose_errors(T: np.ndarray, T_goal: np.ndarray) -> np.ndarray:
    """(B, 6) error twists from ``T`` to ``T_goal`` (both (B, 4, 4)): position [m], rotation vector [rad]."""
    e_p = T_goal[:, :3, 3] - T[:, :3, 3]
    R_err = T_goal[:, :3, :3] @ np.transpose(T[:, :3, :3], (0, 2, 1))
    return np.concatenate([e_p, log_so3(R_err)], axis=1)


@dataclass(frozen=True)
class IkResult:
    """Batched IK outcome: q (B, n), converged (B,), position error [m] and angle error [rad] (B,)."""

    q: np.ndarray
    converged: np.ndarray
    err_m: np.ndarray
    err_rad: np.ndarray


def solve_ik(chain: SerialChain, T_goal: np.ndarray, q_seed: np.ndarray, *, iterations: int = 40,
             tol_m: float = 5e-5, tol_rad: float = 5e-4, damping: float = 1e-3,
             max_step_rad: float = 0.2) -> IkResult:
    """Damped least squares from ``q_seed`` (B, n) toward ``T_goal`` (B, 4, 4) or (4, 4).

    Stays on the seed's branch (small clamped steps, joint limits enforced by
    clipping). Converged rows stop moving; the loop ends when all converged.
    """
    q = np.array(q_seed, dtype=float, copy=True)
    B, n = q.shape
    goal = np.broadcast_to(T_goal, (B, 4, 4))
    active = np.ones(B, dtype=bool)
    err = np.zeros((B, 6))
    eye6 = np.eye(6) * damping**2
    for _ in range(iterations + 1):
        idx = np.flatnonzero(active)
        T, J = chain.fk_jacobian(q[idx])
        e = pose_errors(T, goal[idx])
        err[idx] = e
        ok = (np.linalg.norm(e[:, :3], axis=1) < tol_m) & (np.linalg.norm(e[:, 3:], axis=1) < tol_rad)
        active[idx[ok]] = False
        if not active.any() or _ == iterations:
            break
        keep = ~ok
        idx, J, e = idx[keep], J[keep], e[keep]
        JJt = J @ np.transpose(J, (0, 2, 1)) + eye6
        dq = np.einsum("bji,bj->bi", J, np.linalg.solve(JJt, e[:, :, None])[:, :, 0])
        step = np.max(np.abs(dq), axis=1, keepdims=True)
        dq *= np.minimum(1.0, max_step_rad / np.maximum(step, 1e-12))
        q[idx] = np.clip(q[idx] + dq, chain.lower, chain.upper)
    err_m = np.linalg.norm(err[:, :3], axis=1)
    err_rad = np.linalg.norm(err[:, 3:], axis=1)
    return IkResult(q, (err_m < tol_m) & (err_rad < tol_rad), err_m, err_rad)
