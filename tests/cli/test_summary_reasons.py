"""The run's summary and reasons never claim more than the run did."""

from __future__ import annotations

import py_trees

from drawbot.cli.runner import _draws, _last_skill_failure
from drawbot.cli.summary import _drawing_note


def test_a_drawing_tree_that_never_mapped_says_no_drawing_was_checked() -> None:
    assert _drawing_note({"drawing": True, "draws": True}) == ""
    assert "no drawing was made" in _drawing_note({"drawing": False, "draws": True})
    assert _drawing_note({"drawing": False, "draws": False}) == "  (this tree draws nothing)"
    assert _drawing_note({"drawing": False}) == "  (this tree draws nothing)"  # folders from before 'draws'


def test_the_last_failing_skill_is_the_reason_when_no_failed_leaf_kept_one() -> None:
    events = [{"kind": "skill_failed", "skill": "Pick", "reason": "gripper closed on nothing"},
              {"kind": "grasp_next", "pen": "red"},
              {"kind": "skill_failed", "skill": "DetectScene", "reason": "no object seen"}]
    assert _last_skill_failure(events) == "DetectScene: no object seen"
    assert _last_skill_failure([{"kind": "placed", "pen": "red"}]) == ""


def test_a_tree_draws_when_it_holds_map_strokes() -> None:
    class MapStrokes(py_trees.behaviours.Success):
        pass

    with_map = py_trees.composites.Sequence("s", memory=True, children=[py_trees.behaviours.Success("a"),
                                                                        MapStrokes("m")])
    without = py_trees.composites.Sequence("s", memory=True, children=[py_trees.behaviours.Success("a")])
    assert _draws(with_map) and not _draws(without)


def test_the_summary_names_the_loops_counts_the_lean_and_the_estimates_errors() -> None:
    from drawbot.cli.summary import estimates_note, loop_note

    m = {"counts": {"calibrations": 1, "pick_misses": 2, "rescans": 1, "lost_pens": 0,
                    "pens_put_back_unfinished": 1},
         "layers": [{"pen": "red", "max_lean_deg": 0.0}, {"pen": "blue", "max_lean_deg": 22.4}],
         "calibration": {"error_mm": 0.0268, "error_deg": 0.00475},
         "target": {"estimate_error_mm": [0.3, -0.4, 0.0], "estimate_error_deg": 0.12}}
    assert loop_note(m) == ("loop: camera calibrations 1, pick misses 2, re-scans 1, lost pens 0, "
                            "pens put back unfinished 1, pen lean max 22 deg (blue)")
    assert estimates_note(m) == "estimates vs truth: camera 0.03 mm, 0.005 deg; target 0.50 mm, 0.12 deg"
    m["pens"] = [{"pen": "red", "in_hand_errors": [{"tip_mm": 1.8, "axial_mm": -1.5, "axis_deg": 0.5},
                                                   {"tip_mm": 0.21, "axial_mm": -0.18, "axis_deg": 0.04}]},
                 {"pen": "blue", "in_hand_errors": [{"tip_mm": 0.35, "axial_mm": 0.3, "axis_deg": 0.1}]},
                 {"pen": "black", "in_hand_errors": []}]
    assert estimates_note(m).endswith("; in-hand tip 0.35 mm (+0.30 along the axis), axis 0.10 deg "
                                      "('blue', the worst of the pens' last estimates)")
    assert loop_note({"layers": [{"pen": "red", "max_lean_deg": 0.0}]}) == "loop: no pen lean"
    assert loop_note({}) == "" and estimates_note({}) == ""
