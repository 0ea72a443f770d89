"""Conditions: skills that only look (the belief, the blackboard) and answer SUCCESS or FAILURE."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import py_trees

from drawbot.bt.registry import pen_name, quantity, register_skill
from drawbot.errors import DrawbotError
from skills import keys
from skills.base import Skill, SkillRun, set_entry
from skills.progress import BUDGET, LOST, PLANNING, read_progress, store_progress


@dataclass(frozen=True)
class HoldingPenParams:
    pen: str = pen_name("")  # "" : any pen


@register_skill("HoldingPen", params=HoldingPenParams)
class HoldingPen(Skill):
    """SUCCESS when the robot believes it holds ``pen`` (any pen when ``pen`` is empty);
    FAILURE saying what it holds otherwise. A tree puts a pen back only when it is held:
    ``selector: [inverter(HoldingPen), PlacePen]``.
    """

    def run(self) -> SkillRun:
        att = self.ctx.belief.attachment
        want = self.params.pen
        if att is None:
            raise DrawbotError(f"holding no pen{f' (asked about {want!r})' if want else ''}")
        if want and att.pen != want:
            raise DrawbotError(f"holding '{att.pen}', not '{want}'")
        self.feedback_message = f"holding '{att.pen}'"
        return
        yield  # pragma: no cover


@dataclass(frozen=True)
class DrawErrorParams:
    pen: str = pen_name()


@register_skill("ContactError", params=DrawErrorParams)
class ContactError(Skill):
    """SUCCESS when ``pen``'s drawing stopped on a contact error (force, deviation, contact
    far past the surface), which re-estimating the pen in the hand may mend; FAILURE with the
    reason when it stopped because the drawing cannot be planned, or did not stop on an error.
    A drawing loop leaves on any other error: ``selector: [Draw, inverter(ContactError), recover]``.
    """

    def __init__(self, name: str, params: DrawErrorParams) -> None:
        super().__init__(name, params)
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(keys.DRAW_PROGRESS, access=py_trees.common.Access.READ)

    def run(self) -> SkillRun:
        progress = read_progress(self.bb, self.params.pen)
        if progress["done"] or not progress["reason"]:
            raise DrawbotError(f"no drawing error of '{self.params.pen}'")
        if progress.get("kind") == PLANNING:
            raise DrawbotError(f"not a contact error: {progress['reason']}")
        self.feedback_message = f"contact error: {progress['reason']}"
        return
        yield  # pragma: no cover


@register_skill("PickMissed", params=DrawErrorParams)
class PickMissed(Skill):
    """SUCCESS when ``pen``'s last pick failed on what the hand felt (closed on nothing, lost
    while lifting: ``/pick_misses[pen]``) and the rack has not been re-scanned since; FAILURE
    otherwise (a pick that could not be planned, or one already re-scanned for). A pick loop
    re-scans only after a miss: ``selector: [Pick, success_is_failure([PickMissed, RescanPen])]``.
    Its "no" is not a cause: the pick's own failure stays the one InvalidateGrasp names.
    """

    failure_is_cause: ClassVar[bool] = False

    def __init__(self, name: str, params: DrawErrorParams) -> None:
        super().__init__(name, params)
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(keys.PICK_MISSES, access=py_trees.common.Access.READ)

    def run(self) -> SkillRun:
        miss = (self.bb.get(keys.PICK_MISSES) if self.bb.exists(keys.PICK_MISSES) else {}).get(self.params.pen)
        if miss is None or miss["rescanned"]:
            raise DrawbotError(f"no pick of '{self.params.pen}' missed since the last re-scan")
        self.feedback_message = f"missed: {miss['reason']}"
        return
        yield  # pragma: no cover


@register_skill("DrawingDone", params=DrawErrorParams)
class DrawingDone(Skill):
    """SUCCESS when ``pen``'s layer is drawn to its end; FAILURE with the reason it stopped
    (``/draw_progress``) otherwise: after a drawing loop that was left on an error."""

    def __init__(self, name: str, params: DrawErrorParams) -> None:
        super().__init__(name, params)
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(keys.DRAW_PROGRESS, access=py_trees.common.Access.READ)

    def run(self) -> SkillRun:
        progress = read_progress(self.bb, self.params.pen)
        if not progress["done"]:
            raise DrawbotError(progress["reason"] or f"'{self.params.pen}' is not drawn to its end")
        self.feedback_message = f"'{self.params.pen}' drawn"
        return
        yield  # pragma: no cover


@register_skill("GiveUpPen", params=DrawErrorParams)
class GiveUpPen(Skill):
    """Record that ``pen``'s layer is left undrawn (or unfinished) and why, so the tree can go
    on with the next pen: SUCCESS after writing ``/given_up[pen]`` = the reason, and a
    ``pen_given_up`` event. The reason is the pen's last drawing failure (``/draw_progress``),
    else the last failure of a skill working on the pen. The run then fails, naming it.
    FAILURE when the pen is drawn, or nothing failed with it.
    """

    def __init__(self, name: str, params: DrawErrorParams) -> None:
        super().__init__(name, params)
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(keys.DRAW_PROGRESS, access=py_trees.common.Access.READ)
        self.bb.register_key(keys.GIVEN_UP, access=py_trees.common.Access.WRITE)

    def run(self) -> SkillRun:
        pen = self.params.pen
        progress = read_progress(self.bb, pen)
        reason = progress["reason"] if not progress["done"] else ""
        if progress["done"]:
            raise DrawbotError(f"'{pen}' is drawn: nothing to give up")
        if not reason:
            failed = [e for e in self.ctx.events if e["kind"] == "skill_failed" and e.get("pen") == pen
                      and e.get("reason")]
            if not failed:
                raise DrawbotError(f"nothing failed with '{pen}': no reason to give it up")
            reason = f"{failed[-1]['skill']}: {failed[-1]['reason']}"
        set_entry(self.bb, keys.GIVEN_UP, pen, reason)
        self.ctx.log_event("pen_given_up", pen=pen, stroke=progress["stroke"], index=progress["index"],
                           reason=reason)
        self.feedback_message = f"'{pen}' left undrawn from stroke {progress['stroke']}: {reason}"
        return
        yield  # pragma: no cover


@dataclass(frozen=True)
class BudgetParams:
    pen: str = pen_name()
    budget: float = quantity("time", 120.0, low=1.0, what="a pen's sim-time budget")


@register_skill("WithinBudget", params=BudgetParams)
class WithinBudget(Skill):
    """SUCCESS while the sim time spent on ``pen`` (since the first WithinBudget asked about
    it) is within ``budget``; FAILURE once it is spent, recording on ``/draw_progress`` (kind
    "budget") that the pen stops there and why, so its drawing loop, its next grasp and its
    ranked pick all stop and the tree puts it back and goes on: repeated recoveries end at
    the budget, never at the run's sim-time limit. A pen a re-scan found lost (RescanPen:
    kind "lost") fails it at once, with that reason.
    """

    def __init__(self, name: str, params: BudgetParams) -> None:
        super().__init__(name, params)
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(keys.DRAW_PROGRESS, access=py_trees.common.Access.WRITE)
        self.bb.register_key(keys.BUDGET_START, access=py_trees.common.Access.WRITE)

    def run(self) -> SkillRun:
        pen, budget = self.params.pen, self.params.budget
        lost = read_progress(self.bb, pen)
        if lost.get("kind") == LOST:
            raise DrawbotError(lost["reason"])
        now = self.ctx.robot.sim_time
        starts = dict(self.bb.get(keys.BUDGET_START) if self.bb.exists(keys.BUDGET_START) else {})
        start = starts.setdefault(pen, now)
        self.bb.set(keys.BUDGET_START, starts)
        spent = now - start
        if spent <= budget:
            self.feedback_message = f"'{pen}': {spent:.1f} of {budget:g} s sim spent"
            return
        progress = read_progress(self.bb, pen)
        if progress.get("kind") != BUDGET:
            last = f"; last error: {progress['reason']}" if progress["reason"] else ""
            progress.update(kind=BUDGET, reason=f"the budget of {budget:g} s sim for '{pen}' is spent "
                                                f"({spent:.1f} s, {progress['recoveries']} recoveries){last}")
            store_progress(self.bb, pen, progress)
            self.ctx.log_event("budget_spent", pen=pen, spent_s=round(spent, 1), reason=progress["reason"])
        raise DrawbotError(progress["reason"])
        yield  # pragma: no cover
