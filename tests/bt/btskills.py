"""Throwaway skills for the tree tests: scripted leaves with typed parameters.

They live in their own module (not conftest.py) so that their type hints resolve
against a module name no other test folder shares.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import py_trees

from drawbot.bt.registry import quantity

StatusName = Literal["SUCCESS", "FAILURE", "RUNNING"]


@dataclass(frozen=True)
class PickParams:
    pen: str
    lift: float = quantity("length", 0.10)
    approach: tuple[float, float, float] = quantity("length", (0.0, 0.0, 0.05))
    mode: Literal["top", "side"] = "top"
    attempts: int = 1
    wait: float | None = quantity("time", None)


class Pick(py_trees.behaviour.Behaviour):
    """Stores its parameters and succeeds."""

    def __init__(self, name: str, params: PickParams) -> None:
        super().__init__(name)
        self.params = params

    def update(self) -> py_trees.common.Status:
        return py_trees.common.Status.SUCCESS


@dataclass(frozen=True)
class ScriptParams:
    statuses: tuple[StatusName, ...] = ("SUCCESS",)
    feedback: tuple[str, ...] = ()
    key: str = ""


class Script(py_trees.behaviour.Behaviour):
    """Returns ``statuses`` one per update (then repeats the last), optionally writing ``key``.

    Writes the number of updates so far to blackboard ``key`` when ``key`` is set;
    sets ``feedback_message`` from ``feedback`` by the same index.
    """

    def __init__(self, name: str, params: ScriptParams) -> None:
        super().__init__(name)
        self.params = params
        self.count = 0
        if params.key:
            self.bb = self.attach_blackboard_client(name=name)
            self.bb.register_key(params.key, access=py_trees.common.Access.WRITE)

    def update(self) -> py_trees.common.Status:
        i = min(self.count, len(self.params.statuses) - 1)
        self.count += 1
        if self.params.feedback:
            self.feedback_message = self.params.feedback[min(i, len(self.params.feedback) - 1)]
        if self.params.key:
            self.bb.set(self.params.key, self.count)
        return py_trees.common.Status[self.params.statuses[i]]


class Home(py_trees.behaviour.Behaviour):
    """A skill without parameters that succeeds."""

    def update(self) -> py_trees.common.Status:
        return py_trees.common.Status.SUCCESS
