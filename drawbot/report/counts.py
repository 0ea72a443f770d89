"""How often a run had to help itself, counted from its events (metrics.json's ``counts``)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any


def run_counts(events: Sequence[Mapping[str, Any]], given_up: Mapping[str, str]) -> dict[str, int]:
    """Counts of a run's ``events`` (the run's event list, in order): camera calibrations,
    picks the hand felt fail, re-scans of a pen's slot, pens a re-scan found lost, and pens
    given up (``given_up``: pen -> reason) that were put back in their slot after their last
    pick, unfinished."""
    last_pick: dict[str, int] = {}
    last_place: dict[str, int] = {}
    for i, e in enumerate(events):
        if e["kind"] == "grasp_chosen":
            last_pick[e["pen"]] = i
        elif e["kind"] == "placed":
            last_place[e["pen"]] = i
    put_back = [p for p in given_up if p in last_place and last_place[p] > last_pick.get(p, -1)]

    def n(kind: str) -> int:
        return sum(1 for e in events if e["kind"] == kind)

    return {"calibrations": n("camera_calibration"), "pick_misses": n("pick_missed"),
            "rescans": n("rescan") + n("pen_lost"), "lost_pens": len({e["pen"] for e in events
                                                                   if e["kind"] == "pen_lost"}),
            "pens_put_back_unfinished": len(put_back)}
