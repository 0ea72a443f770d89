"""Blackboard keys, in one place (py_trees style: absolute names, explicit access)."""

from __future__ import annotations

HELD_PEN = "/held_pen"  # str | None: the pen the robot believes it holds
CURRENT_PEN = "/current_pen"  # str | None: the pen the current subtree works on
GRASPS = "/grasps"  # dict[pen, {"grasp": index, "describe": str, "T_tcp_pen": (pos, quat)}]
INSPECTIONS = "/inspections"  # dict[pen, {"points": int, "sim_time": float}]
PLACED = "/placed"  # dict[pen, {"sim_time": float}]
PENS = "/pens"  # dict[pen, {"T_world_pen": (pos, quat), "slot", "colour", "fitness", ...}] from DetectScene
TARGET = "/target"  # {"kind": "mesh", "T_world_object", ...} or {"kind": "cloud", "cloud", "surface", ...}
PERCEPTION_FAILURES = "/perception_failures"  # dict[pen | "target", reason]
IN_HAND = "/in_hand"  # dict[pen, {"T_tcp_pen", "tip_correction_mm", "axis_correction_deg", ...}]
DRAWING = "/drawing"  # dict[pen, drawbot.drawing.LayerPlan]: what each pen draws, world frame
DRAW_PROGRESS = "/draw_progress"  # dict[pen, {"stroke", "index", "done", "recoveries", "reason", "kind"}]
TOUCH = "/touch"  # drawbot.control.touch.TouchEstimate.to_dict(): the target's offset from the belief, from contacts
GRASP_CANDIDATES = "/grasp_candidates"  # dict[pen, {"common", "rejected", "verdicts", "n_grasps", "time_s", "problem"}]
GRASP_CHOICE = "/grasp_choice"  # dict[pen, {"grasp": index, "describe", "T_tcp_pen": (pos, quat)}]
INVALID_GRASPS = "/invalid_grasps"  # dict[pen, {grasp index: reason}]
REFINE = "/refine"  # dict[pen, {"grasp", "ok", "reason", "max_joint_change_rad", "motion", ...}]
BUDGET_START = "/budget_start"  # dict[pen, sim time]: when WithinBudget first asked about the pen
GIVEN_UP = "/given_up"  # dict[pen, reason]: pens whose layer the tree left undrawn (GiveUpPen)
CALIBRATION = "/calibration"  # CalibrateCamera: {"T_camera_correction", "T_world_camera", "views", "rms_*_mm", ...}
PICK_MISSES = "/pick_misses"  # dict[pen, {"reason", "count", "sim_time"}]: picks the hand felt fail (Pick)
RESCANS = "/rescans"  # dict[pen, [{"moved_mm", "sim_time"} | {"lost": reason}]]: RescanPen's results
