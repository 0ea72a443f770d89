"""Plots of a study's robustness envelope: per grid key, the success rate and the lowest layer
coverage against the key's value, one colour per tree.

Drawn with matplotlib's Agg canvas (no pyplot, no display) into PNG bytes; the jitter of
the coverage points is seeded, so the same rows give the same image.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np


def _of(rows: Sequence[dict[str, Any]], tree: str | None, key: str, value: str) -> list[dict[str, Any]]:
    """The rows of ``tree`` (None: of any tree) whose ``key`` is ``value``."""
    return [r for r in rows if tree in (None, r.get("tree")) and str(r.get(key)) == value]


def key_plot(rows: Sequence[dict[str, Any]], key: str, values: Sequence[str], trees: Sequence[str | None],
             dpi: int = 90) -> bytes:
    """Success rate [%] (top) and lowest layer coverage [%] (bottom: a box per value and the
    cases as points, the median as a bar) of ``rows`` against ``key``'s ``values`` (in order,
    as given), one colour per tree (None: all trees as one), as PNG bytes; with ``key`` "tree"
    and ``trees`` [None], against the trees."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11.0, 6.4), dpi=dpi)
    fig.subplots_adjust(left=0.08, right=0.98, top=0.9, bottom=0.13, hspace=0.12)
    ax_ok, ax_cov = fig.subplots(2, 1, sharex=True)
    rng = np.random.default_rng(0)
    x = np.arange(len(values), dtype=float)
    width = 0.8 / len(trees)
    for i, tree in enumerate(trees):
        colour, offset = f"C{i}", (i - (len(trees) - 1) / 2) * width
        groups = [_of(rows, tree, key, v) for v in values]
        rates = [100.0 * np.mean([bool(r["success"]) for r in g]) if g else np.nan for g in groups]
        ax_ok.plot(x + offset, rates, marker="o", color=colour, label=Path(tree).stem if tree else "all")
        for j, g in enumerate(groups):
            if not g:
                continue
            cov = 100.0 * np.array([float(r.get("coverage_min") or 0.0) for r in g])
            at = x[j] + offset
            ax_cov.boxplot([cov], positions=[at], widths=width * 0.7, showfliers=False, manage_ticks=False,
                           medianprops={"color": colour, "lw": 2}, boxprops={"color": colour},
                           whiskerprops={"color": colour}, capprops={"color": colour})
            jitter = rng.uniform(-0.25, 0.25, len(cov)) * width
            ax_cov.scatter(at + jitter, cov, s=12, color=colour, alpha=0.55, lw=0)
    ax_ok.set_ylabel("success [%]", fontsize=9)
    ax_ok.set_ylim(-5, 105)
    ax_cov.set_ylabel("lowest layer coverage [%]", fontsize=9)
    ax_cov.set_ylim(-5, 105)
    ax_cov.set_xticks(x, [v if len(v) <= 24 else v[:23] + "…" for v in values], fontsize=8)
    ax_cov.set_xlabel(key, fontsize=9)
    for ax in (ax_ok, ax_cov):
        ax.grid(True, alpha=0.3)
        ax.tick_params(labelsize=8)
    n = sum(1 for r in rows if str(r.get(key)) in values)
    ax_ok.set_title(f"{key}: success and coverage against its value ({n} cases)", fontsize=10, loc="left")
    if len(trees) > 1:
        ax_ok.legend(fontsize=8, loc="lower left", frameon=False)
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()
