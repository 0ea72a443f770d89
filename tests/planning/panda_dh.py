"""A Panda-like SerialChain from the published (modified) DH parameters, for tests without a simulator."""

from __future__ import annotations

import numpy as np

from drawbot.planning.kinematics import SerialChain

A = (0.0, 0.0, 0.0, 0.0825, -0.0825, 0.0, 0.088)
D = (0.333, 0.0, 0.316, 0.0, 0.384, 0.0, 0.0)
ALPHA = (0.0, -np.pi / 2, np.pi / 2, np.pi / 2, -np.pi / 2, np.pi / 2, np.pi / 2)
LOWER = (-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973)
UPPER = (2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973)
HOME = (0.0, -0.6, 0.0, -2.3, 0.0, 1.75, 0.785)


def _rot_x(a: float) -> np.ndarray:
    T = np.eye(4)
    T[1:3, 1:3] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
    return T


def _trans(x: float = 0.0, z: float = 0.0) -> np.ndarray:
    T = np.eye(4)
    T[0, 3], T[2, 3] = x, z
    return T


def panda_dh_chain() -> SerialChain:
    origins = np.array([_rot_x(al) @ _trans(x=a) @ _trans(z=d) for a, d, al in zip(A, D, ALPHA, strict=True)])
    rz = np.eye(4)
    rz[:2, :2] = [[np.cos(-np.pi / 4), -np.sin(-np.pi / 4)], [np.sin(-np.pi / 4), np.cos(-np.pi / 4)]]
    tool = _trans(z=0.107) @ rz @ _trans(z=0.1034)
    return SerialChain(np.eye(4), origins, np.tile([0.0, 0.0, 1.0], (7, 1)), tool,
                       np.array(LOWER), np.array(UPPER))
