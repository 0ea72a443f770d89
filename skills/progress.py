"""The drawing's state shared by DrawWithImpedance and RecoverError: the pen's progress on
``/draw_progress`` (stroke, index, done, reason, kind, recoveries) and the lift along the pen axis."""

from __future__ import annotations

from typing import Any

import numpy as np

from drawbot.errors import PlanningFailed
from drawbot.geometry import Pose
from skills import keys
from skills.base import SkillRun, read_table, set_entry
from skills.context import SkillContext
from skills.execution import follow
from skills.planning import line_motion

UP = np.array([0.0, 0.0, 1.0])  # world up
BACK_OFF_M = 0.015  # how far a pen in contact is lifted before a motion away from it [m]

#: ``/draw_progress`` ``kind`` of a drawing that cannot be planned (no roll, IK or collision-free
#: pose along a stroke, no transfer): not a contact error, so nothing to recover by lifting
#: and skipping, and the same hand gets the same verdict.
PLANNING = "planning"
#: ``kind`` of a pen whose sim-time budget is spent (WithinBudget): it stops there.
BUDGET = "budget"
#: ``kind`` of a pen a re-scan did not find upright in its slot (RescanPen): knocked out or over,
#: nothing more is tried with it.
LOST = "lost"


def grip_key(ctx: SkillContext) -> list[float]:
    """The believed grip of the held pen (T_tcp_pen, rounded): a planning verdict holds while it
    stays the same."""
    att = ctx.belief.attachment
    if att is None:
        return []
    T = att.T_tcp_pen
    return [round(float(v), 6) for v in (*T.position, *T.quaternion)]


def grip_measured(ctx: SkillContext, bb: Any) -> bool:
    """Whether the held pen's believed grip is the one its last in-hand estimate measured and
    applied (``/in_hand``): the pen is where the belief has it in the hand, to the estimate's
    accuracy, until it is picked again (a pick sets the nominal grasp) or estimated anew."""
    att = ctx.belief.attachment
    if att is None:
        return False
    entry = read_table(bb, keys.IN_HAND).get(att.pen)
    if not entry or not entry.get("applied"):
        return False
    measured = Pose(*(np.asarray(v, dtype=float) for v in entry["T_tcp_pen"]))
    return measured.distance_to(att.T_tcp_pen) < 1e-6 and measured.angle_to(att.T_tcp_pen) < 1e-6


def read_progress(bb: Any, pen: str) -> dict[str, Any]:
    """A copy of ``pen``'s entry of ``/draw_progress`` (a fresh one when it has none)."""
    entry = read_table(bb, keys.DRAW_PROGRESS).get(pen)
    return dict(entry or {"stroke": 0, "index": 0, "done": False, "recoveries": 0, "reason": "", "kind": ""})


def store_progress(bb: Any, pen: str, progress: dict[str, Any]) -> None:
    """``progress`` (a copy) as ``pen``'s entry of ``/draw_progress``."""
    set_entry(bb, keys.DRAW_PROGRESS, pen, dict(progress))


def lift_along_axis(ctx: SkillContext, pen: str, distance: float) -> SkillRun:
    """The held pen straight up along its own axis by ``distance`` [m] (its own contacts aside).

    Where the arm starts in collision (it was driven into something while drawing), the lift
    backs off it: it may keep the contacts it starts with until it is free of them, and must end
    free; along the pen's axis, else straight up (a hand pressed on the table) (PlanningFailed
    with both reasons when neither frees it)."""
    q0 = ctx.robot.joint_positions()
    T_tcp = ctx.belief.fk(q0)
    axis = (T_tcp @ ctx.belief.attachment.T_tcp_pen).R[:, 2]  # type: ignore[union-attr]
    escape = bool(ctx.belief.collisions(q0, ignore_pens=(pen,)))
    reasons = []
    for direction in (axis, UP) if escape else (axis,):
        T_up = Pose(T_tcp.position + distance * direction, T_tcp.quaternion)
        try:
            motion = line_motion(ctx, q0, T_up, ignore_pens=(pen,), escape=escape)
        except PlanningFailed as exc:
            reasons.append(exc.reason)
            continue
        yield from follow(ctx, motion.trajectory, "lift off")
        return
    raise PlanningFailed("lift off: " + "; straight up: ".join(reasons))


def back_off(ctx: SkillContext, distance: float = BACK_OFF_M) -> SkillRun:
    """Lift the held pen off what the arm or the pen touches now (:func:`lift_along_axis`, its
    contacts with the target included), when it touches anything; nothing otherwise."""
    att = ctx.belief.attachment
    if att is not None and ctx.belief.collisions(ctx.robot.joint_positions()):
        yield from lift_along_axis(ctx, att.pen, distance)
