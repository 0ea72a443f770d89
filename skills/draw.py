"""DrawWithImpedance: drawing a pen's strokes under force control.

Hybrid trajectory following (the paper's section V.C.2), by the phase machine of
:mod:`drawbot.control.drawing`, stepped once per control step: the tip follows the
stroke in the surface's tangent plane under position control, while an admittance
loop along the surface normal drives the wrist-measured contact force to its
target. Force loss, excess force or a deviation beyond the threshold stop the stroke
with the index reached, and the tree's recovery branch (:mod:`skills.recover`) lifts
the pen so drawing resumes at the next point — never from the stroke's start.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Generator
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import py_trees

from drawbot.bt.registry import pen_name, quantity, register_skill
from drawbot.control.drawing import DrawingController, Wrist
from drawbot.control.drawing_config import DrawingConfig
from drawbot.control.events import (
    ContactEnded,
    EdgeAhead,
    Event,
    Failed,
    Measurement,
    ProbeFailed,
    Relocating,
    SampleDue,
    TargetAway,
    Touched,
)
from drawbot.control.touch import TouchConfig, TouchEstimate
from drawbot.drawing import LayerPlan, StrokePlan
from drawbot.errors import ExecutionError, PlanningFailed
from drawbot.geometry.track import PoseTrack
from drawbot.planning.lean import MAX_LEAN_RAD
from skills import keys
from skills.base import Skill, SkillRun
from skills.draw_poses import above_first, off_drawing_probes, probe_list, stroke_poses
from skills.execution import follow, hold
from skills.planning import ik_checked, joint_motion
from skills.progress import (
    PLANNING,
    grip_key,
    grip_measured,
    lift_along_axis,
    read_progress,
    store_progress,
)

log = logging.getLogger(__name__)

CONTROL = DrawingConfig()  # the controller's defaults, the skill's too
TARE_READINGS = 24  # wrist readings averaged for the tare above the first point
TARE_HOLD_S = 0.15  # still above the first point before taring
PROBE_SPARES = 2  # probe points beyond probe_points, for those the pen cannot be brought above
MIN_SPEED_MPS = 0.0005  # slower than 0.5 mm/s a stroke is not drawing (the bunny draws at 5 mm/s)
MIN_FORCE_N = 0.1  # under 0.1 N the pen does not press (the trees draw at 1-3 N)


@dataclass(frozen=True)
class DrawParams:
    """The skill's parameters; what they do is :class:`drawbot.control.drawing_config.DrawingConfig`'s."""

    reads_drawing: ClassVar[bool] = True  # works on /drawing[pen]: MapStrokes must give the pen a layer
    pen: str = pen_name()
    # Tip speed along the stroke; target contact force along the normal (leaning too); both > 0.
    speed: float = quantity("speed", CONTROL.speed_mps, low=MIN_SPEED_MPS, what="the drawing speed")
    force: float = quantity("force", CONTROL.force_n, low=MIN_FORCE_N, what="the drawing force")
    band: float = quantity("force", CONTROL.band_n)  # ± band counted as "in band"
    gain: float = CONTROL.gain  # admittance gain [m/(N s)]
    approach: float = quantity("length", CONTROL.approach_m)  # approach starts this far above the surface
    approach_speed: float = quantity("speed", CONTROL.approach_speed_mps, low=MIN_SPEED_MPS, what="the approach speed")
    lift_speed: float = quantity("speed", CONTROL.lift_speed_mps, low=MIN_SPEED_MPS, what="the lift speed")
    impedance: bool = CONTROL.impedance  # False: pure position control onto the believed surface
    detect_errors: bool = CONTROL.detect_errors
    max_deviation: float = quantity("length", CONTROL.max_deviation_m)  # commanded vs measured tip, tangential
    max_turn_rate: float = quantity("angle", CONTROL.max_turn_rate_rad_s)  # pen rotation per second [rad/s]
    max_force: float = quantity("force", CONTROL.max_force_n)
    loss_time: float = quantity("time", CONTROL.loss_time_s)  # force below a quarter of the target this long = lost
    control_every: int = CONTROL.control_every  # plant steps per control step
    use_refined: bool = True  # follow RefineReplan's rolls for the chosen grasp when there are some
    # Where no roll along the normal works, the pen's axis may lean up to this far from it.
    max_lean: float = quantity("angle", MAX_LEAN_RAD, low=0.0, high=np.radians(60.0), what="the pen's lean")
    max_contact_depth: float = quantity("length", CONTROL.max_contact_depth_m)  # contact further: pen moved
    # Sharp edges: lifted by edge_clearance, swung round in the air, set down edge_landing beyond
    # after edge_settle still in the air (lift_at_edges false: rotated about the tip in contact).
    lift_at_edges: bool = CONTROL.lift_at_edges
    edge_turn: float = quantity("angle", CONTROL.edge_turn_rad)
    edge_span: float = quantity("length", CONTROL.edge_span_m)
    edge_clearance: float = quantity("length", CONTROL.edge_clearance_m)
    edge_landing: float = quantity("length", CONTROL.edge_landing_m)
    edge_settle: float = quantity("time", CONTROL.edge_settle_s)
    # Touch localization (drawbot.control.touch): the target's offset estimated from the contacts
    # shifts the rest of the drawing (this pen's and the next pens'), so it lands where it was
    # planned on the object.
    localize: bool = True  # needs impedance: position control does not find the surface
    localize_rate: float = quantity("speed", CONTROL.localize_rate_mps)
    relocate_above: float = quantity("length", CONTROL.relocate_above_m)
    # Before the first stroke on a target nothing has touched yet, the pen touches it (holding
    # probe_dwell at the target force) at up to probe_points points of the drawing whose normals
    # differ most from the first point's (by probe_min_angle), then where readings add most.
    probe_points: int = 2
    probe_min_angle: float = quantity("angle", np.radians(8.0))
    probe_dwell: float = quantity("time", CONTROL.probe_dwell_s)
    # At a stop (a stroke's end, an edge) the pen stays down until the tip is within end_tolerance
    # of it across the surface (at most end_catch_up), then lifts.
    end_tolerance: float = quantity("length", CONTROL.end_tolerance_m)
    end_catch_up: float = quantity("time", CONTROL.end_catch_up_s)

    def control(self) -> DrawingConfig:
        """The controller's parameters (each named here without its unit suffix)."""
        return DrawingConfig.from_unitless(self)


@register_skill("DrawWithImpedance", params=DrawParams)
class DrawWithImpedance(Skill):
    """Draw the held pen's strokes from ``/drawing`` under admittance control.

    Reads ``/drawing`` (the pen's LayerPlan), ``/draw_progress`` (where to resume),
    ``/touch`` (the target's offset found by touch so far) and ``/refine[pen]`` with
    ``/grasp_choice[pen]`` (the refined rolls and joint path of the chosen grasp; without
    them, the roll with the most joint-limit margin is chosen per stroke, and where no roll
    works along the normal the pen leans off it, up to ``max_lean``: :mod:`skills.draw_poses`,
    logged per stroke as a ``stroke_lean`` event) and ``/in_hand`` (whether the grip was
    measured: then a first contact far past the belief that touch can explain is the target's,
    a ``target_away`` event, not the pen moved in the hand); writes
    ``/draw_progress`` (stroke, index, done, reason, kind) and ``/touch``. RUNNING while
    drawing; SUCCESS when every stroke is drawn; FAILURE with the reason and the index
    reached on force loss, excess force, TCP deviation or a force never reached — the index
    already points past the failed point, so a retry resumes there.
    """

    def __init__(self, name: str, params: DrawParams) -> None:
        super().__init__(name, params)
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(keys.DRAWING, access=py_trees.common.Access.READ)
        self.bb.register_key(keys.DRAW_PROGRESS, access=py_trees.common.Access.WRITE)
        self.bb.register_key(keys.TOUCH, access=py_trees.common.Access.WRITE)
        for key in (keys.REFINE, keys.GRASP_CHOICE, keys.IN_HAND):
            self.bb.register_key(key, access=py_trees.common.Access.READ)
        self._touch: TouchEstimate | None = None
        self._loop_start = (0.0, 0.0)  # sim time and wall time [s] at the start of a stroke's control loop
        self._probing = False

    def run(self) -> SkillRun:
        ctx, prm = self.ctx, self.params
        att = ctx.belief.attachment
        if att is None or att.pen != prm.pen:
            raise ExecutionError(f"cannot draw with '{prm.pen}': it is not in the hand")
        plans = self.bb.get(keys.DRAWING) if self.bb.exists(keys.DRAWING) else None
        if not plans or prm.pen not in plans:
            raise PlanningFailed(f"nothing to draw for pen '{prm.pen}' (no MapStrokes result)")
        plan: LayerPlan = plans[prm.pen]
        progress = read_progress(self.bb, prm.pen)
        if progress["done"]:
            self.feedback_message = "already drawn"
            return
        if progress.get("kind") == PLANNING and progress.get("grip") == grip_key(self.ctx):
            raise PlanningFailed(progress["reason"])  # the same grip, the same verdict: not re-planned
        progress.update(reason="", kind="")
        store_progress(self.bb, prm.pen, progress)
        self._touch, self._probing = None, False
        if prm.localize and prm.impedance:
            data = self.bb.get(keys.TOUCH) if self.bb.exists(keys.TOUCH) else None
            self._touch = TouchEstimate.from_dict(data, TouchConfig())
        if self._touch is not None and self._touch.readings == 0 and prm.probe_points > 0:
            yield from self._probe(plan, progress, self._touch)
        for si in range(progress["stroke"], len(plan.strokes)):
            start = progress["index"] if si == progress["stroke"] else 0
            stroke = plan.strokes[si]
            if start < len(stroke.poses) - 1:
                try:
                    yield from self._draw_stroke(si, stroke, start, progress)
                except PlanningFailed as exc:
                    raise self._unplannable(progress, si, start, exc) from exc
            progress.update(stroke=si + 1, index=0)
            store_progress(self.bb, prm.pen, progress)
        progress.update(done=True, reason="")
        store_progress(self.bb, prm.pen, progress)
        self.feedback_message = f"'{prm.pen}': {len(plan.strokes)} strokes drawn"

    def _unplannable(self, progress: dict[str, Any], si: int, start: int, exc: PlanningFailed) -> PlanningFailed:
        """Record a drawing unplannable with this grip (``kind`` planning): not a contact error."""
        pen, reason = self.params.pen, f"pen '{self.params.pen}' cannot draw stroke {si} from point {start}: {exc.reason}"
        progress.update(reason=reason, kind=PLANNING, grip=grip_key(self.ctx), stroke=si, index=start)
        store_progress(self.bb, pen, progress)
        self.ctx.log_event("unplannable", pen=pen, stroke=si, index=start, reason=exc.reason)
        return PlanningFailed(reason)

    def _probe(self, plan: LayerPlan, progress: dict[str, Any], touch: TouchEstimate) -> SkillRun:
        """Touch the target (progress kept as it was) at up to ``probe_points`` of the drawing's
        points (one the pen cannot be brought above gives way to the next, PROBE_SPARES of them),
        then, with the grip measured, near it where a reading adds most (:mod:`skills.draw_poses`).
        A probe far past the belief with the grip measured reads the target's offset (the
        controller's TargetAway); without, it is no verdict on the pen: a probe point may lie on
        another face, across an edge, where the belief's surface is known less well. Any failure
        lifts the pen and drawing goes on without more probes; its first contact is then judged
        where drawing starts (far past the belief: the pen has moved in the hand)."""
        prm, kept = self.params, dict(progress)
        todo = probe_list(self.ctx, plan.strokes, progress["stroke"], progress["index"],
                          prm.probe_points + PROBE_SPARES, prm.probe_min_angle)
        going = yield from self._touch_each(todo, prm.probe_points, progress, kept)
        more = off_drawing_probes(self.ctx, self.bb, prm, plan.strokes, kept["stroke"], kept["index"],
                                  touch) if going and grip_measured(self.ctx, self.bb) else []
        yield from self._touch_each(more, len(more), progress, kept)
        if todo or more:
            self._store_touch(kept["stroke"], "probe")

    def _touch_each(self, todo: list[tuple[int, StrokePlan, int]], count: int, progress: dict[str, Any],
                    kept: dict[str, Any]) -> Generator[None, None, bool]:
        """Probe (stroke number, stroke, point) in turn until ``count`` are touched, ``progress``
        put back to ``kept`` after a failure (:meth:`_probe`); False after one that ends probing."""
        prm, touched = self.params, 0
        for si, stroke, k in todo:
            if touched >= count:
                break
            self.feedback_message = f"touching the target at stroke {si} point {k} to find it"
            self._probing = True
            try:
                yield from self._draw_stroke(si, stroke, k, progress, probe=True)
                touched += 1
            except (PlanningFailed, ExecutionError) as exc:  # not planned: the next; failed: no more
                progress.clear()
                progress.update(kept)
                self.ctx.log_event("probe_failed", pen=prm.pen, stroke=si, index=k, reason=str(exc))
                if isinstance(exc, ExecutionError):
                    store_progress(self.bb, prm.pen, progress)
                    self._probing = False
                    yield from lift_along_axis(self.ctx, prm.pen, prm.approach)
                    return False
            self._probing = False
        return True

    def _draw_stroke(self, si: int, stroke: StrokePlan, start: int, progress: dict[str, Any],
                     probe: bool = False) -> SkillRun:
        """Transfer above point ``start`` of stroke ``si``, tare the wrist, then the control loop."""
        ctx, prm = self.ctx, self.params
        robot, belief = ctx.robot, ctx.belief
        T_pen_tcp = belief.attachment.T_tcp_pen.inverse()  # type: ignore[union-attr]
        poses = stroke_poses(ctx, self.bb, prm, si, stroke, start, T_pen_tcp, log_lean=not probe)
        track = PoseTrack(poses.T_world_pen)
        shift = np.zeros(3) if self._touch is None else self._touch.offset  # the target's offset so far
        T_pre = above_first(track.start, shift, prm.approach, T_pen_tcp)
        q_now = robot.joint_positions()
        q_pre = ik_checked(ctx, T_pre, poses.q_first, f"above stroke {si} point {start}")
        self.feedback_message = f"stroke {si}: transfer to point {start}"
        yield from follow(ctx, joint_motion(ctx, q_now, q_pre).trajectory, "transfer to the stroke")
        yield from hold(ctx, TARE_HOLD_S)
        tare = np.mean([robot.wrist_wrench() for _ in range(TARE_READINGS)], axis=0)
        T_hand_tcp = belief.hand_tcp()
        T_tcp_hand = T_hand_tcp.inverse()
        R_hand_tare = (belief.fk(robot.joint_positions()) @ T_tcp_hand).R
        axis_hand = (T_hand_tcp @ belief.attachment.T_tcp_pen).R[:, 2]  # type: ignore[union-attr]
        wrist = Wrist(tare, R_hand_tare, T_tcp_hand, axis_hand, robot.wrench_noise_sigma_n)
        controller = DrawingController(prm.control(), track, start, si, T_pen_tcp, q_pre, wrist, robot.dt,
                                       belief.ik_track_pose, belief.fk, touch=self._touch, source=prm.pen,
                                       shift_m=shift, probe=probe, normals=poses.normals if poses.leans else None,
                                       grip_measured=grip_measured(ctx, self.bb))
        yield from self._control_loop(controller, si, progress)
        if not probe:
            self._store_touch(si)

    def _control_loop(self, controller: DrawingController, si: int, progress: dict[str, Any]) -> SkillRun:
        """One controller step per control step, its set-points streamed through the plant
        steps between (the joints interpolated); yields every ``steps_per_tick`` plant steps."""
        ctx = self.ctx
        robot, belief = ctx.robot, ctx.belief
        sub = controller.sub
        self._loop_start = (robot.sim_time, time.perf_counter())
        wrench = robot.wrist_wrench()
        while True:
            T_meas = belief.fk(robot.joint_positions())  # the TCP through the encoders, once a step
            command = controller.step(Measurement(T_meas, wrench, robot.sim_time))
            for event in command.events:
                self._on_event(si, event, progress)
            if command.done:
                return
            wrench = robot.step_through(command.q_from, command.q_to, sub)
            if (controller.ticks * sub) % ctx.steps_per_tick < sub:
                yield

    def _on_event(self, si: int, event: Event, progress: dict[str, Any]) -> None:
        """The controller's events as the run's events, samples and feedback; a failure raises."""
        ctx, pen = self.ctx, self.params.pen
        match event:
            case Touched(index=k):
                self.feedback_message = f"stroke {si}: drawing from point {k}"
            case Relocating(index=k, offset_m=goal, across_m=across):
                ctx.log_event("relocate", pen=pen, stroke=si, index=k,
                              offset_mm=[round(float(v) * 1e3, 3) for v in goal], across_mm=round(across * 1e3, 3))
                self.feedback_message = (f"stroke {si}: the target is {np.linalg.norm(goal) * 1e3:.1f} mm "
                                         f"from the belief; moving the drawing")
            case TargetAway(index=k, depth_m=depth):
                ctx.log_event("target_away", pen=pen, stroke=si, index=k, depth_mm=round(depth * 1e3, 2))
                self.feedback_message = (f"stroke {si}: the surface is {depth * 1e3:.1f} mm past the belief "
                                         "with the pen where its in-hand estimate has it: the target moved")
            case EdgeAhead(index=k):
                self.feedback_message = f"stroke {si}: over the edge at point {k}"
            case ContactEnded():
                self._log_contact(si, event)
            case ProbeFailed(index=k, reason=reason):
                ctx.log_event("probe_failed", pen=pen, stroke=si, index=k, reason=reason)
            case SampleDue():
                self._sample(si, event)
            case Failed():
                self._fail(si, event, progress)

    def _sample(self, si: int, row: SampleDue) -> None:
        """One row of the drawing series: force, tip deviation, how far the pen has turned and
        the shift of the drawing by the target's offset found by touch."""
        self.ctx.record_sample("draw", pen=self.params.pen, stroke=si, index=row.index, phase=row.phase,
                               force_n=round(row.force_n, 3), depth_mm=round(row.depth_m * 1e3, 3),
                               dev_mm=round(row.deviation_m * 1e3, 4),
                               turn_deg=round(float(np.degrees(row.turn_rad)), 2),
                               shift_mm=[round(float(v) * 1e3, 3) for v in row.shift_m])

    def _log_contact(self, si: int, contact: ContactEnded) -> None:
        sim0, wall0 = self._loop_start
        self.ctx.log_event("contact", pen=self.params.pen, stroke=si, t_start=contact.t_start_s,
                           t_end=contact.t_end_s, start_index=contact.start_index, end_index=contact.end_index,
                           target_n=self.params.force, band_n=self.params.band,
                           loop_sim_s=round(self.ctx.robot.sim_time - sim0, 4),
                           loop_wall_s=round(time.perf_counter() - wall0, 4))

    def _fail(self, si: int, failure: Failed, progress: dict[str, Any]) -> None:
        """Record where drawing stopped, then raise."""
        progress.update(stroke=si, index=failure.next_index, reason=failure.reason, kind=failure.kind)
        store_progress(self.bb, self.params.pen, progress)
        self._store_touch(si)
        if not self._probing:  # a probe's failure is its caller's probe_failed
            self.ctx.log_event("draw_error", pen=self.params.pen, stroke=si, index=failure.index,
                               reason=failure.reason)
        raise ExecutionError(failure.reason)

    def _store_touch(self, si: int, after: str = "stroke") -> None:
        if self._touch is None:
            return
        data = self._touch.to_dict()
        self.bb.set(keys.TOUCH, data)
        self.ctx.log_event("touch", pen=self.params.pen, stroke=si, after=after,
                           offset_mm=[round(v * 1e3, 3) for v in data["offset_m"]],
                           sigma_mm=[round(v * 1e3, 3) for v in data["sigma_m"]], near_weight=data["near_weight"],
                           readings=data["readings"], rejected=data["rejected"])
