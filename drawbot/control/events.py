"""What goes into the drawing controller each control step, and what comes out.

In: a :class:`Measurement` (the TCP through the encoders, the wrist wrench, the time).
Out: a :class:`Command` (the joint set-point to stream until the next step) with the
events of the step, in the order they happened. The controller's :class:`Phase` says
what the pen is doing.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from drawbot.geometry import Pose


class Phase(enum.Enum):
    """What the pen is doing (the values name the phases in the drawing series and the log)."""

    APPROACH = "approach"
    RELOCATE = "relocate"
    TRACE = "trace"
    PROBE = "probe"
    CATCH_UP = "catch_up"
    HOP = "hop"
    SWING = "swing"
    SETTLE = "settle"
    LIFT = "lift"
    DONE = "done"

    @property
    def series_name(self) -> str:
        """The phase's name in the drawing series: a probe's hold, in contact at the target
        force, is 'trace' there (the ablation tables count those rows as tracing)."""
        return "trace" if self is Phase.PROBE else self.value


@dataclass(frozen=True)
class Measurement:
    """One control step's reading: T_world_tcp [m] through the encoders (the belief's
    kinematics of the measured joints), the wrist wrench (6,) [N, N m] in the hand frame
    (the mean over the last control period's plant steps) and the time [s]."""

    T_world_tcp: Pose
    wrench: np.ndarray
    t_s: float


@dataclass(frozen=True)
class Touched:
    """The approach met the surface at point ``index`` (0.6 of the target force)."""

    index: int


@dataclass(frozen=True)
class Relocating:
    """The first touch moved the drawing ``across_m`` across the surface, more than the
    controller shifts in contact: the pen lifts, shifts to ``offset_m`` (3,) [m, world] in
    the air and lands again."""

    index: int
    offset_m: np.ndarray
    across_m: float


@dataclass(frozen=True)
class EdgeAhead:
    """A sharp edge after point ``index``: the pen stops there to hop over it."""

    index: int


@dataclass(frozen=True)
class ContactEnded:
    """The pen was in contact from ``t_start_s`` at point ``start_index`` to ``t_end_s`` at
    ``end_index`` (times [s])."""

    t_start_s: float
    t_end_s: float
    start_index: int
    end_index: int


@dataclass(frozen=True)
class TouchReading:
    """One contact reading at point ``index``: the measured tip ``reading_m`` [m] past the
    planned one along the planned ``normal`` (3,); ``accepted`` false when the estimate gated
    it out."""

    index: int
    normal: np.ndarray
    reading_m: float
    accepted: bool


@dataclass(frozen=True)
class TargetAway:
    """The approach met the surface at point ``index`` ``depth_m`` [m] past the believed one
    (negative: short of it), further than a pen that moved in the hand is told by, and the
    contact is read as the target's offset instead: the pen's in-hand pose was measured for
    this grip and the touch estimate can explain the reading."""

    index: int
    depth_m: float


@dataclass(frozen=True)
class ProbeFailed:
    """A probe at point ``index`` read nothing: ``reason`` says why."""

    index: int
    reason: str


@dataclass(frozen=True)
class SampleDue:
    """One row of the drawing series (every few control steps): the filtered force [N],
    the commanded tip's depth below the believed surface [m], the tip's deviation across
    the surface [m], how far the pen has turned since the stroke's start [rad] and the
    drawing's shift (3,) [m, world] by the target's offset found by touch. ``phase`` is the
    series' name for the phase (a probe's hold is 'trace')."""

    index: int
    phase: str
    force_n: float
    depth_m: float
    deviation_m: float
    turn_rad: float
    shift_m: np.ndarray


@dataclass(frozen=True)
class Failed:
    """Drawing stopped: ``reason``; drawing resumes at point ``next_index``. ``kind`` marks
    errors that skipping a point cannot recover (``MOVED_IN_HAND``), empty otherwise."""

    reason: str
    next_index: int
    kind: str = ""

    @property
    def index(self) -> int:
        """The point the error is booked at (the one before ``next_index``)."""
        return self.next_index - 1


Event = (Touched | Relocating | EdgeAhead | ContactEnded | TouchReading | TargetAway | ProbeFailed | SampleDue
         | Failed)


@dataclass(frozen=True)
class Command:
    """The joint set-point (7,) [rad] to move linearly from ``q_from`` to ``q_to`` over the
    control period (``q_to`` reached at its last plant step), the TCP set-point it solves
    (T_world_tcp [m]) and the step's events. ``done``: the stroke is over (the pen lifted,
    or it failed: then the last event is :class:`Failed`); nothing is to be streamed."""

    q_from: np.ndarray
    q_to: np.ndarray
    T_world_tcp: Pose | None
    events: tuple[Event, ...]
    done: bool = False

    @property
    def failed(self) -> Failed | None:
        """The step's failure, if it failed."""
        last = self.events[-1] if self.events else None
        return last if isinstance(last, Failed) else None
