"""YAML parsed to nodes that keep their source marks, for errors that name file:line:col.

Tree files are read with PyYAML's composer (``yaml.compose`` with the safe
loader), not ``yaml.safe_load``: every value stays a ``yaml.Node`` with a start
mark, so a bad value anywhere deep in a file is reported at its own line and
column. Lines and columns in messages are 1-based.

Rules checked here, before any interpretation:

* YAML syntax errors become :class:`~drawbot.errors.ConfigError` at the mark
  PyYAML reports;
* mapping keys are plain strings, and a key appears at most once per mapping;
* merge keys (``<<``) are not supported (they hide where a value came from).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import yaml
from yaml.constructor import SafeConstructor

from drawbot.errors import ConfigError

NULL_TAG = "tag:yaml.org,2002:null"
STR_TAG = "tag:yaml.org,2002:str"
MERGE_TAG = "tag:yaml.org,2002:merge"


@dataclass(frozen=True)
class Mark:
    """A position in a source file; ``line`` and ``col`` are 1-based."""

    file: str
    line: int
    col: int

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.col}" if self.line else self.file


@dataclass(frozen=True)
class Where:
    """The file and key path of a node being interpreted, e.g. ``scene.target.radius``."""

    file: str
    path: str

    def key(self, key: str) -> Where:
        """The location of ``key`` inside this mapping."""
        return Where(self.file, f"{self.path}.{key}" if self.path else key)

    def index(self, i: int) -> Where:
        """The location of item ``i`` inside this sequence."""
        return Where(self.file, f"{self.path}[{i}]")

    def mark(self, node: yaml.Node | None) -> Mark | None:
        """The 1-based mark of ``node`` (None for a node without marks).

        The file is the one the node was read from, which differs from
        ``self.file`` for a subtree argument given in another file.
        """
        if node is None or node.start_mark is None:
            return None
        name = node.start_mark.name
        file = self.file if not name or name.startswith("<") else name
        if node.start_mark.line < 0:  # a value from the command line (--set): no line or column
            return Mark(file, 0, 0)
        return Mark(file, node.start_mark.line + 1, node.start_mark.column + 1)

    def error(self, node: yaml.Node | None, message: str) -> ConfigError:
        """A ConfigError at ``node`` (its own file mark) and this key path."""
        mark = self.mark(node)
        if mark is None:
            return ConfigError(message, file=self.file, key_path=self.path)
        if mark.line == 0:
            return ConfigError(message, file=mark.file, key_path=self.path)
        return ConfigError(
            message, file=mark.file, line=mark.line, col=mark.col, key_path=self.path
        )


#: Tree files larger than this are refused before they are read: a real tree is a few kB,
#: and composing a 10 MB file took 97-158 s and up to 1.16 GB.
MAX_TREE_FILE_BYTES = 1_000_000


def compose_file(path: Path, display: str) -> yaml.Node | None:
    """Parse ``path`` into a node tree (None for an empty document).

    ``display`` is the file name used in messages (usually the path as the user
    gave it). Raises ConfigError on unreadable, oversized (over 1 MB) or non-UTF-8 files,
    syntax errors, duplicate or non-string keys and merge keys.
    """
    try:
        size = path.stat().st_size
        if size > MAX_TREE_FILE_BYTES:
            raise ConfigError(f"the file is {size / 1e6:.1f} MB; a tree file may hold at most "
                              f"{MAX_TREE_FILE_BYTES / 1e6:.0f} MB", file=display)
        data = path.read_bytes()
    except OSError as exc:
        raise ConfigError(f"cannot read file: {exc.strerror or exc}", file=display) from exc
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        col = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise ConfigError(f"not UTF-8 text: byte 0x{data[exc.start]:02x} cannot be read "
                          "(save the file as UTF-8)", file=display, line=line, col=col) from exc
    return compose_text(text, display)


def compose_text(text: str, display: str) -> yaml.Node | None:
    """Parse YAML ``text`` into a node tree; see :func:`compose_file`."""
    loader = yaml.SafeLoader(text)
    loader.name = display  # marks carry the file name, so nodes moved between files keep it
    try:
        node = loader.get_single_node()
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        reason = " ".join(p for p in (exc.context, exc.problem) if p) or "invalid YAML"
        if mark is None:
            raise ConfigError(f"YAML syntax error: {reason}", file=display) from exc
        raise ConfigError(
            f"YAML syntax error: {reason}", file=display, line=mark.line + 1, col=mark.column + 1
        ) from exc
    except yaml.YAMLError as exc:
        raise ConfigError(f"YAML error: {exc}", file=display) from exc
    finally:
        loader.dispose()
    if node is not None:
        _check_keys(node, Where(display, ""), set())
    return node


def _check_keys(node: yaml.Node, where: Where, seen: set[int]) -> None:
    """Reject duplicate, non-string and merge keys anywhere below ``node``."""
    if id(node) in seen:
        return
    seen.add(id(node))
    if isinstance(node, yaml.MappingNode):
        first: dict[str, yaml.Node] = {}
        for key_node, value_node in node.value:
            if key_node.tag == MERGE_TAG:
                raise where.error(key_node, "YAML merge keys ('<<') are not supported")
            if not isinstance(key_node, yaml.ScalarNode) or key_node.tag != STR_TAG:
                raise where.error(
                    key_node, f"mapping keys must be strings, got {describe(key_node)}"
                )
            key = key_node.value
            if key in first:
                prev = where.mark(first[key])
                line = prev.line if prev else "?"
                raise where.key(key).error(
                    key_node, f"duplicate key '{key}' (first given at line {line})"
                )
            first[key] = key_node
            _check_keys(value_node, where.key(key), seen)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            _check_keys(item, where.index(i), seen)


def is_null(node: yaml.Node | None) -> bool:
    """True for a missing value or an explicit YAML null (``~``, ``null``, empty)."""
    return node is None or (isinstance(node, yaml.ScalarNode) and node.tag == NULL_TAG)


def construct(node: yaml.Node) -> object:
    """The plain Python value of ``node`` (scalars, lists and dicts, deep)."""
    return SafeConstructor().construct_object(node, deep=True)


def describe(node: yaml.Node) -> str:
    """A short phrase for error messages: "a mapping", "a list", "the string 'x'", "3"."""
    if isinstance(node, yaml.MappingNode):
        return "a mapping"
    if isinstance(node, yaml.SequenceNode):
        return "a list"
    if is_null(node):
        return "null"
    value = construct(node)
    if isinstance(value, str):
        return f"the string '{value}'"
    if isinstance(value, bool):
        return f"the boolean {str(value).lower()}"
    return f"{type(value).__name__} {value!r}"


def mapping_items(
    node: yaml.Node, where: Where, what: str = "a mapping"
) -> list[tuple[str, yaml.Node, yaml.Node]]:
    """``(key, key_node, value_node)`` of a mapping node; raises ConfigError otherwise."""
    if not isinstance(node, yaml.MappingNode):
        raise where.error(node, f"expected {what}, got {describe(node)}")
    return [(k.value, k, v) for k, v in node.value]


def sequence_items(node: yaml.Node, where: Where, what: str = "a list") -> list[yaml.Node]:
    """The item nodes of a sequence node; raises ConfigError otherwise."""
    if not isinstance(node, yaml.SequenceNode):
        raise where.error(node, f"expected {what}, got {describe(node)}")
    return list(node.value)


def string_value(node: yaml.Node, where: Where, what: str = "a string") -> str:
    """The value of a string scalar; raises ConfigError otherwise."""
    if isinstance(node, yaml.ScalarNode) and node.tag == STR_TAG:
        return str(node.value)
    raise where.error(node, f"expected {what}, got {describe(node)}")


def with_items(
    node: yaml.MappingNode, items: list[tuple[yaml.Node, yaml.Node]]
) -> yaml.MappingNode:
    """A copy of mapping ``node`` holding ``items`` (same tag and marks)."""
    return yaml.MappingNode(node.tag, items, node.start_mark, node.end_mark, node.flow_style)
