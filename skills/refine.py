"""RefineReplan: re-solve the drawing for the corrected in-hand pose and re-plan the transfers."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import py_trees

from drawbot.bt.registry import pen_name, quantity, register_skill
from drawbot.errors import PlanningFailed
from drawbot.geometry import Pose
from drawbot.planning.lean import MAX_LEAN_RAD, LeanCone
from drawbot.planning.refine import refine_and_replan
from drawbot.planning.task_motion import MotionOptions
from skills import keys
from skills.base import Skill, SkillRun, read_table
from skills.grasping import belief_chain, belief_checks


@dataclass(frozen=True)
class RefineReplanParams:
    pen: str = pen_name()
    tip_speed: float = quantity("speed", 0.02, low=0.0005, what="the drawing speed")
    # Where no roll along the normal fits the corrected grasp, the pen may lean this far off it.
    max_lean: float = quantity("angle", MAX_LEAN_RAD, low=0.0, high=np.radians(60.0), what="the pen's lean")


@register_skill("RefineReplan", params=RefineReplanParams)
class RefineReplan(Skill):
    """Take the corrected in-hand pose of ``pen`` and make the drawing motion fit it.

    Reads ``/grasp_choice[pen]``, ``/grasp_candidates[pen]`` (the chosen grasp's verdict and
    the task's key poses) and ``/in_hand[pen]["T_tcp_pen"]`` (from InHandEstimate; the
    assumed grasp when absent). Re-solves every drawing pose's IK seeded from the planned
    solution (refine) and plans the transfers and pen-down / pen-up lines again from the
    current joint positions (replan). Writes ``/refine[pen]`` = {"grasp", "ok", "reason",
    "max_joint_change_rad", "duration_s", "time_s", "motion"}. SUCCESS with a motion;
    FAILURE with the reason (no IK, joint jump or collision at a named pose) so a fallback
    can invalidate the grasp.
    """

    def __init__(self, name: str, params: RefineReplanParams) -> None:
        super().__init__(name, params)
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(keys.GRASP_CHOICE, access=py_trees.common.Access.READ)
        self.bb.register_key(keys.GRASP_CANDIDATES, access=py_trees.common.Access.READ)
        self.bb.register_key(keys.IN_HAND, access=py_trees.common.Access.READ)
        self.bb.register_key(keys.REFINE, access=py_trees.common.Access.WRITE)

    def run(self) -> SkillRun:
        ctx, pen = self.ctx, self.params.pen
        choice = read_table(self.bb, keys.GRASP_CHOICE).get(pen)
        cands = read_table(self.bb, keys.GRASP_CANDIDATES).get(pen)
        if choice is None or cands is None:
            raise PlanningFailed(f"no chosen grasp of pen '{pen}' to refine (run ReasonGrasps and NextGrasp)")
        verdict = cands["verdicts"][choice["grasp"]]
        est = read_table(self.bb, keys.IN_HAND).get(pen)
        pos, quat = (est or choice)["T_tcp_pen"]
        T_tcp_pen = Pose(pos, quat)
        checks = belief_checks(ctx, pen)
        table = read_table(self.bb, keys.REFINE)
        yield
        try:
            with checks.restored():
                motion = refine_and_replan(belief_chain(ctx), checks, cands["problem"], verdict, T_tcp_pen,
                                           ctx.robot.joint_positions(), ctx.limits,
                                           MotionOptions(tip_speed_mps=self.params.tip_speed, seed=ctx.seed),
                                           cone=LeanCone.of_pen(ctx.belief.pen_specs[pen], self.params.max_lean))
        except PlanningFailed as exc:
            table[pen] = {"grasp": verdict.grasp.index, "ok": False, "reason": exc.reason}
            self.bb.set(keys.REFINE, table)
            ctx.log_event("refine_failed", pen=pen, grasp=verdict.grasp.index, reason=exc.reason)
            raise
        table[pen] = {"grasp": verdict.grasp.index, "ok": True, "reason": "",
                      "max_joint_change_rad": motion.max_joint_change_rad, "duration_s": motion.duration_s,
                      "time_s": motion.planning_time_s, "motion": motion}
        self.bb.set(keys.REFINE, table)
        self.feedback_message = (f"'{pen}' grasp {verdict.grasp.index}: refined (max joint change "
                                 f"{motion.max_joint_change_rad:.3f} rad), {len(motion.segments)} segments, "
                                 f"{motion.duration_s:.1f} s of motion")
