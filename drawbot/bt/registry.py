"""The skill registry: YAML names -> behaviour classes and their parameter types.

A skill module registers its behaviour with::

    @dataclass(frozen=True)
    class PickParams:
        pen: str
        lift_m: float = quantity("length", 0.10)

    @register_skill("Pick", params=PickParams)
    class Pick(py_trees.behaviour.Behaviour):
        def __init__(self, name: str, params: PickParams) -> None: ...

The tree loader looks names up here, builds the parameter dataclass from the
YAML node (with units, type checks and file:line errors) and constructs the
behaviour as ``cls(name=..., params=...)``. Registering twice is an error.
"""

from __future__ import annotations

import dataclasses
import difflib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeVar

T = TypeVar("T", bound=type)


@dataclass(frozen=True)
class SkillEntry:
    """One registered skill."""

    name: str
    cls: type
    params: type | None
    doc: str


_REGISTRY: dict[str, SkillEntry] = {}


def register_skill(name: str, params: type | None = None) -> Callable[[T], T]:
    """Class decorator registering a behaviour under ``name``.

    ``params`` is a frozen dataclass (or None for a skill without parameters).
    Raises ``ValueError`` when the name is taken or ``params`` is not a frozen dataclass.
    """
    if params is not None:
        if not dataclasses.is_dataclass(params):
            raise ValueError(f"skill '{name}': params must be a dataclass, got {params!r}")
        if not params.__dataclass_params__.frozen:  # type: ignore[attr-defined]
            raise ValueError(f"skill '{name}': params dataclass {params.__name__} must be frozen")

    def decorate(cls: T) -> T:
        if name in _REGISTRY:
            other = _REGISTRY[name].cls
            raise ValueError(
                f"skill '{name}' is registered twice: {other.__module__}.{other.__qualname__} "
                f"and {cls.__module__}.{cls.__qualname__}"
            )
        _REGISTRY[name] = SkillEntry(name=name, cls=cls, params=params, doc=(cls.__doc__ or "").strip())
        return cls

    return decorate


def unregister_skill(name: str) -> None:
    """Remove a registration (for tests that register throwaway skills)."""
    _REGISTRY.pop(name, None)


def known_skills() -> list[str]:
    """Names of all registered skills, sorted."""
    return sorted(_REGISTRY)


def lookup_skill(name: str) -> SkillEntry | None:
    """The entry for ``name``, or None."""
    return _REGISTRY.get(name)


def did_you_mean(name: str, candidates: list[str] | tuple[str, ...] | Any) -> str:
    """A " (did you mean 'X'?)" suffix naming the closest candidate, or ""."""
    close = difflib.get_close_matches(name, list(candidates), n=1, cutoff=0.5)
    if not close:
        lowered = {c.lower(): c for c in candidates}
        if name.lower() in lowered:
            close = [lowered[name.lower()]]
    return f" (did you mean '{close[0]}'?)" if close else ""


def quantity(dimension: str, default: Any = dataclasses.MISSING, *,
             low: float | None = None, high: float | None = None, what: str = "") -> Any:
    """A dataclass field holding an SI quantity of ``dimension`` ("length", "angle", ...).

    YAML may give it as a plain number (SI) or as a string with a unit ("25mm").
    Tuples of quantities use the same marker: ``quantity("length", (0.0, 0.0, 0.1))``.
    ``low`` / ``high`` [SI] bound every value (element-wise in tuples), on top of the
    dimension's plausible range (:data:`drawbot.units.PLAUSIBLE`); ``what`` names the
    quantity in the message ("a target's radius").
    """
    metadata = {"dimension": dimension, "low": low, "high": high, "what": what}
    if default is dataclasses.MISSING:
        return dataclasses.field(metadata=metadata)
    return dataclasses.field(default=default, metadata=metadata)


def pen_name(default: Any = dataclasses.MISSING) -> Any:
    """A field naming pens of the rack: a string, or strings in a tuple or as a mapping's values.

    The tree loader checks every name against the scene's pens (an empty string passes:
    "any pen"), so a pen the rack does not hold is an error before anything runs."""
    if default is dataclasses.MISSING:
        return dataclasses.field(metadata={"role": "pen"})
    return dataclasses.field(default=default, metadata={"role": "pen"})


def file_path(default: str = "", *, kind: str = "file", or_name: bool = False) -> Any:
    """A field naming a file (``kind``: "mesh", "SVG", "font", ...).

    The tree loader resolves a relative path against the folder of the tree file that names
    it (as includes are), keeps an absolute one, and checks that the file exists; an empty
    string means none. With ``or_name`` the value may instead be a built-in name (a font's):
    only a value with a "/" or a "." is taken as a path."""
    role = "name_or_path" if or_name else "path"
    return dataclasses.field(default=default, metadata={"role": role, "kind": kind})


class ParamError(ValueError):
    """A parameter dataclass rejecting one of its fields: the loader reports it at that
    field's line (``__post_init__`` or ``check_in_scene`` raise it)."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(message)
        self.field = field


class isolated_registry:  # noqa: N801  (used as a context manager, like contextlib's)
    """Swap in an empty registry for the duration of a ``with`` block (tests), then restore it."""

    def __enter__(self) -> None:
        self._saved = dict(_REGISTRY)
        _REGISTRY.clear()

    def __exit__(self, *exc: object) -> None:
        _REGISTRY.clear()
        _REGISTRY.update(self._saved)
