"""Drawing behaviour trees as text and graphviz SVG, with or without statuses.

Graphs come from ``py_trees.display.dot_tree`` (shapes per node type); with
statuses, each node is filled by its status and labelled with its feedback
message. SVG needs the graphviz ``dot`` binary; without it the ``.dot`` text is
written instead and one warning is logged. Many graphs are converted in one
``dot`` process (:func:`dot_files_to_svg`), which costs a few ms per graph
instead of a process start per graph.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import re
import shutil
import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import py_trees
import pydot

log = logging.getLogger(__name__)

STATUS_COLOURS = {
    py_trees.common.Status.SUCCESS: "palegreen",
    py_trees.common.Status.FAILURE: "lightcoral",
    py_trees.common.Status.RUNNING: "lightskyblue",
    py_trees.common.Status.INVALID: "white",
}
_DEFAULT_NODES = {"graph", "node", "edge"}
_warned_no_dot = False


def dot_available() -> bool:
    """True when the graphviz ``dot`` binary is on PATH."""
    return shutil.which("dot") is not None


def warn_no_dot_once() -> None:
    """Log, once per process, that SVGs are replaced by ``.dot`` text."""
    global _warned_no_dot
    if not _warned_no_dot:
        log.warning("graphviz 'dot' not found: writing .dot text instead of SVG")
        _warned_no_dot = True


def tree_graph(root: py_trees.behaviour.Behaviour) -> pydot.Dot:
    """The pydot graph of ``root``'s structure (shapes per node type, no statuses)."""
    graph = py_trees.display.dot_tree(root)
    graph.set_name("drawbot")
    return graph


class StatusGraph:
    """The graph of a tree built once, re-coloured per recorded state.

    The dot text is made once with placeholder tokens for each node's fill
    colour and label; :meth:`source` substitutes them, which is much cheaper
    than re-serialising the pydot graph per snapshot. ``states`` map
    ``str(behaviour.id)`` to ``(status value, feedback)``; a behaviour missing
    from them is shown INVALID.
    """

    def __init__(self, root: py_trees.behaviour.Behaviour) -> None:
        self.graph = py_trees.display.dot_tree(root)
        self.graph.set_name("drawbot")
        by_name: dict[str, list[pydot.Node]] = {}
        for node in self.graph.get_nodes():
            name = node.get_name().strip('"')
            if node.get("label") is not None or name not in _DEFAULT_NODES:
                by_name.setdefault(name, []).append(node)
        self._slots: list[tuple[str, str]] = []  # (behaviour id, base label) per placeholder
        for behaviour, dot_name in _dot_names(root):
            for node in by_name.get(dot_name, []):
                label = str(node.get("label") or dot_name).strip('"')
                index = len(self._slots)
                self._slots.append((str(behaviour.id), label))
                node.set("fillcolor", f"__drawbot_fill_{index}__")
                node.set("label", f"__drawbot_label_{index}__")
        self._template = str(self.graph.to_string())

    def source(self, states: dict[str, tuple[str, str]]) -> str:
        """The dot text of the graph for ``states``."""
        fills: list[str] = []
        labels: list[str] = []
        for behaviour_id, label in self._slots:
            value, feedback = states.get(behaviour_id, ("INVALID", ""))
            status = py_trees.common.Status(value)
            fills.append(STATUS_COLOURS[status])
            shown = _clean(feedback)
            text = f"{label}\n{status.value}" + (f"\n{shown}" if shown else "")
            labels.append(_dot_quote(text))

        def replace(match: re.Match[str]) -> str:
            index = int(match.group(2))
            return fills[index] if match.group(1) == "fill" else labels[index]

        return _PLACEHOLDER.sub(replace, self._template)


_PLACEHOLDER = re.compile(r'"?__drawbot_(fill|label)_(\d+)__"?')


def _dot_quote(text: str) -> str:
    """``text`` as a quoted dot string; newlines become dot's ``\\n``."""
    escaped = text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")
    return f'"{escaped}"'


def _dot_names(
    root: py_trees.behaviour.Behaviour,
) -> list[tuple[py_trees.behaviour.Behaviour, str]]:
    """Behaviours with the node names ``dot_tree`` gives them (duplicates get ``*`` appended)."""
    out = [(root, root.name)]
    taken = {root.name}

    def visit(parent: py_trees.behaviour.Behaviour) -> None:
        if py_trees.common.VisibilityLevel.DETAIL >= parent.blackbox_level:
            return
        for child in parent.children:
            name = child.name
            while name in taken:
                name += "*"
            taken.add(name)
            out.append((child, name))
            if child.children:
                visit(child)

    visit(root)
    return out


def _clean(text: str, limit: int = 48) -> str:
    text = text.replace('"', "'").replace("\\", "/").replace("\n", " ")
    return text if len(text) <= limit else text[: limit - 1] + "…"


def dot_files_to_svg(dot_paths: list[Path], chunk: int = 100) -> list[Path]:
    """Convert ``x.dot`` files to ``x.svg``; removes converted ``.dot`` files.

    One ``dot`` process converts up to ``chunk`` files, and processes run in
    parallel. Returns the SVG paths written. Never raises for a missing or
    failing ``dot``: the ``.dot`` files are kept and a warning is logged.
    """
    if not dot_paths:
        return []
    if not dot_available():
        warn_no_dot_once()
        return []
    workers = max(1, min(os.cpu_count() or 1, 8))
    size = max(1, min(chunk, -(-len(dot_paths) // workers)))
    batches = [dot_paths[i : i + size] for i in range(0, len(dot_paths), size)]
    with ThreadPoolExecutor(max_workers=workers) as pool:
        results = list(pool.map(_convert_batch, batches))
    return [svg for batch in results for svg in batch]


def _convert_batch(batch: list[Path]) -> list[Path]:
    try:
        subprocess.run(
            ["dot", "-Tsvg", "-O", *map(str, batch)], check=True, capture_output=True, timeout=600
        )
    except (OSError, subprocess.SubprocessError) as exc:
        log.warning("graphviz 'dot' failed, keeping .dot files: %s", exc)
        return []
    written = []
    for path in batch:
        produced = path.with_name(path.name + ".svg")
        if produced.is_file():
            target = path.with_suffix(".svg")
            produced.replace(target)
            path.unlink()
            written.append(target)
    return written


def params_legend(root: py_trees.behaviour.Behaviour) -> str:
    """One line per behaviour holding a parameter dataclass in ``params``: "name: k=v, ..."."""
    lines = []
    for behaviour in preorder(root):
        params = getattr(behaviour, "params", None)
        if params is not None and dataclasses.is_dataclass(params) and not isinstance(params, type):
            values = ", ".join(
                f"{f.name}={_format_value(getattr(params, f.name))}"
                for f in dataclasses.fields(params)
            )
            lines.append(f"{behaviour.name} ({type(behaviour).__name__}): {values}")
    return "\n".join(lines)


def _format_value(value: object) -> str:
    """Floats with 4 significant digits (SI units), tuples element-wise, the rest as repr."""
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, tuple):
        inner = ", ".join(_format_value(v) for v in value)
        return f"({inner},)" if len(value) == 1 else f"({inner})"
    return repr(value)


def preorder(root: py_trees.behaviour.Behaviour) -> list[py_trees.behaviour.Behaviour]:
    """``root`` and every behaviour below it, parents before children, in child order."""
    out = []
    stack = [root]
    while stack:  # iterative: a run walks its ~400-node tree after every tick
        node = stack.pop()
        out.append(node)
        stack.extend(reversed(node.children))
    return out


def render_tree(root: py_trees.behaviour.Behaviour, out_dir: Path, stem: str) -> list[Path]:
    """Write ``stem.txt`` (unicode tree and parameter legend) and ``stem.svg``.

    Without graphviz ``dot``, ``stem.dot`` is written in place of the SVG.
    Returns the paths written.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    text = py_trees.display.unicode_tree(root, show_status=False)
    legend = params_legend(root)
    if legend:
        text += "\nparameters:\n" + "\n".join(f"  {line}" for line in legend.splitlines()) + "\n"
    txt_path = out_dir / f"{stem}.txt"
    txt_path.write_text(text, encoding="utf-8")
    dot_path = out_dir / f"{stem}.dot"
    dot_path.write_text(tree_graph(root).to_string(), encoding="utf-8")
    svgs = dot_files_to_svg([dot_path])
    return [txt_path, *(svgs or [dot_path])]
