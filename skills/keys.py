"""Blackboard keys, in one place (py_trees style: absolute names, explicit access)."""

from __future__ import annotations

HELD_PEN = "/held_pen"  # str | None: the pen the robot believes it holds
CURRENT_PEN = "/current_pen"  # str | None: the pen the current subtree works on
GRASPS = "/grasps"  # dict[pen, {"grasp": index, "describe": str, "T_tcp_pen": (pos, quat)}]
INSPECTIONS = "/inspections"  # dict[pen, {"points": int, "sim_time": float}]
PLACED = "/placed"  # dict[pen, {"sim_time": float}]
