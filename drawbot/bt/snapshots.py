"""Tree status snapshots: one per tick at which any node's status or feedback changed.

A :class:`SnapshotRecorder` is called after every tick. When the tree changed
it writes

* ``snapshots.txt`` — a header (snapshot index, tick, sim time, wall time) and
  ``py_trees.display.unicode_tree(root, show_status=True)`` (as :class:`StatusText`
  writes it), appended;
* an entry of the timeline written by ``close()`` to ``timeline.json``;
* at ``close()``: ``snapshots/NNNN_tick<T>.svg`` — the graph filled by status
  and labelled with feedback, drawn from the recorded states. Graphs are made
  from the recorded states in batches of ``GRAPH_BATCH`` and converted by one
  ``dot`` process per batch, because a ``dot`` process per snapshot costs ~20 ms
  while a batch costs a few ms per graph. While the tree runs, each full batch is
  converted in the background (``dot`` works on the second core while the
  simulation runs on the first); ``close()`` converts the rest and waits.
  ``record()`` stays under a millisecond for a ~50-node tree. Without ``dot`` the
  ``.dot`` text is kept and one warning is logged.

Blackboard writes (activities WRITE, INITIALISED and UNSET of py_trees'
activity stream, which the recorder enables) are drained at every
``record()`` call, stamped with that tick, and attached to the next snapshot
entry. Writes made after the last snapshot are listed under
``"unattached_blackboard"`` in ``timeline.json``. Values are shown as short
reprs (at most ~200 characters), so large arrays do not bloat the file.

``wall_time`` is seconds since the recorder was created.
"""

from __future__ import annotations

import datetime
import json
import logging
import reprlib
import time
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import py_trees
from py_trees.blackboard import ActivityType, Blackboard

from drawbot.bt.render import StatusGraph, dot_files_to_svg, preorder

log = logging.getLogger(__name__)
#: Snapshot graphs converted by one ``dot`` process; while the tree runs, a full batch is
#: converted in the background.
GRAPH_BATCH = 24

_KEPT_ACTIVITIES = {
    ActivityType.WRITE.value,
    ActivityType.INITIALISED.value,
    ActivityType.UNSET.value,
}
#: Arrays of more elements than this are shown by shape and dtype, wherever they sit in a value.
ARRAY_ITEMS_SHOWN = 8


class _ShortRepr(reprlib.Repr):
    """reprlib's bounded repr, with arrays inside containers summarised as at the top level:
    reprlib truncates an instance's repr only after building all of it, and numpy formats
    every element of an array of up to 1000."""

    def repr_ndarray(self, x: np.ndarray, level: int) -> str:
        if x.size > ARRAY_ITEMS_SHOWN:
            return f"array(shape={tuple(x.shape)}, dtype={x.dtype})"
        return self.repr_instance(x, level)


_REPR = _ShortRepr()
_REPR.maxstring = 160
_REPR.maxother = 160
_REPR.maxlist = _REPR.maxtuple = _REPR.maxdict = _REPR.maxset = 8
VALUE_REPR_LIMIT = 200


def short_repr(value: object, limit: int = VALUE_REPR_LIMIT) -> str:
    """A repr of ``value`` of at most ``limit`` characters (numpy arrays of more than
    :data:`ARRAY_ITEMS_SHOWN` elements summarised by shape and dtype; inside other objects'
    own reprs, such as a dataclass's, numpy shows at most that many elements)."""
    try:
        with np.printoptions(threshold=ARRAY_ITEMS_SHOWN, edgeitems=2):
            text = _REPR.repr(value)
    except Exception:  # noqa: BLE001 -- a broken __repr__ must not stop a run
        text = f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


class StatusText:
    """``py_trees.display.unicode_tree(root, show_status=True)``, character for character, with
    each node's indent, type symbol and name worked out once (the tree's shape and names do not
    change while it runs; a node first seen later is worked out then): 2.7 -> 0.6 ms of CPU per
    snapshot of a 299-node tree. multi_pen writes ~100 snapshots of ~400 nodes."""

    def __init__(self, root: py_trees.behaviour.Behaviour) -> None:
        self.root = root
        # behaviour -> (indent, symbol, name); keyed by the object (a UUID hashes in Python code)
        self._static: dict[py_trees.behaviour.Behaviour, tuple[str, str, str]] = {}

    def _node(self, b: py_trees.behaviour.Behaviour) -> tuple[str, str, str]:
        found = self._static.get(b)
        if found is None:
            depth, node = 0, b
            while node is not self.root and node.parent is not None:
                depth, node = depth + 1, node.parent
            sym = py_trees.display.unicode_symbols
            found = (sym["space"] * 4 * depth, sym[_behaviour_type(b)], b.name.replace("\n", " "))
            self._static[b] = found
        return found

    def render(self, behaviours: list[py_trees.behaviour.Behaviour]) -> str:
        """The text of ``behaviours`` (``root`` and all below it, in :func:`preorder`)."""
        sym = py_trees.display.unicode_symbols
        bold, reset = sym["bold"], sym["bold_reset"]
        tip = self.root.tip()
        lines = []
        for b in behaviours:
            indent, kind, name = self._node(b)
            message = " -- " + b.feedback_message if b.feedback_message else ""
            status = sym[b.status]
            if b is tip:
                lines.append(f"{indent}{bold}{kind}{reset} {bold}{name} [{reset}{bold}{status}{reset}"
                             f"{bold}]{message}{reset}\n")
            else:
                lines.append(f"{indent}{kind} {name} [{status}]{message}\n")
        return "".join(lines)


def _behaviour_type(b: py_trees.behaviour.Behaviour) -> str:
    """The key of ``b``'s symbol in py_trees' display symbols (as its text trees choose it)."""
    if isinstance(b, py_trees.composites.Parallel):
        return "parallel"
    if isinstance(b, py_trees.decorators.Decorator):
        return "decorator"
    if isinstance(b, py_trees.composites.Sequence):
        return "sequence_with_memory" if b.memory else "sequence_without_memory"
    if isinstance(b, py_trees.composites.Selector):
        return "selector_with_memory" if b.memory else "selector_without_memory"
    return "behaviour"


def node_path(behaviour: py_trees.behaviour.Behaviour) -> str:
    """``root/child/...`` by behaviour names."""
    names = []
    node: py_trees.behaviour.Behaviour | None = behaviour
    while node is not None:
        names.append(node.name)
        node = node.parent
    return "/".join(reversed(names))


class SnapshotRecorder:
    """Records status snapshots of ``root`` into ``out_dir``; see the module docstring.

    ``sim_time()`` returns the current sim time [s]. With ``svg=False`` no
    graphs are written (text and timeline only). ``tree_name`` (default: the
    root's name) is stored in the timeline.
    """

    def __init__(
        self,
        out_dir: Path,
        root: py_trees.behaviour.Behaviour,
        sim_time: Callable[[], float],
        svg: bool = True,
        tree_name: str | None = None,
    ) -> None:
        self.out_dir = Path(out_dir)
        self.root = root
        self.sim_time = sim_time
        self.svg = svg
        self.tree_name = tree_name or root.name
        self.snapshots: list[dict[str, Any]] = []
        self.texts: list[str] = []  # each snapshot's unicode render, as in snapshots.txt
        self.unattached_blackboard: list[dict[str, Any]] = []
        self._previous: list[tuple[Any, py_trees.common.Status, str]] | None = None
        self._started = time.perf_counter()
        self._started_iso = datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")
        self._closed = False
        self._graph: StatusGraph | None = None
        self._graphed = 0  # snapshots whose .dot is written
        self._converting: list[Future[list[Path]]] = []
        self._pool: ThreadPoolExecutor | None = None
        self._text = StatusText(root)
        # behaviour -> (str(id), path): names and parents stay while a tree runs
        self._rows: dict[py_trees.behaviour.Behaviour, tuple[str, str]] = {}
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self._text_path = self.out_dir / "snapshots.txt"
        self._text_path.write_text("", encoding="utf-8")
        if svg:
            (self.out_dir / "snapshots").mkdir(exist_ok=True)
        if Blackboard.activity_stream is None:
            Blackboard.enable_activity_stream(maximum_size=100_000)
        else:
            Blackboard.activity_stream.clear()

    def record(self, tick: int) -> bool:
        """Record the state after ``tick``; returns True when a snapshot was taken."""
        self.unattached_blackboard.extend(self._drain_blackboard(tick))
        behaviours = preorder(self.root)
        # Compared as plain tuples; the node rows (paths and all) are built only for a snapshot.
        state = [(b.id, b.status, b.feedback_message) for b in behaviours]
        if state == self._previous:
            return False
        self._previous = state
        nodes = [self._node_state(b) for b in behaviours]
        index = len(self.snapshots)
        sim_time = float(self.sim_time())
        wall_time = time.perf_counter() - self._started
        entry = {
            "index": index,
            "tick": tick,
            "sim_time": sim_time,
            "wall_time": round(wall_time, 6),
            "nodes": nodes,
            "blackboard": self.unattached_blackboard,
        }
        self.unattached_blackboard = []
        self.snapshots.append(entry)
        header = (
            f"=== snapshot {index}  tick {tick}  sim {sim_time:.3f} s  wall {wall_time:.3f} s ==="
        )
        text = self._text.render(behaviours)
        self.texts.append(text)
        with self._text_path.open("a", encoding="utf-8") as fh:
            fh.write(f"{header}\n{text}\n")
        if self.svg and len(self.snapshots) - self._graphed >= GRAPH_BATCH:
            if self._pool is None:
                self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="snapshot-dot")
            self._converting.append(self._pool.submit(dot_files_to_svg, self._write_dots(), GRAPH_BATCH))
        return True

    def _write_dots(self) -> list[Path]:
        """Write the ``.dot`` of every snapshot not written yet; returns their paths."""
        if self._graph is None:
            self._graph = StatusGraph(self.root)
        paths = []
        for entry in self.snapshots[self._graphed:]:
            states = {n["id"]: (n["status"], n["feedback"]) for n in entry["nodes"]}
            path = self.out_dir / "snapshots" / f"{entry['index']:04d}_tick{entry['tick']}.dot"
            path.write_text(self._graph.source(states), encoding="utf-8")
            paths.append(path)
        self._graphed = len(self.snapshots)
        return paths

    def _write_graphs(self) -> None:
        """Write the ``.dot`` of the snapshots not converted yet, convert them, and wait for the
        batches converting in the background."""
        started = time.perf_counter()
        svgs = dot_files_to_svg(self._write_dots())
        for job in self._converting:
            svgs += job.result()
        if self._pool is not None:
            self._pool.shutdown()
        log.info(
            "wrote %d snapshot graphs (%d SVG) in %.2f s at close",
            len(self.snapshots),
            len(svgs),
            time.perf_counter() - started,
        )

    def _node_state(self, behaviour: py_trees.behaviour.Behaviour) -> dict[str, str]:
        row = self._rows.get(behaviour)
        if row is None:
            row = self._rows[behaviour] = (str(behaviour.id), node_path(behaviour))
        ident, path = row
        return {
            "id": ident,
            "name": behaviour.name,
            "path": path,
            "type": type(behaviour).__name__,
            "status": behaviour.status.value,
            "feedback": behaviour.feedback_message,
        }

    def _drain_blackboard(self, tick: int) -> list[dict[str, Any]]:
        stream = Blackboard.activity_stream
        if stream is None:
            return []
        items = [
            {
                "tick": tick,
                "key": item.key,
                "client": item.client_name,
                "activity": item.activity_type,
                "previous": short_repr(item.previous_value),
                "current": short_repr(item.current_value),
            }
            for item in stream.data
            if item.activity_type in _KEPT_ACTIVITIES
        ]
        stream.clear()
        return items

    def timeline(self) -> dict[str, Any]:
        """The timeline as written to ``timeline.json``."""
        return {
            "tree": self.tree_name,
            "started": self._started_iso,
            "snapshots": self.snapshots,
            "unattached_blackboard": self.unattached_blackboard,
        }

    def close(self) -> Path:
        """Render pending SVGs and write ``timeline.json``; returns its path. Idempotent."""
        path = self.out_dir / "timeline.json"
        if self._closed:
            return path
        self._closed = True
        if self.svg:
            self._write_graphs()
        path.write_text(timeline_json(self.timeline()), encoding="utf-8")
        return path


def timeline_json(timeline: dict[str, Any]) -> str:
    """``timeline`` as JSON text, one snapshot per line, each part written by json's C encoder
    (an indented dump takes json's pure-Python path: 0.63 s against 0.23 s for multi_pen's
    96 snapshots of ~340 nodes, 15 MB)."""
    parts = []
    for key, value in timeline.items():
        if key == "snapshots":
            rows = ",\n".join(json.dumps(s) for s in value)
            parts.append(f'"snapshots": [\n{rows}\n]')
        else:
            parts.append(f"{json.dumps(key)}: {json.dumps(value)}")
    return "{" + ",\n".join(parts) + "}\n"
