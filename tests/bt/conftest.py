"""Throwaway skills for the tree tests: scripted leaves with typed parameters."""

from __future__ import annotations

import textwrap
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import py_trees
import pytest

from drawbot.bt.registry import isolated_registry, quantity, register_skill, unregister_skill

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


@pytest.fixture(autouse=True)
def skills() -> Iterator[None]:
    # The real skills may be registered in this process already: swap them out meanwhile.
    with isolated_registry():
        register_skill("Pick", params=PickParams)(Pick)
        register_skill("Script", params=ScriptParams)(Script)
        register_skill("Home")(Home)
        py_trees.blackboard.Blackboard.clear()
        yield
        for name in ("Pick", "Script", "Home"):
            unregister_skill(name)
        py_trees.blackboard.Blackboard.clear()


@pytest.fixture
def write(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):  # type: ignore[no-untyped-def]
    """Write dedented YAML files into tmp_path (the cwd) and return the first path, relative."""
    monkeypatch.chdir(tmp_path)

    def _write(files: dict[str, str]) -> Path:
        for name, text in files.items():
            target = tmp_path / name
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_text(textwrap.dedent(text).lstrip("\n"), encoding="utf-8")
        return Path(next(iter(files)))

    return _write
