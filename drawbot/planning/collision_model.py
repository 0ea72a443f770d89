"""What the collision broad phase tests: an arm's spheres, static obstacles, tabulated link pairs.

:class:`ArmSpheres` are spheres fixed to the joint frames of a
:class:`~drawbot.planning.kinematics.SerialChain`, grouped (one group per link,
one for a held object); :class:`Obstacles` bound the static scene by a floor
half-space, boxes, cylinders and balls; a :class:`PairTable` bounds the distance
of two links from below on a grid of the joints between them. Lengths in m,
world frame unless said otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from drawbot.planning.kinematics import SerialChain


class HeldClearances(NamedTuple):
    """How far [m] a held pen keeps from each kind of obstacle."""

    target: float
    table: float
    rack: float  # the rack and every other pen


@dataclass(frozen=True, eq=False)
class ArmSpheres:
    """Spheres fixed to the frames of a :class:`SerialChain` (its joints' frames).

    centres: (S, 3) [m] each in the frame of joint ``frame[s]`` (S,); radii: (S,) [m];
    group: (S,) index into ``groups``, the names pairs are chosen by ("panda_link3",
    "held pen", ...).
    """

    centres: np.ndarray
    radii: np.ndarray
    frame: np.ndarray
    group: np.ndarray
    groups: tuple[str, ...]

    def __post_init__(self) -> None:
        S = len(self.radii)
        if self.centres.shape != (S, 3) or self.frame.shape != (S,) or self.group.shape != (S,):
            raise ValueError(f"centres (S, 3), radii, frame and group (S,) expected, got {self.centres.shape}, "
                             f"{self.radii.shape}, {self.frame.shape}, {self.group.shape}")

    def world_centres(self, frames: np.ndarray) -> np.ndarray:
        """(3, S, B) sphere centres for link frames (B, n, 4, 4), coordinate-major."""
        Ft = np.ascontiguousarray(frames.transpose(1, 2, 3, 0))[:, :3]  # (n, 3, 4, B)
        G = Ft[self.frame]  # (S, 3, 4, B)
        c = self.centres
        W = G[:, :, 3] + G[:, :, 0] * c[:, 0, None, None] + G[:, :, 1] * c[:, 1, None, None] \
            + G[:, :, 2] * c[:, 2, None, None]
        return np.ascontiguousarray(W.transpose(1, 0, 2))


@dataclass(frozen=True, eq=False)
class Obstacles:
    """Static obstacles, world frame, each with a tag naming the body it stands for.

    floor_z: everything below this height is an obstacle (None: no floor); boxes:
    T_world_box (K, 4, 4) and half extents (K, 3); cylinders: T_world_cyl (M, 4, 4) with
    the axis along its z, radius (M,) and half length (M,); balls: centres (L, 3), radii (L,).
    """

    floor_z: float | None = None
    floor_tag: str = "floor"
    box_T: np.ndarray = field(default_factory=lambda: np.zeros((0, 4, 4)))
    box_half: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    box_tags: tuple[str, ...] = ()
    cyl_T: np.ndarray = field(default_factory=lambda: np.zeros((0, 4, 4)))
    cyl_radius: np.ndarray = field(default_factory=lambda: np.zeros(0))
    cyl_half: np.ndarray = field(default_factory=lambda: np.zeros(0))
    cyl_tags: tuple[str, ...] = ()
    ball_centres: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    ball_radii: np.ndarray = field(default_factory=lambda: np.zeros(0))
    ball_tags: tuple[str, ...] = ()

    def distance_from(self, point: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Distances [m] from ``point`` (3,) to every box, cylinder and ball (0 inside)."""
        x = np.asarray(point, dtype=float)
        lb = np.einsum("kji,kj->ki", self.box_T[:, :3, :3], x - self.box_T[:, :3, 3])
        d_box = np.linalg.norm(np.maximum(np.abs(lb) - self.box_half, 0.0), axis=1)
        lc = np.einsum("kji,kj->ki", self.cyl_T[:, :3, :3], x - self.cyl_T[:, :3, 3])
        dr = np.maximum(np.linalg.norm(lc[:, :2], axis=1) - self.cyl_radius, 0.0)
        d_cyl = np.hypot(dr, np.maximum(np.abs(lc[:, 2]) - self.cyl_half, 0.0))
        d_ball = np.maximum(np.linalg.norm(self.ball_centres - x, axis=1) - self.ball_radii, 0.0)
        return d_box, d_cyl, d_ball


@dataclass(frozen=True, eq=False)
class PairTable:
    """A lower bound on the distance between two links whose relative pose depends only on
    the chain joints ``joints`` (one or two), tabulated on a grid of them.

    ``bound[i, ...]`` [m] holds for every configuration whose joints round to grid node
    ``lower + i * step`` (the exact distance at the node less the most the links can
    approach within half a step). Outside the grid nothing is claimed.
    """

    links: tuple[str, str]
    joints: tuple[int, ...]
    lower: np.ndarray
    step: np.ndarray
    bound: np.ndarray

    def __post_init__(self) -> None:
        J = len(self.joints)
        if self.bound.ndim != J or self.lower.shape != (J,) or self.step.shape != (J,):
            raise ValueError(f"a table over {J} joints needs lower, step (J,) and a J-d bound, got "
                             f"{self.lower.shape}, {self.step.shape}, {self.bound.shape}")

    def clear(self, Q: np.ndarray) -> np.ndarray:
        """(B,) True where the two links are certainly apart at ``Q`` (B, n)."""
        idx = np.rint((Q[:, list(self.joints)] - self.lower) / self.step).astype(int)
        shape = np.array(self.bound.shape)
        inside = np.all((idx >= 0) & (idx < shape), axis=1)
        idx = np.clip(idx, 0, shape - 1)
        return np.asarray(inside & (self.bound[tuple(idx.T)] > 0.0))


def joint_lever_m(chain: SerialChain, spheres: ArmSpheres, group: str, joint: int) -> float:
    """How far [m] any sphere of ``group`` can be from ``joint``'s origin (on its axis): the
    most the group moves per radian of that joint, in every configuration."""
    s = np.flatnonzero(np.asarray(spheres.groups)[spheres.group] == group)
    f = spheres.frame[s]
    if np.any(f < joint):
        raise ValueError(f"group {group!r} has spheres before joint {joint}")
    steps = np.concatenate([[0.0], np.cumsum(np.linalg.norm(chain.origins[joint + 1:, :3, 3], axis=1))])
    return float(np.max(steps[f - joint] + np.linalg.norm(spheres.centres[s], axis=1) + spheres.radii[s]))


def reach_m(chain: SerialChain, spheres: ArmSpheres) -> np.ndarray:
    """(S,) bound on each sphere's centre distance from the first joint's origin, over all q."""
    steps = np.concatenate([[0.0], np.cumsum(np.linalg.norm(chain.origins[1:, :3, 3], axis=1))])
    return np.asarray(steps[spheres.frame] + np.linalg.norm(spheres.centres, axis=1))


def group_bounds(spheres: ArmSpheres) -> ArmSpheres:
    """One sphere per group enclosing all of its spheres (every group rides on one frame)."""
    centres, radii, frames = [], [], []
    for g in range(len(spheres.groups)):
        idx = np.flatnonzero(spheres.group == g)
        if len(set(spheres.frame[idx].tolist())) != 1:
            raise ValueError(f"group {spheres.groups[g]!r} spans several frames")
        C, r = spheres.centres[idx], spheres.radii[idx]
        c = 0.5 * (C.min(axis=0) + C.max(axis=0))
        centres.append(c)
        radii.append(float(np.max(np.linalg.norm(C - c, axis=1) + r)))
        frames.append(int(spheres.frame[idx[0]]))
    G = len(spheres.groups)
    return ArmSpheres(np.array(centres).reshape(-1, 3), np.array(radii), np.array(frames, dtype=int),
                      np.arange(G), spheres.groups)
