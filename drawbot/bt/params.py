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

import dataclasses
import functools
import types
import typing
from typing import Any, Literal

import yaml

from drawbot.bt.registry import did_you_mean
from drawbot.bt.yamlnodes import (
    Where,
    construct,
    describe,
    is_null,
    mapping_items,
    sequence_items,
)
from drawbot.errors import ConfigError
from drawbot.units import parse_quantity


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
    for key, key_node, value_node in items:
        if key in fields:
            field = fields[key]
            kwargs[key] = build_value(
                hints[key], value_node, where.key(key), field.metadata.get("dimension")
            )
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
        return cls(**kwargs)
    except (ValueError, TypeError) as exc:
        raise where.error(missing_at, str(exc)) from exc


@functools.cache
def _type_hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def build_value(tp: Any, node: yaml.Node, where: Where, dimension: str | None = None) -> Any:
    """The value of type ``tp`` from ``node``; ``dimension`` enables unit strings for floats."""
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if tp is Any or tp is object:
        return construct(node)
    if origin in (typing.Union, types.UnionType):
        return _build_union(args, node, where, dimension)
    if is_null(node):
        raise where.error(node, f"expected {_type_name(tp)}, got null")
    if origin is Literal:
        return _build_literal(args, node, where)
    if origin is tuple:
        return _build_tuple(args, node, where, dimension)
    if origin is list:
        elements = sequence_items(node, where)
        return [
            build_value(args[0], item, where.index(i), dimension) for i, item in enumerate(elements)
        ]
    if origin is dict:
        pairs = mapping_items(node, where)
        return {k: build_value(args[1], v, where.key(k), dimension) for k, _, v in pairs}
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        return build_fields(tp, node, where)
    if tp in (str, int, float, bool):
        return _build_scalar(tp, node, where, dimension)
    raise TypeError(f"{where.path}: unsupported parameter type {tp!r}")


def _build_union(
    args: tuple[Any, ...], node: yaml.Node, where: Where, dimension: str | None
) -> Any:
    if is_null(node) and type(None) in args:
        return None
    options = [a for a in args if a is not type(None)]
    if len(options) == 1:
        return build_value(options[0], node, where, dimension)
    first_error: ConfigError | None = None
    for option in options:
        try:
            return build_value(option, node, where, dimension)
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
    args: tuple[Any, ...], node: yaml.Node, where: Where, dimension: str | None
) -> tuple[Any, ...]:
    items = sequence_items(node, where)
    if len(args) == 2 and args[1] is Ellipsis:
        return tuple(
            build_value(args[0], item, where.index(i), dimension) for i, item in enumerate(items)
        )
    if len(items) != len(args):
        raise where.error(node, f"expected a list of {len(args)} values, got {len(items)}")
    return tuple(
        build_value(t, item, where.index(i), dimension)
        for i, (t, item) in enumerate(zip(args, items, strict=True))
    )


def _build_scalar(tp: type, node: yaml.Node, where: Where, dimension: str | None) -> Any:
    if not isinstance(node, yaml.ScalarNode):
        raise where.error(node, f"expected {_type_name(tp, dimension)}, got {describe(node)}")
    value = construct(node)
    if tp is str:
        if isinstance(value, str):
            return value
    elif tp is bool:
        if isinstance(value, bool):
            return value
    elif tp is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
    elif dimension is not None:
        try:
            return parse_quantity(value, dimension)
        except ValueError as exc:
            raise where.error(node, str(exc)) from exc
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    elif isinstance(value, str) and value.strip()[:1].isdigit():
        raise where.error(node, f"expected a plain number (this key takes no units), got '{value}'")
    raise where.error(node, f"expected {_type_name(tp, dimension)}, got {describe(node)}")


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
