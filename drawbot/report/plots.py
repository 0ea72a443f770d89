"""Per-pen plots of the drawing samples: contact force, tip deviation and pen turn vs sim time.

Drawn with matplotlib's Agg canvas (no pyplot, no display) into PNG bytes. Each
:class:`PenPlot` also says where its time axis lies in the image, so the report
can draw the selected snapshot's sim time on it and map a click back to a time.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

#: A gap in the samples longer than this [s] breaks the plotted line.
LINE_GAP_S = 0.2
MARKED_KINDS = {"draw_error": ("crimson", "x", "draw error"), "recovery": ("darkorange", "o", "recovery")}


@dataclass(frozen=True)
class PenPlot:
    """A PNG of one pen's samples; the time axis spans ``t0_s..t1_s`` [s] from
    ``x0`` to ``x1`` (fractions of the image width), the axes from ``y0`` to
    ``y1`` (fractions of the image height from the top)."""

    pen: str
    png: bytes
    t0_s: float
    t1_s: float
    x0: float
    x1: float
    y0: float
    y1: float


def _column(samples: Sequence[dict[str, Any]], key: str) -> np.ndarray:
    return np.array([float(s[key]) if s.get(key) is not None else np.nan for s in samples])


def _with_gaps(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``t``, ``y`` with a NaN inserted wherever consecutive samples are more than LINE_GAP_S apart."""
    breaks = np.flatnonzero(np.diff(t) > LINE_GAP_S) + 1
    return np.insert(t, breaks, np.nan), np.insert(y, breaks, np.nan)


def _line_colour(pen: str) -> str:
    from matplotlib.colors import is_color_like

    return pen if is_color_like(pen) and pen not in ("white", "w") else "tab:blue"


def _shade_bands(ax: Any, contacts: Sequence[dict[str, Any]]) -> None:
    labelled = False
    for c in contacts:
        if c.get("target_n") is None or c.get("t_start") is None or c.get("t_end") is None:
            continue
        target, band = float(c["target_n"]), float(c.get("band_n") or 0.0)
        t0, t1 = float(c["t_start"]), float(c["t_end"])
        ax.fill_between([t0, t1], target - band, target + band, color="tab:green", alpha=0.18, lw=0,
                        label=None if labelled else f"target {target:g} ± {band:g} N")
        ax.plot([t0, t1], [target, target], color="tab:green", lw=0.8, ls="--")
        labelled = True


def _mark_events(axes: Sequence[Any], t: np.ndarray, dev: np.ndarray,
                 events: Sequence[dict[str, Any]]) -> None:
    shown: set[str] = set()
    for e in events:
        style = MARKED_KINDS.get(str(e.get("kind")))
        if style is None or e.get("sim_time") is None:
            continue
        colour, marker, label = style
        te = float(e["sim_time"])
        for ax in axes:
            ax.axvline(te, color=colour, lw=0.8, alpha=0.6)
        ok = ~np.isnan(dev)
        y = float(np.interp(te, t[ok], dev[ok])) if ok.any() else 0.0
        axes[1].plot([te], [y], marker=marker, color=colour, ms=8, mfc="none" if marker == "o" else colour,
                     ls="none", label=None if label in shown else label)
        shown.add(label)


def pen_plot(pen: str, samples: Sequence[dict[str, Any]], events: Sequence[dict[str, Any]],
             dpi: int = 90) -> PenPlot:
    """Force [N], tip deviation [mm] and turn [deg] of ``pen``'s ``samples`` against sim time [s];
    contact bands from its ``contact`` events, draw errors and recoveries marked."""
    from matplotlib.figure import Figure

    t = _column(samples, "t")
    fig = Figure(figsize=(12.0, 6.4), dpi=dpi)
    fig.subplots_adjust(left=0.07, right=0.985, top=0.93, bottom=0.08, hspace=0.12)
    axes = fig.subplots(3, 1, sharex=True)
    colour = _line_colour(pen)
    for ax, key, label in zip(axes, ("force_n", "dev_mm", "turn_deg"),
                              ("contact force [N]", "tip deviation [mm]", "turn [deg]"), strict=True):
        ax.plot(*_with_gaps(t, _column(samples, key)), color=colour, lw=1.0)
        ax.set_ylabel(label, fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.tick_params(labelsize=8)
    _shade_bands(axes[0], [e for e in events if e.get("kind") == "contact"])
    _mark_events(axes, t, _column(samples, "dev_mm"), events)
    axes[-1].set_xlabel("sim time [s]", fontsize=9)
    axes[0].set_title(f"pen {pen}: {len(samples)} samples", fontsize=10, loc="left")
    handles, labels = [], []
    for ax in axes:
        h, lab = ax.get_legend_handles_labels()
        handles += h
        labels += lab
    if handles:
        axes[0].legend(handles, labels, fontsize=8, loc="lower right", bbox_to_anchor=(1.0, 1.0), ncol=len(handles),
                       frameon=False, borderaxespad=0.2)
    if len(t):
        pad = max(0.5, 0.01 * float(t[-1] - t[0]))
        axes[0].set_xlim(float(t[0]) - pad, float(t[-1]) + pad)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", pil_kwargs={"compress_level": 1})  # 4x less CPU than the default 6
    t0, t1 = axes[0].get_xlim()
    top, bottom = axes[0].get_position(), axes[-1].get_position()
    return PenPlot(pen, buf.getvalue(), float(t0), float(t1), float(top.x0), float(top.x1),
                   1.0 - float(top.y1), 1.0 - float(bottom.y0))


def pen_plots(samples: Sequence[dict[str, Any]], events: Sequence[dict[str, Any]]) -> list[PenPlot]:
    """One :func:`pen_plot` per pen that has samples, in the order the pens were drawn."""
    pens = list(dict.fromkeys(str(s.get("pen", "")) for s in samples))
    return [pen_plot(pen, [s for s in samples if str(s.get("pen", "")) == pen],
                     [e for e in events if str(e.get("pen", "")) == pen]) for pen in pens]
