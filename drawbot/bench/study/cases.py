"""The cases of a study: every tree x every point of the grid x every seed.

A grid is given as ``--grid KEY=V1,V2,...`` (repeatable): ``KEY`` is a key path of the tree
file as ``--set`` takes it, the values are YAML split at the commas outside brackets,
braces and quotes (``faults.camera.offset=[1mm,0mm,0mm],[2mm,0mm,0mm]`` is two values).
A case's identity is its tree, its grid values, its seed, the study's ``--set`` overrides
and the sim-time limit: the same identity is the same run, so ``--resume`` may skip it.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from drawbot.bt.overrides import Override
from drawbot.errors import ConfigError

_CLOSING = {"[": "]", "{": "}", "(": ")"}


def split_values(text: str) -> list[str]:
    """``"[1mm,0mm],[2mm,0mm]"`` -> ``["[1mm,0mm]", "[2mm,0mm]"]``: ``text`` split at the commas
    outside brackets, braces, parentheses and quotes, each value stripped; ConfigError for an
    empty value, an unclosed bracket or quote, or a closing bracket that closes nothing."""
    values: list[str] = []
    stack: list[str] = []
    quote = ""
    start = 0
    i = 0
    while i < len(text):
        ch = text[i]
        if quote:
            if ch == "\\" and quote == '"':
                i += 1
            elif ch == quote:
                quote = ""
        elif ch in "'\"":
            quote = ch
        elif ch in _CLOSING:
            stack.append(_CLOSING[ch])
        elif ch in "]})":
            if not stack or stack.pop() != ch:
                raise ConfigError(f"'{text}': '{ch}' at character {i + 1} closes nothing")
        elif ch == "," and not stack:
            values.append(text[start:i].strip())
            start = i + 1
        i += 1
    if quote or stack:
        raise ConfigError(f"'{text}': unclosed {quote or 'bracket'} (expected {quote or stack[-1]})")
    values.append(text[start:].strip())
    if any(not v for v in values):
        raise ConfigError(f"'{text}': an empty value (values are separated by single commas)")
    return values


@dataclass(frozen=True)
class GridAxis:
    """One ``--grid KEY=V1,V2,...``: the key path and its values as given (YAML text)."""

    key: str
    values: tuple[str, ...]

    @staticmethod
    def parse(argument: str) -> GridAxis:
        key, sep, text = argument.partition("=")
        if not sep:
            raise ConfigError(f"--grid {argument}: expected KEY=V1,V2,..., e.g. faults.grasp.axial=0mm,1mm,2mm")
        try:
            values = split_values(text)
        except ConfigError as exc:
            raise ConfigError(f"--grid {argument}: {exc}") from None
        for value in values:
            Override.parse(f"{key.strip()}={value}")  # the key path, as --set checks it
        if len(set(values)) != len(values):
            raise ConfigError(f"--grid {argument}: a value is given twice")
        return GridAxis(key.strip(), tuple(values))


def parse_grid(arguments: Sequence[str], overrides: Sequence[str]) -> list[GridAxis]:
    """The grid axes of ``--grid`` arguments; ConfigError for a key given twice or also by ``--set``."""
    axes = [GridAxis.parse(a) for a in arguments]
    keys = [a.key for a in axes]
    twice = next((k for k in keys if keys.count(k) > 1), None)
    if twice is not None:
        raise ConfigError(f"--grid {twice} is given twice (list all its values in one --grid)")
    set_keys = {Override.parse(o).key for o in overrides}
    both = next((k for k in keys if k in set_keys), None)
    if both is not None:
        raise ConfigError(f"{both} is given by both --set and --grid")
    return axes


@dataclass(frozen=True)
class Case:
    """One run of a study: ``tree`` (the path as given) at grid ``point`` ((key, value) in the
    order of the grid) and ``seed``, with the study's ``overrides`` (``KEY=VALUE``) and
    sim-time limit [s] (None: the tree's)."""

    tree: str
    point: tuple[tuple[str, str], ...]
    seed: int
    overrides: tuple[str, ...] = ()
    max_sim_time: float | None = None

    @property
    def all_overrides(self) -> tuple[str, ...]:
        """What ``drawbot-exec`` gets as ``--set``: the study's overrides, then the grid point's."""
        return self.overrides + tuple(f"{key}={value}" for key, value in self.point)

    @property
    def point_id(self) -> str:
        """``<tree stem>-<10 hex digits>``: the same for every seed of one tree and grid point."""
        identity = {"tree": os.path.normpath(self.tree), "grid": sorted(self.point),
                    "overrides": list(self.overrides), "max_sim_time": self.max_sim_time}
        digest = hashlib.sha256(json.dumps(identity, sort_keys=True).encode()).hexdigest()[:10]
        return f"{Path(self.tree).stem}-{digest}"

    @property
    def case_id(self) -> str:
        """``<point id>-seed-<seed>``: the case's identity, a file name."""
        return f"{self.point_id}-seed-{self.seed:03d}"


def build_cases(trees: Sequence[str], axes: Sequence[GridAxis], seeds: Sequence[int],
                overrides: Sequence[str] = (), max_sim_time: float | None = None) -> list[Case]:
    """The cartesian product trees x grid points x seeds, in that order (seeds vary fastest)."""
    points = list(itertools.product(*[[(a.key, v) for v in a.values] for a in axes]))
    return [Case(tree, tuple(point), seed, tuple(overrides), max_sim_time)
            for tree in trees for point in points for seed in seeds]


def grid_points(cases: Sequence[Case]) -> list[tuple[str, tuple[tuple[str, str], ...]]]:
    """The distinct (tree, grid point) pairs of ``cases``, in their order."""
    return list(dict.fromkeys((c.tree, c.point) for c in cases))
