"""Reading a run folder for the report, tolerant of absent and unreadable files.

A run folder (see README, "run folder") holds ``metrics.json``, ``timeline.json``,
``samples.json``, ``snapshots/NNNN_tick<T>.svg`` and PNG renders. Older folders,
runs that draw nothing and failed runs lack some of them; :func:`load_run` returns
what exists and, in ``notes``, one sentence per file that is absent or unreadable.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

#: The image groups in display order: file name prefix -> caption prefix.
IMAGE_ORDER = ("start_", "after_", "final_")
_VIEW_CAPTIONS = {
    "front": "front view",
    "side": "side view",
    "drawing_left": "drawn side, from the left",
    "drawing_right": "drawn side, from the right",
}
_SNAPSHOT_SVG = re.compile(r"^(\d{4})_tick(\d+)\.svg$")


@dataclass(frozen=True)
class RunImage:
    """One rendered image of the run folder: ``path`` and a caption such as "after black: front view"."""

    path: Path
    caption: str


@dataclass(frozen=True)
class RunFolder:
    """What a run folder holds; ``None`` or empty for what is absent, explained in ``notes``.

    ``samples``: the 20 Hz drawing samples (``samples.json["draw"]``), sorted by
    sim time ``t`` [s]. ``graphs``: snapshot index -> the Graphviz SVG of exactly
    that snapshot (index and tick both match, so stale files of an earlier run in
    the same folder are ignored).
    """

    run_dir: Path
    metrics: dict[str, Any] | None
    timeline: dict[str, Any] | None
    samples: tuple[dict[str, Any], ...]
    images: tuple[RunImage, ...]
    graphs: dict[int, Path]
    notes: tuple[str, ...]

    @property
    def events(self) -> list[dict[str, Any]]:
        """The events of ``metrics.json`` (empty without it)."""
        return list((self.metrics or {}).get("events", []))


def _read_json(path: Path, notes: list[str], absent: str) -> Any:
    """The JSON in ``path``, or ``None`` with a note (``absent`` says what is lost without it)."""
    if not path.is_file():
        notes.append(f"{path.name} is absent: {absent}.")
        return None
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        notes.append(f"{path.name} is unreadable ({type(exc).__name__}: {exc}): {absent}.")
        return None


def image_caption(name: str) -> str:
    """A caption from a render's file name: ``after_black_drawing_left.png`` -> "after black: drawn side, from the left"."""
    stem = name.removesuffix(".png")
    for view, text in _VIEW_CAPTIONS.items():
        if stem.endswith("_" + view):
            moment = stem[: -len(view) - 1].replace("_", " ")
            return f"{moment}: {text}"
    return stem.replace("_", " ")


def _image_key(name: str, listed: list[str]) -> tuple[int, int, str]:
    group = next((i for i, p in enumerate(IMAGE_ORDER) if name.startswith(p)), len(IMAGE_ORDER))
    order = listed.index(name) if name in listed else len(listed)
    return group, order, name


def _images(run_dir: Path, metrics: dict[str, Any] | None) -> tuple[RunImage, ...]:
    listed = [str(n) for n in (metrics or {}).get("images", [])]
    names = sorted((p.name for p in run_dir.glob("*.png")), key=lambda n: _image_key(n, listed))
    return tuple(RunImage(run_dir / n, image_caption(n)) for n in names)


def _graphs(run_dir: Path, timeline: dict[str, Any] | None) -> dict[int, Path]:
    folder = run_dir / "snapshots"
    if timeline is None or not folder.is_dir():
        return {}
    ticks = {int(s["index"]): int(s["tick"]) for s in timeline.get("snapshots", [])}
    graphs = {}
    for path in folder.glob("*.svg"):
        match = _SNAPSHOT_SVG.match(path.name)
        if match and ticks.get(int(match[1])) == int(match[2]):
            graphs[int(match[1])] = path
    return graphs


def load_run(run_dir: Path) -> RunFolder:
    """Read ``run_dir``; absent or unreadable files become ``notes``, never an exception."""
    run_dir = Path(run_dir)
    notes: list[str] = []
    metrics = _read_json(run_dir / "metrics.json", notes,
                         "no header, checks, metrics or events (the run may have stopped with an error)")
    timeline = _read_json(run_dir / "timeline.json", notes, "no tree snapshot timeline")
    draws = not isinstance(metrics, dict) or metrics.get("drawing") is not False
    samples_doc = _read_json(run_dir / "samples.json", notes if draws else [],
                             "no force, deviation or turn plots (older folder, or nothing was drawn)")
    samples = sorted((s for s in (samples_doc or {}).get("draw", []) if "t" in s), key=lambda s: s["t"])
    if samples_doc is not None and not samples:
        notes.append("samples.json holds no drawing samples: no plots.")
    if metrics is not None and not isinstance(metrics, dict):
        notes.append("metrics.json is not an object: ignored.")
        metrics = None
    if timeline is not None and not isinstance(timeline, dict):
        notes.append("timeline.json is not an object: ignored.")
        timeline = None
    images = _images(run_dir, metrics)
    if not images:
        notes.append("no rendered images (*.png) in the folder.")
    elif draws and not any(i.path.name.startswith("after_") for i in images):
        notes.append("no after_<pen>_*.png images (older folder, or no pen was put back).")
    graphs = _graphs(run_dir, timeline)
    if timeline is not None and not graphs:
        notes.append("no snapshot SVGs matching the timeline (run with --no-svg, or no Graphviz).")
    return RunFolder(run_dir, metrics, timeline, tuple(samples), images, graphs, tuple(notes))
