"""Shared fixtures of the skill tests: a clean blackboard per test, one plant per module.

A module sets ``SESSION_ARGS`` (keyword arguments of ``skilltest.make_session``) to
get a module-scoped ``session`` built that way.
"""

from __future__ import annotations

from collections.abc import Iterator

import py_trees
import pytest
from skilltest import make_session

from sim.session import Session


@pytest.fixture(autouse=True)
def fresh_blackboard() -> Iterator[None]:
    py_trees.blackboard.Blackboard.clear()
    yield
    py_trees.blackboard.Blackboard.clear()


@pytest.fixture(scope="module")
def session(request: pytest.FixtureRequest) -> Iterator[Session]:
    s = make_session(**getattr(request.module, "SESSION_ARGS", {}))
    yield s
    s.close()
