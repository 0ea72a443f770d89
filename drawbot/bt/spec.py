"""Validated tree specs and the py_trees behaviours they build.

A :class:`NodeSpec` is one node of a loaded tree with every name resolved and
every argument built: composites (``sequence``, ``selector``, ``parallel``),
py_trees decorators (``retry``, ``timeout``, ``inverter``, ...) and skills with
their frozen parameter dataclasses. :func:`build_behaviour` turns a spec into
a fresh behaviour tree; it cannot fail on input, since the loader validated it.

The ``timeout`` decorator is py_trees' ``Timeout``, which measures wall-clock
time, not sim time.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import py_trees

from drawbot.bt.registry import lookup_skill, quantity
from drawbot.bt.yamlnodes import Mark
from drawbot.errors import ConfigError


@dataclass(frozen=True)
class NodeSpec:
    """One validated node of a tree.

    ``kind`` is ``sequence``, ``selector``, ``parallel``, a decorator key
    (``retry``, ``timeout``, ...) or ``skill``; ``options`` holds the
    composite/decorator arguments or the skill's parameter dataclass.
    """

    kind: str
    name: str
    options: Any
    children: tuple[NodeSpec, ...] = ()
    skill: str | None = None
    mark: Mark | None = None
    key_path: str = ""

    def walk(self) -> list[NodeSpec]:
        """This node and all below it, depth first, parents before children."""
        out = [self]
        for child in self.children:
            out.extend(child.walk())
        return out


@dataclass(frozen=True)
class SequenceArgs:
    memory: bool


@dataclass(frozen=True)
class ParallelArgs:
    """``synchronise`` (default true) applies to ``success_on_all`` only."""

    policy: Literal["success_on_all", "success_on_one"]
    synchronise: bool | None = None

    def __post_init__(self) -> None:
        if self.policy == "success_on_one" and self.synchronise is not None:
            raise ValueError("'synchronise' applies only to policy success_on_all")


@dataclass(frozen=True)
class NoArgs:
    pass


@dataclass(frozen=True)
class RetryArgs:
    num_failures: int

    def __post_init__(self) -> None:
        if self.num_failures < 1:
            raise ValueError("num_failures must be at least 1")


@dataclass(frozen=True)
class RepeatArgs:
    num_success: int

    def __post_init__(self) -> None:
        if self.num_success < 1 and self.num_success != -1:
            raise ValueError("num_success must be at least 1 (or -1 to repeat forever)")


@dataclass(frozen=True)
class TimeoutArgs:
    duration: float = quantity("time")

    def __post_init__(self) -> None:
        if self.duration <= 0.0:
            raise ValueError("duration must be positive")


@dataclass(frozen=True)
class OneShotArgs:
    policy: Literal["on_completion", "on_successful_completion"]


@dataclass(frozen=True)
class ConditionArgs:
    status: Literal["SUCCESS", "FAILURE", "RUNNING"]


Factory = Callable[[str, Any, list[py_trees.behaviour.Behaviour]], py_trees.behaviour.Behaviour]

_D = py_trees.decorators
_SIMPLE_DECORATORS: dict[str, type[py_trees.decorators.Decorator]] = {
    "inverter": _D.Inverter,
    "success_is_failure": _D.SuccessIsFailure,
    "failure_is_success": _D.FailureIsSuccess,
    "failure_is_running": _D.FailureIsRunning,
    "running_is_failure": _D.RunningIsFailure,
    "running_is_success": _D.RunningIsSuccess,
    "success_is_running": _D.SuccessIsRunning,
    "pass_through": _D.PassThrough,
}

# decorator key -> (argument dataclass, default display name, factory)
DECORATORS: dict[str, tuple[type, str, Factory]] = {
    "retry": (RetryArgs, "Retry", lambda n, a, c: _D.Retry(n, c[0], num_failures=a.num_failures)),
    "timeout": (TimeoutArgs, "Timeout", lambda n, a, c: _D.Timeout(n, c[0], duration=a.duration)),
    "repeat": (RepeatArgs, "Repeat", lambda n, a, c: _D.Repeat(n, c[0], num_success=a.num_success)),
    "one_shot": (
        OneShotArgs,
        "OneShot",
        lambda n, a, c: _D.OneShot(n, c[0], policy=py_trees.common.OneShotPolicy[a.policy.upper()]),
    ),
    "condition": (
        ConditionArgs,
        "Condition",
        lambda n, a, c: _D.Condition(n, c[0], status=py_trees.common.Status[a.status]),
    ),
}


def _simple(cls: type[py_trees.decorators.Decorator]) -> Factory:
    return lambda name, _args, children: cls(name, children[0])


for _key, _cls in _SIMPLE_DECORATORS.items():
    DECORATORS[_key] = (NoArgs, _cls.__name__, _simple(_cls))

COMPOSITES: dict[str, str] = {
    "sequence": "sequence",
    "selector": "selector",
    "fallback": "selector",
    "parallel": "parallel",
}
COMPOSITE_NAMES = {"sequence": "Sequence", "selector": "Selector", "parallel": "Parallel"}


def build_behaviour(spec: NodeSpec) -> py_trees.behaviour.Behaviour:
    """A fresh behaviour tree for ``spec`` (skills get ``cls(name=..., params=...)``)."""
    children = [build_behaviour(c) for c in spec.children]
    if spec.kind == "sequence":
        return py_trees.composites.Sequence(
            spec.name, memory=spec.options.memory, children=children
        )
    if spec.kind == "selector":
        return py_trees.composites.Selector(
            spec.name, memory=spec.options.memory, children=children
        )
    if spec.kind == "parallel":
        policy: py_trees.common.ParallelPolicy.Base
        if spec.options.policy == "success_on_all":
            policy = py_trees.common.ParallelPolicy.SuccessOnAll(
                synchronise=spec.options.synchronise
            )
        else:
            policy = py_trees.common.ParallelPolicy.SuccessOnOne()
        return py_trees.composites.Parallel(spec.name, policy=policy, children=children)
    if spec.kind in DECORATORS:
        return DECORATORS[spec.kind][2](spec.name, spec.options, children)
    entry = lookup_skill(spec.skill or "")
    if entry is None:
        raise ConfigError(f"skill '{spec.skill}' is no longer registered", key_path=spec.key_path)
    if entry.params is None:
        return entry.cls(name=spec.name)
    return entry.cls(name=spec.name, params=spec.options)


def under_inverter(node: py_trees.behaviour.Behaviour) -> bool:
    """Whether ``node`` sits under an inverter: its FAILURE is the answer the tree asked for
    (``inverter(HoldingPen)``: "put it back if held"), which picks a branch, not a cause."""
    parent = node.parent
    while parent is not None:
        if isinstance(parent, py_trees.decorators.Inverter):
            return True
        parent = parent.parent
    return False
