"""Leaning the pen away from the surface normal where the hand would hit the table or the object.

Drawing with the pen along the outward normal leaves only its roll free. Low on an
object, next to the table, every roll can put the hand (or a finger, or the arm) into
the table: the hand sits about 12 mm above it with the pen along the normal. There the
pen's axis may lean away from the normal, within a cone of ``max_lean_rad``:

- **direction**: a smooth field in the tangent plane (:func:`lean_directions`): world up
  projected off the normal (the cap rises away from the table), blended with the
  horizontal direction to the robot base (which decides on a top surface, where up has no
  tangential part);
- **magnitude**: per checked point the least lean of a ladder (0, 5, 10, ... deg) at which
  the arm tracks it without a collision or a joint jump (:func:`needed_lean`), then widened
  by :data:`DILATE_M` each way and ramped at no more than :data:`LEAN_RATE_RAD_PER_M`
  (:func:`smooth_lean`), so the lean is zero where no point needs it and the joint steps
  stay small;
- the leaned sequence is checked again, whole, by the roll search of
  :mod:`drawbot.planning.rolls`.

The pen poses keep their indices (a leaned sequence has the stroke's poses, turned), so
resuming a stroke at a pose index means the same point with or without a lean. Where the
pen leans, its apex (a small flat, rounded: :func:`drawbot.pen_model.tip_contact_radii`)
touches the surface off its centre, on the side the cap leans to: the apex is moved back by
that offset (:func:`lean_poses`), so the ink lands on the stroke. The drawing controller then presses along the surface normal, not
the pen axis (:mod:`drawbot.control.drawing`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.spatial.transform import Rotation

from drawbot.config.scene import PenSpec
from drawbot.errors import PlanningFailed
from drawbot.geometry import Pose
from drawbot.geometry.rotation import rolls_about_z
from drawbot.pen_model import tip_contact_radii
from drawbot.planning.penposes import PenPoseSequence
from drawbot.planning.rolls import (
    MAX_JOINT_STEP_RAD,
    ROLL_SAMPLES,
    ROLLS_RAD,
    CollisionsFn,
    IkFn,
    choose_roll,
    tracked_margin,
)

MAX_LEAN_RAD = np.radians(30.0)  # the cone's default half-angle
LEAN_STEP_RAD = np.radians(5.0)  # the ladder of leans tried at a point
LEAN_RATE_RAD_PER_M = np.radians(2.0) / 1e-3  # the lean changes by at most 2 deg per mm of stroke
DILATE_M = 0.003  # a point's lean also holds this far either way along the stroke
TOWARD_BASE_WEIGHT = 0.25  # of the direction to the robot base in the lean direction field
RIM_RAMP_RAD = np.radians(3.0)  # the apex's contact moves from its centre to its rim over this lean
CANDIDATE_ROLLS = 3  # the rolls (least lean first) whose smoothed profile is checked: the least
# lean of them wins, then the most joint-limit margin

#: (T_world_pen (4, 4), q (7,) [rad] reaching it) -> what the arm or the held pen would touch
#: with the pen lifted off that drawing pose (as after a stroke or for a recovery)
AboveFn = Callable[[np.ndarray, np.ndarray], list[str]]


@dataclass(frozen=True)
class LeanCone:
    """How far a pen may lean off the normal (``max_lean_rad``) and the apex it touches the
    surface with when it does (``tip_radii_m``: flat radius, rounding [m], as
    :func:`lean_poses` takes them). Drawing and refinement take it from :meth:`of_pen`."""

    max_lean_rad: float = MAX_LEAN_RAD
    tip_radii_m: tuple[float, float] = (0.0, 0.0)

    @classmethod
    def of_pen(cls, spec: PenSpec, max_lean_rad: float = MAX_LEAN_RAD) -> LeanCone:
        """The cone of a pen of ``spec``: its collision model's apex
        (:func:`drawbot.pen_model.tip_contact_radii`)."""
        return cls(float(max_lean_rad), tip_contact_radii(spec))


@dataclass(frozen=True, eq=False)
class DrawingPoses:
    """The poses a stroke is drawn with, from its point ``start`` on (M of them).

    T_world_pen: (M, 4, 4) [m] at the chosen roll; q_first: (7,) [rad] at the first;
    normals: (M, 3) the outward surface normals, world frame; lean_rad: (M,) the angle
    between each pose's axis and its normal (0 where the pen stands along it)."""

    T_world_pen: np.ndarray
    q_first: np.ndarray
    normals: np.ndarray
    lean_rad: np.ndarray

    @classmethod
    def of(cls, T_world_pen: np.ndarray, q_first: np.ndarray, normals: np.ndarray) -> DrawingPoses:
        """The poses with their leans measured from ``normals`` (M, 3)."""
        cos = np.clip(np.sum(T_world_pen[:, :3, 2] * normals, axis=1), -1.0, 1.0)
        return cls(T_world_pen, q_first, normals, np.arccos(cos))

    @property
    def leans(self) -> bool:
        """True where the pen leans anywhere (by more than 0.01 deg, above rounding)."""
        return bool(np.any(self.lean_rad > 1.7e-4))


def lean_directions(normals: npt.ArrayLike, tips_m: npt.ArrayLike,
                    base_m: npt.ArrayLike = (0.0, 0.0, 0.0)) -> np.ndarray:
    """(N, 3) unit directions in each tangent plane the pen's cap leans toward: world +z off
    the normal, plus :data:`TOWARD_BASE_WEIGHT` of the horizontal direction from the tip to
    ``base_m``, off the normal. ``normals``, ``tips_m``: (N, 3), world frame."""
    n = np.asarray(normals, dtype=float).reshape(-1, 3)
    tips = np.asarray(tips_m, dtype=float).reshape(-1, 3)
    if len(n) != len(tips):
        raise ValueError(f"normals {n.shape} and tips {tips.shape} must match")
    to_base = np.asarray(base_m, dtype=float) - tips
    to_base[:, 2] = 0.0
    to_base /= np.maximum(np.linalg.norm(to_base, axis=1, keepdims=True), 1e-9)
    d = np.array([0.0, 0.0, 1.0]) + TOWARD_BASE_WEIGHT * to_base
    d = d - n * np.sum(d * n, axis=1, keepdims=True)
    norm = np.linalg.norm(d, axis=1, keepdims=True)
    for k in np.flatnonzero(norm[:, 0] < 1e-6):  # the normal along the field: any tangent will do
        alt = np.cross(n[k], np.eye(3)[int(np.argmin(np.abs(n[k])))])
        d[k], norm[k, 0] = alt, np.linalg.norm(alt)
    return d / norm


def lean_poses(T_world_pen: npt.ArrayLike, lean_rad: npt.ArrayLike, directions: npt.ArrayLike,
               tip_radii_m: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """(N, 4, 4) the poses T_world_pen (N, 4, 4) (axis along the normal) with the axis leaned by
    ``lean_rad`` (N,) toward ``directions`` (N, 3) (unit, tangent), turned about the tip so the
    roll about the axis is kept; the apex is moved so the point it now touches with stays on
    the stroke point. ``tip_radii_m`` (flat r, rounding rho) [m] shape the apex: a flat disc of
    radius r rho up the axis, swept by a ball of radius rho. Leaning by t it touches
    (rho sin t + r cos t) toward the lean direction and (rho (1 - cos t) + r sin t) below the
    apex along the normal (the flat's share in full past :data:`RIM_RAMP_RAD`)."""
    T = np.array(T_world_pen, dtype=float)
    lean = np.broadcast_to(np.asarray(lean_rad, dtype=float), (len(T),))
    d = np.asarray(directions, dtype=float).reshape(-1, 3)
    n = T[:, :3, 2].copy()
    R = Rotation.from_rotvec(np.cross(n, d) * lean[:, None]).as_matrix()
    T[:, :3, :3] = R @ T[:, :3, :3]
    flat, rho = tip_radii_m
    rim = flat * np.minimum(1.0, lean / RIM_RAMP_RAD)
    across = rho * np.sin(lean) + rim * np.cos(lean)
    up = rho * (1.0 - np.cos(lean)) + rim * np.sin(lean)
    T[:, :3, 3] += up[:, None] * n - across[:, None] * d
    return T


def smooth_lean(needed_rad: npt.ArrayLike, arc_m: npt.ArrayLike, max_lean_rad: float, *,
                dilate_m: float = DILATE_M, rate_rad_per_m: float = LEAN_RATE_RAD_PER_M) -> np.ndarray:
    """(N,) a lean profile along the stroke at or above ``needed_rad`` (N,) [rad] everywhere:
    each point's need held ``dilate_m`` [m] either way along ``arc_m`` (N,) [m, increasing],
    then ramped down at ``rate_rad_per_m`` (the least such envelope: zero where no need is
    near), within [0, ``max_lean_rad``]."""
    need = np.clip(np.asarray(needed_rad, dtype=float), 0.0, max_lean_rad)
    arc = np.asarray(arc_m, dtype=float)
    if need.shape != arc.shape:
        raise ValueError(f"needed_rad {need.shape} and arc_m {arc.shape} must match")
    if not np.any(need > 0.0):
        return np.zeros_like(need)
    lo = np.searchsorted(arc, arc - dilate_m, side="left")
    hi = np.searchsorted(arc, arc + dilate_m, side="right")
    held = np.array([need[a:b].max() for a, b in zip(lo, hi, strict=True)])
    out = held.copy()
    for k in range(1, len(out)):  # the ramp: forward, then backward
        out[k] = max(out[k], out[k - 1] - rate_rad_per_m * (arc[k] - arc[k - 1]))
    for k in range(len(out) - 2, -1, -1):
        out[k] = max(out[k], out[k + 1] - rate_rad_per_m * (arc[k + 1] - arc[k]))
    return np.clip(out, 0.0, max_lean_rad)


def needed_lean(T_world_pen: np.ndarray, directions: np.ndarray, roll_rad: float, T_pen_tcp: Pose,
                q_now: np.ndarray, ik: IkFn, ik_local: IkFn, collisions: CollisionsFn,
                max_lean_rad: float, tip_radii_m: tuple[float, float], above: AboveFn | None = None
                ) -> tuple[np.ndarray, np.ndarray]:
    """(indices (J,), leans (J,) [rad]): at about ROLL_SAMPLES poses of T_world_pen (M, 4, 4)
    (axis along the normal) turned by ``roll_rad``, the least lean of the ladder that the arm
    tracks (from the last sample's lean down one step upward) without a joint jump or a
    collision, there and (``above``) lifted off it. Raises PlanningFailed naming the first
    sample no lean within the cone frees."""
    ladder = np.arange(0.0, max_lean_rad + 1e-9, LEAN_STEP_RAD)
    idx = np.arange(0, len(T_world_pen), max(1, len(T_world_pen) // ROLL_SAMPLES))
    Rz = rolls_about_z(np.array([roll_rad]))[0]
    q, level, out = q_now, 0, []
    for j, k in enumerate(idx):
        why: list[str] = []
        seed = q  # the first pose: each lean from the last one's answer, the arm's joints at first
        for lv in range(max(0, level - 1), len(ladder)):
            T = lean_poses(T_world_pen[k:k + 1], ladder[lv:lv + 1], directions[k:k + 1], tip_radii_m)[0] @ Rz
            goal = Pose.from_matrix(T) @ T_pen_tcp
            try:
                q_next = ik(goal, seed) if j == 0 else ik_local(goal, q)
            except PlanningFailed as exc:
                why.append(exc.reason)
                continue
            seed = q_next
            hits = collisions(q_next)
            if j > 0 and float(np.max(np.abs(q_next - q))) > MAX_JOINT_STEP_RAD:
                why.append("joint jump")
            elif hits:
                why.append(f"collision ({hits[0]})")
            elif above is not None and (lifted := above(T, q_next)):
                why.append(f"above it: {lifted[0]}")
            else:
                q, level = q_next, lv
                break
        else:
            raise PlanningFailed(f"sample {j}: {why[0]} at {np.degrees(ladder[max(0, level - 1)]):.0f} deg, "
                                 f"{why[-1]} at {np.degrees(ladder[-1]):.0f} deg")
        out.append(ladder[level])
    return idx, np.array(out)


def _per_pose(idx: np.ndarray, leans: np.ndarray, n: int) -> np.ndarray:
    """(n,) each pose's need: the larger of the samples at or before and after it."""
    at = np.interp(np.arange(n), idx, np.arange(len(idx)))
    lo, hi = np.floor(at).astype(int), np.ceil(at).astype(int)
    return np.maximum(leans[lo], leans[hi])


def choose_leaned_roll(poses: PenPoseSequence, start: int, T_pen_tcp: Pose, q_now: np.ndarray, ik: IkFn,
                       ik_local: IkFn, collisions: CollisionsFn, lower: np.ndarray, upper: np.ndarray,
                       pen: str, *, max_lean_rad: float = MAX_LEAN_RAD, tip_radii_m: tuple[float, float] = (0.0, 0.0),
                       base_m: npt.ArrayLike = (0.0, 0.0, 0.0),
                       lean_collisions: CollisionsFn | None = None, above: AboveFn | None = None
                       ) -> DrawingPoses:
    """The poses to draw ``poses`` from point ``start`` with: along the normal at the roll of
    :func:`~drawbot.planning.rolls.choose_roll` when one works; else leaned (see the module) at
    the roll needing the least lean that then tracks (of equal leans, with the most margin). Arguments as :func:`choose_roll`'s;
    ``lean_collisions`` (default ``collisions``) checks the leaned poses: next to the table
    it should hold the held pen to its clearance from it, which a pen along the normal keeps
    by itself; ``above`` checks a leaned pose's lift (a pen leaning out of an underside may
    lift toward the table). Raises PlanningFailed naming why when no roll works within
    ``max_lean_rad``."""
    T0 = poses.T_world_pen[start:]
    normals = T0[:, :3, 2].copy()
    try:
        T_pens, q_first = choose_roll(poses, start, T_pen_tcp, q_now, ik, ik_local, collisions, lower, upper, pen)
        return DrawingPoses(T_pens, q_first, normals, np.zeros(len(T_pens)))
    except PlanningFailed as exc:
        if max_lean_rad <= 0.0:
            raise
        upright = exc
    collisions = collisions if lean_collisions is None else lean_collisions
    directions = lean_directions(normals, T0[:, :3, 3], base_m)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(T0[:, :3, 3], axis=0), axis=1))])
    needs, reasons = [], []
    for roll in ROLLS_RAD:
        try:
            idx, leans = needed_lean(T0, directions, roll, T_pen_tcp, q_now, ik, ik_local, collisions,
                                     max_lean_rad, tip_radii_m, above)
            needs.append((float(leans.max()), float(leans.mean()), roll, _per_pose(idx, leans, len(T0))))
        except PlanningFailed as e:
            reasons.append(f"roll {np.degrees(roll):.0f} deg: {e.reason}")
    best: tuple[tuple[int, float], DrawingPoses] | None = None
    for _, _, roll, need in sorted(needs, key=lambda r: r[:2])[:CANDIDATE_ROLLS]:
        lean = smooth_lean(need, arc, max_lean_rad)
        T_pens = lean_poses(T0, lean, directions, tip_radii_m) @ rolls_about_z(np.full(len(T0), roll))
        try:
            q_first = ik(Pose.from_matrix(T_pens[0]) @ T_pen_tcp, q_now)
            margin = tracked_margin(T_pens, T_pen_tcp, q_first, ik_local, collisions, lower, upper)
        except PlanningFailed as e:
            reasons.append(f"roll {np.degrees(roll):.0f} deg leaning up to {np.degrees(lean.max()):.0f} deg: "
                           f"{e.reason}")
            continue
        rank = (int(round(lean.max() / LEAN_STEP_RAD)), -margin)  # the least lean, then the most margin
        if best is None or rank < best[0]:
            best = (rank, DrawingPoses(T_pens, q_first, normals, lean))
    if best is not None:
        return best[1]
    raise PlanningFailed(f"{upright.reason}; leaning up to {np.degrees(max_lean_rad):.0f} deg: "
                         + "; ".join(reasons[:6]))


def stroke_leans(events: list[dict[str, Any]], pen: str, n_strokes: int) -> list[dict[str, Any]]:
    """Per stroke of ``pen``, how far the pen leaned off the normal drawing it, from the run's
    ``stroke_lean`` events: {"stroke", "max_deg" (over every attempt), "mean_deg" (of the
    attempt from the earliest point)}; both None for a stroke never planned."""
    out = []
    for s in range(n_strokes):
        rows = [e for e in events if e["kind"] == "stroke_lean" and e["pen"] == pen and e["stroke"] == s]
        first = min(rows, key=lambda e: e["start"]) if rows else None
        out.append({"stroke": s, "max_deg": max(e["max_deg"] for e in rows) if rows else None,
                    "mean_deg": first["mean_deg"] if first else None})
    return out
