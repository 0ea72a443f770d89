"""metrics.json's counts, from a run's events."""

from __future__ import annotations

from drawbot.bench.study.process import ExecResult
from drawbot.bench.study.rows import run_row
from drawbot.report.counts import run_counts

EVENTS = [
    {"kind": "camera_calibration"},
    {"kind": "grasp_chosen", "pen": "red"},
    {"kind": "pick_missed", "pen": "red"},
    {"kind": "rescan", "pen": "red"},
    {"kind": "grasp_chosen", "pen": "red"},
    {"kind": "pick_missed", "pen": "red"},
    {"kind": "pen_lost", "pen": "red"},
    {"kind": "grasp_chosen", "pen": "green"},
    {"kind": "placed", "pen": "green"},   # put back to try another grasp, then given up held
    {"kind": "grasp_chosen", "pen": "green"},
    {"kind": "placed", "pen": "green"},
    {"kind": "grasp_chosen", "pen": "blue"},
    {"kind": "placed", "pen": "blue"},
]


def test_counts_of_calibrations_rescans_lost_and_put_back_pens() -> None:
    given_up = {"red": "pen 'red' lost: ...", "green": "the budget ... is spent"}
    counts = run_counts(EVENTS, given_up)
    # red was lost (never put back after its last pick); green went back unfinished; blue was drawn.
    assert counts == {"calibrations": 1, "pick_misses": 2, "rescans": 2, "lost_pens": 1,
                      "pens_put_back_unfinished": 1}


def test_a_sweep_row_carries_the_counts() -> None:
    metrics = {"success": False, "layers": [], "events": [], "given_up": {"red": "lost"},
               "counts": run_counts(EVENTS, {"red": "lost", "green": "spent"}), "failure_reason": "x"}
    row = run_row(ExecResult(metrics=metrics, status=1, wall_s=1.0, last_line=""), seed=3)
    assert (row["calibrations"], row["pick_misses"], row["rescans"], row["lost_pens"]) == (1, 2, 2, 1)
    assert row["pens_put_back_unfinished"] == 1
    old = run_row(ExecResult(metrics={**metrics, "counts": None}, status=1, wall_s=1.0, last_line=""), seed=3)
    assert old["rescans"] == 0 and old["pens_put_back_unfinished"] == 1  # a run from before the counts
