"""RecoverError: after a drawing error, lift the pen so drawing resumes past the failed point."""

from __future__ import annotations

from dataclasses import dataclass

import py_trees

from drawbot.bt.registry import pen_name, quantity, register_skill
from drawbot.control.detection import MOVED_IN_HAND
from drawbot.errors import ExecutionError, PlanningFailed
from skills import keys
from skills.base import Skill, SkillRun
from skills.progress import PLANNING, lift_along_axis, read_progress, store_progress


@dataclass(frozen=True)
class RecoverParams:
    pen: str = pen_name()
    lift: float = quantity("length", 0.015)
    max_recoveries: int = 16  # in all, for this pen
    max_repeats: int = 3  # errors in a row, each within ``repeat_window`` points of the last
    repeat_window: int = 4


@register_skill("RecoverError", params=RecoverParams)
class RecoverError(Skill):
    """After a drawing error: pause, lift the pen off the surface along its axis, count the
    recovery. Drawing then resumes at the point after the failed one (``/draw_progress``).

    Reads and writes ``/draw_progress`` (the pen's recoveries, its streak of errors in a row
    and the last error's point). FAILURE (after lifting) when the error is not recoverable
    by skipping a point: ``max_repeats`` errors in a row, each within ``repeat_window``
    points of the last (the pen has moved in the hand, or the surface is not where it is
    believed) — the tree then re-estimates the in-hand pose and re-plans, and drawing
    resumes at the index reached; and after ``max_recoveries`` in all; at once when the
    error says the pen has moved in the hand (contact far past the believed surface).
    FAILURE without moving when there is no error, or when the drawing could not be planned
    (no roll, IK or collision-free pose: ``kind`` planning), which lifting cannot mend.
    """

    def __init__(self, name: str, params: RecoverParams) -> None:
        super().__init__(name, params)
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(keys.DRAW_PROGRESS, access=py_trees.common.Access.WRITE)

    def _what_failed(self) -> str:
        """The last failure of another skill with this pen (what the tree is recovering from)."""
        failed = [e for e in self.ctx.events if e["kind"] == "skill_failed" and e.get("pen") == self.params.pen
                  and e.get("skill") != self.name and e.get("reason")]
        return f" (it failed: {failed[-1]['skill']}: {failed[-1]['reason']})" if failed else ""

    def run(self) -> SkillRun:
        ctx, prm = self.ctx, self.params
        progress = read_progress(self.bb, prm.pen)
        if progress["done"] or not progress["reason"]:
            raise ExecutionError(f"no drawing error of '{prm.pen}' to recover from{self._what_failed()}")
        if progress.get("kind") == PLANNING:
            raise PlanningFailed(f"not a contact error, nothing to recover by lifting: {progress['reason']}")
        if progress["recoveries"] >= prm.max_recoveries:
            raise ExecutionError(f"unrecoverable: {progress['recoveries']} recoveries already; "
                                 f"last error: {progress['reason']}")
        att = ctx.belief.attachment
        if att is None or att.pen != prm.pen:
            raise ExecutionError(f"cannot recover '{prm.pen}': it is not in the hand")
        self.feedback_message = f"lifting after: {progress['reason']}"
        yield from lift_along_axis(ctx, prm.pen, prm.lift)
        stroke, index = progress["stroke"], progress["index"] - 1
        if progress.get("kind") == MOVED_IN_HAND:
            progress["streak"] = 0
            store_progress(self.bb, prm.pen, progress)
            reason = f"unrecoverable by skipping points: {progress['reason']}"
            ctx.log_event("unrecoverable", pen=prm.pen, stroke=stroke, index=index + 1, reason=reason)
            raise ExecutionError(reason)
        last = progress.get("last_error")
        repeated = last is not None and last[0] == stroke and 0 <= index - last[1] <= prm.repeat_window
        streak = progress.get("streak", 0) + 1 if repeated else 1
        progress.update(last_error=(stroke, index), streak=streak)
        if streak >= prm.max_repeats:
            progress["streak"] = 0
            store_progress(self.bb, prm.pen, progress)
            reason = (f"unrecoverable by skipping points: {streak} errors in a row up to stroke {stroke} "
                      f"point {index} (last: {progress['reason']})")
            ctx.log_event("unrecoverable", pen=prm.pen, stroke=stroke, index=index, reason=reason)
            raise ExecutionError(reason)
        progress["recoveries"] += 1
        store_progress(self.bb, prm.pen, progress)
        ctx.log_event("recovery", pen=prm.pen, stroke=stroke, index=index, reason=progress["reason"])
        self.feedback_message = f"recovered ({progress['recoveries']}): resuming at point {progress['index']}"
