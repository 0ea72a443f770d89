"""Fixtures of the tree tests: the throwaway skills registered, a clean blackboard, YAML files."""

from __future__ import annotations

import textwrap
from collections.abc import Iterator
from pathlib import Path

import py_trees
import pytest
from btskills import Home, Pick, PickParams, Script, ScriptParams

from drawbot.bt.registry import isolated_registry, register_skill, unregister_skill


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
