"""``write_report``: one self-contained HTML page per run folder.

The page needs nothing but itself: styles and script are inline, images and
plots are base64 data URIs, and the run data is embedded as JSON in
``<script type="application/json">`` elements (``run-data``: the compact
timeline and the events; ``graph-data``: the snapshot SVGs, each gzipped and
base64-encoded, decoded on demand by the browser).
"""

from __future__ import annotations

import base64
import gzip
import json
import logging
import math
import re
import time
from html import escape
from importlib import resources
from pathlib import Path
from typing import Any

from drawbot.report import sections
from drawbot.report.plots import pen_plots
from drawbot.report.rundata import RunFolder, load_run
from drawbot.report.timeline import timeline_payload

log = logging.getLogger(__name__)

REPORT_NAME = "report.html"
#: Embedded snapshot SVGs (gzipped, base64) stop at about this many bytes; past it
#: every k-th snapshot's drawing is embedded and the others are named by file.
GRAPH_BUDGET_BYTES = 2_000_000
GRAPH_SAMPLE_STEP = 8  # every 8th graph is compressed to estimate the embedded size
_SVG_START = re.compile(r"<svg\b")
_SVG_COMMENT = re.compile(r"<!--.*?-->", re.S)
_SVG_XMLNS = re.compile(r'\s+xmlns(:xlink)?="[^"]*"')


def _asset(name: str) -> str:
    return (resources.files("drawbot.report") / name).read_text(encoding="utf-8")


def _json_script(element_id: str, value: Any) -> str:
    """``value`` as JSON in a script element; ``</`` is escaped so no value can close the element."""
    text = json.dumps(value, separators=(",", ":"), ensure_ascii=False).replace("</", "<\\/")
    return f'<script type="application/json" id="{element_id}">{text}</script>'


def _inline_svg(text: str) -> str:
    """A Graphviz SVG file reduced to the ``<svg>`` element an HTML page can hold inline
    (no XML prolog, doctype, comments or namespace declarations). Graphviz declares its
    namespaces on the ``<svg>`` tag only, so only that tag is searched for them: the pattern
    over a whole 300 kB graph cost 10 ms, half the report's time on its graphs."""
    match = _SVG_START.search(text)
    body = text[match.start():] if match else text
    end = body.find(">") + 1
    return _SVG_COMMENT.sub("", _SVG_XMLNS.sub("", body[:end]) + body[end:])


def _graphs(run: RunFolder, count: int) -> tuple[list[str | None], str]:
    """Per snapshot the gzipped, base64 SVG (``None`` where not embedded), and a note on what is left out.

    Every ``step``-th snapshot is embedded, ``step`` chosen so the embedded total stays within
    ``GRAPH_BUDGET_BYTES``. The total is estimated from every ``GRAPH_SAMPLE_STEP``-th graph's
    compression ratio (snapshots of one tree compress alike), so only the graphs embedded and
    the sample are compressed: multi_pen's 86 graphs (26 MB of SVG) took 1.6 s to compress, of
    which two thirds were then left out."""
    svgs: dict[int, bytes] = {}
    for index, path in sorted(run.graphs.items()):
        try:
            svgs[index] = _inline_svg(path.read_text(encoding="utf-8")).encode("utf-8")
        except (OSError, UnicodeDecodeError):
            continue
    order = sorted(svgs)
    encoded: dict[int, str] = {}

    def encode(index: int) -> str:
        if index not in encoded:
            encoded[index] = base64.b64encode(gzip.compress(svgs[index], mtime=0)).decode("ascii")
        return encoded[index]

    sample = order[::GRAPH_SAMPLE_STEP]
    ratio = sum(len(encode(i)) for i in sample) / max(1, sum(len(svgs[i]) for i in sample))
    total = ratio * sum(len(v) for v in svgs.values())
    step = max(1, math.ceil(total / GRAPH_BUDGET_BYTES))
    kept = {i: encode(i) for n, i in enumerate(order) if n % step == 0}
    note = "" if len(kept) == count else (
        f"{len(kept)} of {count} snapshot drawings embedded; the others are in snapshots/.")
    return [kept.get(i) for i in range(count)], note


def _events_payload(events: list[dict[str, Any]]) -> list[list[Any]]:
    """[sim time, kind, pen, one-line detail] per event, for the timeline's "events since" list."""
    rows = []
    for e in events:
        detail = e.get("reason") or e.get("describe") or ", ".join(
            f"{k}={v}" for k, v in e.items() if k not in ("kind", "sim_time", "pen"))
        rows.append([e.get("sim_time"), str(e.get("kind", "")), str(e.get("pen", "")), str(detail)[:200]])
    return rows


def _timeline_section(run: RunFolder) -> tuple[str, dict[str, Any] | None, list[str | None]]:
    if run.timeline is None or not run.timeline.get("snapshots"):
        return '<p class="absent">No tree snapshot timeline (timeline.json is absent or empty).</p>', None, []
    payload = timeline_payload(run.timeline, run.samples)
    graphs, note = _graphs(run, len(payload["tick"]))
    payload["graph_note"] = note
    return sections.TIMELINE_SKELETON, payload, graphs


def render(run: RunFolder) -> str:
    """The report page of ``run`` as one HTML string."""
    m = run.metrics or {}
    events = run.events
    timeline_html, payload, graphs = _timeline_section(run)
    why_no_plots = ("This tree draws nothing." if m.get("drawing") is False else
                    "No drawing samples: samples.json is absent (older folder) or empty (nothing was drawn).")
    plots = pen_plots(run.samples, events) if run.samples else []
    title = escape(f"drawbot report: {m.get('tree') or run.run_dir.name}")
    nav = "".join(f'<a href="#{i}">{t}</a>' for i, t in (
        ("timeline", "timeline"), ("images", "images"), ("plots", "plots"), ("metrics", "metrics"),
        ("reasons", "reasons")))
    body = (
        f"{sections.header(run)}<nav>{nav}</nav>"
        f'<section id="timeline"><h2>Tree snapshot timeline</h2>{timeline_html}</section>'
        f'<section id="images"><h2>Rendered images</h2>{sections.images(run)}</section>'
        f'<section id="plots"><h2>Contact force, tip deviation and turn</h2>'
        f"{sections.plots(plots, why_no_plots)}</section>"
        f'<section id="metrics"><h2>Metrics</h2><h3>Per layer (ground truth)</h3>'
        f"{sections.layer_table(m.get('layers'))}<h3>Per pen</h3>{sections.pen_table(m.get('pens'), events)}"
        "</section>"
        f'<section id="reasons"><h2>Invalidated grasps, refine failures, drawing errors, recoveries</h2>'
        f"{sections.reasons(events, run.metrics is not None)}</section>"
    )
    data = {"timeline": payload, "events": _events_payload(events)}
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        '<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"<title>{title}</title><style>{_asset('report.css')}</style></head>"
        f'<body data-ready="0">{body}<div id="lightbox" hidden></div>'
        f"{_json_script('run-data', data)}{_json_script('graph-data', graphs)}"
        f"<script>{_asset('report.js')}</script></body></html>\n"
    )


def write_report(run_dir: Path) -> Path:
    """Write ``run_dir/report.html`` from what the folder holds; returns its path.

    Absent files (older folders, runs that draw nothing, failed runs) are named
    in the page instead of failing. The file is written to a temporary name and
    renamed, so a half-written report never lies in the folder.
    """
    started = time.perf_counter()
    run_dir = Path(run_dir)
    html = render(load_run(run_dir))
    path = run_dir / REPORT_NAME
    tmp = path.with_suffix(".html.tmp")
    tmp.write_text(html, encoding="utf-8")
    tmp.replace(path)
    log.info("wrote %s (%.1f MB) in %.2f s", path, path.stat().st_size / 1e6, time.perf_counter() - started)
    return path
