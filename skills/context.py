"""What a skill receives in ``setup(context=...)``: the robot, the camera and the belief.

The plant itself is not here: skills act only through the robot and camera
protocols of :mod:`drawbot.interfaces` (no client id, no rendered images), and
plan only in the belief world.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from drawbot.config.scene import SceneConfig
from drawbot.interfaces import Camera, Robot
from drawbot.trajectory.limits import JointLimits, panda_limits
from drawbot.trajectory.timing import JointTrajectory

log = logging.getLogger("drawbot.events")

if TYPE_CHECKING:
    from sim.belief import Belief


@dataclass
class SkillContext:
    """Shared handles for the skills of one run: the robot and camera protocols, the belief
    (planning world), the scene, and the run's seed, which every random choice of a skill
    or of the perception it calls is drawn from."""

    robot: Robot
    camera: Camera
    belief: Belief
    scene: SceneConfig
    steps_per_tick: int = 24
    limits: JointLimits = field(default_factory=lambda: panda_limits(0.3))
    seed: int = 0
    events: list[dict[str, Any]] = field(default_factory=list)
    samples: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    #: wall seconds per pen ("" for skills of no pen): {"planning": s, "executing": s}
    timing: dict[str, dict[str, float]] = field(default_factory=dict)
    #: per skill (its class name): {"updates": n, "planning": s, "executing": s, "cpu": s} (wall
    #: seconds split as in ``timing``; CPU seconds of the process over the same updates)
    skill_timing: dict[str, dict[str, float]] = field(default_factory=dict)
    #: told of every timed motion a skill starts to follow (what it is, the trajectory), when
    #: set: a recording draws the planned transfers this way
    on_motion: Callable[[str, JointTrajectory], None] | None = None

    def log_event(self, kind: str, **data: Any) -> None:
        """Record an event (grasp chosen or rejected, inspection, ...) for metrics and the report."""
        self.events.append({"kind": kind, "sim_time": self.robot.sim_time, **data})
        log.info("t=%.2f s %s %s", self.robot.sim_time, kind,
                 ", ".join(f"{k}={v}" for k, v in data.items() if k not in ("T_tcp_pen",)))

    def record_sample(self, series: str, **data: Any) -> None:
        """Append one row to a sampled time series (drawing force and deviation, ...), written
        to the run folder's ``samples.json`` for plots."""
        self.samples.setdefault(series, []).append({"t": round(self.robot.sim_time, 4), **data})

    def add_time(self, pen: str | None, planning: float, executing: float,
                 skill: str = "", cpu: float = 0.0) -> None:
        """Book wall time of one skill update (see :meth:`skills.base.Skill.update`), per pen
        and, when ``skill`` is named, per skill with the update's ``cpu`` seconds."""
        row = self.timing.setdefault(pen or "", {"planning": 0.0, "executing": 0.0})
        row["planning"] += planning
        row["executing"] += executing
        if skill:
            per = self.skill_timing.setdefault(skill, {"updates": 0, "planning": 0.0, "executing": 0.0, "cpu": 0.0})
            per["updates"] += 1
            per["planning"] += planning
            per["executing"] += executing
            per["cpu"] += cpu
