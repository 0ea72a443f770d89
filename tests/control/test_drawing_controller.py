"""The drawing controller against contact models, without a simulator.

The arm is a point TCP that follows its command with a first-order lag (``tau_s``) and
gives way to the contact force through a spring (``k_arm``); the surface is a solid of
half-spaces (or a union of them) pressing back through a spring (``k_surface``) along the
normal of the face the tip is least deep in. The wrist sensor reads minus the load on
the hand (contact force and the hand's and pen's weight) in the hand frame, with
Gaussian noise. The pen is the TCP (the in-hand pose is the identity), its axis the
TCP's z; the believed surface is the plane z = 0 unless a test says otherwise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from drawbot.control.compliance import MEASURED_LEVER_M, GripCompliance
from drawbot.control.detection import MOVED_IN_HAND
from drawbot.control.drawing import DrawingController, TrackIk, Wrist
from drawbot.control.drawing_config import DrawingConfig
from drawbot.control.events import (
    Command,
    ContactEnded,
    EdgeAhead,
    Failed,
    Measurement,
    Phase,
    SampleDue,
    TargetAway,
    Touched,
    TouchReading,
)
from drawbot.control.touch import TouchEstimate
from drawbot.geometry import Pose
from drawbot.geometry.track import PoseTrack

PLANT_DT_S = 1.0 / 240.0
WEIGHT_N = 6.0  # the hand's and the pen's, seen by the wrist sensor
CONFIG = DrawingConfig()


@dataclass(frozen=True)
class HalfSpace:
    """The solid side of a plane through ``point`` (3,) [m] with outward unit ``normal`` (3,)."""

    point: tuple[float, float, float]
    normal: tuple[float, float, float]

    def depth(self, p: np.ndarray) -> float:
        return -float((p - np.asarray(self.point)) @ np.asarray(self.normal))


@dataclass(frozen=True)
class Solid:
    """The intersection of half-spaces (a box corner, a fold); several solids are a union."""

    faces: tuple[HalfSpace, ...]

    def contact(self, p: np.ndarray) -> tuple[float, np.ndarray]:
        """(depth [m] the point is inside, the outward normal of the nearest face)."""
        depths = [f.depth(p) for f in self.faces]
        i = int(np.argmin(depths))
        return max(0.0, depths[i]), np.asarray(self.faces[i].normal, dtype=float)


def _plane(z: float = 0.0) -> tuple[Solid, ...]:
    return (Solid((HalfSpace((0.0, 0.0, z), (0.0, 0.0, 1.0)),)),)


@dataclass
class ContactWorld:
    """The arm and the surface; :meth:`advance` is one control period."""

    solids: tuple[Solid, ...]
    tau_s: float = 0.03
    k_arm: float = 10000.0  # N/m, the arm's position loop at the TCP
    k_surface: float = 5000.0  # N/m
    sigma_n: float = 0.1  # wrist noise per reading [N]
    seed: int = 0
    tip_free: np.ndarray = field(default_factory=lambda: np.zeros(3))
    quat: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 0.0, 1.0]))
    t_s: float = 0.0

    def __post_init__(self) -> None:
        self.rng = np.random.default_rng(self.seed)
        self._settle()

    def _settle(self) -> None:
        """Where the tip sits, pushed out of the surface, and the force [N] on it (world)."""
        k = self.k_arm * self.k_surface / (self.k_arm + self.k_surface)
        depth, normal = max((s.contact(self.tip_free) for s in self.solids), key=lambda c: c[0])
        self.force_world = k * depth * normal
        self.tip = self.tip_free + self.force_world / self.k_arm

    def place(self, T_world_tcp: Pose) -> None:
        self.tip_free = T_world_tcp.position.copy()
        self.quat = T_world_tcp.quaternion.copy()
        self._settle()

    @property
    def pen_force_n(self) -> float:
        """The true contact force along the pen axis [N] (what the controller estimates)."""
        return float(self.force_world @ Pose((0, 0, 0), self.quat).R[:, 2])

    def wrench(self, noisy: bool = True) -> np.ndarray:
        R = Pose((0, 0, 0), self.quat).R
        load = self.force_world + np.array([0.0, 0.0, -WEIGHT_N])
        w = np.zeros(6)
        w[:3] = -(R.T @ load)
        if noisy:  # the mean of a control period's readings
            w[:3] += self.rng.normal(0.0, self.sigma_n / math.sqrt(CONFIG.control_every), 3)
        return w

    def measure(self) -> Measurement:
        return Measurement(Pose(self.tip, self.quat), self.wrench(), self.t_s)

    def advance(self, command: Command) -> None:
        q = command.q_to
        dt = PLANT_DT_S * CONFIG.control_every
        self.tip_free = self.tip_free + (q[:3] - self.tip_free) * (1.0 - math.exp(-dt / self.tau_s))
        self.quat = q[3:] / np.linalg.norm(q[3:])
        self.t_s += dt
        self._settle()


def _fk(q: np.ndarray) -> Pose:
    return Pose(q[:3], q[3:])


def _ik_exact(T: Pose, q_seed: np.ndarray, seed_tcp: Pose | None) -> tuple[np.ndarray, Pose | None]:
    return np.concatenate([T.position, T.quaternion]), T


def _line(length_m: float, step_m: float = 1e-3, z: float = 0.0) -> np.ndarray:
    """Pen poses (N, 4, 4) along world x on the plane z, the pen along +z."""
    n = int(round(length_m / step_m)) + 1
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, 0, 3] = np.arange(n) * step_m
    T[:, 2, 3] = z
    return T


@dataclass
class Run:
    """One stroke's steps: the phase, time, true force and tip after each, and the events."""

    phases: list[Phase] = field(default_factory=list)
    t_s: list[float] = field(default_factory=list)
    force_n: list[float] = field(default_factory=list)
    tips: list[np.ndarray] = field(default_factory=list)
    events: list[object] = field(default_factory=list)
    done: bool = False

    def of(self, kind: type) -> list:
        return [e for e in self.events if isinstance(e, kind)]

    @property
    def failure(self) -> Failed | None:
        failed = self.of(Failed)
        return failed[0] if failed else None

    def sequence(self) -> list[Phase]:
        """The phases in the order they were entered."""
        return [p for i, p in enumerate(self.phases) if i == 0 or p is not self.phases[i - 1]]


def _draw(world: ContactWorld, T_pens: np.ndarray, config: DrawingConfig = CONFIG, start: int = 0,
          touch: TouchEstimate | None = None, probe: bool = False, ik: TrackIk = _ik_exact,
          max_s: float = 30.0, normals: np.ndarray | None = None, grip_measured: bool = False) -> Run:
    """The controller stepped against ``world`` from ``approach`` above the first pose (along
    its axis); ``normals`` (N, 3) the surface's where the pen leans off it."""
    track = PoseTrack(T_pens)
    T0 = track.start
    T_pre = Pose(T0.position + config.approach_m * T0.R[:, 2], T0.quaternion)
    world.place(T_pre)
    q_pre = np.concatenate([T_pre.position, T_pre.quaternion])
    tare = world.wrench(noisy=False)
    wrist = Wrist(tare, T0.R, Pose(), np.array([0.0, 0.0, 1.0]), world.sigma_n)
    ctl = DrawingController(config, track, start, 0, Pose(), q_pre, wrist, PLANT_DT_S, ik, _fk, touch=touch,
                            source="pen", probe=probe, normals=normals, grip_measured=grip_measured)
    run = Run()
    while world.t_s < max_s:
        command = ctl.step(world.measure())
        run.events += command.events
        if command.done:
            run.done = True
            break
        world.advance(command)
        run.phases.append(ctl.phase)
        run.t_s.append(world.t_s)
        run.force_n.append(world.pen_force_n)
        run.tips.append(world.tip.copy())
    return run


def test_the_force_settles_at_the_target_on_a_spring_surface_with_noise() -> None:
    """A 30 mm line at 20 mm/s on a flat 3333 N/m contact, 0.1 N noise per reading: within
    0.3 s of touching, the true force stays within 0.3 N of 3 N for the rest of the stroke,
    the tip within 0.1 mm of the line's plane's contact depth; then the pen lifts clear."""
    world = ContactWorld(_plane())
    run = _draw(world, _line(0.03))
    assert run.done and run.failure is None
    assert run.sequence() == [Phase.APPROACH, Phase.TRACE, Phase.CATCH_UP, Phase.LIFT]
    t_touch = next(t for t, p in zip(run.t_s, run.phases, strict=True) if p is Phase.TRACE)
    held = [f for t, f, p in zip(run.t_s, run.force_n, run.phases, strict=True)
            if t >= t_touch + 0.3 and p in (Phase.TRACE, Phase.CATCH_UP)]
    assert len(held) > 60 and max(abs(f - 3.0) for f in held) < 0.3, (min(held), max(held))
    assert run.force_n[-1] == 0.0 and run.tips[-1][2] > 0.011  # lifted back to the approach height
    (contact,) = run.of(ContactEnded)
    assert contact.start_index == 0 and contact.end_index == 30
    rows = run.of(SampleDue)
    assert rows and {r.phase for r in rows} >= {"approach", "trace", "lift"}


def test_a_surface_3_mm_further_than_believed_is_found_and_read() -> None:
    """The plane 3 mm below the believed one: the approach goes on until the force is there,
    the force settles at the target, and the first contact reading says -3 mm less the
    surface's own give at the touch force (0.6 x 3 N / 5000 N/m = 0.36 mm), within 0.05 mm."""
    world = ContactWorld(_plane(-0.003), sigma_n=0.0)
    touch = TouchEstimate()
    run = _draw(world, _line(0.02), touch=touch)
    assert run.done and run.failure is None
    first = run.of(TouchReading)[0]
    assert first.accepted and abs(first.reading_m - (-0.003 - 1.8 / 5000.0)) < 5e-5, first.reading_m
    traced = [f for p, f in zip(run.phases, run.force_n, strict=True) if p is Phase.TRACE]
    assert abs(traced[-1] - 3.0) < 0.1
    assert touch.readings >= 2


def test_contact_this_far_past_the_believed_surface_says_the_pen_has_moved_in_the_hand() -> None:
    """The plane 8 mm below: more than max_contact_depth (5 mm). Drawing stops at the first
    point (nothing skipped), with the kind that skipping points cannot recover."""
    run = _draw(ContactWorld(_plane(-0.008)), _line(0.02), start=7)
    failure = run.failure
    assert failure is not None and failure.kind == MOVED_IN_HAND and failure.next_index == 7
    assert failure.reason.startswith(MOVED_IN_HAND) and failure.reason.endswith("at stroke 0 point 7")
    depth_mm = float(failure.reason.split("contact ")[1].split(" mm")[0])
    assert 8.0 <= depth_mm <= 9.0  # the plane's 8 mm, the springs' give at 1.8 N and the filter's lag
    assert not run.of(ContactEnded)


def test_with_the_grip_measured_a_first_contact_that_far_past_is_the_target_moved() -> None:
    """The same plane 8 mm below, but the pen's in-hand pose was measured for this grip and
    nothing has touched the target yet: the contact is the target's offset (TargetAway), read
    into the estimate, and the line is drawn from point 7 without a failure."""
    touch = TouchEstimate()
    run = _draw(ContactWorld(_plane(-0.008), sigma_n=0.0), _line(0.02), start=7, touch=touch, grip_measured=True)
    assert run.done and run.failure is None
    (away,) = run.of(TargetAway)
    assert away.index == 7 and 0.008 <= away.depth_m <= 0.009
    first = run.of(TouchReading)[0]
    assert first.accepted and abs(first.reading_m - (-0.008 - 1.8 / 5000.0)) < 5e-5, first.reading_m
    assert Phase.TRACE in run.phases and touch.readings >= 2
    assert abs(touch.offset[2] + 0.008) < 0.001  # the plane's offset along its normal, found
    (contact,) = run.of(ContactEnded)
    assert contact.start_index == 7 and contact.end_index == 27  # the track's 21 points, numbered from 7


def test_a_contact_the_estimate_rules_out_is_the_pen_even_with_the_grip_measured() -> None:
    """Earlier readings pinned the target where the belief has it (a tilted set of normals,
    0 mm each): a contact 8 mm past it cannot be the target's, so the pen has moved in the
    hand although its grip was measured."""
    touch = TouchEstimate()
    for n in ([0.0, 0.0, 1.0], [0.3, 0.0, 0.954], [0.0, 0.3, 0.954], [-0.3, 0.0, 0.954]) * 3:
        touch.add("earlier", [0.0] * 7, n, 0.0)
    run = _draw(ContactWorld(_plane(-0.008)), _line(0.02), start=7, touch=touch, grip_measured=True)
    failure = run.failure
    assert failure is not None and failure.kind == MOVED_IN_HAND and failure.next_index == 7
    assert not run.of(TargetAway)


def test_a_tip_held_back_fails_on_deviation_and_resumes_after_the_failed_point() -> None:
    """A snag at x = 8 mm holds the tip back (the arm gives way at 10000 N/m): once the tip
    is 3 mm behind its command the stroke stops at that point, and drawing resumes at the
    next one; the contact up to there is booked."""
    snag = Solid((HalfSpace((0.0, 0.0, 0.0), (0.0, 0.0, 1.0)),))
    wall = Solid((HalfSpace((0.008, 0.0, 0.0), (-1.0, 0.0, 0.0)), HalfSpace((0.0, 0.0, 0.01), (0.0, 0.0, 1.0))))
    world = ContactWorld((snag, wall), k_surface=1e6)
    run = _draw(world, _line(0.03))
    failure = run.failure
    assert failure is not None and failure.reason.startswith("TCP deviation"), failure
    k = int(failure.reason.split("point ")[1])
    assert failure.next_index == k + 1 and failure.index == k
    assert 10 <= k <= 12  # the command 3 mm past the snag, within the lag
    (contact,) = run.of(ContactEnded)
    assert contact.end_index == k and contact.start_index == 0


def test_an_arm_that_cannot_reach_fails_on_the_ik_residual() -> None:
    """IK that stops at x = 10 mm: the residual passes 1 mm at the point after 11 mm."""
    def ik_clamped(T: Pose, q_seed: np.ndarray, seed_tcp: Pose | None) -> tuple[np.ndarray, Pose | None]:
        p = T.position.copy()
        p[0] = min(p[0], 0.010)
        return np.concatenate([p, T.quaternion]), None

    run = _draw(ContactWorld(_plane()), _line(0.03), ik=ik_clamped)
    failure = run.failure
    assert failure is not None and "IK residual" in failure.reason, failure
    k = int(failure.reason.split("point ")[1].split(" ")[0])
    assert 11 <= k <= 12 and failure.next_index == k + 1


def test_contact_lost_past_a_cliff_is_reported() -> None:
    """The surface ends at x = 10 mm (a 30 mm drop): the force falls away, and after
    loss_time (0.3 s, within 0.1 s) below a quarter of the target the stroke stops saying so."""
    top = Solid((HalfSpace((0.0, 0.0, 0.0), (0.0, 0.0, 1.0)), HalfSpace((0.010, 0.0, 0.0), (1.0, 0.0, 0.0))))
    floor = Solid((HalfSpace((0.0, 0.0, -0.03), (0.0, 0.0, 1.0)),))
    run = _draw(ContactWorld((top, floor)), _line(0.04))
    failure = run.failure
    assert failure is not None and failure.reason.startswith("contact lost at stroke 0 point"), failure
    k = int(failure.reason.split("point ")[1].split(" ")[0])
    assert 15 <= k <= 18  # 0.3 s at 20 mm/s past the cliff, after the filter's lag
    t_touch = next(t for t, p in zip(run.t_s, run.phases, strict=True) if p is Phase.TRACE)
    t_low = next(t for t, f in zip(run.t_s, run.force_n, strict=True) if t > t_touch + 0.1 and f < 0.25 * 3.0)
    # loss_time after the force fell, plus the filter's lag and the check every other step
    assert 0.3 <= run.t_s[-1] - t_low <= 0.4


def test_a_ramp_steeper_than_the_admittance_can_follow_is_excess_force() -> None:
    """A 40 deg ramp from x = 10 mm, where the belief has a flat surface: at 20 mm/s the
    surface rises at 17 mm/s, faster than the 10 mm/s admittance; the force passes 12 N."""
    ramp = Solid((HalfSpace((0.010, 0.0, 0.0), (-math.sin(math.radians(40)), 0.0, math.cos(math.radians(40)))),))
    run = _draw(ContactWorld(_plane() + (ramp,)), _line(0.04))
    failure = run.failure
    assert failure is not None and failure.reason.startswith("excess force"), failure
    assert float(failure.reason.split()[2]) > 12.0
    assert run.of(ContactEnded)[0].end_index == failure.index


def _box_edge() -> np.ndarray:
    """20 mm along the top (z = 0) to the edge at x = 0, the pen turned 90 deg about y over
    0.45 mm round it, then 20 mm down the side face (x = 0)."""
    top = [(x, 0.0, 0.0, 0.0) for x in np.arange(-0.020, 0.0, 0.001)]
    turn = [(0.00005 * math.sin(a), 0.0, 0.00005 * math.cos(a) - 0.00005, a)
            for a in np.radians(np.arange(0.0, 91.0, 10.0))]
    side = [(0.0, 0.0, -z, math.pi / 2) for z in np.arange(0.001, 0.021, 0.001)]
    pts = top + turn + side
    T = np.tile(np.eye(4), (len(pts), 1, 1))
    for i, (x, y, z, a) in enumerate(pts):
        T[i, :3, :3] = Rotation.from_euler("y", a).as_matrix()
        T[i, :3, 3] = (x, y, z)
    return T


def test_the_pen_hops_a_sharp_edge_lift_swing_settle_approach() -> None:
    """A box edge: the pen stops at it, lifts 3 mm, swings round in the air (no contact,
    2.4 mm clear of the corner at least), settles, tares again (the 6 N weight seen from a
    hand turned 90 deg) and lands on the side face at the target force; two contacts, no error."""
    box = Solid((HalfSpace((0.0, 0.0, 0.0), (0.0, 0.0, 1.0)), HalfSpace((0.0, 0.0, 0.0), (1.0, 0.0, 0.0))))
    run = _draw(ContactWorld((box,)), _box_edge())
    assert run.done and run.failure is None
    assert run.sequence() == [Phase.APPROACH, Phase.TRACE, Phase.CATCH_UP, Phase.HOP, Phase.SWING, Phase.SETTLE,
                              Phase.APPROACH, Phase.TRACE, Phase.CATCH_UP, Phase.LIFT]
    assert len(run.of(EdgeAhead)) == 1 and len(run.of(Touched)) == 2
    swing = [(f, tip) for p, f, tip in zip(run.phases, run.force_n, run.tips, strict=True) if p is Phase.SWING]
    assert max(f for f, _ in swing) == 0.0
    # Round the corner at the clearance (3 mm), less the arm's lag behind the lift (0.6 mm).
    assert min(float(np.linalg.norm(tip)) for _, tip in swing) > 0.0024
    second = [f for i, (p, f) in enumerate(zip(run.phases, run.force_n, strict=True))
              if p is Phase.TRACE and i > run.phases.index(Phase.SWING)]
    assert abs(second[-1] - 3.0) < 0.3
    first, other = run.of(ContactEnded)
    assert first.end_index <= 20 and other.start_index > 20


def test_a_gentle_fold_is_drawn_in_contact() -> None:
    """A 15 deg fold (below edge_turn, 25 deg) at x = 10 mm: the pen turns over it in
    contact; the force stays within the band (1 N) of the target all the while."""
    a = math.radians(15.0)
    fold = Solid((HalfSpace((0.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
                  HalfSpace((0.010, 0.0, 0.0), (math.sin(a), 0.0, math.cos(a)))))
    top = [(x, 0.0) for x in np.arange(0.0, 0.0105, 0.001)]
    down = [(0.010 + d * math.cos(a), -d * math.sin(a)) for d in np.arange(0.001, 0.0205, 0.001)]
    T = np.tile(np.eye(4), (len(top) + len(down), 1, 1))
    for i, (x, z) in enumerate(top + down):
        T[i, :3, :3] = Rotation.from_euler("y", a if i >= len(top) else 0.0).as_matrix()
        T[i, :3, 3] = (x, 0.0, z)
    run = _draw(ContactWorld((fold,)), T)
    assert run.done and run.failure is None and not run.of(EdgeAhead)
    t_touch = next(t for t, p in zip(run.t_s, run.phases, strict=True) if p is Phase.TRACE)
    traced = [f for t, p, f in zip(run.t_s, run.phases, run.force_n, strict=True)
              if p is Phase.TRACE and t > t_touch + 0.3]
    assert max(abs(f - 3.0) for f in traced) < 1.0, (min(traced), max(traced))


def test_the_pen_stays_down_at_a_stroke_end_until_the_tip_has_caught_up() -> None:
    """An arm lagging 0.06 s (1.2 mm at 20 mm/s): at the end the set-point waits, pen down
    at the target force, until the tip is within end_tolerance (0.1 mm) of the last point,
    which takes less than end_catch_up (0.3 s)."""
    world = ContactWorld(_plane(), tau_s=0.06, sigma_n=0.0)
    run = _draw(world, _line(0.02))
    assert run.done and run.failure is None
    caught = [i for i, p in enumerate(run.phases) if p is Phase.CATCH_UP]
    assert caught, run.sequence()
    assert 0.020 - run.tips[caught[0]][0] > 0.001  # the tip was well behind when the set-point stopped
    assert min(run.force_n[i] for i in caught) > 0.6 * 3.0  # held down
    assert run.t_s[caught[-1]] - run.t_s[caught[0]] < 0.3 - 0.02
    (contact,) = run.of(ContactEnded)
    assert contact.end_index == 20
    assert abs(0.020 - run.tips[caught[-1]][0]) <= 1e-4  # the tip when the pen lifted


def test_a_probe_touches_reads_once_and_lifts() -> None:
    """A probe at point 5 of a line on the plane 1 mm below: approach, hold probe_dwell,
    one accepted reading of -1 mm less the surface's give at 3 N (0.6 mm), within 0.05 mm,
    lift; no drawing along the line."""
    world = ContactWorld(_plane(-0.001), sigma_n=0.0)
    touch = TouchEstimate()
    run = _draw(world, _line(0.02)[5:], start=5, touch=touch, probe=True)
    assert run.done and run.failure is None
    assert run.sequence() == [Phase.APPROACH, Phase.PROBE, Phase.LIFT]
    (reading,) = run.of(TouchReading)
    assert reading.index == 5 and reading.accepted and abs(reading.reading_m - (-0.001 - 3.0 / 5000.0)) < 5e-5
    assert max(abs(tip[0] - 0.005) for tip in run.tips) < 1e-6
    assert {r.phase for r in run.of(SampleDue)} >= {"trace"}  # the hold counts as tracing in the series


def test_a_leaning_pen_holds_the_normal_force_at_the_target_and_lifts_up_its_axis() -> None:
    """The pen leaned 30 deg off the plane's normal (a frictionless contact: the force is along
    the normal, its share along the axis F_n cos 30 deg): given the normals, the controller
    holds the true normal force within 0.3 N of 3 N and the tip on the line, and lifts along
    the pen axis; reading along the axis instead it would press to 3 / cos 30 deg = 3.46 N."""
    cos30 = math.cos(np.radians(30.0))
    T = _line(0.03)
    T[:, :3, :3] = Rotation.from_rotvec([0.0, np.radians(30.0), 0.0]).as_matrix()
    axis = T[0, :3, 2]

    def held_normal_force(run: Run) -> list[float]:
        t_touch = next(t for t, p in zip(run.t_s, run.phases, strict=True) if p is Phase.TRACE)
        return [f / cos30 for t, f, p in zip(run.t_s, run.force_n, run.phases, strict=True)
                if t >= t_touch + 0.3 and p is Phase.TRACE]

    world = ContactWorld(_plane())
    run = _draw(world, T, normals=np.tile([0.0, 0.0, 1.0], (len(T), 1)))
    assert run.done and run.failure is None
    assert run.sequence() == [Phase.APPROACH, Phase.TRACE, Phase.CATCH_UP, Phase.LIFT]
    held = held_normal_force(run)
    assert len(held) > 60 and max(abs(f - 3.0) for f in held) < 0.3, (min(held), max(held))
    traced = [tip for tip, p in zip(run.tips, run.phases, strict=True) if p is Phase.TRACE]
    assert max(abs(tip[1]) for tip in traced) < 1e-4  # on the line across the surface
    lift = run.tips[-1] - T[-1, :3, 3]
    assert np.linalg.norm(np.cross(lift, axis)) < 1e-4 and lift @ axis > 0.011  # up the pen
    axial = held_normal_force(_draw(ContactWorld(_plane()), T))  # no normals: the axial share held
    assert abs(float(np.mean(axial)) - 3.0 / cos30) < 0.1, np.mean(axial)


@dataclass
class YieldingGripWorld(ContactWorld):
    """:class:`ContactWorld` with the pen's apex ``lever_m`` down the axis from the TCP, and the
    apex yielding in the hand by ``grip`` under the contact force (the plant's measured figure)."""

    lever_m: float = MEASURED_LEVER_M
    grip: GripCompliance = field(default_factory=GripCompliance)

    def _settle(self) -> None:
        axis = Pose((0, 0, 0), self.quat).R[:, 2]
        apex_free = self.tip_free - self.lever_m * axis
        depth, normal = max((s.contact(apex_free) for s in self.solids), key=lambda c: c[0])
        k = self.k_arm * self.k_surface / (self.k_arm + self.k_surface)
        self.force_world = k * depth * normal
        self.tcp = self.tip_free + self.force_world / self.k_arm
        self.tip = self.tcp - self.lever_m * axis + self.grip.deflection(self.force_world, axis, self.lever_m)

    def measure(self) -> Measurement:
        return Measurement(Pose(self.tcp, self.quat), self.wrench(), self.t_s)


def test_a_leaning_pen_that_yields_in_the_hand_is_set_back_so_its_apex_stays_on_the_line() -> None:
    """Leaning 25 deg across a line on a plane, the apex yields 0.5 mm away from the lean under
    the 3 N; the controller, told the grip's compliance, moves its set-point back so the apex
    stays within 0.1 mm of the line (measured: 0.004 mm); taking the grip for rigid it draws
    0.64 mm off."""
    T = _line(0.03)
    T[:, :3, :3] = Rotation.from_rotvec([np.radians(25.0), 0.0, 0.0]).as_matrix()  # the cap leans to -y
    normals = np.tile([0.0, 0.0, 1.0], (len(T), 1))

    def drawn_across(grip: GripCompliance) -> list[float]:
        world = YieldingGripWorld(_plane(), sigma_n=0.02)
        track = PoseTrack(T)
        T_pen_tcp = Pose((0.0, 0.0, MEASURED_LEVER_M))
        T_pre = Pose(T[0, :3, 3] + CONFIG.approach_m * T[0, :3, 2], track.start.quaternion) @ T_pen_tcp
        world.place(T_pre)
        wrist = Wrist(world.wrench(noisy=False), T_pre.R, Pose(), np.array([0.0, 0.0, 1.0]), world.sigma_n, grip)
        ctl = DrawingController(CONFIG, track, 0, 0, T_pen_tcp, np.concatenate([T_pre.position, T_pre.quaternion]),
                                wrist, PLANT_DT_S, _ik_exact, _fk, normals=normals)
        across, t_touch = [], None
        while world.t_s < 10.0:
            command = ctl.step(world.measure())
            if command.done:
                break
            world.advance(command)
            if ctl.phase is Phase.TRACE:
                t_touch = world.t_s if t_touch is None else t_touch
                if world.t_s > t_touch + 0.3:
                    across.append(float(world.tip[1]))
        assert ctl.phase is Phase.DONE and len(across) > 50
        return across

    modelled = drawn_across(GripCompliance())
    assert max(abs(y) for y in modelled) < 1e-4, (min(modelled), max(modelled))
    rigid = drawn_across(GripCompliance(0.0, 0.0))
    assert min(abs(y) for y in rigid) > 4e-4, (min(rigid), max(rigid))
