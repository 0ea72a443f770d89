"""Status snapshots and renders of a scripted tree: counts, timeline contents, files."""

from __future__ import annotations

import dataclasses
import json
import logging
from pathlib import Path

import numpy as np
import py_trees
import pytest

from drawbot.bt import render
from drawbot.bt.loader import build_tree, load_tree_file
from drawbot.bt.render import preorder, render_tree
from drawbot.bt.snapshots import SnapshotRecorder, short_repr

needs_dot = pytest.mark.skipif(not render.dot_available(), reason="graphviz 'dot' not installed")

TREE = """
tree:
  sequence:
    name: root
    memory: true
    children:
      - Script:
          name: a
          statuses: [RUNNING, RUNNING, SUCCESS]
          feedback: [moving, moving, arrived]
          key: progress
      - Script: {name: b, statuses: [RUNNING, SUCCESS]}
"""


def run_recorded(write, out: Path, ticks: int, svg: bool = True) -> SnapshotRecorder:  # type: ignore[no-untyped-def]
    root = build_tree(load_tree_file(write({"t.yaml": TREE})))
    clock = {"t": 0.0}
    recorder = SnapshotRecorder(
        out, root, sim_time=lambda: clock["t"], svg=svg, tree_name="scripted"
    )
    for tick in range(1, ticks + 1):
        root.tick_once()
        clock["t"] += 0.1
        recorder.record(tick)
    recorder.close()
    return recorder


def statuses(entry: dict) -> dict[str, tuple[str, str]]:  # type: ignore[type-arg]
    return {n["name"]: (n["status"], n["feedback"]) for n in entry["nodes"]}


def test_one_snapshot_per_tick_with_a_change(write, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "run"
    run_recorded(write, out, ticks=5, svg=False)
    timeline = json.loads((out / "timeline.json").read_text())
    assert timeline["tree"] == "scripted"
    snaps = timeline["snapshots"]
    # tick 1: a starts; tick 2: nothing changes; tick 3: a done, b runs; tick 4: all done;
    # tick 5: the sequence restarts and ends in the same state.
    assert [s["tick"] for s in snaps] == [1, 3, 4]
    assert [s["index"] for s in snaps] == [0, 1, 2]
    assert [s["sim_time"] for s in snaps] == pytest.approx([0.1, 0.3, 0.4])
    assert statuses(snaps[0]) == {
        "root": ("RUNNING", ""),
        "a": ("RUNNING", "moving"),
        "b": ("INVALID", ""),
    }
    assert statuses(snaps[1]) == {
        "root": ("RUNNING", ""),
        "a": ("SUCCESS", "arrived"),
        "b": ("RUNNING", ""),
    }
    assert statuses(snaps[2]) == {
        "root": ("SUCCESS", ""),
        "a": ("SUCCESS", "arrived"),
        "b": ("SUCCESS", ""),
    }
    first = snaps[0]["nodes"]
    assert [(n["path"], n["type"]) for n in first] == [
        ("root", "Sequence"),
        ("root/a", "Script"),
        ("root/b", "Script"),
    ]
    assert len({n["id"] for n in first}) == 3
    assert snaps[0]["wall_time"] <= snaps[1]["wall_time"] <= snaps[2]["wall_time"]


def test_blackboard_writes_are_stamped_and_attached_to_the_next_snapshot(
    write, tmp_path: Path
) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "run"
    run_recorded(write, out, ticks=5, svg=False)
    timeline = json.loads((out / "timeline.json").read_text())
    writes = [
        [(w["tick"], w["key"], w["client"], w["current"]) for w in s["blackboard"]]
        for s in timeline["snapshots"]
    ]
    assert writes == [
        [(1, "/progress", "a", "1")],
        [(2, "/progress", "a", "2"), (3, "/progress", "a", "3")],
        [],
    ]
    first = timeline["snapshots"][0]["blackboard"][0]
    assert first["activity"] == "INITIALISED" and first["previous"] == "None"
    assert timeline["snapshots"][1]["blackboard"][0]["activity"] == "WRITE"
    assert timeline["snapshots"][1]["blackboard"][0]["previous"] == "1"
    assert [(w["tick"], w["current"]) for w in timeline["unattached_blackboard"]] == [(5, "4")]


def test_text_snapshots_have_a_header_and_status_tree(write, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "run"
    run_recorded(write, out, ticks=4, svg=False)
    text = (out / "snapshots.txt").read_text()
    headers = [line for line in text.splitlines() if line.startswith("=== snapshot")]
    assert [h.split("  ")[1] for h in headers] == ["tick 1", "tick 3", "tick 4"]
    assert "sim 0.300 s" in headers[1]
    first_block = text.split("\n\n")[0].splitlines()
    assert first_block[1:] == ["{-} root [*]", "    --> a [*] -- moving", "    --> b [-]"]


@needs_dot
def test_svg_snapshots_exist_after_close(write, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "run"
    run_recorded(write, out, ticks=5)
    files = sorted(p.name for p in (out / "snapshots").iterdir())
    assert files == ["0000_tick1.svg", "0001_tick3.svg", "0002_tick4.svg"]
    svg = (out / "snapshots" / "0000_tick1.svg").read_text()
    assert svg.lstrip().startswith("<?xml") and "<svg" in svg
    assert "moving" in svg and "lightskyblue" in svg  # a is RUNNING with its feedback


@needs_dot
def test_full_batches_are_converted_while_the_tree_runs(write, tmp_path: Path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    from drawbot.bt import snapshots

    monkeypatch.setattr(snapshots, "GRAPH_BATCH", 2)
    out = tmp_path / "run"
    recorder = run_recorded(write, out, ticks=5)
    assert len(recorder._converting) == 1  # the first two snapshots, before close
    files = sorted(p.name for p in (out / "snapshots").iterdir())
    assert files == ["0000_tick1.svg", "0001_tick3.svg", "0002_tick4.svg"]


def test_without_dot_the_dot_text_is_kept_and_one_warning_logged(
    write, tmp_path: Path, monkeypatch, caplog
) -> None:  # type: ignore[no-untyped-def]
    monkeypatch.setattr(render, "dot_available", lambda: False)
    monkeypatch.setattr(render, "_warned_no_dot", False)
    out = tmp_path / "run"
    with caplog.at_level(logging.WARNING, logger="drawbot.bt.render"):
        run_recorded(write, out, ticks=5)
    files = sorted(p.name for p in (out / "snapshots").iterdir())
    assert files == ["0000_tick1.dot", "0001_tick3.dot", "0002_tick4.dot"]
    assert (out / "snapshots" / "0000_tick1.dot").read_text().startswith("digraph drawbot")
    assert len([r for r in caplog.records if "dot" in r.getMessage()]) == 1
    assert (out / "timeline.json").is_file()


def test_short_repr_keeps_large_values_small() -> None:
    assert short_repr(np.zeros((1000, 3))) == "array(shape=(1000, 3), dtype=float64)"
    assert len(short_repr("x" * 10_000)) <= 200
    assert len(short_repr(list(range(10_000)))) <= 200
    assert short_repr(np.array([1.0, 2.0])) == "array([1., 2.])"


def test_render_tree_writes_text_with_parameters_and_svg(write, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    path = write(
        {
            "t.yaml": "tree:\n  sequence:\n    name: root\n    memory: true\n    children:\n      - Pick: {pen: red, lift: 25mm}\n      - Home: null\n"
        }
    )
    written = render_tree(build_tree(load_tree_file(path)), tmp_path / "out", "t")
    text = (tmp_path / "out" / "t.txt").read_text()
    assert text.splitlines() == [
        "{-} root",
        "    --> Pick",
        "    --> Home",
        "",
        "parameters:",
        "  Pick (Pick): pen='red', lift=0.025, approach=(0, 0, 0.05), mode='top', attempts=1, wait=None",
    ]
    suffix = ".svg" if render.dot_available() else ".dot"
    assert [p.name for p in written] == ["t.txt", f"t{suffix}"]
    assert written[1].is_file()


def test_short_repr_summarises_arrays_inside_values() -> None:
    table = {"red": {"points": np.zeros((1000, 3)), "q": np.array([1.0, 2.0])}}
    assert short_repr(table) == "{'red': {'points': array(shape=(1000, 3), dtype=float64), 'q': array([1., 2.])}}"

    @dataclasses.dataclass
    class Holder:
        points: np.ndarray

    text = short_repr(Holder(np.arange(5000.0)))
    assert text.startswith("test_short_repr_summarises_arrays_inside_values.<locals>.Holder(points=array([0")
    assert "..." in text and len(text) <= 200
    assert np.get_printoptions()["threshold"] == 1000  # the summary does not leak out


def test_preorder_lists_parents_before_children_in_child_order() -> None:
    leaves = [py_trees.behaviours.Success(name=f"l{i}") for i in range(4)]
    inner = py_trees.composites.Sequence("inner", memory=True, children=leaves[1:3])
    root = py_trees.composites.Selector("root", memory=False, children=[leaves[0], inner, leaves[3]])
    assert [b.name for b in preorder(root)] == ["root", "l0", "inner", "l1", "l2", "l3"]


def _mixed_tree(depth: int, rng: np.random.Generator) -> py_trees.behaviour.Behaviour:
    """A random tree of every composite kind (with and without memory), decorators and leaves."""
    c = py_trees.composites
    if depth == 0:
        return py_trees.behaviours.Success(name=f"leaf {rng.integers(1000)}")
    kind = int(rng.integers(5))
    if kind == 4:
        return py_trees.decorators.Inverter(name="not", child=_mixed_tree(depth - 1, rng))
    kids = [_mixed_tree(depth - 1, rng) for _ in range(3)]
    if kind == 0:
        return c.Sequence(name="seq", memory=bool(rng.integers(2)), children=kids)
    if kind == 1:
        return c.Selector(name="sel\nlines", memory=bool(rng.integers(2)), children=kids)
    return c.Parallel(name="par", policy=py_trees.common.ParallelPolicy.SuccessOnAll(), children=kids)


def test_status_text_is_py_trees_unicode_tree() -> None:
    """The cached text render gives py_trees' own text, tip in bold, for statuses and
    feedback (some with a line break) set all over a tree of every node kind."""
    from drawbot.bt.snapshots import StatusText

    rng = np.random.default_rng(0)
    root = py_trees.composites.Sequence(
        name="root", memory=True, children=[_mixed_tree(4, rng) for _ in range(3)]
    )
    nodes = preorder(root)
    text = StatusText(root)
    states = list(py_trees.common.Status)
    for _ in range(5):
        for b in nodes:
            b.status = states[int(rng.integers(len(states)))]
            b.feedback_message = "" if rng.random() < 0.5 else f"step {rng.integers(99)}\nnext"
        root.status = py_trees.common.Status.RUNNING
        assert text.render(nodes) == py_trees.display.unicode_tree(root, show_status=True)
    assert len(nodes) > 50
