"""Tree nodes from YAML: composites, decorators, subtrees and skills as validated specs.

A node is a mapping with exactly one key, its kind::

    sequence: {name: "pen cycle", memory: true, children: [...]}
    selector: {memory: true, children: [...]}          # alias: fallback
    parallel: {policy: success_on_all, synchronise: true, children: [...]}
    retry: {num_failures: 3, child: {...}}
    Pick: {pen: red, lift: 10cm, name: "pick red"}     # a registered skill
    Home: null                                         # a skill without parameters

The one exception is a subtree use, which reads as a small mapping of its own::

    subtree: pen_cycle
    with: {pen: red}
    name: "red pen"        # optional display name of the instance

Parsing produces a :class:`NodeSpec` tree: every name resolved, every
parameter built into its frozen dataclass, every subtree expanded. Building
behaviours from a spec (:func:`drawbot.bt.spec.build_behaviour`) cannot fail
on input.
"""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass

import yaml

from drawbot.bt.params import build_fields
from drawbot.bt.registry import did_you_mean, known_skills, lookup_skill
from drawbot.bt.spec import (
    COMPOSITE_NAMES,
    COMPOSITES,
    DECORATORS,
    NodeSpec,
    ParallelArgs,
    SequenceArgs,
)
from drawbot.bt.yamlnodes import (
    STR_TAG,
    Mark,
    Where,
    is_null,
    mapping_items,
    sequence_items,
    string_value,
    with_items,
)
from drawbot.errors import ConfigError

_WHOLE_REF = re.compile(r"^\$(?:(\w+)|\{(\w+)\})$")
_INNER_REF = re.compile(r"\$\{(\w+)\}")


def node_kinds() -> list[str]:
    """Every built-in node key: composites, decorators and ``subtree``."""
    return sorted([*COMPOSITES, *DECORATORS, "subtree"])


@dataclass(frozen=True)
class SubtreeDef:
    """A subtree defined under ``subtrees:``; a None default marks a required parameter."""

    name: str
    params: dict[str, yaml.Node | None]
    root: yaml.Node
    where: Where
    mark: Mark | None


class NodeParser:
    """Turns node YAML into :class:`NodeSpec` trees, expanding subtrees from ``subtrees``."""

    def __init__(self, subtrees: dict[str, SubtreeDef]) -> None:
        self.subtrees = subtrees
        self.used: set[str] = set()
        self._stack: list[str] = []

    def parse(self, node: yaml.Node, where: Where, default_name: str | None = None) -> NodeSpec:
        """The spec of one node; raises ConfigError naming file:line:col and key path."""
        items = mapping_items(
            node, where, "a node (a mapping with one key such as 'sequence' or a skill name)"
        )
        keys = [k for k, _, _ in items]
        if "subtree" in keys:
            return self._subtree_use(node, items, where)
        if len(items) != 1:
            shown = ", ".join(f"'{k}'" for k in keys) or "none"
            at = items[1][1] if len(items) > 1 else node
            raise where.error(
                at,
                f"a node has exactly one key (its kind or skill name), got {shown}; indent the body under the kind",
            )
        key, key_node, body = items[0]
        if key in COMPOSITES:
            return self._composite(COMPOSITES[key], key, key_node, body, where, default_name)
        if key in DECORATORS:
            return self._decorator(key, key_node, body, where, default_name)
        return self._skill(key, key_node, body, where)

    def _body(self, key_node: yaml.Node, body: yaml.Node, where: Where) -> yaml.MappingNode:
        if is_null(body):
            return yaml.MappingNode(
                "tag:yaml.org,2002:map", [], key_node.start_mark, key_node.end_mark
            )
        mapping_items(body, where)
        assert isinstance(body, yaml.MappingNode)
        return body

    def _name(self, body: yaml.MappingNode, where: Where, default: str) -> str:
        for key, _, value in mapping_items(body, where):
            if key == "name":
                return string_value(value, where.key("name"))
        return default

    def _composite(
        self,
        kind: str,
        key: str,
        key_node: yaml.Node,
        body: yaml.Node,
        where: Where,
        default_name: str | None,
    ) -> NodeSpec:
        sub = where.key(key)
        mapping = self._body(key_node, body, sub)
        present = {k for k, _, _ in mapping_items(mapping, sub)}
        if kind != "parallel" and "memory" not in present:
            raise sub.error(
                key_node if is_null(body) else mapping,
                f"missing required key 'memory' (a {key} must say memory: true or memory: false)",
            )
        args_type = ParallelArgs if kind == "parallel" else SequenceArgs
        args = build_fields(args_type, mapping, sub, reserved=("name", "children"), anchor=key_node)
        children_node = next(
            (v for k, _, v in mapping_items(mapping, sub) if k == "children"), None
        )
        if children_node is None:
            raise sub.error(
                key_node if is_null(body) else mapping, "missing required key 'children'"
            )
        child_where = sub.key("children")
        items = sequence_items(children_node, child_where, "a list of nodes")
        if not items:
            raise child_where.error(children_node, f"a {key} needs at least one child")
        children = tuple(self.parse(c, child_where.index(i)) for i, c in enumerate(items))
        name = self._name(mapping, sub, default_name or COMPOSITE_NAMES[kind])
        return NodeSpec(kind, name, args, children, mark=where.mark(key_node), key_path=where.path)

    def _decorator(
        self, key: str, key_node: yaml.Node, body: yaml.Node, where: Where, default_name: str | None
    ) -> NodeSpec:
        sub = where.key(key)
        args_type, display, _ = DECORATORS[key]
        mapping = self._body(key_node, body, sub)
        args = build_fields(args_type, mapping, sub, reserved=("name", "child"), anchor=key_node)
        child_node = next((v for k, _, v in mapping_items(mapping, sub) if k == "child"), None)
        if child_node is None:
            raise sub.error(key_node if is_null(body) else mapping, "missing required key 'child'")
        child = self.parse(child_node, sub.key("child"))
        name = self._name(mapping, sub, default_name or display)
        return NodeSpec(key, name, args, (child,), mark=where.mark(key_node), key_path=where.path)

    def _skill(self, key: str, key_node: yaml.Node, body: yaml.Node, where: Where) -> NodeSpec:
        entry = lookup_skill(key)
        if entry is None:
            raise where.error(key_node, _unknown_node_message(key))
        sub = where.key(key)
        mapping = self._body(key_node, body, sub)
        name = self._name(mapping, sub, key)
        if entry.params is None:
            extra = [(k, kn) for k, kn, _ in mapping_items(mapping, sub) if k != "name"]
            if extra:
                raise sub.key(extra[0][0]).error(
                    extra[0][1], f"skill '{key}' takes no parameters (only 'name')"
                )
            params = None
        else:
            own_name = "name" in {f.name for f in dataclasses.fields(entry.params)}
            params = build_fields(
                entry.params, mapping, sub, reserved=() if own_name else ("name",), anchor=key_node
            )
        return NodeSpec(
            "skill", name, params, skill=key, mark=where.mark(key_node), key_path=where.path
        )

    def _subtree_use(
        self, node: yaml.Node, items: list[tuple[str, yaml.Node, yaml.Node]], where: Where
    ) -> NodeSpec:
        fields = {k: (kn, v) for k, kn, v in items}
        for key, key_node, _ in items:
            if key not in ("subtree", "with", "name"):
                hint = did_you_mean(key, ["with", "name"])
                raise where.key(key).error(
                    key_node,
                    f"unknown key '{key}' in a subtree use{hint}; known: subtree, with, name",
                )
        name_node = fields["subtree"][1]
        name = string_value(name_node, where.key("subtree"), "a subtree name")
        defn = self.subtrees.get(name)
        if defn is None:
            hint = did_you_mean(name, list(self.subtrees))
            listing = (
                f"; defined: {', '.join(sorted(self.subtrees))}"
                if self.subtrees
                else "; no subtrees are defined"
            )
            raise where.key("subtree").error(name_node, f"unknown subtree '{name}'{hint}{listing}")
        if name in self._stack:
            chain = " -> ".join([*self._stack[self._stack.index(name) :], name])
            raise where.key("subtree").error(name_node, f"subtree recursion: {chain}")
        values = self._arguments(defn, fields, node, where)
        spec = self.expand(defn, values, where.mark(name_node))
        if "name" in fields:
            return dataclasses.replace(
                spec, name=string_value(fields["name"][1], where.key("name"))
            )
        return spec

    def expand(
        self, defn: SubtreeDef, values: dict[str, yaml.Node], used_at: Mark | None
    ) -> NodeSpec:
        """The spec of subtree ``defn`` with its parameters bound to ``values``."""
        body = substitute(defn.root, values, defn.where.key("root"), defn.name)
        self._stack.append(defn.name)
        self.used.add(defn.name)
        try:
            return self.parse(body, defn.where.key("root"), default_name=defn.name)
        except ConfigError as exc:
            if (
                used_at is not None
                and exc.key_path
                and exc.key_path.startswith(f"subtrees.{defn.name}.")
            ):
                raise ConfigError(
                    f"{exc.reason} (in subtree '{defn.name}' used at {used_at})",
                    file=exc.file,
                    line=exc.line,
                    col=exc.col,
                    key_path=exc.key_path,
                ) from exc
            raise
        finally:
            self._stack.pop()

    def _arguments(
        self,
        defn: SubtreeDef,
        fields: dict[str, tuple[yaml.Node, yaml.Node]],
        node: yaml.Node,
        where: Where,
    ) -> dict[str, yaml.Node]:
        given: dict[str, yaml.Node] = {}
        if "with" in fields and not is_null(fields["with"][1]):
            for key, key_node, value in mapping_items(fields["with"][1], where.key("with")):
                if key not in defn.params:
                    hint = did_you_mean(key, list(defn.params))
                    declared = ", ".join(defn.params) or "none"
                    raise (
                        where.key("with")
                        .key(key)
                        .error(
                            key_node,
                            f"subtree '{defn.name}' has no parameter '{key}'{hint}; declared: {declared}",
                        )
                    )
                given[key] = value
        values: dict[str, yaml.Node] = {}
        for pname, default in defn.params.items():
            if pname in given:
                values[pname] = given[pname]
            elif default is None:
                raise where.error(
                    fields["subtree"][1],
                    f"subtree '{defn.name}' needs argument '{pname}' (declared without default at {defn.mark})",
                )
            else:
                values[pname] = default
        return values


def _unknown_node_message(key: str) -> str:
    skills = known_skills()
    hint = did_you_mean(key, [*node_kinds(), *skills])
    what = "skill" if key[:1].isupper() else "node kind"
    if hint:
        return f"unknown {what} '{key}'{hint}"
    return (
        f"unknown {what} '{key}'; known skills: {', '.join(skills) or 'none registered'}; "
        f"node kinds: {', '.join(node_kinds())}"
    )


def substitute(
    node: yaml.Node, values: dict[str, yaml.Node], where: Where, subtree: str
) -> yaml.Node:
    """A copy of ``node`` with ``$param`` / ``${param}`` string values replaced from ``values``.

    A whole-value reference is replaced by the argument node itself (keeping its
    type and its mark at the use site); ``${param}`` inside a longer string is
    replaced by the argument's text. Keys are never substituted.
    """
    if isinstance(node, yaml.MappingNode):
        return with_items(
            node, [(k, substitute(v, values, where.key(k.value), subtree)) for k, v in node.value]
        )
    if isinstance(node, yaml.SequenceNode):
        items = [substitute(v, values, where.index(i), subtree) for i, v in enumerate(node.value)]
        return yaml.SequenceNode(node.tag, items, node.start_mark, node.end_mark, node.flow_style)
    if not isinstance(node, yaml.ScalarNode) or node.tag != STR_TAG or "$" not in node.value:
        return node
    whole = _WHOLE_REF.match(node.value)
    if whole:
        return _argument(whole.group(1) or whole.group(2), node, values, where, subtree)

    def replace(match: re.Match[str]) -> str:
        arg = _argument(match.group(1), node, values, where, subtree)
        if not isinstance(arg, yaml.ScalarNode) or is_null(arg):
            raise where.error(
                node,
                f"'${{{match.group(1)}}}' inside a string needs a plain value, not a list or mapping",
            )
        return str(arg.value)

    text = _INNER_REF.sub(replace, node.value)
    return yaml.ScalarNode(STR_TAG, text, node.start_mark, node.end_mark, node.style)


def _argument(
    name: str, node: yaml.Node, values: dict[str, yaml.Node], where: Where, subtree: str
) -> yaml.Node:
    if name not in values:
        hint = did_you_mean(name, list(values))
        declared = ", ".join(values) or "none"
        raise where.error(
            node,
            f"'{node.value}' refers to no parameter of subtree '{subtree}'{hint}; declared: {declared}",
        )
    return values[name]
