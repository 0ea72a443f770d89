"""The poses DrawWithImpedance draws a stroke with: RefineReplan's for the grasp in the hand,
else a roll chosen now, the pen leaning off the normal where no roll works along it
(:mod:`drawbot.planning.lean`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from drawbot.drawing import StrokePlan
from drawbot.errors import PlanningFailed
from drawbot.geometry import Pose
from drawbot.planning.lean import DrawingPoses, LeanCone, choose_leaned_roll
from drawbot.planning.penposes import offset_along_axis
from drawbot.planning.task_motion import MotionOptions
from skills import keys
from skills.base import read_table
from skills.context import SkillContext

#: A drawing pose's held pen may touch the target this deep [m], and keeps its clearance from
#: the table (:mod:`sim.collision`), as grasp reasoning checks the poses along the normal: a roll
#: along the normal as a leaned one (ignoring the held pen let a roll chosen from a new arm pose
#: put its back end through the table under an overhang).
TOUCH_M = MotionOptions().touch_m


def refined(bb: Any, pen: str, si: int) -> tuple[np.ndarray, np.ndarray, np.ndarray | None] | None:
    """(rolls (N,), joint path (N, 7), the leaned poses (N, 4, 4) or None) of stroke ``si`` from
    RefineReplan (``/refine[pen]``), when it refined the grasp chosen now
    (``/grasp_choice[pen]``); None otherwise."""
    refine = read_table(bb, keys.REFINE).get(pen)
    choice = read_table(bb, keys.GRASP_CHOICE).get(pen)
    if not refine or not refine.get("ok") or choice is None or refine["grasp"] != choice["grasp"]:
        return None
    motion = refine["motion"]
    if si >= len(motion.rolls):
        return None
    leaned = motion.leaned[si] if si < len(motion.leaned) else None
    return np.asarray(motion.rolls[si], dtype=float), np.asarray(motion.q_strokes[si]), leaned


def stroke_poses(ctx: SkillContext, bb: Any, params: Any, si: int, stroke: StrokePlan, start: int,
                 T_pen_tcp: Pose, log_lean: bool = True) -> DrawingPoses:
    """The poses of stroke ``si`` from point ``start`` on for the pen ``params.pen`` held at
    ``T_pen_tcp``: RefineReplan's when it solved this grasp's drawing (and
    ``params.use_refined``), else the roll the arm tracks best, leaning up to
    ``params.max_lean`` [rad] where none works along the normal. With ``log_lean``, a
    ``stroke_lean`` event gives the lean's max and mean [deg]. PlanningFailed when none works."""
    belief, pen = ctx.belief, params.pen
    ref = refined(bb, pen, si) if params.use_refined else None
    if ref is not None:
        rolls, q_path, leaned = ref
        T_pens = (stroke.poses.rolled(rolls) if leaned is None else leaned)[start:]
        q = belief.ik_local(Pose.from_matrix(T_pens[0]) @ T_pen_tcp, q_path[start])
        poses = DrawingPoses.of(T_pens, q, stroke.poses.axes[start:])
    else:
        cone = LeanCone.of_pen(belief.pen_specs[pen], params.max_lean)
        poses = choose_leaned_roll(stroke.poses, start, T_pen_tcp, ctx.robot.joint_positions(), belief.ik,
                                   belief.ik_local, lambda q: belief.collisions(q, penetration_m=TOUCH_M),
                                   belief.panda.lower, belief.panda.upper, pen, max_lean_rad=cone.max_lean_rad,
                                   tip_radii_m=cone.tip_radii_m,
                                   lean_collisions=lambda q: belief.collisions(q, penetration_m=TOUCH_M),
                                   above=lambda T, q: _lifted_hits(ctx, T, q, T_pen_tcp, params.approach))
    if log_lean:
        ctx.log_event("stroke_lean", pen=pen, stroke=si, start=start, refined=ref is not None,
                      max_deg=round(float(np.degrees(poses.lean_rad.max())), 2),
                      mean_deg=round(float(np.degrees(poses.lean_rad.mean())), 2))
    return poses


def _lifted_hits(ctx: SkillContext, T_world_pen: np.ndarray, q: np.ndarray, T_pen_tcp: Pose, lift_m: float
                 ) -> list[str]:
    """What the arm or the held pen would touch lifted ``lift_m`` [m] up the pen's axis from the
    drawing pose T_world_pen (4, 4) reached at ``q`` (7,) [rad] (the full rule: clearances kept)."""
    belief = ctx.belief
    try:
        q_up = belief.ik_local(Pose.from_matrix(offset_along_axis(T_world_pen, lift_m)) @ T_pen_tcp, q)
    except PlanningFailed as exc:
        return [exc.reason]
    return belief.collisions(q_up)
