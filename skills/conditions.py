"""Conditions: skills that only look (the belief, the blackboard) and answer SUCCESS or FAILURE."""

from __future__ import annotations

from dataclasses import dataclass

from drawbot.bt.registry import pen_name, register_skill
from drawbot.errors import DrawbotError
from skills.base import Skill, SkillRun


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
