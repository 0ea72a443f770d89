"""The poses DrawWithImpedance draws a stroke with: RefineReplan's for the grasp in the hand,
else a roll chosen now, the pen leaning off the normal where no roll works along it
(:mod:`drawbot.planning.lean`)."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from drawbot.control.touch import TouchEstimate
from drawbot.drawing import StrokePlan
from drawbot.errors import PlanningFailed
from drawbot.geometry import Pose
from drawbot.geometry.track import PoseTrack
from drawbot.mapping.base import SurfacePath
from drawbot.planning.lean import DrawingPoses, LeanCone, choose_leaned_roll
from drawbot.planning.penposes import offset_along_axis, pen_pose_sequence
from drawbot.planning.probes import (
    face_samples,
    informative_probes,
    planar_sigma,
    probe_candidates,
    probe_path,
    probe_points,
)
from drawbot.planning.task_motion import MotionOptions
from skills import keys
from skills.base import read_table
from skills.context import SkillContext
from skills.planning import ik_checked

#: A drawing pose's held pen may touch the target this deep [m], and keeps its clearance from
#: the table (:mod:`sim.collision`), as grasp reasoning checks the poses along the normal: a roll
#: along the normal as a leaned one (ignoring the held pen let a roll chosen from a new arm pose
#: put its back end through the table under an overhang).
TOUCH_M = MotionOptions().touch_m
FACE_SAMPLES = 4000  # points spread over the believed target to find where else to probe
PROBE_EXTRA = 4  # probes off the drawing at most
ROBOT_BASE_M = np.zeros(3)  # the world frame's origin is the robot's base: probes face it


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


def above_first(T0: Pose, shift_m: np.ndarray, approach_m: float, T_pen_tcp: Pose) -> Pose:
    """The TCP pose a stroke's drawing starts from: ``approach_m`` [m] up the pen's axis above
    its first pose T0 (world frame), moved by the target's offset ``shift_m`` (3,) [m] found by
    touch so far."""
    return Pose(T0.position + shift_m + approach_m * T0.R[:, 2], T0.quaternion) @ T_pen_tcp


def _touchable(ctx: SkillContext, bb: Any, params: Any, si: int, stroke: StrokePlan, shift_m: np.ndarray) -> bool:
    """Whether the held pen can be brought above the first point of stroke ``si`` and down to
    it: its drawing poses (:func:`stroke_poses`) and a collision-free IK above it, as the
    stroke's own drawing checks them."""
    T_pen_tcp = ctx.belief.attachment.T_tcp_pen.inverse()  # type: ignore[union-attr]
    try:
        poses = stroke_poses(ctx, bb, params, si, stroke, 0, T_pen_tcp, log_lean=False)
        T0 = PoseTrack(poses.T_world_pen).start
        ik_checked(ctx, above_first(T0, shift_m, params.approach, T_pen_tcp), poses.q_first, "above the probe")
    except PlanningFailed:
        return False
    return True


def off_drawing_probes(ctx: SkillContext, bb: Any, params: Any, plan_strokes: tuple[StrokePlan, ...], si0: int,
                       start: int, touch: TouchEstimate) -> list[tuple[int, StrokePlan, int]]:
    """(stroke number, short probe stroke (world frame), 0) at points of the believed target near
    the drawing from point ``start`` of stroke ``si0`` on, numbered after the drawing's strokes,
    chosen by what their readings add to those read so far (``touch``: the drawing's own probes),
    until the offset's largest sigma in the table plane across the drawing's first normal is
    PROBE_SIGMA_M or no point lowers it enough (:func:`drawbot.planning.probes.informative_probes`);
    each one the pen can be brought to (its drawing poses and the IK above it, as its stroke
    checks them). For a grip an in-hand estimate measured: with the pen's seat along its axis
    unknown by millimetres, a reading elsewhere tells the target's offset no better than the
    pen's (it has the pen's share in it, and the prior would give that to the target). A
    ``probe_plan`` event gives the readings so far, the probes added, the sigma [mm] before and
    after them and the planning's wall time [s]."""
    wall0 = time.perf_counter()
    strokes = plan_strokes[si0:]
    first = strokes[0].normals[min(start, len(strokes[0].normals) - 1)]
    T = ctx.belief.target_pose()
    mesh = ctx.belief.target.mesh
    pts, nrm = face_samples(mesh.vertices, mesh.faces, FACE_SAMPLES)
    pts, nrm = T.apply(pts), T.rotation.apply(nrm)
    idx, gaps = probe_candidates(first, np.vstack([st.points_m for st in strokes]), pts, nrm, ROBOT_BASE_M)
    plans: dict[int, StrokePlan] = {}

    def plan(j: int) -> StrokePlan:
        if j not in plans:
            path_pts, path_nrm = probe_path(pts[idx[j]], nrm[idx[j]])
            plans[j] = StrokePlan(path_pts, path_nrm, pen_pose_sequence(SurfacePath(path_pts, path_nrm)))
        return plans[j]

    def sigma_after(normals: np.ndarray) -> float:
        return planar_sigma(touch.move_covariance(params.pen, normals), first)

    chosen = informative_probes(sigma_after, nrm[idx], gaps, PROBE_EXTRA,
                                lambda j: _touchable(ctx, bb, params, len(plan_strokes), plan(j), touch.offset))
    ctx.log_event("probe_plan", pen=params.pen, readings=touch.readings, added=len(chosen), candidates=len(idx),
                  sigma_before_mm=round(sigma_after(np.zeros((0, 3))) * 1e3, 3),
                  sigma_after_mm=round(sigma_after(nrm[idx[chosen]]) * 1e3, 3),
                  wall_s=round(time.perf_counter() - wall0, 3))
    return [(len(plan_strokes) + n, plan(j), 0) for n, j in enumerate(chosen)]


def probe_list(ctx: SkillContext, plan_strokes: tuple[StrokePlan, ...], si0: int, start: int, count: int,
               min_angle_rad: float) -> list[tuple[int, StrokePlan, int]]:
    """(stroke number, stroke, point) of up to ``count`` probes before drawing from point
    ``start`` of stroke ``si0``: the drawing's own points whose normals differ most
    (:func:`drawbot.planning.probes.probe_points`)."""
    strokes = plan_strokes[si0:]
    points = probe_points([np.asarray(st.poses.rolled(0.0)) for st in strokes], [st.points_m for st in strokes],
                          start, count, min_angle_rad)
    return [(si0 + i, strokes[i], k) for i, k in points]
