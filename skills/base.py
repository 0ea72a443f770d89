"""The skill base class: a thin py_trees behaviour driven by a generator.

A skill's ``run()`` is a generator: it plans with drawbot functions, commands
the robot, and ``yield``s whenever it has advanced the plant by at most one
tick's worth of steps. ``update()`` resumes it once per tick, so a motion is
RUNNING across many ticks and snapshots stay bound to sim time. Returning
normally is SUCCESS; raising a :class:`drawbot.DrawbotError` is FAILURE with
the error as ``feedback_message``.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Generator
from typing import Any, ClassVar

import py_trees

from drawbot.bt.spec import under_inverter
from drawbot.errors import DrawbotError
from skills.context import SkillContext

log = logging.getLogger(__name__)

SkillRun = Generator[None, None, None]


class Skill(py_trees.behaviour.Behaviour):
    """Base of every registered skill: parameters in ``__init__``, the context in ``setup``.

    A FAILURE is logged as a ``skill_failed`` event (what InvalidateGrasp and GiveUpPen name
    as the cause) unless it only answers a question that picks a branch: the skill says so
    (``failure_is_cause`` False), or the tree asked for the "no" (the skill is under an
    inverter, ``inverter(HoldingPen)``)."""

    failure_is_cause: ClassVar[bool] = True

    def __init__(self, name: str, params: Any = None) -> None:
        super().__init__(name=name)
        self.params = params
        self._ctx: SkillContext | None = None
        self._run: SkillRun | None = None
        self._moving = False  # the last update advanced the plant

    @property
    def ctx(self) -> SkillContext:
        if self._ctx is None:
            raise DrawbotError(f"skill '{self.name}' was ticked before setup(context=...)")
        return self._ctx

    def setup(self, **kwargs: Any) -> None:
        context = kwargs.get("context")
        if context is not None:
            self._ctx = context

    def initialise(self) -> None:
        self.feedback_message = ""
        self._moving = False
        self._run = self.run()

    def update(self) -> py_trees.common.Status:
        if self._run is None:
            self._run = self.run()
        t0, c0 = time.perf_counter(), time.process_time()
        robot = getattr(self._ctx, "robot", None)
        if not hasattr(robot, "watch_first_step"):
            robot = None  # a scripted context without a robot interface
        if robot is not None:
            robot.watch_first_step()
        try:
            next(self._run)
        except StopIteration:
            self._run = None
            return py_trees.common.Status.SUCCESS
        except DrawbotError as exc:
            self._run = None
            self.feedback_message = str(exc)
            log.info("%s failed: %s", self.name, exc)
            if self._ctx is not None and self.failure_is_cause and not under_inverter(self):
                self._ctx.log_event("skill_failed", skill=self.name, pen=getattr(self.params, "pen", None),
                                    reason=str(exc))
            return py_trees.common.Status.FAILURE
        finally:
            self._book_time(t0, c0, robot)
        return py_trees.common.Status.RUNNING

    def _book_time(self, t0: float, c0: float, robot: Any) -> None:
        """Split this update's wall time into planning and executing, per pen.

        Work before the update's first plant step is computation (planning, perception,
        IK), unless the skill was already moving in its previous update (then it is the
        control between steps). From the first step on it is execution."""
        if self._ctx is None or robot is None:
            return
        t1 = time.perf_counter()
        first = robot.first_step_wall()
        if first is None:
            planning, executing = t1 - t0, 0.0
        elif self._moving:
            planning, executing = 0.0, t1 - t0
        else:
            planning, executing = first - t0, t1 - first
        self._moving = first is not None
        self._ctx.add_time(getattr(self.params, "pen", None), planning, executing,
                           skill=type(self).__name__, cpu=time.process_time() - c0)

    def terminate(self, new_status: py_trees.common.Status) -> None:
        if self._run is not None and new_status == py_trees.common.Status.INVALID:
            self._run.close()
            self._run = None

    def run(self) -> SkillRun:
        """The skill's work; yield once per tick while it advances the plant."""
        raise NotImplementedError
        yield  # pragma: no cover


def read_table(bb: Any, key: str) -> dict[str, Any]:
    """A copy of the per-pen table stored under ``key`` (empty when never written)."""
    return dict(bb.get(key)) if bb.exists(key) else {}


def set_entry(bb: Any, key: str, name: str, value: Any) -> None:
    """Write ``value`` as entry ``name`` of the per-pen table under ``key`` (a new dict each
    time, so the blackboard's activity stream sees every write)."""
    table = read_table(bb, key)
    table[name] = value
    bb.set(key, table)
