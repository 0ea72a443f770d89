"""Tree files: loading, includes, sections and validation before anything runs.

A tree file is a YAML mapping with these top-level keys (all optional except
``tree`` in the file being run)::

    name: multi_pen                 # defaults to the file stem
    description: "..."
    include: [common/pens.yaml]     # relative to this file
    scene: {...}                    # -> drawbot.config.scene.SceneConfig
    faults: {...}                   # -> drawbot.config.scene.FaultsConfig
    run: {...}                      # -> drawbot.config.run.RunConfig
    subtrees:
      pen_cycle:
        params: {pen: null, lift: 10cm}   # null: the argument is required
        root: {sequence: {...}}
    tree: {sequence: {...}}         # the root node, see drawbot.bt.nodes

Further sections are added with :func:`register_section`. Included files may
define ``subtrees``, ``include`` and sections; a section in the including file
replaces the included one wholesale, and a later include replaces an earlier
one. An included file may not define ``tree``. A subtree defined in two
included files is an error; the including file may redefine it.

A subtree the tree never uses is still validated when all its parameters have
defaults (a subtree with required parameters can only be checked at a use).

:func:`load_tree_file` validates everything (sections, subtrees, skills and
their parameters) by building the tree once; :func:`build_tree` then returns a
fresh behaviour tree per call.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import py_trees
import yaml

from drawbot.bt.nodes import NodeParser, SubtreeDef
from drawbot.bt.overrides import Override, set_path
from drawbot.bt.params import SceneContext, build_fields, validating_in
from drawbot.bt.registry import did_you_mean
from drawbot.bt.spec import NodeSpec, build_behaviour
from drawbot.bt.yamlnodes import (
    Where,
    compose_file,
    is_null,
    mapping_items,
    sequence_items,
    string_value,
)
from drawbot.config.run import RunConfig
from drawbot.config.scene import FaultsConfig, SceneConfig
from drawbot.errors import ConfigError

_FIXED_KEYS = ("name", "description", "include", "subtrees", "tree")
_BUILTIN_SECTIONS: dict[str, type] = {
    "scene": SceneConfig,
    "faults": FaultsConfig,
    "run": RunConfig,
}
_SECTIONS: dict[str, type] = dict(_BUILTIN_SECTIONS)


def register_section(key: str, dataclass_type: type) -> None:
    """Accept a top-level ``key:`` section built into ``dataclass_type``.

    Raises ValueError for a reserved key, a key already registered with another
    type, or a type that is not a dataclass.
    """
    if key in _FIXED_KEYS or key in _BUILTIN_SECTIONS:
        raise ValueError(f"section '{key}' is built in")
    if not dataclasses.is_dataclass(dataclass_type):
        raise ValueError(f"section '{key}': {dataclass_type!r} is not a dataclass")
    if _SECTIONS.get(key, dataclass_type) is not dataclass_type:
        raise ValueError(f"section '{key}' is already registered as {_SECTIONS[key].__name__}")
    _SECTIONS[key] = dataclass_type


TreeCheck = Callable[["TreeFile"], None]
_TREE_CHECKS: list[TreeCheck] = []


def register_tree_check(check: TreeCheck) -> TreeCheck:
    """Run ``check(tree_file)`` on every loaded tree, after its nodes are validated: a check
    across nodes (e.g. that every pen a skill draws with gets a layer of the artwork). It
    raises ConfigError. Returns ``check``, so it can decorate."""
    if check not in _TREE_CHECKS:
        _TREE_CHECKS.append(check)
    return check


def unregister_section(key: str) -> None:
    """Forget a section registered with :func:`register_section` (for tests)."""
    if key not in _BUILTIN_SECTIONS:
        _SECTIONS.pop(key, None)


def known_sections() -> list[str]:
    """Every accepted top-level key."""
    return sorted([*_FIXED_KEYS, *_SECTIONS])


@dataclass(frozen=True)
class TreeFile:
    """A loaded, fully validated tree file.

    ``sections`` holds registered extra sections: the ones given in the file,
    plus a default instance for each registered section whose dataclass can be
    built without arguments.
    """

    path: Path
    name: str
    description: str
    scene: SceneConfig
    faults: FaultsConfig
    run: RunConfig
    sections: dict[str, Any]
    root: NodeSpec
    overrides: tuple[Override, ...] = ()


@dataclass
class _Content:
    """What one file (with its includes merged) contributes."""

    sections: dict[str, tuple[yaml.Node, Where]] = field(default_factory=dict)
    subtrees: dict[str, SubtreeDef] = field(default_factory=dict)
    name: str | None = None
    description: str | None = None
    tree: tuple[yaml.Node, Where] | None = None


def load_tree_file(path: str | Path, overrides: tuple[Override, ...] = ()) -> TreeFile:
    """Load and validate the tree file at ``path``, with ``overrides`` (``--set``) applied to
    it first; raises ConfigError on any problem."""
    path = Path(path)
    display = str(path)
    content = _load(path, display, chain=())
    for override in overrides:
        _apply(content, override, display)
    if content.tree is None:
        raise ConfigError("missing 'tree' (the root node of the tree)", file=display, line=1, col=1)
    # The scene first: the other sections are checked against it (a fault that moves the
    # target off the table).
    built = {key: build_fields(_SECTIONS[key], node, where)
             for key, (node, where) in content.sections.items() if key == "scene"}
    scene = built.get("scene", SceneConfig())
    with validating_in(SceneContext(pens=tuple(p.name for p in scene.pens), scene=scene)):
        built |= {key: build_fields(_SECTIONS[key], node, where)
                  for key, (node, where) in content.sections.items() if key != "scene"}
    parser = NodeParser(content.subtrees)
    tree_node, tree_where = content.tree
    # Skill parameters are checked against the scene: pen names, and artwork that must fit.
    with validating_in(SceneContext(pens=tuple(p.name for p in scene.pens), scene=scene)):
        root = parser.parse(tree_node, tree_where)
        _check_unused_subtrees(parser, content.subtrees)
    extra: dict[str, Any] = {}
    for key, cls in _SECTIONS.items():
        if key in _BUILTIN_SECTIONS:
            continue
        if key in built:
            extra[key] = built[key]
        elif _default_constructible(cls):
            extra[key] = cls()
    tree_file = TreeFile(
        path=path,
        name=content.name or path.stem,
        description=content.description or "",
        scene=scene,
        faults=built.get("faults", FaultsConfig()),
        run=built.get("run", RunConfig()),
        sections=extra,
        root=root,
        overrides=tuple(overrides),
    )
    _check_construction(root)
    with validating_in(SceneContext(pens=tuple(p.name for p in scene.pens), scene=scene)):
        for check in _TREE_CHECKS:
            check(tree_file)
    return tree_file


def _apply(content: _Content, override: Override, display: str) -> None:
    """Put ``override``'s value into the loaded ``content`` at its key path."""
    head, *rest = override.segments
    value = override.value_node()
    if head in ("name", "description") and not rest:
        text = string_value(value, Where(override.display, head))
        if head == "name":
            content.name = text
        else:
            content.description = text
        return
    if head == "tree":
        node, where = content.tree if content.tree is not None else (None, Where(display, "tree"))
        content.tree = (set_path(node, rest, value, where, override), where)
        return
    if head in _SECTIONS:
        node, where = content.sections.get(head, (None, Where(display, head)))
        content.sections[head] = (set_path(node, rest, value, where, override), where)
        return
    if head in ("subtrees", "include"):
        raise ConfigError(f"'{head}' cannot be set from the command line (set a subtree use's arguments "
                          "at tree....with.NAME)", file=override.display)
    hint = did_you_mean(str(head), known_sections())
    raise ConfigError(f"unknown top-level key '{head}'{hint}; known: {', '.join(known_sections())}",
                      file=override.display, key_path=str(head))


def build_tree(tree_file: TreeFile) -> py_trees.behaviour.Behaviour:
    """A fresh behaviour tree for ``tree_file`` (a new root each call)."""
    return build_behaviour(tree_file.root)


def _check_construction(spec: NodeSpec) -> None:
    """Construct every behaviour once, reporting a skill that rejects its parameters."""
    for node in spec.walk():
        if node.kind != "skill":
            continue
        try:
            build_behaviour(node)
        except (ValueError, TypeError) as exc:
            mark = node.mark
            raise ConfigError(
                f"skill '{node.skill}' rejected its parameters: {exc}",
                file=mark.file if mark else None,
                line=mark.line if mark else None,
                col=mark.col if mark else None,
                key_path=node.key_path,
            ) from exc


def _check_unused_subtrees(parser: NodeParser, subtrees: dict[str, SubtreeDef]) -> None:
    """Validate subtrees the tree does not use, when they can be built from their defaults."""
    for name, defn in subtrees.items():
        if name in parser.used or any(v is None for v in defn.params.values()):
            continue
        values = {k: v for k, v in defn.params.items() if v is not None}
        parser.expand(defn, values, None)


def _default_constructible(cls: type) -> bool:
    return all(
        f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING
        for f in dataclasses.fields(cls)
        if f.init
    )


def _load(path: Path, display: str, chain: tuple[tuple[Path, str], ...]) -> _Content:
    node = compose_file(path, display)
    where = Where(display, "")
    content = _Content()
    if node is None:
        return content
    items = mapping_items(node, where, "a mapping of sections (name, scene, tree, ...)")
    include_items = [(kn, v) for k, kn, v in items if k == "include"]
    for _, value in include_items:
        for inc_where, inc_node, inc_path, inc_display in _include_entries(value, path, display):
            resolved = inc_path.resolve()
            names = [d for _, d in chain] + [display]
            cycle = [p for p, _ in chain] + [path.resolve()]
            if resolved in cycle:
                loop = " -> ".join([*names[cycle.index(resolved) :], inc_display])
                raise inc_where.error(inc_node, f"include cycle: {loop}")
            if not inc_path.is_file():
                raise inc_where.error(inc_node, f"included file '{inc_display}' does not exist")
            included = _load(inc_path, inc_display, (*chain, (path.resolve(), display)))
            _merge(content, included)
    for key, key_node, value in items:
        sub = where.key(key)
        if key == "include":
            continue
        if key == "name":
            content.name = string_value(value, sub)
        elif key == "description":
            content.description = string_value(value, sub)
        elif key == "tree":
            if chain:
                raise sub.error(
                    key_node, "an included file may not define 'tree' (only subtrees and sections)"
                )
            content.tree = (value, sub)
        elif key == "subtrees":
            for sname, defn in _subtree_defs(value, sub).items():
                content.subtrees[sname] = defn
        elif key in _SECTIONS:
            content.sections[key] = (value, sub)
        else:
            hint = did_you_mean(key, known_sections())
            listing = "" if hint else f"; known: {', '.join(known_sections())}"
            raise sub.error(key_node, f"unknown top-level key '{key}'{hint}{listing}")
    return content


def _include_entries(
    value: yaml.Node, path: Path, display: str
) -> list[tuple[Where, yaml.Node, Path, str]]:
    """``(where, node, path, display name)`` per include entry, relative to the including file."""
    where = Where(display, "include")
    entries: list[tuple[Where, yaml.Node]]
    if isinstance(value, yaml.ScalarNode) and not is_null(value):
        entries = [(where, value)]
    else:
        entries = [
            (where.index(i), v)
            for i, v in enumerate(sequence_items(value, where, "a list of file paths"))
        ]
    out: list[tuple[Where, yaml.Node, Path, str]] = []
    for entry_where, entry in entries:
        rel = string_value(entry, entry_where, "a file path")
        shown = os.path.normpath(str(Path(display).parent / rel))
        out.append((entry_where, entry, path.parent / rel, shown))
    return out


def _merge(into: _Content, included: _Content) -> None:
    """Merge an included file's content; the first definition of a subtree must not clash."""
    into.sections.update(included.sections)
    for name, defn in included.subtrees.items():
        other = into.subtrees.get(name)
        if other is not None and other.mark != defn.mark:
            mark = defn.mark
            raise ConfigError(
                f"subtree '{name}' is defined twice: at {other.mark} and here",
                file=mark.file if mark else None,
                line=mark.line if mark else None,
                col=mark.col if mark else None,
                key_path=defn.where.path,
            )
        into.subtrees[name] = defn


def _subtree_defs(node: yaml.Node, where: Where) -> dict[str, SubtreeDef]:
    out: dict[str, SubtreeDef] = {}
    if is_null(node):
        return out
    for name, key_node, body in mapping_items(
        node, where, "a mapping of subtree names to definitions"
    ):
        sub = where.key(name)
        params: dict[str, yaml.Node | None] = {}
        root: yaml.Node | None = None
        for key, kn, value in mapping_items(body, sub, "a mapping with 'params' and 'root'"):
            if key == "params":
                if not is_null(value):
                    for pname, _, default in mapping_items(value, sub.key("params")):
                        params[pname] = None if is_null(default) else default
            elif key == "root":
                root = value
            elif key != "description":
                hint = did_you_mean(key, ["params", "root", "description"])
                raise sub.key(key).error(
                    kn, f"unknown key '{key}'{hint}; known: params, root, description"
                )
        if root is None:
            raise sub.error(key_node, "missing required key 'root'")
        out[name] = SubtreeDef(
            name=name, params=params, root=root, where=sub, mark=sub.mark(key_node)
        )
    return out
