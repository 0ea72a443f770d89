"""The poses DrawWithImpedance draws a stroke with: RefineReplan's for the grasp in the hand,
else a roll chosen now, the pen leaning off the normal where no roll works along it
(:mod:`drawbot.planning.lean`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from drawbot.drawing import StrokePlan
from drawbot.errors import PlanningFailed
from drawbot.geometry import Pose
from drawbot.mapping.base import SurfacePath
from drawbot.planning.lean import DrawingPoses, LeanCone, choose_leaned_roll
from drawbot.planning.penposes import offset_along_axis, pen_pose_sequence
from drawbot.planning.probes import face_probes, face_samples, probe_path, probe_points
from drawbot.planning.task_motion import MotionOptions
from skills import keys
from skills.base import read_table
from skills.context import SkillContext

#: A drawing pose's held pen may touch the target this deep [m], and keeps its clearance from
#: the table (:mod:`sim.collision`), as grasp reasoning checks the poses along the normal: a roll
#: along the normal as a leaned one (ignoring the held pen let a roll chosen from a new arm pose
#: put its back end through the table under an overhang).
TOUCH_M = MotionOptions().touch_m
FACE_SAMPLES = 4000  # points spread over the believed target to find another face to probe


def refined(bb: Any, pen: str, si: int) -> tuple[np.ndarray, np.ndarray, np.ndarray | None] | None:
    """(rolls (N,), joint path (N, 7), the leaned poses (N, 4, 4) or None) of stroke ``si`` from
    RefineReplan (``/refine[pen]``), when it refined the grasp chosen now
    (``/grasp_choice[pen]``); None otherwise."""
    refine = read_table(bb, keys.REFINE).get(pen)
    choice = read_table(bb, keys.GRASP_CHOICE).get(pen)
    if not refine or not refine.get("ok") or choice is None or refine["grasp"] != choice["grasp"]:
        return None
    motion = refine["motion"]
    if si >= len(motion.rolls):
        return None
    leaned = motion.leaned[si] if si < len(motion.leaned) else None
    return np.asarray(motion.rolls[si], dtype=float), np.asarray(motion.q_strokes[si]), leaned


def stroke_poses(ctx: SkillContext, bb: Any, params: Any, si: int, stroke: StrokePlan, start: int,
                 T_pen_tcp: Pose, log_lean: bool = True) -> DrawingPoses:
    """The poses of stroke ``si`` from point ``start`` on for the pen ``params.pen`` held at
    ``T_pen_tcp``: RefineReplan's when it solved this grasp's drawing (and
    ``params.use_refined``), else the roll the arm tracks best, leaning up to
    ``params.max_lean`` [rad] where none works along the normal. With ``log_lean``, a
    ``stroke_lean`` event gives the lean's max and mean [deg]. PlanningFailed when none works."""
    belief, pen = ctx.belief, params.pen
    ref = refined(bb, pen, si) if params.use_refined else None
    if ref is not None:
        rolls, q_path, leaned = ref
        T_pens = (stroke.poses.rolled(rolls) if leaned is None else leaned)[start:]
        q = belief.ik_local(Pose.from_matrix(T_pens[0]) @ T_pen_tcp, q_path[start])
        poses = DrawingPoses.of(T_pens, q, stroke.poses.axes[start:])
    else:
        cone = LeanCone.of_pen(belief.pen_specs[pen], params.max_lean)
        poses = choose_leaned_roll(stroke.poses, start, T_pen_tcp, ctx.robot.joint_positions(), belief.ik,
                                   belief.ik_local, lambda q: belief.collisions(q, penetration_m=TOUCH_M),
                                   belief.panda.lower, belief.panda.upper, pen, max_lean_rad=cone.max_lean_rad,
                                   tip_radii_m=cone.tip_radii_m,
                                   lean_collisions=lambda q: belief.collisions(q, penetration_m=TOUCH_M),
                                   above=lambda T, q: _lifted_hits(ctx, T, q, T_pen_tcp, params.approach))
    if log_lean:
        ctx.log_event("stroke_lean", pen=pen, stroke=si, start=start, refined=ref is not None,
                      max_deg=round(float(np.degrees(poses.lean_rad.max())), 2),
                      mean_deg=round(float(np.degrees(poses.lean_rad.mean())), 2))
    return poses


def _lifted_hits(ctx: SkillContext, T_world_pen: np.ndarray, q: np.ndarray, T_pen_tcp: Pose, lift_m: float
                 ) -> list[str]:
    """What the arm or the held pen would touch lifted ``lift_m`` [m] up the pen's axis from the
    drawing pose T_world_pen (4, 4) reached at ``q`` (7,) [rad] (the full rule: clearances kept)."""
    belief = ctx.belief
    try:
        q_up = belief.ik_local(Pose.from_matrix(offset_along_axis(T_world_pen, lift_m)) @ T_pen_tcp, q)
    except PlanningFailed as exc:
        return [exc.reason]
    return belief.collisions(q_up)


def face_probe_strokes(ctx: SkillContext, strokes: tuple[StrokePlan, ...] | list[StrokePlan],
                       chosen_normals: np.ndarray, count: int, min_angle_rad: float) -> list[StrokePlan]:
    """Short probe strokes (world frame) on up to ``count`` faces of the believed target other
    than the one the drawing's first point and probes (``chosen_normals`` (K, 3)) all see, near
    the drawing's ``strokes`` (:func:`drawbot.planning.probes.face_probes`); none when their
    normals differ (the drawing itself spans faces or curves)."""
    target = ctx.belief.target
    T = ctx.belief.target_pose()
    pts, nrm = face_samples(target.mesh.vertices, target.mesh.faces, FACE_SAMPLES)
    drawing = np.vstack([st.points_m for st in strokes])
    found = face_probes(chosen_normals, drawing, T.apply(pts), T.rotation.apply(nrm), count, min_angle_rad)
    out = []
    for point, normal in found:
        path_pts, path_nrm = probe_path(point, normal)
        out.append(StrokePlan(path_pts, path_nrm, pen_pose_sequence(SurfacePath(path_pts, path_nrm))))
    return out


def probe_list(ctx: SkillContext, plan_strokes: tuple[StrokePlan, ...], si0: int, start: int, count: int,
               min_angle_rad: float, other_faces: bool) -> list[tuple[int, StrokePlan, int]]:
    """(stroke number, stroke, point) of up to ``count`` probes before drawing from point
    ``start`` of stroke ``si0``: the drawing's own points whose normals differ most
    (:func:`drawbot.planning.probes.probe_points`), then, with ``other_faces`` and where those
    all see one face, short strokes on other faces near it (:func:`face_probe_strokes`),
    numbered after the drawing's. ``other_faces`` is for a grip an in-hand estimate measured:
    with the pen's seat along its axis unknown by millimetres, the faces' readings would tell
    the target's offset no better than the pen's (each face's reading has the pen's share in
    it, and the prior would give it to the target)."""
    strokes = plan_strokes[si0:]
    points = probe_points([np.asarray(st.poses.rolled(0.0)) for st in strokes], [st.points_m for st in strokes],
                          start, count, min_angle_rad)
    seen = np.array([strokes[0].normals[min(start, len(strokes[0].normals) - 1)]]
                    + [strokes[i].normals[k] for i, k in points])
    faces = face_probe_strokes(ctx, strokes, seen, count, min_angle_rad) if other_faces else []
    return ([(si0 + i, strokes[i], k) for i, k in points]
            + [(len(plan_strokes) + j, st, 0) for j, st in enumerate(faces)])
