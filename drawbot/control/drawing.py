"""The hybrid force/position controller that draws one stroke, as a phase machine.

The paper's section V.C.2: the tip follows the stroke in the surface's tangent plane
under position control, while an admittance along the surface normal drives the
wrist-measured contact force to its target, so the tip stays on a surface that is not
quite where the belief put it. The commanded and measured tips are compared at every
step; excess force, lost contact or a deviation beyond the threshold stop the stroke
with the index reached, so drawing resumes at the next point.

A :class:`DrawingController` is stepped once per control step with a
:class:`~drawbot.control.events.Measurement` and answers a
:class:`~drawbot.control.events.Command`: the joint set-point to stream until the next
step, and the step's events. It owns the force filter, the admittance, the error
detection and the touch readings; the arm's kinematics come in as callables:

- ``ik_track(T_world_tcp, q_seed, seed_tcp) -> (q, T_world_tcp at q or None)``: a
  best-effort tracking IK from the last command (``seed_tcp``, the TCP at ``q_seed`` when
  known, saves a forward kinematics);
- ``fk(q) -> T_world_tcp``.

Where the pen leans away from the normal (:mod:`drawbot.planning.lean`) the controller is
given the surface normals beside the poses: the force it holds at its target is the
*normal* contact force, read from the wrist along the normal (not the pen axis: for a
frictionless contact the axial share is only F_n cos(lean), and the friction would add
to it); the depth into the surface — the admittance, the contact-depth checks and the
touch readings — is measured and moved along the normal, as the deviation is across it.
Above the surface (a negative depth: the approach, the lift, a hop over an edge) the tip
moves along the pen axis instead, which keeps the hand clear of the table the lean is
for; the two meet at the surface point, so the set-point is continuous in the depth.

The phases of a stroke: APPROACH (down along the normal until the force is there) —
TRACE (along the stroke) — CATCH_UP (at a stop, until the tip has caught up) — LIFT.
At a sharp edge: CATCH_UP — HOP (up by the clearance) — SWING (round the edge in the
air) — SETTLE (still, to tare the wrist again) — APPROACH. A first touch that moves the
drawing across the surface: RELOCATE (up, shifted in the air) — SETTLE — APPROACH. A
probe: APPROACH — PROBE (held at the point, one reading) — LIFT.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from drawbot.control.admittance import AdmittanceGains, NormalAdmittance
from drawbot.control.compliance import GripCompliance
from drawbot.control.detection import MOVED_IN_HAND, PRESSING_SHARE, ErrorDetector
from drawbot.control.drawing_config import DrawingConfig
from drawbot.control.events import (
    Command,
    ContactEnded,
    EdgeAhead,
    Event,
    Failed,
    Measurement,
    Phase,
    ProbeFailed,
    Relocating,
    SampleDue,
    TargetAway,
    Touched,
    TouchReading,
)
from drawbot.control.force import ForceFilter, ForceFilterConfig, axial_contact_force, turned_tare
from drawbot.control.touch import TouchEstimate, rate_limited
from drawbot.geometry import Pose
from drawbot.geometry.track import PoseTrack

log = logging.getLogger(__name__)

SAMPLE_EVERY = 12  # plant steps between rows of the drawing series (20 Hz at 240 Hz)
PROBE_MAX_SINK_M = 0.002  # a probe whose tip moves further along the normal while held reads nothing
GRIP_RAMP_S = 0.1  # the pen's yield in the hand is taken in over this from the touch (and out from the lift)
PROBE_GIVE_UP = 4.0  # probe dwells without a force in band: no reading

TrackIk = Callable[[Pose, np.ndarray, Pose | None], tuple[np.ndarray, Pose | None]]
Fk = Callable[[np.ndarray], Pose]


@dataclass(frozen=True)
class Wrist:
    """The wrist force/torque sensor as the controller reads it: ``tare`` (6,) [N, N m] the
    wrench before contact, with the hand at ``R_world_hand`` (3, 3); ``T_tcp_hand`` the hand
    in the TCP frame; ``axis_hand`` (3,) the pen axis in the hand frame; ``sigma_n`` the
    sensor's noise per reading [N] (its datasheet figure); ``grip`` how the held pen yields in
    the hand under the force at its apex (:mod:`drawbot.control.compliance`)."""

    tare: np.ndarray
    R_world_hand: np.ndarray
    T_tcp_hand: Pose
    axis_hand: np.ndarray
    sigma_n: float
    grip: GripCompliance = GripCompliance()


class _StrokeFailedError(Exception):
    """Raised inside a step to end the stroke with a failure."""

    def __init__(self, failure: Failed) -> None:
        super().__init__(failure.reason)
        self.failure = failure


def _across(v: np.ndarray, n: np.ndarray) -> np.ndarray:
    """``v`` less its part along the unit normal ``n``: its part across the surface."""
    return v - n * float(n @ v)


class DrawingController:
    """One stroke's (or one probe's) hybrid force/position control; see the module.

    ``track``: the pen poses T_world_pen from point ``start`` of stroke ``stroke`` on (the
    indices in events and reasons are the stroke's). ``T_pen_tcp``: the TCP in the pen frame
    (the in-hand pose the belief holds); ``q_start`` (7,) [rad]: the joint command the arm
    holds above the first point; ``wrist``: the sensor, tared there; ``plant_dt_s`` the
    plant's step [s] (a control step is ``control_every`` of them). ``touch``: the estimate of the
    target's offset readings go into (None: no touch localisation), ``source`` (the pen)
    names them; ``shift_m`` (3,) [m, world] the offset the drawing is shifted by at the start.
    ``probe``: hold at the first point for one reading, then lift (no drawing). ``normals``:
    (M, 3) the outward surface normal at each pose of ``track`` (None: the pen axis, no lean).
    ``grip_measured``: the pen's in-hand pose was measured for this grip (an in-hand estimate
    since the pick), so a first contact further past the believed surface than
    ``max_contact_depth_m`` that the touch estimate can explain as a rigid offset of the target
    is the target's (a :class:`TargetAway` event, then read like any contact), not the pen
    moved in the hand; without it, or with a reading the estimate rules out (earlier pens have
    pinned the target down), it is the pen's."""

    def __init__(self, config: DrawingConfig, track: PoseTrack, start: int, stroke: int, T_pen_tcp: Pose,
                 q_start: np.ndarray, wrist: Wrist, plant_dt_s: float, ik_track: TrackIk, fk: Fk,
                 touch: TouchEstimate | None = None, source: str = "", shift_m: np.ndarray | None = None,
                 probe: bool = False, normals: np.ndarray | None = None, grip_measured: bool = False) -> None:
        cfg = self.config = config
        self.grip_measured = grip_measured
        self.normals = None if normals is None else np.asarray(normals, dtype=float)
        self.track, self.start, self.stroke, self.probe = track, start, stroke, probe
        self.T_pen_tcp = T_pen_tcp
        self.T_tcp_pen = T_pen_tcp.inverse()
        self._tip_in_tcp = self.T_tcp_pen.position
        self._hand_key = [round(float(v), 7) for v in (*self.T_tcp_pen.position, *self.T_tcp_pen.quaternion)]
        self.tare, self.R_world_hand_tare = wrist.tare, wrist.R_world_hand  # taken again after a swing
        self.T_tcp_hand, self.axis_hand = wrist.T_tcp_hand, wrist.axis_hand
        self.grip, self._lever = wrist.grip, abs(float(T_pen_tcp.position[2]))  # grasp to apex [m]
        self.grip_yield = np.zeros(3)  # how far the apex has yielded in the hand [m, world]
        self._pressed = 0.0  # 0 in the air .. 1 pressing: the yield's share, ramped
        self.sub = max(1, cfg.control_every)
        self.dt = plant_dt_s * self.sub
        # The filter sees the mean of each control period's F/T readings (sigma / sqrt(n)).
        self.filter = ForceFilter(self.dt, ForceFilterConfig(
            measurement_sigma=max(wrist.sigma_n / math.sqrt(self.sub), 1e-3)))
        self.filter.reset(0.0)
        self.admittance = NormalAdmittance(AdmittanceGains(target_n=cfg.force_n, gain=cfg.gain), depth=-cfg.approach_m)
        self.detector = ErrorDetector(cfg, stroke)
        self._ik_track, self._fk = ik_track, fk
        self._fk_cache: tuple[np.ndarray, Pose] | None = None
        self.touch, self.source = touch, source
        self.q_cmd = q_start
        self.phase, self.s, self.ticks = Phase.APPROACH, 0.0, 0
        self.shift = np.zeros(3) if shift_m is None else shift_m  # the target's offset applied so far
        self.goal, self.s_read, self.relocated = self.shift, -np.inf, probe  # a probe does not relocate
        self.dwell, self.touched_at = 0.0, 0.0  # a probe's hold [s] and its depth [m] when it began
        self.t_contact, self.contact_from = 0.0, start
        self.swings = track.swings(cfg.edge_turn_rad, cfg.edge_span_m) if cfg.lift_at_edges else []
        self.swing_end = 0.0
        self.settle: list[np.ndarray] = []  # wrist readings while settling in the air
        self.after, self.caught = Phase.LIFT, 0.0  # the phase after catching up at a stop, and the time spent so far
        self._events: list[Event] = []
        self._t_s = 0.0  # the time of the step being taken [s]

    # -- the step -------------------------------------------------------------------------

    def step(self, m: Measurement) -> Command:
        """One control step: the measurement in, the set-point until the next step out."""
        if self.phase is Phase.DONE:
            raise RuntimeError("the stroke is over: the controller takes no more steps")
        self._events = []
        q_from = self.q_cmd
        try:
            T_cmd = self._step(m)
        except _StrokeFailedError as stop:
            self._events.append(stop.failure)
            self.phase = Phase.DONE
            return Command(q_from, q_from, None, tuple(self._events), done=True)
        if T_cmd is None:
            self.phase = Phase.DONE
            return Command(q_from, q_from, None, tuple(self._events), done=True)
        return Command(q_from, self.q_cmd, T_cmd, tuple(self._events))

    def _step(self, m: Measurement) -> Pose | None:
        T_nom = self.track.at(self.s)
        n = self.normal_at(self.s, T_nom)
        T_meas = m.T_world_tcp
        R_hand = (T_meas @ self.T_tcp_hand).R
        along = self.axis_hand if self.normals is None else R_hand.T @ n  # the normal, in the hand
        f = self.filter.update(axial_contact_force(
            m.wrench, turned_tare(self.tare, self.R_world_hand_tare, R_hand), along))
        self.grip_yield = self._grip_yield(n, T_nom)
        k = self.start + self.track.index(self.s)
        self._t_s = m.t_s
        if self._phase_step(k, f, n, T_nom, T_meas, R_hand, m.wrench):
            return None
        if self.touch is not None:
            self._localise(k, f, n, T_nom, T_meas)
        T_cmd = self._track_command(k, n, T_nom)
        if self.ticks % max(1, SAMPLE_EVERY // self.sub) == 0:
            self._sample(k, f, T_nom, T_meas)
        self.ticks += 1
        if self.ticks % 60 == 0:
            log.debug("%s stroke %d point %d: %.2f N, depth %.2f mm", self.phase.value, self.stroke, k, f,
                      self.admittance.depth * 1e3)
        return T_cmd

    def _phase_step(self, k: int, f: float, n: np.ndarray, T_nom: Pose, T_meas: Pose, R_hand: np.ndarray,
                    wrench: np.ndarray) -> bool:
        """The phase's work for this step (the phase it started in); True when the stroke is over."""
        phase = self.phase
        if phase is Phase.APPROACH:
            self._approach(k, f, n, T_nom, T_meas)
        elif phase is Phase.PROBE:
            self._hold_probe(k, f, T_nom, T_meas)
        elif phase is Phase.TRACE:
            self._trace(k, f, T_nom, T_meas, check=self.config.detect_errors and self.ticks % 2 == 0)
        elif phase is Phase.CATCH_UP:
            self._catch_up(k, f, n, T_nom, T_meas)
        elif phase is Phase.HOP or phase is Phase.RELOCATE:
            self._up(phase)
        elif phase is Phase.SWING:
            self._swing(T_nom)
        elif phase is Phase.SETTLE:
            self._settle(wrench, R_hand)
        else:  # LIFT: up along the normal to where the approach began
            adm = self.admittance
            adm.depth -= self.config.lift_speed_mps * self.dt
            return adm.depth <= -self.config.approach_m
        return False

    # -- the phases -----------------------------------------------------------------------

    def _approach(self, k: int, f: float, n: np.ndarray, T_nom: Pose, T_meas: Pose) -> None:
        """Down along the normal at the approach speed until the force is there."""
        cfg, adm = self.config, self.admittance
        adm.depth = min(adm.gains.max_depth, adm.depth + cfg.approach_speed_mps * self.dt)
        pressing = f >= PRESSING_SHARE * cfg.force_n
        if pressing and cfg.detect_errors:
            # Touching this far past the believed surface means the pen is not where the
            # belief has it in the hand: skipping points will not help, re-estimate.
            reason = self.detector.contact_too_deep(k, adm.depth)
            if reason is not None and self._target_explains(T_meas, T_nom):
                self._events.append(TargetAway(k, adm.depth))
            elif reason is not None:
                raise _StrokeFailedError(Failed(reason, k, MOVED_IN_HAND))
        if pressing and self.touch is not None and not self.relocated:
            # The first touch of this approach: where is the surface? If the estimate now
            # moves the drawing across the surface, lift, shift in the air, land again.
            if self._read(k, T_meas, T_nom):
                self.goal, self.s_read = self.touch.offset, self.s
            lateral = _across(self.goal - self.shift, n)
            self.relocated = True
            if float(np.linalg.norm(lateral)) > cfg.relocate_above_m:
                self.phase = Phase.RELOCATE
                self._events.append(Relocating(k, self.goal, float(np.linalg.norm(lateral))))
        if self.phase is Phase.APPROACH and pressing:
            self.phase = Phase.PROBE if self.probe else Phase.TRACE
            self.t_contact, self.contact_from = self._t_s, k
            self._events.append(Touched(k))
        elif adm.saturated and self.probe:  # nothing there: back up the way it came
            self._events.append(ProbeFailed(k, f"no contact {adm.depth * 1e3:.0f} mm past the believed surface"))
            self.phase = Phase.LIFT
        elif adm.saturated:
            raise _StrokeFailedError(Failed(self.detector.never_reached(k, adm.depth), k + 1))

    def _hold_probe(self, k: int, f: float, T_nom: Pose, T_meas: Pose) -> None:
        """Held at the point in force control; one reading once the force is in band, then lift."""
        cfg, adm, dt = self.config, self.admittance, self.dt
        adm.update(f, dt)
        self.dwell += dt
        if self.dwell <= dt:
            self.touched_at = adm.depth
        if abs(adm.depth - self.touched_at) > PROBE_MAX_SINK_M:  # slid off, or the surface gave way
            self._events.append(ProbeFailed(
                k, f"the tip sank {(adm.depth - self.touched_at) * 1e3:.1f} mm while held"))
            self.phase = Phase.LIFT
        elif self.dwell >= cfg.probe_dwell_s and abs(f - cfg.force_n) <= cfg.band_n and self.touch is not None:
            self._read(k, T_meas, T_nom)
            self.phase = Phase.LIFT
        elif self.dwell >= PROBE_GIVE_UP * cfg.probe_dwell_s:
            self.phase = Phase.LIFT  # the force did not settle: no reading

    def _trace(self, k: int, f: float, T_nom: Pose, T_meas: Pose, check: bool) -> None:
        """Along the stroke; at a sharp edge or the stroke's end, stop there and catch up."""
        cfg, adm, dt, track, s = self.config, self.admittance, self.dt, self.track, self.s
        if cfg.impedance:
            adm.update(f, dt)
        else:
            adm.depth = 0.0
        s_next = track.advance(s, cfg.speed_mps * dt, cfg.max_turn_rate_rad_s * dt, here=T_nom)
        edge = next((w for w in self.swings if s < w[1] and s_next >= w[0]), None)
        if edge is not None:  # a sharp edge ahead: stop at it, lift, swing round in the air
            self.s, self.swing_end = max(s, edge[0]), edge[1]
            self.phase, self.after, self.caught = Phase.CATCH_UP, Phase.HOP, 0.0
            self._events.append(EdgeAhead(k))
        elif s_next >= track.arc[-1]:
            self.s, self.phase, self.after, self.caught = track.arc[-1], Phase.CATCH_UP, Phase.LIFT, 0.0
        else:
            self.s = s_next
            if check:
                q_cmd = self.q_cmd
                reason = self.detector.check(k, f, self._t_s, lambda: self.deviation(T_nom, q_cmd, T_meas))
                if reason is not None:
                    self._fail_in_contact(reason, k + 1)

    def _catch_up(self, k: int, f: float, n: np.ndarray, T_nom: Pose, T_meas: Pose) -> None:
        """At the stop, pen down, until the tip has caught up with it (or the time is up)."""
        cfg = self.config
        if cfg.impedance:
            self.admittance.update(f, self.dt)
        self.caught += self.dt
        lag = _across(T_nom.position + self.shift - self._tip(T_meas) - self.grip_yield, n)
        if float(lag @ lag) <= cfg.end_tolerance_m ** 2 or self.caught >= cfg.end_catch_up_s:
            self.phase = self.after
            self._events.append(ContactEnded(self.t_contact, self._t_s, self.contact_from, k))

    def _up(self, phase: Phase) -> None:
        """Up off the surface by the clearance: over an edge, then swing; to relocate, then
        settle once the drawing has been shifted in the air (:meth:`_localise`)."""
        cfg, adm = self.config, self.admittance
        adm.depth = max(-cfg.edge_clearance_m, adm.depth - cfg.lift_speed_mps * self.dt)
        if phase is Phase.HOP and adm.depth <= -cfg.edge_clearance_m:
            self.phase = Phase.SWING
        elif (phase is Phase.RELOCATE and adm.depth <= -cfg.edge_clearance_m
              and np.array_equal(self.shift, self.goal)):
            self.phase, self.settle = Phase.SETTLE, []

    def _swing(self, T_nom: Pose) -> None:
        """Round the edge in the air, at twice the turn rate, to just past it."""
        cfg = self.config
        self.s = self.track.advance(self.s, cfg.speed_mps * self.dt, 2.0 * cfg.max_turn_rate_rad_s * self.dt,
                                    here=T_nom)
        if self.s >= self.swing_end:
            self.s = min(self.track.arc[-1], self.swing_end + cfg.edge_landing_m)
            self.phase, self.settle = Phase.SETTLE, []

    def _settle(self, wrench: np.ndarray, R_hand: np.ndarray) -> None:
        """Hold in the air over the landing point, then tare again (the second half's mean)."""
        self.settle.append(wrench)
        if len(self.settle) * self.dt >= self.config.edge_settle_s:
            self.tare = np.mean(self.settle[len(self.settle) // 2:], axis=0)
            self.R_world_hand_tare = R_hand
            self.phase = Phase.APPROACH
            self.detector.reset()
            self.filter.reset(0.0)

    # -- touch, the set-point, the series -------------------------------------------------

    def _localise(self, k: int, f: float, n: np.ndarray, T_nom: Pose, T_meas: Pose) -> None:
        """Readings while tracing in band, ``spacing`` apart; the drawing's shift toward the estimate."""
        cfg, touch, adm = self.config, self.touch, self.admittance
        assert touch is not None
        if (self.phase is Phase.TRACE and abs(f - cfg.force_n) <= cfg.band_n
                and self.s - self.s_read >= touch.config.spacing):
            if self._read(k, T_meas, T_nom):
                self.goal = touch.offset
            self.s_read = self.s
        if self.phase is Phase.RELOCATE:  # in the air: shift at the lift speed, no depth to keep
            if adm.depth <= -cfg.edge_clearance_m:
                self.shift = rate_limited(self.shift, self.goal, cfg.lift_speed_mps * self.dt)
        elif self.shift is not self.goal:
            # Along the normal here the shift is taken at once and turned into depth, so the
            # command does not move (the force loop owns that direction); across the
            # surface, where the tip does move, at most localize_rate.
            shift, goal = self.shift, self.goal
            change = goal - shift
            normal = n * float(n @ change)
            moved = shift + normal + rate_limited(np.zeros(3), change - normal, cfg.localize_rate_mps * self.dt)
            adm.depth += float(n @ normal)
            self.shift = goal if np.allclose(moved, goal, rtol=0.0, atol=1e-9) else moved

    def _reading(self, T_meas: Pose, T_nom: Pose) -> tuple[np.ndarray, float, np.ndarray]:
        """(the normal n (3,), the measured tip past the planned one along n [m], the pen axis (3,))."""
        T_tip = T_meas @ self.T_tcp_pen
        n = self.normal_at(self.s, T_nom)
        return n, float(n @ (T_tip.position - T_nom.position)), T_tip.R[:, 2]

    def _target_explains(self, T_meas: Pose, T_nom: Pose) -> bool:
        """Whether a contact here is the target's offset rather than the pen's: the grip was
        measured and the touch estimate admits the reading (see the class)."""
        if not self.grip_measured or self.touch is None:
            return False
        n, reading, _ = self._reading(T_meas, T_nom)
        self.touch.forget_unless(self.source, self._hand_key)  # as the reading's add would
        return self.touch.explains(n, reading)

    def _read(self, k: int, T_meas: Pose, T_nom: Pose) -> bool:
        """One contact reading into the estimate: the measured tip past the planned one, along n."""
        assert self.touch is not None
        n, reading, axis = self._reading(T_meas, T_nom)
        accepted = self.touch.add(self.source, self._hand_key, n, reading, axis)
        self._events.append(TouchReading(k, n, reading, accepted))
        return accepted

    def _track_command(self, k: int, n: np.ndarray, T_nom: Pose) -> Pose:
        """The TCP set-point (the stroke's pose, shifted, at the admittance's depth) and its IK;
        while in contact, a residual beyond MAX_IK_RESIDUAL_M stops the stroke."""
        depth = self.admittance.depth
        away = n if self.normals is None or depth >= 0.0 else T_nom.R[:, 2]  # above the surface: up the pen
        # The apex yields in the hand under the contact force: across the surface the set-point
        # goes back by that much, so the apex that touches is on the stroke.
        T_cmd = Pose(T_nom.position + self.shift - away * depth - _across(self.grip_yield, n),
                     T_nom.quaternion) @ self.T_pen_tcp
        q_new, tcp_new = self._ik_track(T_cmd, self.q_cmd, self._fk_cached(self.q_cmd))
        self.q_cmd = q_new
        if tcp_new is not None:
            self._fk_cache = (q_new, tcp_new)
        if self.phase in (Phase.TRACE, Phase.PROBE) and self.config.detect_errors and self.ticks % 4 == 0:
            reason = self.detector.ik_residual(k, self.fk_of(q_new).distance_to(T_cmd))
            if reason is not None:
                self._fail_in_contact(reason, k + 1)
        return T_cmd

    def _grip_yield(self, n: np.ndarray, T_nom: Pose) -> np.ndarray:
        """(3,) [m, world] how far the apex yields in the hand (:class:`GripCompliance`) under
        the target force along the normal ``n``, with the pen along the planned axis of
        ``T_nom``: in full while pressing (tracing, catching up, probing), ramped in over
        GRIP_RAMP_S from the touch and out over it from the lift. From the plan, not the wrist:
        a set-point moved by the wrist's reading moves the hand, whose inertia the wrist reads
        (fed back, that diverged in the air)."""
        if self.grip.rigid:
            return self.grip_yield
        pressing = self.phase in (Phase.TRACE, Phase.CATCH_UP, Phase.PROBE)
        step = self.dt / GRIP_RAMP_S
        self._pressed = min(1.0, self._pressed + step) if pressing else max(0.0, self._pressed - step)
        if self._pressed == 0.0:
            return np.zeros(3)
        force = self.config.force_n * n
        return self._pressed * self.grip.deflection(force, T_nom.R[:, 2], self._lever)

    def _sample(self, k: int, f: float, T_nom: Pose, T_meas: Pose) -> None:
        self._events.append(SampleDue(k, self.phase.series_name, f, self.admittance.depth,
                                      self.deviation(T_nom, self.q_cmd, T_meas),
                                      self.track.start.angle_to(T_nom), self.shift))

    def _fail_in_contact(self, reason: str, next_index: int) -> None:
        """Stop with ``reason``, booking the contact up to the failed point."""
        self._events.append(ContactEnded(self.t_contact, self._t_s, self.contact_from, next_index - 1))
        raise _StrokeFailedError(Failed(reason, next_index))

    # -- kinematics -----------------------------------------------------------------------

    def deviation(self, T_nom: Pose, q_cmd: np.ndarray, T_meas: Pose) -> float:
        """Tangential deviation [m] of the pen tip (the TCP that draws), measured through the
        encoders (``T_meas``) and the in-hand pose, from the one commanded by ``q_cmd``;
        across the surface at ``T_nom`` (its normal)."""
        e = _across(self._tip(T_meas) - self._tip(self.fk_of(q_cmd)), self.normal_at(self.s, T_nom))
        return math.sqrt(float(e @ e))

    def normal_at(self, s: float, T_nom: Pose) -> np.ndarray:
        """(3,) the unit surface normal at arc length ``s`` [m]: the pen axis of ``T_nom`` (the
        pose there) without a lean, else the given normals interpolated along the track."""
        if self.normals is None:
            return T_nom.R[:, 2]
        track, k = self.track, self.track.index(s)
        if k + 1 >= len(self.normals):
            return self.normals[-1]
        span = track.arc[k + 1] - track.arc[k]
        u = 0.0 if span <= 0 else min(1.0, max(0.0, (s - track.arc[k]) / span))
        n = (1.0 - u) * self.normals[k] + u * self.normals[k + 1]
        return n / np.linalg.norm(n)

    def _tip(self, T_world_tcp: Pose) -> np.ndarray:
        """Where the pen tip is with the TCP at ``T_world_tcp`` (the in-hand pose the belief holds)."""
        return T_world_tcp.position + T_world_tcp.R @ self._tip_in_tcp

    def fk_of(self, q: np.ndarray) -> Pose:
        """The FK of a joint command, kept for the last command seen: the residual check, the
        deviation check and the sample of one control step all ask for it."""
        cached = self._fk_cache
        if cached is None or cached[0] is not q:
            cached = self._fk_cache = (q, self._fk(q))
        return cached[1]

    def _fk_cached(self, q: np.ndarray) -> Pose | None:
        cached = self._fk_cache
        return cached[1] if cached is not None and cached[0] is q else None
