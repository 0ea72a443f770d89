"""The static HTML sections of the report: header and checks, images, plots, metrics, reasons.

Each function returns an HTML fragment with every run-supplied string escaped.
The timeline section is a skeleton that ``report.js`` fills in.
"""

from __future__ import annotations

import base64
import io
from collections.abc import Iterable, Sequence
from html import escape
from typing import Any

from drawbot.report.plots import PenPlot
from drawbot.report.rundata import RunFolder, RunImage
from drawbot.report.wording import touch_text

#: Event kinds whose reasons the report lists in one table.
REASON_KINDS = ("grasp_invalidated", "refine_failed", "draw_error", "recovery")
JPEG_QUALITY = 90


def _table(head: Sequence[str], rows: Iterable[Sequence[str]], cls: str = "") -> str:
    """A table; ``rows`` hold HTML (already escaped) cells."""
    th = "".join(f"<th>{escape(h)}</th>" for h in head)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in row) + "</tr>" for row in rows)
    return f'<table class="{cls}"><thead><tr>{th}</tr></thead><tbody>{body}</tbody></table>'


def _num(value: Any, fmt: str = "{:.2f}", scale: float = 1.0) -> str:
    """``value`` formatted (times ``scale``), "–" when absent, escaped text when not a number."""
    if value is None or isinstance(value, bool):
        return "–"
    try:
        return fmt.format(float(value) * scale)
    except (TypeError, ValueError):
        return escape(str(value))


def verdict(metrics: dict[str, Any]) -> tuple[str, bool]:
    """The run's one-word result as the summary prints it, and whether it is a success."""
    if metrics.get("success"):
        return "SUCCESS", True
    status = str(metrics.get("status", "?"))
    return ("FAILED (checks failed)" if status == "SUCCESS" else status), False


def header(run: RunFolder) -> str:
    m = run.metrics or {}
    title = escape(str(m.get("tree") or (run.timeline or {}).get("tree") or run.run_dir.name))
    if run.metrics is None:
        badge = '<span class="badge unknown">no metrics</span>'
    else:
        word, ok = verdict(m)
        badge = f'<span class="badge {"ok" if ok else "fail"}">{escape(word)}</span>'
    facts = [
        ("tree file", escape(str(m.get("tree_file", "–")))),
        ("seed", escape(str(m.get("seed", "–")))),
        ("tree status", escape(str(m.get("status", "–")))),
        ("success", escape(str(m.get("success", "–")))),
        ("failure reason", escape(str(m.get("failure_reason") or "–"))),
        ("sim time", _num(m.get("sim_time_s"), "{:.2f} s")),
        ("wall time", _num(m.get("wall_time_s"), "{:.1f} s")),
        ("time split", _time_split(m.get("timing"))),
        ("plant while drawing", _num(m.get("drawing_realtime_factor"), "{:.1f}x real time")),
        ("target offset found by touch", escape(touch_text(m.get("touch")) or "–")),
        ("pens", escape("; ".join(f"{c.get('layer')} ({c.get('colour')}) -> {c.get('pen')} ({c.get('how')})"
                                  for c in m.get("pen_assignment") or []) or "–")),
        ("ticks", escape(str(m.get("ticks", "–")))),
        ("snapshots", escape(str(len((run.timeline or {}).get("snapshots", [])) or m.get("snapshots", "–")))),
        ("folder", escape(str(run.run_dir))),
    ]
    dl = "".join(f"<dt>{k}</dt><dd>{v}</dd>" for k, v in facts)
    notes = "".join(f"<li>{escape(n)}</li>" for n in run.notes)
    notes_html = f'<div class="notes"><b>Absent from this folder</b><ul>{notes}</ul></div>' if notes else ""
    warned = "".join(f"<li>{escape(str(w))}</li>" for w in m.get("warnings") or [])
    if warned:
        notes_html += f'<div class="notes warnings"><b>Warnings</b><ul>{warned}</ul></div>'

    return (f'<header><h1>drawbot run: {title} {badge}</h1><dl class="facts">{dl}</dl>{notes_html}'
            f"{checks(m.get('checks'))}</header>")


def _time_split(timing: dict[str, Any] | None) -> str:
    """Planning / executing / run overhead wall seconds (older runs have none)."""
    if not timing:
        return "–"
    return escape(f"planning {timing.get('planning_s', 0.0):.1f} s, executing {timing.get('executing_s', 0.0):.1f} s, "
                  f"overhead {timing.get('overhead_s', 0.0):.1f} s")


def checks(items: Sequence[dict[str, Any]] | None) -> str:
    if not items:
        return '<p class="absent">No checks recorded.</p>'
    rows = [(f'<span class="badge {"ok" if c.get("ok") else "fail"}">{"ok" if c.get("ok") else "failed"}</span>',
             escape(str(c.get("name", ""))), escape(str(c.get("detail", ""))), escape(str(c.get("limits", ""))),
             "yes" if c.get("handled") else "") for c in items]
    passed = sum(1 for c in items if c.get("ok"))
    return (f"<h3>Checks: {passed}/{len(items)} passed</h3>"
            + _table(("result", "check", "measured", "limits", "handled by this tree"), rows, "checks"))


def _data_uri(image: RunImage) -> str:
    """The image as a data URI: JPEG (much smaller than the renders' RGBA PNG) when Pillow is there."""
    raw = image.path.read_bytes()
    try:
        from PIL import Image

        with Image.open(io.BytesIO(raw)) as im:
            buf = io.BytesIO()
            im.convert("RGB").save(buf, "JPEG", quality=JPEG_QUALITY)
        return "data:image/jpeg;base64," + base64.b64encode(buf.getvalue()).decode("ascii")
    except (ImportError, OSError, ValueError):
        return "data:image/png;base64," + base64.b64encode(raw).decode("ascii")


def images(run: RunFolder) -> str:
    if not run.images:
        return '<p class="absent">No rendered images in this folder.</p>'
    figures = []
    for image in run.images:
        try:
            uri = _data_uri(image)
        except OSError as exc:
            figures.append(f'<figure class="shot"><p class="absent">{escape(image.path.name)}: {escape(str(exc))}'
                           "</p></figure>")
            continue
        figures.append(f'<figure class="shot"><img src="{uri}" alt="{escape(image.caption)}">'
                       f"<figcaption>{escape(image.caption)} <small>{escape(image.path.name)}</small>"
                       "</figcaption></figure>")
    return f'<div class="shots">{"".join(figures)}</div>'


def plots(items: Sequence[PenPlot], why_absent: str) -> str:
    if not items:
        return f'<p class="absent">{escape(why_absent)}</p>'
    out = []
    for p in items:
        uri = "data:image/png;base64," + base64.b64encode(p.png).decode("ascii")
        out.append(f'<figure class="plot" data-t0="{p.t0_s:.4f}" data-t1="{p.t1_s:.4f}" data-x0="{p.x0:.5f}" '
                   f'data-x1="{p.x1:.5f}" data-y0="{p.y0:.5f}" data-y1="{p.y1:.5f}">'
                   f'<img src="{uri}" alt="force, deviation and turn of pen {escape(p.pen)}">'
                   '<div class="cursor"></div></figure>')
    return ('<p class="hint">Green: the target force band during each contact; ✕ draw error, ○ recovery. '
            "The vertical line is the selected snapshot's sim time; click a plot to select the snapshot "
            "at that time.</p>" + "".join(out))


def layer_table(layers: Sequence[dict[str, Any]] | None) -> str:
    if not layers:
        return '<p class="absent">No drawn layers (this run drew nothing, or metrics.json is absent).</p>'
    rows = [(escape(str(r.get("pen", ""))), escape(str(r.get("strokes", "–"))), _num(r.get("planned_mm"), "{:.0f}"),
             _num(r.get("coverage"), "{:.1f}", 100), _num(r.get("mean_dev_mm")), _num(r.get("max_dev_mm")),
             _num(r.get("spurious_mm"), "{:.1f}"), _num(r.get("force_in_band"), "{:.1f}", 100),
             escape(str(r.get("recoveries", "–"))),
             escape(", ".join(f"{g:.1f}" for g in r.get("gaps_mm", []) or []) or "–")) for r in layers]
    return _table(("pen", "strokes", "planned mm", "coverage %", "mean dev mm", "max dev mm", "spurious mm",
                   "force in band %", "recoveries", "gaps mm"), rows, "num")


def pen_table(pens: Sequence[dict[str, Any]] | None, events: Sequence[dict[str, Any]]) -> str:
    if not pens:
        return '<p class="absent">No per-pen results (metrics.json is absent).</p>'
    rows = []
    for r in pens:
        pen = r.get("pen")
        invalidated = sum(1 for e in events if e.get("kind") == "grasp_invalidated" and e.get("pen") == pen)
        rows.append((escape(str(pen)), escape(str(r.get("picks", "–"))),
                     escape(", ".join(map(str, r.get("grasps", []) or [])) or "–"),
                     escape(str(r.get("grasps_rejected", "–"))), str(invalidated),
                     _num(r.get("in_hand_correction_mm")), _num(r.get("slot_pos_err_mm")), _num(r.get("tilt_deg"))))
    return _table(("pen", "picks", "grasps", "rejected", "invalidated", "in-hand correction mm", "slot error mm",
                   "tilt deg"), rows, "num")


def _where(e: dict[str, Any]) -> str:
    parts = [f"grasp {e['grasp']}" if e.get("grasp") is not None else "",
             f"stroke {e['stroke']}" if e.get("stroke") is not None else "",
             f"index {e['index']}" if e.get("index") is not None else ""]
    return escape(", ".join(p for p in parts if p) or "–")


def _event_row(e: dict[str, Any]) -> str:
    t = e.get("sim_time")
    data_t = f' data-t="{float(t):.4f}"' if isinstance(t, int | float) else ""
    return (f'<tr class="jump"{data_t}><td>{_num(t)}</td><td>{escape(str(e.get("kind", "")))}</td>'
            f'<td>{escape(str(e.get("pen", "–")))}</td><td>{_where(e)}</td>'
            f'<td>{escape(str(e.get("reason", "")))}</td></tr>')


def _events_table(events: Sequence[dict[str, Any]]) -> str:
    head = "".join(f"<th>{h}</th>" for h in ("sim time s", "kind", "pen", "grasp / stroke / index", "reason"))
    return (f'<table class="events"><thead><tr>{head}</tr></thead><tbody>'
            f'{"".join(_event_row(e) for e in events)}</tbody></table>')


def reasons(events: Sequence[dict[str, Any]], have_metrics: bool) -> str:
    if not have_metrics:
        return '<p class="absent">No events (metrics.json is absent).</p>'
    listed = [e for e in events if e.get("kind") in REASON_KINDS]
    counts = ", ".join(f"{k.replace('_', ' ')}: {sum(1 for e in listed if e.get('kind') == k)}" for k in REASON_KINDS)
    body = (_events_table(listed) if listed else
            '<p class="none">No grasp was invalidated, no refinement failed, no drawing error, no recovery.</p>')
    rejected = [e for e in events if e.get("kind") == "grasp_rejected"]
    plural = "" if len(rejected) == 1 else "s"
    extra = (f"<details><summary>{len(rejected)} grasp{plural} rejected before use</summary>"
             f"{_events_table(rejected)}</details>") if rejected else ""
    every = "".join(
        f'<tr class="jump" data-t="{float(e.get("sim_time") or 0):.4f}"><td>{_num(e.get("sim_time"))}</td>'
        f'<td>{escape(str(e.get("kind", "")))}</td><td>{escape(str(e.get("pen", "–")))}</td><td>'
        + escape(", ".join(f"{k}={v}" for k, v in e.items() if k not in ("kind", "sim_time", "pen")))
        + "</td></tr>" for e in events)
    all_html = (f"<details><summary>{'the one event' if len(events) == 1 else f'all {len(events)} events'}</summary><table class=\"events\"><thead><tr>"
                f"<th>sim time s</th><th>kind</th><th>pen</th><th>details</th></tr></thead><tbody>{every}"
                "</tbody></table></details>")
    return f'<p class="hint">{escape(counts)}. Click a row to select the snapshot at that time.</p>{body}{extra}{all_html}'


TIMELINE_SKELETON = """
<div id="scrubber" class="scrubber">
  <button id="prev" title="previous snapshot (←)">◀</button>
  <input id="slider" type="range" min="0" max="0" value="0" aria-label="snapshot">
  <button id="next" title="next snapshot (→)">▶</button>
  <span class="count">snapshot <b id="snap-index">–</b> of <b id="snap-count">–</b></span>
  <label>tick <input id="goto-tick" type="number" min="0" step="1"></label>
  <label>sim s <input id="goto-sim" type="number" min="0" step="0.1"></label>
  <small>keys: ← → Home End</small>
  <div class="now">
    <span>tick <b id="cur-tick">–</b></span><span>sim <b id="cur-sim">–</b> s</span>
    <span>wall <b id="cur-wall">–</b> s</span><span>skill <b id="cur-skill">–</b></span>
    <span>pen <b id="cur-pen">–</b></span><span>held <b id="cur-held">–</b></span>
    <span>stroke <b id="cur-where">–</b></span>
  </div>
</div>
<div class="tl-body">
  <div class="tl-tree"><h3>Node status <small class="legend"><i class="st-s">SUCCESS</i> <i class="st-f">FAILURE</i>
    <i class="st-r">RUNNING</i> <i class="st-i">INVALID</i> <i class="changed-key">changed</i></small></h3>
    <div id="node-tree" class="node-tree"></div></div>
  <div class="tl-side">
    <h3>Current skill</h3><div id="skill-detail"></div>
    <h3>Blackboard writes of this snapshot</h3><div id="bb-writes"></div>
    <h3>Events since the previous snapshot</h3><div id="snap-events"></div>
  </div>
</div>
<details id="graph-box"><summary>Graphviz drawing of this snapshot <span id="graph-note"></span></summary>
  <label><input id="graph-fit" type="checkbox" checked> fit to width</label>
  <div id="graph" class="graph fit"></div></details>
"""
