"""``--set KEY=VALUE``: a value of a tree file replaced from the command line.

``KEY`` is a key path of the tree file as error messages spell it (``scene.target.radius``,
``faults.camera.offset``, ``run.max_sim_time``, ``tree.sequence.children[2].MapStrokes.size``);
``VALUE`` is YAML (``45mm``, ``[2mm, 1mm, 0mm]``, ``{axial: 4mm}``). The override replaces
the value at that path in the file as loaded (includes merged), creating the mappings on the
way when they are absent, and the result is validated exactly like the file: a misspelt
key, a bad unit or an implausible value is one line naming ``--set KEY=VALUE`` and the key
path. Subtree definitions are out of reach (set a subtree use's ``with:`` arguments through
``tree....with.NAME``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import yaml

from drawbot.bt.yamlnodes import STR_TAG, Where, compose_text, is_null
from drawbot.errors import ConfigError

_SEGMENT = re.compile(r"([^.\[\]]+)|\[(\d+)\]")
_KEY_PATH = re.compile(r"^[^.\[\]=\s]+(?:\.[^.\[\]=\s]+|\[\d+\])*$")

Segment = str | int


@dataclass(frozen=True)
class Override:
    """One ``--set KEY=VALUE``."""

    key: str
    text: str

    @staticmethod
    def parse(argument: str) -> Override:
        """``"scene.target.radius=45mm"`` -> Override; ConfigError for a malformed argument."""
        key, sep, text = argument.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ConfigError(f"--set {argument}: expected KEY=VALUE, e.g. scene.target.radius=45mm")
        if not _KEY_PATH.match(key):
            raise ConfigError(f"--set {argument}: '{key}' is not a key path (keys joined by '.', "
                              "list items as [i]: tree.sequence.children[2].MapStrokes.size)")
        return Override(key, text.strip())

    @property
    def display(self) -> str:
        """How messages name it: ``--set scene.target.radius=45mm``."""
        return f"--set {self.key}={self.text}"

    @property
    def segments(self) -> list[Segment]:
        return [m.group(1) if m.group(1) is not None else int(m.group(2))
                for m in _SEGMENT.finditer(self.key)]

    def value_node(self) -> yaml.Node:
        """The value as a YAML node whose marks name this override (no line or column)."""
        node = compose_text(self.text, self.display) if self.text else None
        if node is None:
            node = yaml.ScalarNode("tag:yaml.org,2002:null", "", _mark(self.display), _mark(self.display))
        _unmark(node, self.display)
        return node

    def as_dict(self) -> dict[str, str]:
        return {"key": self.key, "value": self.text}


def _mark(name: str) -> yaml.Mark:
    """A mark naming ``name`` with no line or column (an override is not in a file)."""
    return yaml.Mark(name, 0, -1, -1, None, None)


def _unmark(node: yaml.Node, name: str) -> None:
    node.start_mark = node.end_mark = _mark(name)
    if isinstance(node, yaml.MappingNode):
        for key, value in node.value:
            _unmark(key, name)
            _unmark(value, name)
    elif isinstance(node, yaml.SequenceNode):
        for item in node.value:
            _unmark(item, name)


def set_path(node: yaml.Node | None, path: list[Segment], value: yaml.Node, where: Where,
             override: Override) -> yaml.Node:
    """A copy of ``node`` with the value at ``path`` replaced by ``value`` (mappings created on
    the way); ConfigError naming the override when the path runs through a scalar or past a list."""
    if not path:
        return value
    head, rest = path[0], path[1:]
    if isinstance(head, int):
        if not isinstance(node, yaml.SequenceNode):
            raise ConfigError(f"{where.path or 'the file'} is not a list, so it has no item [{head}]",
                              file=override.display, key_path=where.index(head).path)
        if head >= len(node.value):
            raise ConfigError(f"no item [{head}]: the list has {len(node.value)}", file=override.display,
                              key_path=where.index(head).path)
        items = list(node.value)
        _check_node_kind(items, head, rest, where, override)
        items[head] = set_path(items[head], rest, value, where.index(head), override)
        return yaml.SequenceNode(node.tag, items, node.start_mark, node.end_mark, node.flow_style)
    if is_null(node):
        mark = _mark(override.display)
        node = yaml.MappingNode("tag:yaml.org,2002:map", [], mark, mark)
    if not isinstance(node, yaml.MappingNode):
        raise ConfigError(f"{where.path} is a single value, so it has no key '{head}'", file=override.display,
                          key_path=where.key(head).path)
    items = list(node.value)
    for i, (key_node, child) in enumerate(items):
        if isinstance(key_node, yaml.ScalarNode) and key_node.value == head:
            items[i] = (key_node, set_path(child, rest, value, where.key(head), override))
            break
    else:
        mark = _mark(override.display)
        key_node = yaml.ScalarNode(STR_TAG, head, mark, mark)
        items.append((key_node, set_path(None, rest, value, where.key(head), override)))
    return yaml.MappingNode(node.tag, items, node.start_mark, node.end_mark, node.flow_style)


def _single_key(node: yaml.Node) -> str | None:
    """The key of a one-key mapping (a tree node: its kind or skill), else None."""
    if isinstance(node, yaml.MappingNode) and len(node.value) == 1 and isinstance(node.value[0][0], yaml.ScalarNode):
        return str(node.value[0][0].value)
    return None


def _check_node_kind(items: list[yaml.Node], index: int, rest: list[Segment], where: Where,
                     override: Override) -> None:
    """ConfigError when ``rest`` names a skill (a capitalised key) that the tree node at item
    ``index`` is not ("children[1] is 'DetectScene', not 'MapStrokes'"), naming the items that
    are: setting it would give that node a second kind."""
    if not rest or not isinstance(rest[0], str):
        return
    want, have = rest[0], _single_key(items[index])
    if have is None or have == want or not (want[:1].isupper() or have[:1].isupper()):
        return
    found = [i for i, item in enumerate(items) if _single_key(item) == want]
    hint = (f"; '{want}' is item " + ", ".join(f"[{i}]" for i in found)) if found else ""
    raise ConfigError(f"item [{index}] is a '{have}' node, not '{want}'{hint}", file=override.display,
                      key_path=where.index(index).path)
