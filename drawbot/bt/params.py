"""Frozen parameter dataclasses built from YAML nodes, with units and file:line errors.

Supported field types: ``str``, ``int``, ``float``, ``bool``, ``Literal[...]``,
``tuple[X, ...]``, fixed tuples (``tuple[float, float, float]``), ``list[X]``,
``dict[str, X]``, nested dataclasses, tuples of dataclasses, ``X | None`` and
``Any``/``object`` (the plain YAML value). A field declared with
:func:`drawbot.bt.registry.quantity` carries a dimension: it accepts a number
(already SI) or a string with a unit ("25mm", "5deg", "2s"), also element-wise
inside tuples. An ``int`` is accepted where a ``float`` is expected, never the
other way round.

Every error is a :class:`~drawbot.errors.ConfigError` at the offending node
with its key path, e.g. ``x.yaml:7:13: scene.target.radius: unit 'parsecs' is
not a length unit (known: m, cm, mm, um)``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import os
import types
import typing
from collections.abc import Iterator, Mapping
from contextvars import ContextVar
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import yaml

from drawbot.bt.registry import ParamError, did_you_mean
from drawbot.bt.yamlnodes import (
    Where,
    construct,
    describe,
    is_null,
    mapping_items,
    sequence_items,
)
from drawbot.errors import ConfigError
from drawbot.units import PLAUSIBLE, format_quantity, parse_quantity, si_unit


@dataclass(frozen=True)
class ValueSpec:
    """What a field's metadata asks of its values (see :mod:`drawbot.bt.registry`):
    a dimension and bounds, or a role ("pen": a rack pen's name; "path": a file)."""

    dimension: str | None = None
    low: float | None = None
    high: float | None = None
    what: str = ""
    role: str | None = None
    kind: str = "file"

    @staticmethod
    def of(metadata: Mapping[str, Any]) -> ValueSpec | None:
        if not metadata:
            return None
        return ValueSpec(metadata.get("dimension"), metadata.get("low"), metadata.get("high"),
                         metadata.get("what", ""), metadata.get("role"), metadata.get("kind", "file"))


@dataclass(frozen=True)
class SceneContext:
    """What the tree loader validates parameters against, beyond their own types: the
    scene's pens (a pen name must be one of them) and the scene itself. A parameter
    dataclass with a ``validate(context)`` method is asked, once built from YAML, whether
    it holds up (``context`` is None outside the loader's tree pass), e.g. whether an
    artwork fits the target; it raises :class:`~drawbot.bt.registry.ParamError`."""

    pens: tuple[str, ...]
    scene: Any


_SCENE: ContextVar[SceneContext | None] = ContextVar("drawbot_scene_context", default=None)


@contextlib.contextmanager
def validating_in(context: SceneContext) -> Iterator[None]:
    """Build parameters inside this block against ``context`` (the loader's tree pass)."""
    token = _SCENE.set(context)
    try:
        yield
    finally:
        _SCENE.reset(token)


def build_dataclass(cls: type, node: yaml.Node | None, file: str, key_path: str) -> Any:
    """An instance of frozen dataclass ``cls`` from mapping ``node`` (null or None: all defaults).

    ``file`` is the name used in messages, ``key_path`` the dotted path of
    ``node`` (e.g. ``"scene"``). Raises ConfigError.
    """
    return build_fields(cls, node, Where(file, key_path))


def build_fields(
    cls: type,
    node: yaml.Node | None,
    where: Where,
    *,
    reserved: tuple[str, ...] = (),
    anchor: yaml.Node | None = None,
) -> Any:
    """Like :func:`build_dataclass`, with a :class:`Where` and extra options.

    Keys in ``reserved`` are skipped (the caller interprets them) but count as
    known for "did you mean". ``anchor`` is the node at which a missing field is
    reported when ``node`` is null (e.g. the key of an empty ``Pick:``).
    """
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"{cls!r} is not a dataclass")
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    hints = _type_hints(cls)
    items = [] if is_null(node) else mapping_items(node, where)
    kwargs: dict[str, Any] = {}
    value_nodes: dict[str, yaml.Node] = {}
    for key, key_node, value_node in items:
        if key in fields:
            field = fields[key]
            kwargs[key] = build_value(
                hints[key], value_node, where.key(key), ValueSpec.of(field.metadata)
            )
            value_nodes[key] = value_node
        elif key not in reserved:
            known = sorted(fields) + sorted(reserved)
            hint = did_you_mean(key, known)
            listing = f"; known: {', '.join(known)}" if not hint else ""
            raise where.key(key).error(key_node, f"unknown key '{key}'{hint}{listing}")
    missing_at = anchor if is_null(node) and anchor is not None else node
    for name, field in fields.items():
        required = (
            field.default is dataclasses.MISSING and field.default_factory is dataclasses.MISSING
        )
        if required and name not in kwargs:
            raise where.error(missing_at, f"missing required key '{name}'")
    try:
        instance = cls(**kwargs)
        check = getattr(instance, "validate", None)
        if callable(check):  # checks beyond the fields' types, some against the scene
            check(_SCENE.get())
    except ParamError as exc:
        at = value_nodes.get(exc.field, missing_at)
        raise where.key(exc.field).error(at, str(exc)) from exc
    except (ValueError, TypeError) as exc:
        raise where.error(missing_at, str(exc)) from exc
    return instance


@functools.cache
def _type_hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def build_value(tp: Any, node: yaml.Node, where: Where, spec: ValueSpec | None = None) -> Any:
    """The value of type ``tp`` from ``node``; ``spec`` (from the field's metadata) enables unit
    strings and bounds for floats, and pen-name and file-path checks for strings."""
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if tp is Any or tp is object:
        return construct(node)
    if origin in (typing.Union, types.UnionType):
        return _build_union(args, node, where, spec)
    if is_null(node):
        raise where.error(node, f"expected {_type_name(tp)}, got null")
    if origin is Literal:
        return _build_literal(args, node, where)
    if origin is tuple:
        return _build_tuple(args, node, where, spec)
    if origin is list:
        elements = sequence_items(node, where)
        return [
            build_value(args[0], item, where.index(i), spec) for i, item in enumerate(elements)
        ]
    if origin is dict:
        pairs = mapping_items(node, where)
        return {k: build_value(args[1], v, where.key(k), spec) for k, _, v in pairs}
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        return build_fields(tp, node, where)
    if tp in (str, int, float, bool):
        return _build_scalar(tp, node, where, spec)
    raise TypeError(f"{where.path}: unsupported parameter type {tp!r}")


def _build_union(args: tuple[Any, ...], node: yaml.Node, where: Where, spec: ValueSpec | None) -> Any:
    if is_null(node) and type(None) in args:
        return None
    options = [a for a in args if a is not type(None)]
    if len(options) == 1:
        return build_value(options[0], node, where, spec)
    first_error: ConfigError | None = None
    for option in options:
        try:
            return build_value(option, node, where, spec)
        except ConfigError as exc:
            first_error = first_error or exc
    assert first_error is not None
    raise first_error


def _build_literal(args: tuple[Any, ...], node: yaml.Node, where: Where) -> Any:
    allowed_text = ", ".join(repr(a) for a in args)
    if not isinstance(node, yaml.ScalarNode):
        raise where.error(node, f"expected one of {allowed_text}, got {describe(node)}")
    value = construct(node)
    for allowed in args:
        if value == allowed and type(value) is type(allowed):
            return allowed
    hint = did_you_mean(str(value), [str(a) for a in args])
    raise where.error(node, f"{value!r} is not one of {allowed_text}{hint}")


def _build_tuple(
    args: tuple[Any, ...], node: yaml.Node, where: Where, spec: ValueSpec | None
) -> tuple[Any, ...]:
    items = sequence_items(node, where)
    if len(args) == 2 and args[1] is Ellipsis:
        return tuple(
            build_value(args[0], item, where.index(i), spec) for i, item in enumerate(items)
        )
    if len(items) != len(args):
        raise where.error(node, f"expected a list of {len(args)} values, got {len(items)}")
    return tuple(
        build_value(t, item, where.index(i), spec)
        for i, (t, item) in enumerate(zip(args, items, strict=True))
    )


def _build_scalar(tp: type, node: yaml.Node, where: Where, spec: ValueSpec | None) -> Any:
    dimension = spec.dimension if spec is not None else None
    if not isinstance(node, yaml.ScalarNode):
        raise where.error(node, f"expected {_type_name(tp, dimension)}, got {describe(node)}")
    value = construct(node)
    if tp is str:
        if isinstance(value, str):
            if spec is not None and spec.role == "pen":
                _check_pen(value, node, where)
            if spec is not None and spec.role == "path":
                return _resolve_path(value, spec.kind, node, where)
            if spec is not None and spec.role == "name_or_path" and ("/" in value or "." in value):
                return _resolve_path(value, spec.kind, node, where)
            return value
    elif tp is bool:
        if isinstance(value, bool):
            return value
    elif tp is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
    elif dimension is not None:
        assert spec is not None
        try:
            number = parse_quantity(value, dimension)
        except ValueError as exc:
            raise where.error(node, str(exc)) from exc
        _check_bounds(number, value, spec, node, where)
        return number
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    elif isinstance(value, str) and value.strip()[:1].isdigit():
        raise where.error(node, f"expected a plain number (this key takes no units), got '{value}'")
    raise where.error(node, f"expected {_type_name(tp, dimension)}, got {describe(node)}")


def _check_bounds(number: float, given: object, spec: ValueSpec, node: yaml.Node, where: Where) -> None:
    """Refuse a quantity outside the field's bounds or its dimension's plausible range,
    stating the limit (and, for a bare number, that it was read in SI units)."""
    dimension = spec.dimension or ""
    low, high = PLAUSIBLE.get(dimension, (None, None))
    if spec.low is not None:
        low = spec.low if low is None else max(low, spec.low)
    if spec.high is not None:
        high = spec.high if high is None else min(high, spec.high)
    what = spec.what or f"a {dimension}"
    shown = format_quantity(number, dimension)
    if high is not None and number > high:
        problem = f"{shown} is over the limit of {format_quantity(high, dimension)} for {what}"
    elif low is not None and number < low:
        problem = f"{shown} is under the limit of {format_quantity(low, dimension)} for {what}"
    else:
        return
    if isinstance(given, (int, float)):
        problem += f" (a bare number is read in SI units, {si_unit(dimension)}"
        usual = _SMALLER_UNIT.get(dimension)
        if usual is not None:
            meant = parse_quantity(f"{given}{usual}", dimension)
            if (low is None or meant >= low) and (high is None or meant <= high):
                problem += f"; write '{given}{usual}' if you meant {usual}"
        problem += ")"
    raise where.error(node, problem)


#: The unit a bare number too large in SI was most likely meant in.
_SMALLER_UNIT = {"length": "mm", "speed": "mm/s", "force": "mN", "mass": "g", "angle": "deg"}


def _check_pen(name: str, node: yaml.Node, where: Where) -> None:
    context = _SCENE.get()
    if context is None or name == "" or name in context.pens:
        return
    hint = did_you_mean(name, context.pens)
    raise where.error(node, f"no pen '{name}' in the rack{hint}; the rack holds: {', '.join(context.pens)}")


def _resolve_path(value: str, kind: str, node: yaml.Node, where: Where) -> str:
    """``value`` relative to the folder of the file that names it (as includes are); checked to exist."""
    if value == "":
        return value
    path = Path(os.path.expanduser(value))
    if not path.is_absolute():
        mark = where.mark(node)
        base = Path(mark.file if mark is not None else where.file).parent
        path = Path(os.path.normpath(base / path))
    if not path.is_file():
        why = "is a folder" if path.is_dir() else "does not exist"
        raise where.error(node, f"{kind} file '{value}' {why} (looked for {path}; a relative path "
                                "is relative to the tree file that names it)")
    return str(path)


def _type_name(tp: Any, dimension: str | None = None) -> str:
    if dimension is not None:
        return f"a {dimension} (number in SI units or a string like '25mm')"
    names = {str: "a string", int: "an integer", float: "a number", bool: "a boolean (true/false)"}
    if tp in names:
        return names[tp]
    origin = typing.get_origin(tp)
    if origin in (tuple, list):
        return "a list"
    if origin is dict or dataclasses.is_dataclass(tp):
        return "a mapping"
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in typing.get_args(tp))
    return repr(tp)
