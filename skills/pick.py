"""Pick: take a pen out of the rack with a grasp from the grasp set."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import py_trees

from drawbot.bt.registry import pen_name, quantity, register_skill
from drawbot.errors import ExecutionError, PlanningFailed
from drawbot.geometry import Pose
from drawbot.grasping.grasp import Grasp, rank_grasps_for_pick, small_grasp_set
from drawbot.grasping.store import grasp_opening_m, pen_grasps
from drawbot.trajectory.moves import PlannedMotion
from skills import keys
from skills.base import Skill, SkillRun, read_table, set_entry
from skills.execution import follow, hold, wait_gripper
from skills.planning import ik_checked, joint_motion, line_motion

WIDTH_TOLERANCE = 0.004  # [m] finger gap vs the barrel diameter that still counts as holding it
WRIST_READINGS = 24  # wrist readings averaged before closing and after the lift
#: After the lift the wrist must carry at least this share of the pen's weight more than before
#: the close (15 g: 0.15 N; 24 readings of a 0.05 N sensor average to 0.01 N).
FELT_WEIGHT_SHARE = 0.5
GRAVITY_MPS2 = 9.81


@dataclass(frozen=True)
class PickParams:
    pen: str = pen_name()
    grasp: int = -1  # index into the small grasp set; -1: the chosen grasp, else the best feasible
    use_choice: bool = True  # take /grasp_choice[pen] (NextGrasp) when there is one
    approach: float = quantity("length", 0.08)
    lift: float = quantity("length", 0.10)
    clearance: float = quantity("length", 0.008)  # per side, when opening before the approach
    max_grasps: int = 12


@dataclass(frozen=True)
class PickPlan:
    grasp: Grasp
    transfer: PlannedMotion
    approach: PlannedMotion
    lift: PlannedMotion


@register_skill("Pick", params=PickParams)
class Pick(Skill):
    """Pick ``pen`` from where the belief has it: transfer to a pre-grasp, approach along
    the TCP axis, close with a force limit, lift.

    Reads the belief's pen estimate and ``/grasp_choice[pen]`` (the grasp NextGrasp chose
    from the annotated set; without one, the best feasible grasp of a small set). Writes
    ``/held_pen`` and ``/grasps[pen]`` (the grasp index, the assumed T_tcp_pen and ``felt_n``,
    the force [N] the wrist gained in the lift) and attaches the pen in the belief at the
    assumed grasp. RUNNING while moving; FAILURE when no grasp of the set is feasible (the reason
    for each rejected grasp is logged as an event), or when the hand feels the pick fail: the
    fingers close on nothing (they open again and the hand backs out to the pre-grasp), or the
    pen is lost during the lift (the fingers close past the barrel, or the wrist does not carry
    the pen's weight). A felt failure is counted on ``/pick_misses[pen]`` (reason, count, sim
    time, rescanned false): a re-scan of the rack (RescanPen) may mend it, a planning failure not.
    """

    def __init__(self, name: str, params: PickParams) -> None:
        super().__init__(name, params)
        self.bb = self.attach_blackboard_client(name=name)
        for key in (keys.HELD_PEN, keys.GRASPS, keys.CURRENT_PEN, keys.PICK_MISSES):
            self.bb.register_key(key, access=py_trees.common.Access.WRITE)
        self.bb.register_key(keys.GRASP_CHOICE, access=py_trees.common.Access.READ)
        self.bb.register_key(keys.GRASP_CANDIDATES, access=py_trees.common.Access.READ)

    def plan(self) -> PickPlan:
        ctx, prm = self.ctx, self.params
        belief = ctx.belief
        if prm.pen not in belief.pens:
            raise PlanningFailed(f"unknown pen '{prm.pen}' (known: {', '.join(belief.pens)})")
        spec = belief.pen_specs[prm.pen]
        T_world_pen = belief.pen_estimates[prm.pen]
        grasps = small_grasp_set(spec)
        choice = read_table(self.bb, keys.GRASP_CHOICE).get(prm.pen) if prm.use_choice else None
        seeds: dict[str, np.ndarray] = {}
        if prm.grasp < 0 and choice is not None:
            candidates = [pen_grasps(spec)[int(choice["grasp"])]]
            # The reasoner's solutions for this grasp keep the pick on the branch it checked.
            cands = read_table(self.bb, keys.GRASP_CANDIDATES).get(prm.pen) or {}
            verdict = cands.get("verdicts", {}).get(int(choice["grasp"]))
            seeds = dict(getattr(verdict, "q", {}) or {})
        elif prm.grasp >= 0:
            if prm.grasp >= len(grasps):
                raise PlanningFailed(f"grasp {prm.grasp} does not exist (the set has {len(grasps)})")
            candidates = [grasps[prm.grasp]]
        else:
            candidates = rank_grasps_for_pick(grasps, T_world_pen)[: prm.max_grasps]
        q0 = ctx.robot.joint_positions()
        belief.set_gripper(spec.barrel_radius + prm.clearance)
        reasons: list[str] = []
        for g in candidates:
            try:
                return self._plan_grasp(g, T_world_pen, q0, seeds.get("pre-pick"))
            except PlanningFailed as exc:
                reasons.append(f"{g.describe()}: {exc.reason}")
                ctx.log_event("grasp_rejected", pen=prm.pen, grasp=g.index, reason=exc.reason)
        raise PlanningFailed(f"no feasible grasp of pen '{prm.pen}' among {len(candidates)}: "
                             + "; ".join(reasons[:3]))

    def _plan_grasp(self, g: Grasp, T_world_pen: Pose, q0: np.ndarray, seed_pre: np.ndarray | None = None
                    ) -> PickPlan:
        ctx, prm = self.ctx, self.params
        T_grasp = T_world_pen @ g.T_pen_tcp
        T_pre = T_grasp @ Pose((0.0, 0.0, -prm.approach))
        T_lift = Pose(T_grasp.position + (0.0, 0.0, prm.lift), T_grasp.quaternion)
        q_pre = ik_checked(ctx, T_pre, q0 if seed_pre is None else seed_pre, "pre-grasp")
        transfer = joint_motion(ctx, q0, q_pre)
        approach = line_motion(ctx, q_pre, T_grasp, ignore_pens=(prm.pen,))
        # The fingers must close on the barrel alone, not on the rack or a neighbour.
        belief = ctx.belief
        spec = belief.pen_specs[prm.pen]
        belief.set_gripper(spec.barrel_radius)
        closed_hits = belief.collisions(approach.q_goal, ignore_pens=(prm.pen,))
        belief.set_gripper(spec.barrel_radius + prm.clearance)
        if closed_hits:
            raise PlanningFailed(f"closing the fingers would touch more than the pen ({closed_hits[0]})")
        lift = line_motion(ctx, approach.q_goal, T_lift, ignore_pens=(prm.pen,))
        return PickPlan(g, transfer, approach, lift)

    def run(self) -> SkillRun:
        ctx, prm = self.ctx, self.params
        if ctx.belief.attachment is not None:
            raise ExecutionError(f"cannot pick '{prm.pen}': already holding '{ctx.belief.attachment.pen}'")
        self.bb.set(keys.CURRENT_PEN, prm.pen)
        plan = self.plan()
        g = plan.grasp
        ctx.log_event("grasp_chosen", pen=prm.pen, grasp=g.index, describe=g.describe())
        spec = ctx.belief.pen_specs[prm.pen]
        self.feedback_message = f"{g.describe()}: transfer"
        ctx.robot.gripper_open(2 * (spec.barrel_radius + prm.clearance))
        yield from follow(ctx, plan.transfer.trajectory, "transfer to pre-grasp")
        yield from wait_gripper(ctx)
        self.feedback_message = f"{g.describe()}: approach"
        yield from follow(ctx, plan.approach.trajectory, "approach")
        self.feedback_message = f"{g.describe()}: closing"
        tare = self._wrist_force()
        ctx.robot.gripper_close()
        yield from wait_gripper(ctx)
        width = ctx.robot.gripper_width()
        diameter = 2 * grasp_opening_m(spec, g)
        if width < diameter - WIDTH_TOLERANCE:
            miss = self._missed(f"gripper closed on nothing (width {width * 1e3:.1f} mm, the barrel is "
                                f"{diameter * 1e3:.0f} mm) picking '{prm.pen}'")
            yield from self._back_out(plan)
            raise miss
        if width > diameter + WIDTH_TOLERANCE:
            ctx.robot.gripper_open(2 * (spec.barrel_radius + prm.clearance))
            yield from wait_gripper(ctx)
            raise ExecutionError(f"fingers blocked at {width * 1e3:.1f} mm (the barrel is {diameter * 1e3:.0f} mm) "
                                 f"picking '{prm.pen}'")
        T_tcp_pen = g.T_pen_tcp.inverse()
        ctx.belief.set_gripper(width / 2)
        ctx.belief.set_q(plan.approach.q_goal)
        ctx.belief.attach(prm.pen, T_tcp_pen)
        self.feedback_message = f"{g.describe()}: lift"
        yield from follow(ctx, plan.lift.trajectory, "lift")
        yield from hold(ctx, 0.1)
        ctx.belief.set_q(plan.lift.q_goal)
        width = ctx.robot.gripper_width()
        felt = float(np.linalg.norm(self._wrist_force() - tare))
        weight = spec.mass * GRAVITY_MPS2
        lost = (f"the fingers closed to {width * 1e3:.1f} mm" if width < diameter - WIDTH_TOLERANCE else
                f"the wrist carries {felt:.2f} N more, the pen weighs {weight:.2f} N"
                if felt < FELT_WEIGHT_SHARE * weight else "")
        if lost:
            ctx.belief.detach()
            ctx.robot.gripper_open(2 * (spec.barrel_radius + prm.clearance))
            yield from wait_gripper(ctx)
            raise self._missed(f"pen '{prm.pen}' lost while lifting ({lost})")
        set_entry(self.bb, keys.GRASPS, prm.pen,
                  {"grasp": g.index, "describe": g.describe(), "felt_n": round(felt, 3),
                   "T_tcp_pen": [T_tcp_pen.position.tolist(), T_tcp_pen.quaternion.tolist()]})
        self.bb.set(keys.HELD_PEN, prm.pen)
        self.feedback_message = f"holding '{prm.pen}' with {g.describe()}"

    def _wrist_force(self) -> np.ndarray:
        """The wrist force (3,) [N, hand-joint frame], averaged over WRIST_READINGS readings."""
        return np.mean([self.ctx.robot.wrist_wrench()[:3] for _ in range(WRIST_READINGS)], axis=0)

    def _back_out(self, plan: PickPlan) -> SkillRun:
        """Open the fingers and back the hand out along the approach to the pre-grasp (as far as
        it goes: a back-out that cannot be planned or is blocked is logged, not raised)."""
        ctx, spec = self.ctx, self.ctx.belief.pen_specs[self.params.pen]
        ctx.robot.gripper_open(2 * (spec.barrel_radius + self.params.clearance))
        yield from wait_gripper(ctx)
        T_pre = ctx.belief.fk(plan.transfer.q_goal)
        try:
            back = line_motion(ctx, ctx.robot.joint_positions(), T_pre, ignore_pens=(self.params.pen,))
            yield from follow(ctx, back.trajectory, "back out")
        except (PlanningFailed, ExecutionError) as exc:  # the miss stays the cause; the tree moves on
            ctx.log_event("back_out_failed", pen=self.params.pen, reason=str(exc))
            return
        ctx.belief.set_q(back.q_goal)

    def _missed(self, reason: str) -> ExecutionError:
        """A pick the hand felt fail, counted on ``/pick_misses[pen]``."""
        pen = self.params.pen
        count = int((read_table(self.bb, keys.PICK_MISSES).get(pen) or {}).get("count", 0)) + 1
        set_entry(self.bb, keys.PICK_MISSES, pen,
                  {"reason": reason, "count": count, "sim_time": round(self.ctx.robot.sim_time, 3),
                   "rescanned": False})
        self.ctx.log_event("pick_missed", pen=pen, reason=reason, count=count)
        return ExecutionError(reason)
