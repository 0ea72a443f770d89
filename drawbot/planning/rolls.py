"""The roll about the pen's axis to draw a stroke with, when nothing refined one.

A pen drawn along its axis may turn about that axis freely: the roll changes the
hand's orientation, and with it how near the arm's joints come to their limits
along the stroke. The roll chosen is the one the arm tracks with the most margin,
without a joint jump and without a collision.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from drawbot.errors import PlanningFailed
from drawbot.geometry import Pose
from drawbot.planning.penposes import PenPoseSequence

MAX_JOINT_STEP_RAD = 0.35  # between the roll check's samples (about 1/60 of the stroke)
ROLL_SAMPLES = 60  # poses of the stroke checked per roll
ROLLS_RAD = tuple(np.radians(a) for a in (0, 30, -30, 60, -60, 90, -90, 120, -120, 150, -150, 180))

IkFn = Callable[[Pose, np.ndarray], np.ndarray]  # (T_world_tcp, seed q (7,)) -> q (7,); raises PlanningFailed
CollisionsFn = Callable[[np.ndarray], list[str]]  # q (7,) -> what the arm and the held pen would touch


def tracked_margin(T_pens: np.ndarray, T_pen_tcp: Pose, q_first: np.ndarray, ik_local: IkFn,
                    collisions: CollisionsFn, lower: np.ndarray, upper: np.ndarray) -> float:
    """The least joint-limit margin [rad] tracking about ROLL_SAMPLES of the poses
    T_world_pen (M, 4, 4) from ``q_first``; raises PlanningFailed at a joint jump or a collision."""
    q, margin = q_first, np.inf
    for j, T in enumerate(T_pens[:: max(1, len(T_pens) // ROLL_SAMPLES)]):
        q_next = ik_local(Pose.from_matrix(T) @ T_pen_tcp, q)
        jump = float(np.max(np.abs(q_next - q)))
        if jump > MAX_JOINT_STEP_RAD:
            raise PlanningFailed(f"joint jump of {jump:.2f} rad along the stroke (sample {j})")
        hits = collisions(q_next)
        if hits:
            raise PlanningFailed(f"collision along the stroke ({hits[0]})")
        margin = min(margin, float(np.min(np.minimum(q_next - lower, upper - q_next))))
        q = q_next
    return margin


def choose_roll(poses: PenPoseSequence, start: int, T_pen_tcp: Pose, q_now: np.ndarray, ik: IkFn,
                ik_local: IkFn, collisions: CollisionsFn, lower: np.ndarray, upper: np.ndarray,
                pen: str) -> tuple[np.ndarray, np.ndarray]:
    """Of ROLLS_RAD, the roll about the pen axis whose poses (from point ``start`` on) the arm
    tracks with the most joint-limit margin (``lower``, ``upper`` (7,) [rad]), collision-free.

    ``T_pen_tcp``: the TCP in the pen frame (the in-hand pose); ``ik`` solves the first pose
    from the arm's joints now ``q_now`` (7,) [rad], ``ik_local`` each next one from the last.
    Returns (T_world_pen (M, 4, 4) [m] at that roll, q (7,) [rad] at the first); raises
    PlanningFailed naming why each roll failed when none can."""
    best: tuple[float, np.ndarray, np.ndarray] | None = None
    reasons = []
    for roll in ROLLS_RAD:
        T_pens = poses.rolled(roll)[start:]
        try:
            q_first = ik(Pose.from_matrix(T_pens[0]) @ T_pen_tcp, q_now)
            margin = tracked_margin(T_pens, T_pen_tcp, q_first, ik_local, collisions, lower, upper)
            if best is None or margin > best[0]:
                best = (margin, T_pens, q_first)
        except PlanningFailed as exc:
            reasons.append(f"roll {np.degrees(roll):.0f} deg: {exc.reason}")
    if best is None:
        raise PlanningFailed(f"no roll of pen '{pen}' can follow the stroke from point "
                             f"{start}: " + "; ".join(reasons[:12]))
    return best[1], best[2]
