"""``write_envelope``: a study's robustness envelope as one offline page, ``sweep.html``.

From the study's rows (``sweep.json``): per grid key the success rate and the lowest layer
coverage against its value, per tree (plots as PNG data URIs); the results per tree and grid
point; the failure reasons grouped (numbers masked) and counted, each case linking to its
run's ``report.html`` (relative links into ``runs/``); the slowest and the worst cases; every
row. Styles and script are inline, the page needs no network.
"""

from __future__ import annotations

import base64
import os
import re
from collections.abc import Sequence
from html import escape
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from drawbot.report.envelope_plots import key_plot

ENVELOPE_NAME = "sweep.html"
#: The fields of a study's row that describe its run (``drawbot-bench sweep`` fills them).
RUN_FIELDS = ("seed", "success", "coverage_min", "mean_dev_mm", "wall_s", "invalidated_grasps", "recoveries",
              "given_up", "pens_put_back_unfinished", "calibrations", "pick_misses", "rescans", "lost_pens",
              "warnings", "exit", "reason")
#: Every field of a row that is not a grid key: the case's identity, its tree, the run fields,
#: whether it was killed at the case time limit, its run folder (relative to the study's).
FIXED_FIELDS = ("case", "tree", *RUN_FIELDS, "timed_out", "run")
#: How many cases the slowest and worst lists show, and how many links a reason lists.
LISTED = 10
LINKS_PER_REASON = 40
_NUMBER = re.compile(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?")
_SCRIPT = """
window.addEventListener("load", function () {
  var imgs = Array.prototype.slice.call(document.querySelectorAll("figure.plot img"));
  var loaded = imgs.filter(function (i) { return i.complete && i.naturalWidth > 0; }).length;
  document.body.setAttribute("data-plots-loaded", String(loaded));
  document.body.setAttribute("data-ready", "1");
});
"""
_CSS = """
.envelope td.reason { max-width: 560px; overflow-wrap: anywhere; }
.envelope .cases a { margin-right: 8px; white-space: nowrap; }
"""


def grid_keys(rows: Sequence[dict[str, Any]]) -> list[str]:
    """The grid keys of ``rows`` (fields that are not FIXED_FIELDS), in order of first appearance."""
    return list(dict.fromkeys(k for r in rows for k in r if k not in FIXED_FIELDS))


def _values(rows: Sequence[dict[str, Any]], key: str) -> list[str]:
    return list(dict.fromkeys(str(r[key]) for r in rows if key in r))


def _table(head: Sequence[str], body: Sequence[Sequence[str]], cls: str = "num") -> str:
    th = "".join(f"<th>{escape(h)}</th>" for h in head)
    tr = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in row) + "</tr>" for row in body)
    return f'<table class="{cls}"><thead><tr>{th}</tr></thead><tbody>{tr}</tbody></table>'


def _pct(x: float) -> str:
    return f"{100.0 * x:.1f}"


class _Links:
    """Links from the page in ``folder`` to a row's run: its report.html, else its folder."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder

    def __call__(self, row: dict[str, Any], text: str) -> str:
        run = str(row.get("run") or "")
        if run and (self.folder / run / "report.html").is_file():
            return f'<a href="{escape(run)}/report.html">{escape(text)}</a>'
        if run and (self.folder / run).is_dir():
            return f'<a href="{escape(run)}/">{escape(text)}</a>'
        return escape(text)


def _label(row: dict[str, Any], keys: Sequence[str]) -> str:
    """``circle_cylinder axial=1mm seed 3``: a case in a few words."""
    parts = [Path(str(row.get("tree", ""))).stem] + [f"{k.rsplit('.', 1)[-1]}={row.get(k)}" for k in keys]
    return " ".join(parts + [f"seed {row.get('seed')}"])


def _points_table(rows: Sequence[dict[str, Any]], keys: Sequence[str]) -> str:
    groups: dict[tuple[str, ...], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((str(r.get("tree")), *(str(r.get(k)) for k in keys)), []).append(r)
    body = []
    for point, mine in groups.items():
        cov = [float(r.get("coverage_min") or 0.0) for r in mine]
        dev = [float(r["mean_dev_mm"]) for r in mine if r.get("mean_dev_mm") is not None]
        ok = sum(bool(r["success"]) for r in mine)
        body.append([escape(point[0]), *map(escape, point[1:]), str(len(mine)), f"{ok}/{len(mine)}",
                     _pct(ok / len(mine)), _pct(float(np.min(cov))), _pct(float(np.median(cov))),
                     f"{np.median(dev):.3f}" if dev else "–",
                     f"{np.median([float(r.get('wall_s') or 0.0) for r in mine]):.1f}"])
    return _table(["tree", *keys, "cases", "succeeded", "success %", "coverage min %", "coverage median %",
                   "mean dev median mm", "wall median s"], body)


def _reasons(rows: Sequence[dict[str, Any]], keys: Sequence[str], link: _Links) -> str:
    failed = [r for r in rows if not r.get("success")]
    if not failed:
        return '<p class="none">Every case succeeded.</p>'
    groups: dict[str, list[dict[str, Any]]] = {}
    for r in failed:
        groups.setdefault(_NUMBER.sub("#", str(r.get("reason") or "no reason given")), []).append(r)
    body = []
    for mine in sorted(groups.values(), key=len, reverse=True):
        links = " ".join(link(r, _label(r, keys)) for r in mine[:LINKS_PER_REASON])
        more = f" … and {len(mine) - LINKS_PER_REASON} more" if len(mine) > LINKS_PER_REASON else ""
        body.append([str(len(mine)), f'<span class="reason">{escape(str(mine[0].get("reason") or "–"))}</span>',
                     f'<span class="cases">{links}{more}</span>'])
    return (f"<p>{len(failed)} of {len(rows)} cases failed, for {len(groups)} reasons (numbers aside); "
            "the reason shown is the first case's.</p>"
            + _table(["cases", "reason (first case)", "runs"], body, "num reasons"))


def _case_rows(rows: Sequence[dict[str, Any]], keys: Sequence[str], link: _Links) -> list[list[str]]:
    return [[link(r, _label(r, keys)), "yes" if r.get("success") else "no", _pct(float(r.get("coverage_min") or 0)),
             "–" if r.get("mean_dev_mm") is None else f"{float(r['mean_dev_mm']):.3f}",
             f"{float(r.get('wall_s') or 0):.1f}", escape(str(r.get("exit"))),
             f'<span class="reason">{escape(str(r.get("reason") or ""))}</span>'] for r in rows]


CASE_HEAD = ["case", "ok", "coverage min %", "mean dev mm", "wall s", "exit", "reason"]


def _worst(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Failures first, then the lowest coverage, then the largest mean deviation."""
    return sorted(rows, key=lambda r: (bool(r.get("success")), float(r.get("coverage_min") or 0.0),
                                       -float(r.get("mean_dev_mm") or 0.0)))[:LISTED]


def _plots(rows: Sequence[dict[str, Any]], keys: Sequence[str], trees: Sequence[str]) -> str:
    if keys:
        items = [(key, key_plot(rows, key, _values(rows, key), trees)) for key in keys]
    else:
        items = [("tree", key_plot(rows, "tree", list(trees), [None]))]
    out = []
    for key, png in items:
        uri = "data:image/png;base64," + base64.b64encode(png).decode("ascii")
        out.append(f'<figure class="plot" data-key="{escape(key)}"><img src="{uri}" '
                   f'alt="success and coverage against {escape(key)}"></figure>')
    return ('<p class="hint">Top: the share of cases that succeeded; bottom: each case\'s lowest layer '
            "coverage (points), the box its quartiles, the bar its median. Other grid keys are pooled.</p>"
            + "".join(out))


def render(folder: Path, rows: Sequence[dict[str, Any]]) -> str:
    """The envelope page of ``rows`` (the study in ``folder``, where the links point) as HTML."""
    keys = grid_keys(rows)
    trees = list(dict.fromkeys(str(r.get("tree")) for r in rows))
    link = _Links(folder)
    ok = sum(bool(r.get("success")) for r in rows)
    seeds = sorted({int(r["seed"]) for r in rows}) if rows else []
    facts = [("trees", ", ".join(trees) or "–"), ("cases", str(len(rows))),
             ("succeeded", f"{ok}/{len(rows)}" + (f" ({_pct(ok / len(rows))} %)" if rows else "")),
             ("seeds", f"{seeds[0]}..{seeds[-1]} ({len(seeds)})" if seeds else "–"),
             ("grid", "; ".join(f"{k} = {', '.join(_values(rows, k))}" for k in keys) or "none"),
             ("timed out", str(sum(bool(r.get("timed_out")) for r in rows))),
             ("wall", f"{sum(float(r.get('wall_s') or 0) for r in rows):.0f} s over all cases"),
             ("folder", str(folder))]
    dl = "".join(f"<dt>{escape(k)}</dt><dd>{escape(v)}</dd>" for k, v in facts)
    nav = "".join(f'<a href="#{i}">{t}</a>' for i, t in (("envelope", "envelope"), ("points", "per point"),
                                                         ("reasons", "failure reasons"), ("slowest", "slowest"),
                                                         ("worst", "worst"), ("rows", "all cases")))
    empty = '<p class="absent">No case finished.</p>'
    slowest = sorted(rows, key=lambda r: -float(r.get("wall_s") or 0.0))[:LISTED]
    body = (
        f'<header><h1>drawbot robustness envelope: {escape(", ".join(Path(t).stem for t in trees) or "no cases")}'
        f'</h1><dl class="facts">{dl}</dl></header><nav>{nav}</nav>'
        f'<section id="envelope"><h2>Success and coverage against each grid key</h2>'
        f"{_plots(rows, keys, trees) if rows else empty}</section>"
        f'<section id="points"><h2>Per tree and grid point</h2>{_points_table(rows, keys) if rows else empty}</section>'
        f'<section id="reasons"><h2>Failure reasons</h2>{_reasons(rows, keys, link) if rows else empty}</section>'
        f'<section id="slowest"><h2>Slowest cases</h2>{_table(CASE_HEAD, _case_rows(slowest, keys, link))}</section>'
        f'<section id="worst"><h2>Worst cases</h2>{_table(CASE_HEAD, _case_rows(_worst(rows), keys, link))}</section>'
        f'<section id="rows"><h2>All cases</h2><details><summary>{len(rows)} rows</summary>'
        f"{_table(CASE_HEAD, _case_rows(rows, keys, link))}</details></section>"
    )
    css = (resources.files("drawbot.report") / "report.css").read_text(encoding="utf-8") + _CSS
    return ('<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
            '<meta name="viewport" content="width=device-width, initial-scale=1">'
            f"<title>drawbot robustness envelope ({len(rows)} cases)</title><style>{css}</style></head>"
            f'<body class="envelope" data-ready="0" data-plots="{body.count("<figure class=")}">{body}'
            f"<script>{_SCRIPT}</script></body></html>\n")


def write_envelope(folder: Path, rows: Sequence[dict[str, Any]]) -> Path:
    """Write ``folder/sweep.html`` from ``rows`` (written to a temporary name and renamed); its path."""
    folder = Path(folder)
    path = folder / ENVELOPE_NAME
    tmp = path.with_name(f".{ENVELOPE_NAME}.tmp")
    tmp.write_text(render(folder, rows), encoding="utf-8")
    os.replace(tmp, path)
    return path
