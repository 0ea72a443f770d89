"""DrawWithImpedance: drawing a pen's strokes under force control.

Hybrid trajectory following (the paper's section V.C.2): the tip follows the
stroke in the surface's tangent plane under position control, while an
admittance loop along the surface normal drives the wrist-measured contact
force to its target, so the tip stays on a surface that is not quite where the
belief put it. The commanded and measured TCP are compared at every step;
force loss, excess force or a deviation beyond the threshold stop the stroke
with the index reached, and the tree's recovery branch (RecoverError, in
:mod:`skills.recover`) lifts the pen so drawing resumes at the next point — never from
the stroke's start.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import py_trees

from drawbot.bt.registry import quantity, register_skill
from drawbot.control.admittance import AdmittanceGains, NormalAdmittance
from drawbot.control.force import ForceFilter, ForceFilterConfig, axial_contact_force, turned_tare
from drawbot.control.touch import TouchConfig, TouchEstimate, rate_limited
from drawbot.drawing import LayerPlan, StrokePlan
from drawbot.errors import ExecutionError, PlanningFailed
from drawbot.geometry import Pose
from drawbot.geometry.track import PoseTrack
from drawbot.planning.probes import probe_points
from drawbot.planning.rolls import choose_roll
from skills import keys
from skills.base import Skill, SkillRun, read_table, set_entry
from skills.context import SkillContext
from skills.execution import follow, hold
from skills.planning import ik_checked, joint_motion, line_motion

import logging

log = logging.getLogger(__name__)

MAX_IK_RESIDUAL_M = 0.001
MOVED_IN_HAND = "the pen has moved in the hand"
SAMPLE_EVERY = 12  # plant steps between rows of the drawing series (20 Hz at 240 Hz)
PROBE_MAX_SINK_M = 0.002  # a probe whose tip moves further along the normal while held reads nothing


@dataclass(frozen=True)
class DrawParams:
    pen: str
    speed: float = quantity("speed", 0.02)  # tip speed along the stroke
    force: float = quantity("force", 3.0)  # target contact force
    band: float = quantity("force", 1.0)  # ± band counted as "in band"
    gain: float = 0.01  # admittance gain [m/(N s)]
    approach: float = quantity("length", 0.012)  # approach starts this far above the surface
    approach_speed: float = quantity("speed", 0.004)
    lift_speed: float = quantity("speed", 0.02)
    impedance: bool = True  # False: pure position control onto the believed surface
    detect_errors: bool = True
    max_deviation: float = quantity("length", 0.003)  # commanded vs measured tip, tangential
    max_turn_rate: float = quantity("angle", 0.5)  # pen rotation per second while drawing [rad/s]
    max_force: float = quantity("force", 12.0)
    loss_time: float = quantity("time", 0.3)  # force below a quarter of the target this long = lost
    control_every: int = 4  # plant steps per control step (4: 60 Hz at the plant's 240 Hz)
    use_refined: bool = True  # follow RefineReplan's rolls for the chosen grasp when there are some
    max_contact_depth: float = quantity("length", 0.005)  # contact further past the surface: pen moved
    # At a sharp edge (the pen turns more than edge_turn within edge_span of tip travel) the pen
    # is lifted edge_clearance off the surface, swung round in the air and set down again
    # beyond the edge, instead of rotating about the tip in contact (lift_at_edges false: off).
    lift_at_edges: bool = True
    edge_turn: float = quantity("angle", np.radians(25.0))
    edge_span: float = quantity("length", 0.002)
    edge_clearance: float = quantity("length", 0.003)
    # ... and set down this far past the edge: the tip's contact shell (about 1 mm round, see
    # PROBES.md) landing nearer would sit on the edge line itself and ride along it.
    edge_landing: float = quantity("length", 0.001)
    # ... after holding still in the air this long and taring the wrist sensor again: the swing
    # leaves the reading off by up to 1.5 N (the pen's weight seen from a new hand orientation,
    # and the swing's own accelerations), enough to pass for contact 3 mm above the surface.
    edge_settle: float = quantity("time", 0.15)
    # Touch localization (drawbot.control.touch): each contact in the force band says how far
    # the real surface is from the believed one along the normal; the target's offset
    # estimated from them shifts the rest of the drawing (this pen's and the next pens'), so
    # it lands where it was planned on the object. In contact, the shift moves the tip across
    # the surface at most localize_rate; a first contact that moves it across the surface by
    # more than relocate_above lifts the pen, shifts it in the air and sets it down again.
    localize: bool = True  # needs impedance: position control does not find the surface
    localize_rate: float = quantity("speed", 0.002)
    relocate_above: float = quantity("length", 0.0003)
    # Before the first stroke on a target nothing has touched yet, the pen touches it at up to
    # probe_points points of the drawing whose normals differ most from the first point's (by
    # at least probe_min_angle), holding probe_dwell at the target force: a translation shows
    # across the surface only through normals that differ, which the first millimetres of a
    # stroke do not have.
    probe_points: int = 2
    probe_min_angle: float = quantity("angle", np.radians(8.0))
    probe_dwell: float = quantity("time", 0.25)
    # At a stop (a stroke's end, an edge) the arm's set-point is there before the tip is: it lags
    # about 1 mm at 20 mm/s. The pen stays down, in force control, until the tip is within
    # end_tolerance of the stop across the surface (at most end_catch_up), then lifts; lifting at
    # once left the last millimetre of every stroke without ink.
    end_tolerance: float = quantity("length", 0.0001)
    end_catch_up: float = quantity("time", 0.3)


def read_progress(bb: Any, pen: str) -> dict[str, Any]:
    """A copy of ``pen``'s entry of ``/draw_progress`` (a fresh one when it has none)."""
    entry = read_table(bb, keys.DRAW_PROGRESS).get(pen)
    return dict(entry or {"stroke": 0, "index": 0, "done": False, "recoveries": 0, "reason": "", "kind": ""})


def store_progress(bb: Any, pen: str, progress: dict[str, Any]) -> None:
    """``progress`` (a copy) as ``pen``'s entry of ``/draw_progress``."""
    set_entry(bb, keys.DRAW_PROGRESS, pen, dict(progress))


def _across(v: np.ndarray, n: np.ndarray) -> np.ndarray:
    """``v`` less its part along the unit normal ``n``: its part across the surface."""
    return v - n * float(n @ v)


def lift_along_axis(ctx: SkillContext, pen: str, distance: float) -> SkillRun:
    """The held pen straight up along its own axis by ``distance`` [m]."""
    q0 = ctx.robot.joint_positions()
    T_tcp = ctx.belief.fk(q0)
    axis = (T_tcp @ ctx.belief.attachment.T_tcp_pen).R[:, 2]  # type: ignore[union-attr]
    T_up = Pose(T_tcp.position + distance * axis, T_tcp.quaternion)
    yield from follow(ctx, line_motion(ctx, q0, T_up, ignore_pens=(pen,)).trajectory, "lift off")


@register_skill("DrawWithImpedance", params=DrawParams)
class DrawWithImpedance(Skill):
    """Draw the held pen's strokes from ``/drawing`` under admittance control.

    Reads ``/drawing`` (the pen's LayerPlan), ``/draw_progress`` (where to resume) and
    ``/refine[pen]`` (the refined rolls and joint path of the chosen grasp; without it, the
    roll with the most joint-limit margin is chosen per stroke); writes ``/draw_progress`` (stroke, index, done, reason). RUNNING while drawing;
    SUCCESS when every stroke is drawn; FAILURE with the reason and the index reached
    on force loss, excess force, TCP deviation or a force never reached — the index
    already points past the failed point, so a retry resumes there.
    """

    def __init__(self, name: str, params: DrawParams) -> None:
        super().__init__(name, params)
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(keys.DRAWING, access=py_trees.common.Access.READ)
        self.bb.register_key(keys.DRAW_PROGRESS, access=py_trees.common.Access.WRITE)
        self.bb.register_key(keys.TOUCH, access=py_trees.common.Access.WRITE)
        for key in (keys.REFINE, keys.GRASP_CHOICE):
            self.bb.register_key(key, access=py_trees.common.Access.READ)
        self._fk_cache: tuple[np.ndarray, Pose] | None = None
        self._touch: TouchEstimate | None = None
        self._tip_in_tcp = np.zeros(3)  # the pen tip in the TCP frame, for the stroke being drawn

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
        progress.update(reason="", kind="")
        store_progress(self.bb, prm.pen, progress)
        self._touch = None
        if prm.localize and prm.impedance:
            data = self.bb.get(keys.TOUCH) if self.bb.exists(keys.TOUCH) else None
            self._touch = TouchEstimate.from_dict(data, TouchConfig())
        if self._touch is not None and self._touch.readings == 0 and prm.probe_points > 0:
            yield from self._probe(plan, progress)
        for si in range(progress["stroke"], len(plan.strokes)):
            start = progress["index"] if si == progress["stroke"] else 0
            stroke = plan.strokes[si]
            if start < len(stroke.poses) - 1:
                yield from self._draw_stroke(si, stroke, start, progress)
            progress.update(stroke=si + 1, index=0)
            store_progress(self.bb, prm.pen, progress)
        progress.update(done=True, reason="")
        store_progress(self.bb, prm.pen, progress)
        self.feedback_message = f"'{prm.pen}': {len(plan.strokes)} strokes drawn"

    def _probe_points(self, plan: LayerPlan, progress: dict[str, Any]) -> list[tuple[int, int]]:
        """(stroke, index) of the points to probe (:func:`drawbot.planning.probes.probe_points`)."""
        prm, si0 = self.params, progress["stroke"]
        strokes = plan.strokes[si0:]
        points = probe_points([np.asarray(st.poses.rolled(0.0)) for st in strokes], [st.points_m for st in strokes],
                              progress["index"], prm.probe_points, prm.probe_min_angle, prm.edge_turn, prm.edge_span)
        return [(si0 + i, k) for i, k in points]

    def _probe(self, plan: LayerPlan, progress: dict[str, Any]) -> SkillRun:
        """Touch the target at the probe points (no drawing: the progress is kept as it was).

        A probe that finds the surface far past the belief fails the drawing as its first
        contact would (the pen has moved in the hand: re-estimate it), at the point drawing
        was to start; any other failure lifts the pen and drawing goes on without the probes."""
        kept = dict(progress)
        points = self._probe_points(plan, progress)
        if not points:
            return
        for si, k in points:
            self.feedback_message = f"touching the target at stroke {si} point {k} to find it"
            try:
                yield from self._draw_stroke(si, plan.strokes[si], k, progress, probe=True)
            except ExecutionError as exc:
                failure = dict(progress)
                progress.clear()
                progress.update(kept)
                if failure.get("kind") == MOVED_IN_HAND:
                    progress.update(reason=failure["reason"], kind=MOVED_IN_HAND)
                    store_progress(self.bb, self.params.pen, progress)
                    raise
                store_progress(self.bb, self.params.pen, progress)
                self.ctx.log_event("probe_failed", pen=self.params.pen, stroke=si, index=k, reason=str(exc))
                yield from lift_along_axis(self.ctx, self.params.pen, self.params.approach)
                break
        self._store_touch(kept["stroke"], "probe")

    def _refined(self, si: int) -> tuple[np.ndarray, np.ndarray] | None:
        """(rolls (N,), joint path (N, 7)) of stroke ``si`` from RefineReplan, when it refined
        the grasp in the hand now; None otherwise."""
        pen = self.params.pen
        if not self.params.use_refined:
            return None
        refine = read_table(self.bb, keys.REFINE).get(pen)
        choice = read_table(self.bb, keys.GRASP_CHOICE).get(pen)
        if not refine or not refine.get("ok") or choice is None or refine["grasp"] != choice["grasp"]:
            return None
        motion = refine["motion"]
        if si >= len(motion.rolls):
            return None
        return np.asarray(motion.rolls[si], dtype=float), np.asarray(motion.q_strokes[si])

    def _choose_roll(self, stroke: StrokePlan, start: int, T_pen_tcp: Pose) -> tuple[np.ndarray, np.ndarray]:
        """The roll the arm tracks best (:func:`drawbot.planning.rolls.choose_roll`); returns
        (T_world_pen (M, 4, 4), q at the first)."""
        belief, pen = self.ctx.belief, self.params.pen
        return choose_roll(stroke.poses, start, T_pen_tcp, self.ctx.robot.joint_positions(), belief.ik,
                           belief.ik_local, lambda q: belief.collisions(q, ignore_pens=(pen,)),
                           belief.panda.lower, belief.panda.upper, pen)

    def _draw_stroke(self, si: int, stroke: StrokePlan, start: int, progress: dict[str, Any],
                     probe: bool = False) -> SkillRun:
        ctx, prm = self.ctx, self.params
        robot, belief = ctx.robot, ctx.belief
        T_pen_tcp = belief.attachment.T_tcp_pen.inverse()  # type: ignore[union-attr]
        refined = self._refined(si)
        if refined is not None:  # RefineReplan solved this grasp's drawing: keep its rolls
            rolls, q_path = refined
            T_pens = stroke.poses.rolled(rolls)[start:]
            q_first = belief.ik_local(Pose.from_matrix(T_pens[0]) @ T_pen_tcp, q_path[start])
        else:
            T_pens, q_first = self._choose_roll(stroke, start, T_pen_tcp)
        track = PoseTrack(T_pens)
        T0 = track.start
        axis0 = T0.R[:, 2]
        shift = np.zeros(3) if self._touch is None else self._touch.offset  # the target's offset so far
        T_pre = Pose(T0.position + shift + prm.approach * axis0, T0.quaternion) @ T_pen_tcp
        q_now = robot.joint_positions()
        q_pre = ik_checked(ctx, T_pre, q_first, f"above stroke {si} point {start}")
        self.feedback_message = f"stroke {si}: transfer to point {start}"
        yield from follow(ctx, joint_motion(ctx, q_now, q_pre).trajectory, "transfer to the stroke")
        yield from hold(ctx, 0.15)
        tare = np.mean([robot.wrist_wrench() for _ in range(24)], axis=0)
        T_hand_tcp = belief.hand_tcp()
        self._T_tcp_hand = T_hand_tcp.inverse()
        self._R_hand_tare = (belief.fk(robot.joint_positions()) @ self._T_tcp_hand).R
        axis_hand = (T_hand_tcp @ belief.attachment.T_tcp_pen).R[:, 2]  # type: ignore[union-attr]
        # The filter sees the mean of each control period's F/T readings (sigma / sqrt(n)).
        sub = max(1, prm.control_every)
        filt = ForceFilter(robot.dt * sub, ForceFilterConfig(
            measurement_sigma=max(robot.wrench_noise_sigma_n / math.sqrt(sub), 1e-3)))
        filt.reset(0.0)
        adm = NormalAdmittance(AdmittanceGains(target_n=prm.force, gain=prm.gain), depth=-prm.approach)
        yield from self._control_loop(si, start, track, T_pen_tcp, tare, axis_hand, filt, adm, q_pre, progress,
                                      shift, probe)
        if not probe:
            self._store_touch(si)

    def _store_touch(self, si: int, after: str = "stroke") -> None:
        if self._touch is None:
            return
        data = self._touch.to_dict()
        self.bb.set(keys.TOUCH, data)
        self.ctx.log_event("touch", pen=self.params.pen, stroke=si, after=after,
                           offset_mm=[round(v * 1e3, 3) for v in data["offset_m"]],
                           sigma_mm=[round(v * 1e3, 3) for v in data["sigma_m"]], near_weight=data["near_weight"],
                           readings=data["readings"], rejected=data["rejected"])

    def _control_loop(self, si: int, start: int, track: PoseTrack, T_pen_tcp: Pose, tare: np.ndarray,
                      axis_hand: np.ndarray, filt: ForceFilter, adm: NormalAdmittance, q_cmd: np.ndarray,
                      progress: dict[str, Any], shift: np.ndarray, probe: bool = False) -> SkillRun:
        """The hybrid loop at the control rate (every ``control_every`` plant steps): filtered
        force, admittance along the normal, the track along the stroke (shifted by the
        target's offset from touch), IK of the next set-point; between control steps the
        joint set-point is interpolated every plant step. A ``probe`` holds at the first
        point at the target force for ``probe_dwell``, takes one contact reading and lifts."""
        ctx, prm = self.ctx, self.params
        robot, belief = ctx.robot, ctx.belief
        sub = max(1, prm.control_every)
        dt = robot.dt * sub
        s, phase, ticks, low_since = 0.0, "approach", 0, None
        touch = self._touch
        T_tcp_pen = T_pen_tcp.inverse()
        self._tip_in_tcp = T_tcp_pen.position
        hand_key = [round(float(v), 7) for v in (*T_tcp_pen.position, *T_tcp_pen.quaternion)]
        goal, s_read, relocated = shift, -np.inf, probe  # a probe does not relocate

        def read(T_meas: Pose, T_nom: Pose) -> bool:
            """One contact reading into the estimate: the measured tip past the planned one, along n."""
            assert touch is not None
            T_tip = T_meas @ T_tcp_pen
            n = T_nom.R[:, 2]
            return touch.add(prm.pen, hand_key, n, float(n @ (T_tip.position - T_nom.position)), T_tip.R[:, 2])

        dwell, touched_at = 0.0, 0.0
        self._loop_start = (robot.sim_time, time.perf_counter())
        t_contact, contact_from = 0.0, start
        swings = track.swings(prm.edge_turn, prm.edge_span) if prm.lift_at_edges else []
        swing_end = 0.0
        settle: list[np.ndarray] = []  # wrist readings while settling after a swing
        after, caught = "lift", 0.0  # the phase after catching up at a stop, and the time spent so far
        wrench = robot.wrist_wrench()
        q_prev = q_cmd
        while True:
            T_nom = track.at(s)
            n = T_nom.R[:, 2]
            T_meas = belief.fk(robot.joint_positions())  # the TCP through the encoders, once a step
            R_hand = (T_meas @ self._T_tcp_hand).R
            f = filt.update(axial_contact_force(wrench, turned_tare(tare, self._R_hand_tare, R_hand), axis_hand))
            k = start + track.index(s)
            check = prm.detect_errors and ticks % 2 == 0
            if phase == "approach":
                adm.depth = min(adm.gains.max_depth, adm.depth + prm.approach_speed * dt)
                if f >= 0.6 * prm.force and prm.detect_errors and adm.depth > prm.max_contact_depth:
                    # Touching this far past the believed surface means the pen is not where the
                    # belief has it in the hand: skipping points will not help, re-estimate.
                    self._fail(si, k, progress, f"{MOVED_IN_HAND}: contact {adm.depth * 1e3:.1f} mm past the "
                               f"believed surface at stroke {si} point {k}", kind=MOVED_IN_HAND)
                if f >= 0.6 * prm.force and touch is not None and not relocated:
                    # The first touch of this approach: where is the surface? If the estimate now
                    # moves the drawing across the surface, lift, shift in the air, land again.
                    if read(T_meas, T_nom):
                        goal, s_read = touch.offset, s
                    lateral = _across(goal - shift, n)
                    relocated = True
                    if float(np.linalg.norm(lateral)) > prm.relocate_above:
                        phase = "relocate"
                        ctx.log_event("relocate", pen=prm.pen, stroke=si, index=k,
                                      offset_mm=[round(float(v) * 1e3, 3) for v in goal],
                                      across_mm=round(float(np.linalg.norm(lateral)) * 1e3, 3))
                        self.feedback_message = (f"stroke {si}: the target is {np.linalg.norm(goal) * 1e3:.1f} mm "
                                                 f"from the belief; moving the drawing")
                if phase == "approach" and f >= 0.6 * prm.force:
                    phase, t_contact, contact_from = "trace", robot.sim_time, k
                    self.feedback_message = f"stroke {si}: drawing from point {k}"
                elif adm.saturated and probe:  # nothing there: back up the way it came
                    ctx.log_event("probe_failed", pen=prm.pen, stroke=si, index=k,
                                  reason=f"no contact {adm.depth * 1e3:.0f} mm past the believed surface")
                    phase = "lift"
                elif adm.saturated:
                    self._fail(si, k + 1, progress, f"force never reached at stroke {si} point {k} "
                               f"({adm.depth * 1e3:.0f} mm past the believed surface)")
            elif phase == "trace" and probe:  # hold at the point, read once in band, lift
                adm.update(f, dt)
                dwell += dt
                if dwell <= dt:
                    touched_at = adm.depth
                if abs(adm.depth - touched_at) > PROBE_MAX_SINK_M:  # slid off, or the surface gave way
                    ctx.log_event("probe_failed", pen=prm.pen, stroke=si, index=k,
                                  reason=f"the tip sank {(adm.depth - touched_at) * 1e3:.1f} mm while held")
                    phase = "lift"
                elif dwell >= prm.probe_dwell and abs(f - prm.force) <= prm.band and touch is not None:
                    read(T_meas, T_nom)
                    phase = "lift"
                elif dwell >= 4.0 * prm.probe_dwell:
                    phase = "lift"  # the force did not settle: no reading
            elif phase == "trace":
                if prm.impedance:
                    adm.update(f, dt)
                else:
                    adm.depth = 0.0
                s_next = track.advance(s, prm.speed * dt, prm.max_turn_rate * dt, here=T_nom)
                edge = next((w for w in swings if s < w[1] and s_next >= w[0]), None)
                if edge is not None:  # a sharp edge ahead: stop at it, lift, swing round in the air
                    s, swing_end = max(s, edge[0]), edge[1]
                    phase, after, caught = "catch_up", "hop", 0.0
                    self.feedback_message = f"stroke {si}: over the edge at point {k}"
                elif s_next >= track.arc[-1]:
                    s, phase, after, caught = track.arc[-1], "catch_up", "lift", 0.0
                else:
                    s = s_next
                    if check:
                        low_since = self._check(si, k, f, low_since, T_nom, q_cmd, T_meas,
                                                progress, t_contact, contact_from)
            elif phase == "catch_up":  # at the stop, pen down, until the tip has caught up with it
                if prm.impedance:
                    adm.update(f, dt)
                caught += dt
                lag = _across(T_nom.position + shift - self._tip(T_meas), n)
                if float(lag @ lag) <= prm.end_tolerance ** 2 or caught >= prm.end_catch_up:
                    phase = after
                    self._log_contact(si, t_contact, contact_from, k)
            elif phase == "hop":
                adm.depth = max(-prm.edge_clearance, adm.depth - prm.lift_speed * dt)
                if adm.depth <= -prm.edge_clearance:
                    phase = "swing"
            elif phase == "relocate":  # up off the surface, then shifted in the air (below), then down
                adm.depth = max(-prm.edge_clearance, adm.depth - prm.lift_speed * dt)
                if adm.depth <= -prm.edge_clearance and np.array_equal(shift, goal):
                    phase, settle = "settle", []
            elif phase == "swing":
                s = track.advance(s, prm.speed * dt, 2.0 * prm.max_turn_rate * dt, here=T_nom)
                if s >= swing_end:
                    s = min(track.arc[-1], swing_end + prm.edge_landing)
                    phase, settle = "settle", []
            elif phase == "settle":  # hold in the air over the landing point, then tare again
                settle.append(wrench)
                if len(settle) * dt >= prm.edge_settle:
                    tare = np.mean(settle[len(settle) // 2:], axis=0)
                    self._R_hand_tare = R_hand
                    phase, low_since = "approach", None
                    filt.reset(0.0)
            else:
                adm.depth -= prm.lift_speed * dt
                if adm.depth <= -prm.approach:
                    return
            if touch is not None:
                if (phase == "trace" and not probe and abs(f - prm.force) <= prm.band
                        and s - s_read >= touch.config.spacing):
                    if read(T_meas, T_nom):
                        goal = touch.offset
                    s_read = s
                if phase == "relocate":  # in the air: shift at the lift speed, no depth to keep
                    if adm.depth <= -prm.edge_clearance:
                        shift = rate_limited(shift, goal, prm.lift_speed * dt)
                elif shift is not goal:
                    # Along the normal here the shift is taken at once and turned into depth, so the
                    # command does not move (the force loop owns that direction); across the
                    # surface, where the tip does move, at most localize_rate.
                    change = goal - shift
                    normal = n * float(n @ change)
                    moved = shift + normal + rate_limited(np.zeros(3), change - normal, prm.localize_rate * dt)
                    adm.depth += float(n @ normal)
                    shift = goal if np.allclose(moved, goal, rtol=0.0, atol=1e-9) else moved
            T_cmd = Pose(T_nom.position + shift - n * adm.depth, T_nom.quaternion) @ T_pen_tcp
            q_new, tcp_new = belief.ik_track_pose(T_cmd, q_cmd, self._fk_cache_for(q_cmd))
            q_prev, q_cmd = q_cmd, q_new
            if tcp_new is not None:
                self._fk_cache = (q_cmd, tcp_new)
            if phase == "trace" and prm.detect_errors and ticks % 4 == 0:
                residual = self._fk_of(q_cmd).distance_to(T_cmd)
                if residual > MAX_IK_RESIDUAL_M:
                    self._fail(si, k + 1, progress, f"the arm cannot follow the stroke at point {k} "
                               f"(IK residual {residual * 1e3:.1f} mm)", (t_contact, contact_from))
            if ticks % max(1, SAMPLE_EVERY // sub) == 0:
                self._sample(si, k, phase, f, adm.depth, T_nom, q_cmd, T_meas, track, shift)
            wrench = robot.step_through(q_prev, q_cmd, sub)
            ticks += 1
            if ticks % 60 == 0:
                log.debug("%s stroke %d point %d: %.2f N, depth %.2f mm", phase, si, k, f, adm.depth * 1e3)
            if (ticks * sub) % ctx.steps_per_tick < sub:
                yield

    def _sample(self, si: int, k: int, phase: str, f: float, depth: float, T_nom: Pose, q_cmd: np.ndarray,
                T_meas: Pose, track: PoseTrack, shift: np.ndarray) -> None:
        """One row of the drawing series: force, tip deviation, how far the pen has turned and
        the shift of the drawing by the target's offset found by touch."""
        turned = float(np.degrees(track.start.angle_to(T_nom)))
        self.ctx.record_sample("draw", pen=self.params.pen, stroke=si, index=k, phase=phase,
                               force_n=round(f, 3), depth_mm=round(depth * 1e3, 3),
                               dev_mm=round(self._deviation(T_nom, q_cmd, T_meas) * 1e3, 4),
                               turn_deg=round(turned, 2), shift_mm=[round(float(v) * 1e3, 3) for v in shift])

    def _check(self, si: int, k: int, f: float, low_since: float | None, T_nom: Pose, q_cmd: np.ndarray,
               T_meas: Pose, progress: dict[str, Any], t_contact: float, start: int
               ) -> float | None:
        """Error detection while tracing; returns the time force has been low since (or None)."""
        ctx, prm = self.ctx, self.params
        robot = ctx.robot
        now = robot.sim_time
        if f > prm.max_force:
            self._fail(si, k + 1, progress, f"excess force {f:.1f} N at stroke {si} point {k}", (t_contact, start))
        if f < 0.25 * prm.force:
            low_since = now if low_since is None else low_since
            if now - low_since > prm.loss_time:
                self._fail(si, k + 1, progress, f"contact lost at stroke {si} point {k} ({f:.2f} N)",
                           (t_contact, start))
        else:
            low_since = None
        tangential = self._deviation(T_nom, q_cmd, T_meas)
        if tangential > prm.max_deviation:
            self._fail(si, k + 1, progress, f"TCP deviation {tangential * 1e3:.1f} mm at stroke {si} point {k}",
                       (t_contact, start))
        return low_since

    def _deviation(self, T_nom: Pose, q_cmd: np.ndarray, T_meas: Pose) -> float:
        """Tangential deviation [m] of the pen tip (the TCP that draws), measured through the
        encoders (``T_meas``) and the in-hand pose the belief holds, from the commanded one."""
        e = _across(self._tip(T_meas) - self._tip(self._fk_of(q_cmd)), T_nom.R[:, 2])
        return math.sqrt(float(e @ e))

    def _tip(self, T_world_tcp: Pose) -> np.ndarray:
        """Where the pen tip is with the TCP at ``T_world_tcp`` (the in-hand pose the belief holds)."""
        return T_world_tcp.position + T_world_tcp.R @ self._tip_in_tcp

    def _fk_of(self, q: np.ndarray) -> Pose:
        """The belief's FK of a joint command, kept for the last command seen: the residual
        check, the deviation check and the sample of one control step all ask for it."""
        cached = self._fk_cache
        if cached is None or cached[0] is not q:
            cached = self._fk_cache = (q, self.ctx.belief.fk(q))
        return cached[1]

    def _fk_cache_for(self, q: np.ndarray) -> Pose | None:
        cached = self._fk_cache
        return cached[1] if cached is not None and cached[0] is q else None

    def _log_contact(self, si: int, t0: float, start: int, k: int) -> None:
        sim0, wall0 = self._loop_start
        self.ctx.log_event("contact", pen=self.params.pen, stroke=si, t_start=t0,
                           t_end=self.ctx.robot.sim_time, start_index=start, end_index=k,
                           target_n=self.params.force, band_n=self.params.band,
                           loop_sim_s=round(self.ctx.robot.sim_time - sim0, 4),
                           loop_wall_s=round(time.perf_counter() - wall0, 4))

    def _fail(self, si: int, next_index: int, progress: dict[str, Any], reason: str,
              contact: tuple[float, int] | None = None, kind: str = "") -> None:
        """Record where drawing stopped (and the contact up to there), then raise. ``kind``
        marks errors that skipping a point cannot recover (:data:`MOVED_IN_HAND`)."""
        if contact is not None:
            self._log_contact(si, contact[0], contact[1], next_index - 1)
        progress.update(stroke=si, index=next_index, reason=reason, kind=kind)
        store_progress(self.bb, self.params.pen, progress)
        self._store_touch(si)
        self.ctx.log_event("draw_error", pen=self.params.pen, stroke=si, index=next_index - 1, reason=reason)
        raise ExecutionError(reason)
