"""ReasonGrasps, NextGrasp, InvalidateGrasp: the paper's loop over common grasps."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import py_trees

from drawbot.bt.registry import pen_name, quantity, register_skill
from drawbot.errors import PlanningFailed
from drawbot.grasping.reasoning import (
    GraspReasoner,
    ReasoningOptions,
    ReasoningProblem,
    ReasoningResult,
    search_order,
)
from drawbot.grasping.store import pen_grasps
from drawbot.planning.keyposes import INSPECTION_CENTRE_M, inspection_pen_poses
from drawbot.planning.penposes import PenPoseSequence
from skills import keys
from skills.base import Skill, SkillRun, read_table
from skills.context import SkillContext


def grasp_problem(ctx: SkillContext, pen: str, strokes: tuple[PenPoseSequence, ...],
                  centre_m: tuple[float, float, float] = INSPECTION_CENTRE_M) -> ReasoningProblem:
    """The key poses of ``pen``'s task in the belief: where it stands, where it is shown, what it draws."""
    belief = ctx.belief
    if pen not in belief.pens:
        raise PlanningFailed(f"unknown pen '{pen}' (known: {', '.join(belief.pens)})")
    spec = belief.pen_specs[pen]
    return ReasoningProblem(belief.pen_estimates[pen], inspection_pen_poses(centre_m, pen_length_m=spec.length),
                            strokes, np.asarray(ctx.robot.joint_positions(), dtype=float))


def belief_checks(ctx: SkillContext, pen: str) -> Any:
    """The belief's collision callables for ``pen`` (fingers open 8 mm clear of the barrel)."""
    from sim.scene_checks import BeliefChecks

    spec = ctx.belief.pen_specs[pen]
    return BeliefChecks(ctx.belief, pen, spec.barrel_radius + 0.008, spec.barrel_radius)


def belief_chain(ctx: SkillContext) -> Any:
    from sim.panda import panda_chain

    return panda_chain(ctx.belief.panda)


COM_NEAR_M = 0.03  # grasps within this of the pen's centre of mass (along its axis) are tried first


@dataclass(frozen=True)
class ReasonGraspsParams:
    reads_drawing: ClassVar[bool] = True  # works on /drawing[pen]: MapStrokes must give the pen a layer
    pen: str = pen_name()
    stop_after: int = 0  # stop reasoning once this many common grasps are known (0: reason all)
    centre: tuple[float, float, float] = quantity("length", INSPECTION_CENTRE_M)


@register_skill("ReasonGrasps", params=ReasonGraspsParams)
class ReasonGrasps(Skill):
    """Reason which annotated grasps of ``pen`` are common to the pick, an inspection pose and
    every drawing pose (IK, collisions, joint continuity; belief world).

    Reads ``/drawing[pen]`` (its strokes' pen poses). Writes ``/grasp_candidates[pen]`` =
    {"common": [grasp indices, in trial order], "rejected": {index: reason}, "verdicts":
    {index: GraspVerdict}, "n_grasps", "time_s", "problem"}. RUNNING between chunks of grasps;
    SUCCESS with at least one common grasp; FAILURE with the reason the closest grasp failed
    ("no grasp reaches drawing pose 43: nearest miss 31 mm") otherwise, or when ``pen`` has no
    drawing.
    """

    def __init__(self, name: str, params: ReasonGraspsParams) -> None:
        super().__init__(name, params)
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(keys.DRAWING, access=py_trees.common.Access.READ)
        self.bb.register_key(keys.GRASP_CANDIDATES, access=py_trees.common.Access.WRITE)

    def run(self) -> SkillRun:
        ctx, prm = self.ctx, self.params
        plans = self.bb.get(keys.DRAWING) if self.bb.exists(keys.DRAWING) else None
        if not plans or prm.pen not in plans:
            raise PlanningFailed(f"no drawing for pen '{prm.pen}' on the blackboard (run MapStrokes first)")
        strokes = tuple(s.poses for s in plans[prm.pen].strokes)
        problem = grasp_problem(ctx, prm.pen, strokes, prm.centre)
        grasps = search_order(pen_grasps(ctx.belief.pen_specs[prm.pen]), problem)
        if not grasps:
            raise PlanningFailed("no grasps to reason about: the grasp set is empty")
        checks = belief_checks(ctx, prm.pen)
        reasoner = GraspReasoner(belief_chain(ctx), checks, ReasoningOptions(seed=ctx.seed))
        verdicts = []
        it = reasoner.iter_verdicts(problem, grasps)
        while True:
            with checks.restored():  # the belief is back as it was between ticks
                try:
                    v = next(it)
                except StopIteration:
                    break
            verdicts.append(v)
            self.feedback_message = f"reasoned {len(verdicts)} of {len(grasps)} grasps"
            if len(verdicts) % reasoner.opt.chunk_size == 0:
                if prm.stop_after and sum(x.common for x in verdicts) >= prm.stop_after:
                    break
                yield
        result = ReasoningResult(tuple(verdicts), len(grasps), verdicts[-1].t_s if verdicts else 0.0)
        for v in result.rejected:
            ctx.log_event("grasp_rejected", pen=prm.pen, grasp=v.grasp.index, reason=v.reason)
        # Try the common grasps that hold the pen near its centre of mass first: a grasp at the
        # pen's end levers its weight and the drawing force into the grip, which then slips
        # in fast moves. Within each group the reasoning order stays.
        from sim.bodies import pen_inertial_frame

        com_h = float(pen_inertial_frame(ctx.belief.pen_specs[prm.pen])[0].position[2])
        common = sorted(result.common, key=lambda v: abs(v.grasp.height_m - com_h) > COM_NEAR_M)
        table = read_table(self.bb, keys.GRASP_CANDIDATES)
        table[prm.pen] = {"common": [v.grasp.index for v in common],
                          "rejected": {v.grasp.index: v.reason for v in result.rejected},
                          "verdicts": {v.grasp.index: v for v in verdicts}, "n_grasps": len(grasps),
                          "time_s": result.time_s, "problem": problem}
        self.bb.set(keys.GRASP_CANDIDATES, table)
        if not result.common:
            raise PlanningFailed(result.failure_summary())
        self.feedback_message = (f"'{prm.pen}': {len(result.common)} common grasps of {len(verdicts)} "
                                 f"reasoned in {result.time_s:.2f} s")


@dataclass(frozen=True)
class GraspParams:
    pen: str = pen_name()


@register_skill("NextGrasp", params=GraspParams)
class NextGrasp(Skill):
    """Choose the first common grasp of ``pen`` not yet invalidated.

    Reads ``/grasp_candidates[pen]`` and ``/invalid_grasps[pen]``. Writes
    ``/grasp_choice[pen]`` = {"grasp", "describe", "T_tcp_pen"}. SUCCESS when one is left;
    FAILURE naming why every common grasp was invalidated, or when no reasoning ran.
    """

    def __init__(self, name: str, params: GraspParams) -> None:
        super().__init__(name, params)
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(keys.GRASP_CANDIDATES, access=py_trees.common.Access.READ)
        self.bb.register_key(keys.INVALID_GRASPS, access=py_trees.common.Access.READ)
        self.bb.register_key(keys.GRASP_CHOICE, access=py_trees.common.Access.WRITE)

    def run(self) -> SkillRun:
        pen = self.params.pen
        cands = read_table(self.bb, keys.GRASP_CANDIDATES).get(pen)
        if cands is None:
            raise PlanningFailed(f"no grasp candidates for pen '{pen}' (run ReasonGrasps first)")
        invalid = read_table(self.bb, keys.INVALID_GRASPS).get(pen, {})
        left = [i for i in cands["common"] if i not in invalid]
        if not left:
            why = "; ".join(f"grasp {i}: {r}" for i, r in list(invalid.items())[:3])
            raise PlanningFailed(f"all {len(cands['common'])} common grasps of pen '{pen}' were invalidated"
                                 + (f" ({why})" if why else ""))
        g = cands["verdicts"][left[0]].grasp
        T = g.T_pen_tcp.inverse()
        choice = read_table(self.bb, keys.GRASP_CHOICE)
        choice[pen] = {"grasp": g.index, "describe": g.describe(),
                       "T_tcp_pen": [T.position.tolist(), T.quaternion.tolist()]}
        self.bb.set(keys.GRASP_CHOICE, choice)
        self.ctx.log_event("grasp_next", pen=pen, grasp=g.index, describe=g.describe(), left=len(left) - 1)
        self.feedback_message = f"'{pen}': {g.describe()} ({len(left) - 1} more left)"
        return
        yield  # pragma: no cover


@dataclass(frozen=True)
class InvalidateGraspParams:
    pen: str = pen_name()
    reason: str = ""  # default: the last RefineReplan failure for this pen, if any


@register_skill("InvalidateGrasp", params=InvalidateGraspParams)
class InvalidateGrasp(Skill):
    """Mark the chosen grasp of ``pen`` invalid so the next NextGrasp skips it.

    Reads ``/grasp_choice[pen]`` and ``/refine[pen]``; the reason is the refine failure of
    this grasp, else the last skill that failed with ``pen`` since the grasp was chosen. Writes
    ``/invalid_grasps[pen][index]`` = reason and clears ``/grasp_choice[pen]``. SUCCESS;
    FAILURE when no grasp is chosen.
    """

    def __init__(self, name: str, params: InvalidateGraspParams) -> None:
        super().__init__(name, params)
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(keys.GRASP_CHOICE, access=py_trees.common.Access.WRITE)
        self.bb.register_key(keys.INVALID_GRASPS, access=py_trees.common.Access.WRITE)
        self.bb.register_key(keys.REFINE, access=py_trees.common.Access.READ)

    def _last_failure(self, pen: str, grasp: int) -> str:
        """The last skill failure with ``pen`` since ``grasp`` was chosen, as "skill: reason"."""
        events = self.ctx.events
        since = max((i for i, e in enumerate(events) if e["kind"] == "grasp_next" and e.get("pen") == pen
                     and e.get("grasp") == grasp), default=-1)
        fails = [e for e in events[since + 1:] if e["kind"] == "skill_failed" and e.get("pen") == pen]
        return f"{fails[-1]['skill']}: {fails[-1]['reason']}" if fails else ""

    def run(self) -> SkillRun:
        pen = self.params.pen
        choice = read_table(self.bb, keys.GRASP_CHOICE)
        if pen not in choice:
            raise PlanningFailed(f"no grasp of pen '{pen}' is chosen, nothing to invalidate")
        index = int(choice.pop(pen)["grasp"])
        refine = read_table(self.bb, keys.REFINE).get(pen, {})
        if refine.get("grasp") == index and not refine.get("ok", True):
            why = refine.get("reason", "")
        else:
            why = self._last_failure(pen, index)
        reason = self.params.reason or why or "the attempt with it failed (see the run log)"
        invalid = read_table(self.bb, keys.INVALID_GRASPS)
        invalid[pen] = {**invalid.get(pen, {}), index: reason}
        self.bb.set(keys.INVALID_GRASPS, invalid)
        self.bb.set(keys.GRASP_CHOICE, choice)
        self.ctx.log_event("grasp_invalidated", pen=pen, grasp=index, reason=reason)
        self.feedback_message = f"'{pen}': grasp {index} invalidated: {reason}"
        return
        yield  # pragma: no cover
