"""Wiring one run: worlds, tree, tick loop, snapshots, evaluation, images."""

from __future__ import annotations

import json
import logging
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import py_trees

from drawbot.bt.loader import TreeFile, build_tree
from drawbot.bt.snapshots import SnapshotRecorder
from drawbot.bt.spec import under_inverter
from drawbot.cli.phases import PhaseClock
from drawbot.report.counts import run_counts

log = logging.getLogger("drawbot.exec")

# Two viewpoints of the workspace (rack and target) for the run's images: front-right, back-left.
VIEWS: dict[str, tuple[tuple[float, float, float], tuple[float, float, float]]] = {
    "front": ((1.00, -0.42, 0.45), (0.48, 0.06, 0.06)),
    "side": ((0.10, -0.55, 0.42), (0.50, 0.08, 0.05)),
}
SLOT_TOLERANCE_MM = 5.0
COVERAGE_TARGET = 0.98
UPRIGHT_TOLERANCE_DEG = 5.0


@dataclass(frozen=True)
class RunResult:
    metrics: dict[str, Any]


def tick_once(tree: py_trees.trees.BehaviourTree) -> None:
    """``tree.tick()`` without its walk over every node for visitors when the tree has none
    (and no tick handlers): that walk is ~340 generator steps per tick on multi_pen."""
    if tree.visitors or tree.pre_tick_handlers or tree.post_tick_handlers:
        tree.tick()
        return
    for _ in tree.root.tick():
        pass
    tree.count += 1


def _tip_name(tree: py_trees.trees.BehaviourTree) -> str:
    tip = tree.root.tip()
    return tip.name if tip is not None else "-"


class StopRequest:
    """SIGINT and SIGTERM while the tree ticks stop the run at the next tick: the handler only
    notes the signal, so it never lands inside a library's lazy import or a C call (a
    KeyboardInterrupt raised there became "ImportError: initialization failed"). A signal during
    the set-up lets it finish and stops the loop before its first tick; before :func:`execute`
    starts, or at a second signal, the handler raises KeyboardInterrupt at once."""

    def __init__(self) -> None:
        self.signal = ""  # the signal noted, if any
        self.armed = False  # True from the first tick: signals are noted, not raised

    def handler(self, signum: int, frame: Any) -> None:
        import signal

        name = signal.Signals(signum).name
        if self.armed and not self.signal:
            self.signal = name
            return
        raise KeyboardInterrupt(name)

    def install(self) -> None:
        import signal

        signal.signal(signal.SIGINT, self.handler)
        signal.signal(signal.SIGTERM, self.handler)


def execute(tree_file: TreeFile, out: Path, *, seed: int = 0, gui: bool = False,
            max_sim_time: float | None = None, svg: bool = True, live: bool = True,
            stop: StopRequest | None = None, rerun: Path | None = None) -> RunResult:
    """Run ``tree_file`` on a fresh plant and belief; write the run folder ``out``. With ``stop``,
    a signal it notes ends the tick loop at the next tick (the run is then "interrupted"); with
    ``rerun``, a Rerun recording of the run to that file (:mod:`drawbot.cli.rerun_log`)."""
    from sim.evaluate import grip_log, in_hand_error, pen_placement
    from sim.session import Session
    from skills import keys
    from skills.context import SkillContext

    if stop is not None:  # from here a signal is noted: the set-up finishes, the loop stops at once
        stop.armed = True
    limit = max_sim_time if max_sim_time is not None else tree_file.run.max_sim_time
    wall0, cpu0 = time.perf_counter(), time.process_time()
    clock = PhaseClock()
    log.info("tree %s, seed %d, sim-time limit %.0f s", tree_file.path, seed, limit)
    py_trees.blackboard.Blackboard.clear()
    with Session(tree_file.scene, tree_file.faults, seed=seed, gui=gui) as session:
        ctx = SkillContext(robot=session.robot, camera=session.camera, belief=session.belief,
                           scene=tree_file.scene, steps_per_tick=tree_file.run.steps_per_tick, seed=seed)
        with clock.phase("renders"):
            images = _render_views(session.plant.client, out, "start")
        root = build_tree(tree_file)
        tree = py_trees.trees.BehaviourTree(root)
        tree.setup(context=ctx)
        recorder = SnapshotRecorder(out, root, lambda: session.robot.sim_time, svg=svg)
        watcher = None
        if rerun is not None:
            from drawbot.cli.rerun_log import LiveRecorder

            watcher = LiveRecorder(session, ctx)
        bb = py_trees.blackboard.Client(name="drawbot-exec")
        bb.register_key(keys.CURRENT_PEN, access=py_trees.common.Access.READ)
        progress = _Progress(live)
        stop_reason = ""
        tick = 0
        seen_events = 0
        in_hand_truth: list[dict[str, Any]] = []  # the evaluator: each applied in-hand estimate vs truth
        interrupted_by = ""  # the signal that stopped the run, if one did
        clock.add("set-up", time.perf_counter() - wall0 - clock.wall_s["renders"],  # the start renders apart
                  time.process_time() - cpu0 - clock.cpu_s["renders"])
        try:
            while True:
                if stop is not None and stop.signal:
                    raise KeyboardInterrupt(stop.signal)
                tick += 1
                with clock.phase("ticks"):
                    tick_once(tree)
                with clock.phase("snapshots"):
                    recorder.record(tick)
                if watcher is not None:
                    watcher.on_tick(tick)
                for event in ctx.events[seen_events:]:
                    att = session.belief.attachment
                    if event["kind"] == "in_hand_estimate" and event.get("applied") and att is not None:
                        err = in_hand_error(session.plant, att.pen, att.T_tcp_pen)
                        if err is not None:
                            in_hand_truth.append({"pen": att.pen, "sim_time": event.get("sim_time"), **err})
                    if event["kind"] == "placed" and _blackboard(keys.DRAWING):
                        with clock.phase("renders"):
                                images += _render_views(session.plant.client, out, f"after_{event['pen']}",
                                                    _ink(session.plant), _target_views(session.plant), base=False)
                seen_events = len(ctx.events)
                pen = bb.get(keys.CURRENT_PEN) if bb.exists(keys.CURRENT_PEN) else None
                progress.update(tick, session.robot.sim_time, _tip_name(tree), pen, root.tip())
                if root.status in (py_trees.common.Status.SUCCESS, py_trees.common.Status.FAILURE):
                    break
                if session.robot.sim_time >= limit:
                    stop_reason = f"sim-time limit of {limit:.0f} s reached"
                    break
                if tick >= tree_file.run.max_ticks:
                    stop_reason = f"tick limit of {tree_file.run.max_ticks} reached"
                    break
        except KeyboardInterrupt as exc:  # SIGINT, or SIGTERM as drawbot-exec turns it: stop cleanly
            interrupted_by = str(exc.args[0]) if exc.args else "SIGINT"
            stop_reason = f"interrupted by {interrupted_by} at sim time " \
                          f"{session.robot.sim_time:.1f} s; the folder holds the run up to there"
            log.warning(stop_reason)
        finally:
            progress.close()
            if root.status == py_trees.common.Status.RUNNING:
                root.stop(py_trees.common.Status.INVALID)
                recorder.record(tick + 1)
            with clock.phase("snapshot graphs"):
                recorder.close()
        status = "interrupted" if interrupted_by else (root.status.name if not stop_reason else "TIMEOUT")
        plans = _blackboard(keys.DRAWING) or {}
        with clock.phase("evaluation"):
            layers = _layer_rows(session.plant, plans, ctx.events)
            placement = pen_placement(session.plant)
        with clock.phase("renders"):
            images += _render_views(session.plant.client, out, "final", _ink(session.plant),
                                    _target_views(session.plant) if plans else None)
        with clock.phase("files"):
            if plans:
                session.plant.ink.export(out)
            if ctx.samples:
                (out / "samples.json").write_text(json.dumps(ctx.samples))
            if plans:
                (out / "plan.json").write_text(json.dumps(_plan_rows(session.plant, plans, ctx.events)))
        wall = time.perf_counter() - wall0
        given_up = {e["pen"]: e["reason"] for e in ctx.events if e["kind"] == "pen_given_up"}
        checks = _pen_checks(placement, ctx.events) + _given_up_checks(given_up) + _layer_checks(layers)
        # A given-up pen's coverage says nothing its own check does not say better.
        failed = [c for c in checks if (not c["ok"] and c.get("pen") not in given_up) or c.get("given_up")]
        success = status == "SUCCESS" and not failed
        if status != "SUCCESS":
            failure = (stop_reason or _failure_reason(root) or _last_skill_failure(ctx.events)
                       or f"the tree ended {status} and no skill said why")
        elif failed:
            failure = "; ".join(f"{c['name']}: {c['detail']}" for c in failed)
        else:
            failure = ""
        metrics: dict[str, Any] = {
            "tree": tree_file.name,
            "tree_file": str(tree_file.path),
            "overrides": [o.as_dict() for o in tree_file.overrides],  # --set KEY=VALUE, in order
            "seed": seed,
            "status": status,
            "success": success,
            "failure_reason": failure,
            "interrupted_by": interrupted_by or None,
            "sim_time_s": round(session.robot.sim_time, 3),
            "wall_time_s": round(wall, 2),
            "ticks": tick,
            "snapshots": len(recorder.timeline()["snapshots"]),
            "drawing": bool(plans),
            "draws": _draws(root),
            "layers": layers,
            # which pen drew which layer of the artwork, and why (listed, named, by colour)
            "given_up": given_up,  # pens whose layer the tree left undrawn, and why
            "counts": run_counts(ctx.events, given_up),  # calibrations, pick misses, re-scans, lost pens, ...
            "pen_assignment": next((e["layers"] for e in ctx.events if e["kind"] == "pens_assigned"), []),
            "drawing_realtime_factor": _drawing_realtime_factor(ctx.events),
            "touch": _touch_summary(session.plant),
            "target": {**_target_row(tree_file.scene.target), **_target_estimate_error(session)},
            "calibration": _calibration_summary(session),
            "checks": checks,
            "pens": _pen_rows(placement, grip_log(session.plant), ctx.events, in_hand_truth),
            "timing": {**_timing(ctx.timing, wall), "phases": clock.as_dict(),
                       "by_skill": _skill_timing(ctx.skill_timing)},
            "events": ctx.events,
            "slips": list(getattr(session.plant, "slip_log", [])),  # ground truth: the pen slid in the grip
            "samples": "samples.json" if ctx.samples else None,
            "images": images,
        }
        log.info("finished: %s in %.1f s sim, %.1f s wall", status, session.robot.sim_time, wall)
        if watcher is not None and rerun is not None:
            from drawbot.cli.rerun_log import live_content, write_live

            try:
                content = live_content(tree_file.name, session.robot.sim_time, recorder, ctx, session.plant,
                                       {pen: _plan_on_object(session.plant, plan) for pen, plan in plans.items()},
                                       watcher.close())
                metrics["recording"] = write_live(content, out, rerun, watcher.hooks_s)
            except Exception as exc:  # noqa: BLE001 -- the run's result stands without its recording
                log.error("recording %s not written:\n%s", rerun, traceback.format_exc())
                metrics["recording"] = {"file": str(rerun), "error": f"{type(exc).__name__}: {exc}"}
    return RunResult(metrics)


def _target_views(plant: Any) -> dict[str, tuple[tuple[float, ...], tuple[float, ...]]]:
    return target_views(plant.T_world_target.position)


def target_views(position: Any, prefix: str = "drawing") -> dict[str, tuple[tuple[float, ...], tuple[float, ...]]]:
    """Two close views (eye, look-at) [m] of the side facing the robot of a target standing at
    ``position`` (world), where drawings go, 40 deg apart: ``{prefix}_left``, ``{prefix}_right``."""
    c = np.asarray(position, dtype=float)
    yaw = float(np.arctan2(-c[1], -c[0]))
    views: dict[str, tuple[tuple[float, ...], tuple[float, ...]]] = {}
    for name, dyaw in ((f"{prefix}_left", 0.35), (f"{prefix}_right", -0.35)):
        d = np.array([np.cos(yaw + dyaw), np.sin(yaw + dyaw), 0.0])
        eye = c + 0.30 * d + np.array([0.0, 0.0, 0.16])
        views[name] = (tuple(eye.tolist()), (float(c[0]), float(c[1]), 0.05))
    return views


def _ink(plant: Any) -> list[Any]:
    return [(plant.ink.world_points(pen), tuple(plant.pen_specs[pen].colour[:3])) for pen in plant.pens]


def _render_views(client: int, out: Path, stem: str, ink: list[Any] | None = None,
                  extra: dict[str, Any] | None = None, base: bool = True) -> list[str]:
    from sim.render import render_image

    names = []
    for view, (eye, target) in {**(VIEWS if base else {}), **(extra or {})}.items():
        name = f"{stem}_{view}.png"
        render_image(client, out / name, eye, target, ink=ink)
        names.append(name)
    return names


def _blackboard(key: str) -> Any:
    return py_trees.blackboard.Blackboard.storage.get(key)


def _layer_rows(plant: Any, plans: dict[str, Any], events: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per drawn pen: ink against its plan, from the plant's ground truth."""
    from drawbot.drawing.metrics import force_in_band, ink_metrics

    rows = []
    times = np.array([t for t, _, _ in plant.ink.force_log])
    from sim.evaluate import landed_plan

    for pen, plan in plans.items():
        ink = plant.ink.traces[pen].array()
        m = ink_metrics(_plan_on_object(plant, plan), ink)
        landed = ink_metrics(landed_plan(plant, [s.points_m for s in plan.strokes],
                                         [s.normals for s in plan.strokes]), ink)
        contacts = [e for e in events if e["kind"] == "contact" and e["pen"] == pen]
        forces = np.array([f if held == pen else 0.0 for _, held, f in plant.ink.force_log])
        target = contacts[0]["target_n"] if contacts else 0.0
        band = contacts[0]["band_n"] if contacts else 0.0
        in_band = force_in_band(times, forces, [(e["t_start"], e["t_end"]) for e in contacts], target, band)
        leans = [e["max_deg"] for e in events if e["kind"] == "stroke_lean" and e["pen"] == pen]
        recoveries = [{"stroke": e["stroke"], "index": e["index"], "reason": e["reason"]}
                      for e in events if e["kind"] == "recovery" and e["pen"] == pen]
        rows.append({"pen": pen, "coverage": round(m.coverage, 4), "mean_dev_mm": round(m.mean_dev_mm, 3),
                     "max_dev_mm": round(m.max_dev_mm, 3), "spurious_mm": round(m.spurious_mm, 2),
                     "spurious_points": m.spurious_points,
                     "force_in_band": round(in_band, 4), "recoveries": len(recoveries),
                     "recovery_events": recoveries, "gaps_mm": list(m.gaps_mm),
                     "planned_mm": round(m.planned_mm, 1), "ink_points": m.ink_points,
                     "coverage_landed": round(landed.coverage, 4), "mean_dev_landed_mm": round(landed.mean_dev_mm, 3),
                     "strokes": len(plan.strokes), "max_lean_deg": max(leans) if leans else None})
    return rows


def _target_row(spec: Any) -> dict[str, Any]:
    """The target's shape and its mesh's facts (:class:`drawbot.surfaces.targets.MeshFacts`):
    faces, extents, whether it is watertight, what loading it repaired; for a mesh file also
    the units, scale and turn it was read with."""
    from drawbot.surfaces.targets import target_facts
    from sim.bodies import BUNNY_FILE

    facts = target_facts(spec, BUNNY_FILE)
    log.info("target: %s", facts.describe())
    row = facts.as_dict()
    if spec.shape == "mesh":
        row.update(units=spec.units, scale=spec.scale, rpy_deg=[round(float(np.degrees(a)), 3) for a in spec.rpy])
    return row


def _target_estimate_error(session: Any) -> dict[str, Any]:
    """How far perception's estimate of a modelled target (DetectScene) was from where the
    target really stood when the camera looked (ground truth): ``estimate_error_mm`` (x, y, z)
    ``estimate_error_deg`` (the rotation's angle) and ``estimate_tilt_deg`` (between the up
    axes); nothing when no estimate was made."""
    from skills import keys

    detected = _blackboard(keys.TARGET)
    if not isinstance(detected, dict) or detected.get("kind") != "mesh":
        return {}
    from drawbot.geometry import Pose
    from drawbot.perception.register import axis_angle_between

    estimate, truth = Pose(*detected["T_world_object"]), session.plant.T_world_target_perceived
    return {"estimate_error_mm": [round(float(v) * 1e3, 3) for v in estimate.position - truth.position],
            "estimate_error_deg": round(float(np.degrees(estimate.angle_to(truth))), 4),
            "estimate_tilt_deg": round(float(np.degrees(axis_angle_between(estimate, truth))), 4)}


def _touch_summary(plant: Any) -> dict[str, Any] | None:
    """The target's offset as touch estimated it (``/touch``), beside how far the target really
    moved after perception looked (ground truth), or None when nothing was touched."""
    from skills import keys

    touch = _blackboard(keys.TOUCH)
    if not isinstance(touch, dict):
        return None
    moved = plant.T_world_target.position - plant.T_world_target_perceived.position
    return {"offset_mm": [round(v * 1e3, 3) for v in touch["offset_m"]],
            "sigma_mm": [round(v * 1e3, 3) for v in touch["sigma_m"]],
            "near_weight": touch["near_weight"], "readings": touch["readings"], "rejected": touch["rejected"],
            "moved_after_perception_mm": [round(float(v) * 1e3, 3) for v in moved]}


def _calibration_summary(session: Any) -> dict[str, Any] | None:
    """What CalibrateCamera estimated (``/calibration``), and from ground truth how far the
    camera pose in use at the end is from the true one, beside the installed calibration's
    error; None when the camera was not calibrated."""
    from sim.evaluate import camera_pose_error
    from skills import keys

    cal = _blackboard(keys.CALIBRATION)
    if not isinstance(cal, dict):
        return None
    camera = session.camera
    after = camera_pose_error(session.plant, camera.T_world_camera)
    before = camera_pose_error(session.plant, camera.T_world_camera @ camera.correction.inverse())
    return {**_rounded(cal),
            "error_mm": round(after["error_mm"], 4), "error_deg": round(after["error_deg"], 5),
            "installed_error_mm": round(before["error_mm"], 4),
            "installed_error_deg": round(before["error_deg"], 5)}


def _rounded(value: Any, digits: int = 5) -> Any:
    """``value`` with every float in it (nested lists and dicts too) rounded to ``digits``."""
    if isinstance(value, float):
        return round(value, digits)
    if isinstance(value, (list, tuple)):
        return [_rounded(v, digits) for v in value]
    if isinstance(value, dict):
        return {k: _rounded(v, digits) for k, v in value.items()}
    return value


def _plan_on_object(plant: Any, plan: Any) -> list[np.ndarray]:
    """The planned strokes in the target's own frame, where the plant records ink. A modelled
    target's plan is in the believed object frame already; a scanned target's plan is in the
    world, on the scan, which stands where the target was when the camera looked."""
    from skills import keys

    target = _blackboard(keys.TARGET)
    if isinstance(target, dict) and target.get("kind") == "cloud":
        inv = plant.T_world_target_perceived.inverse()
        return [inv.apply(s.points_m) for s in plan.strokes]
    return plan.points_surface()


def _plan_rows(plant: Any, plans: dict[str, Any], events: list[dict[str, Any]]) -> dict[str, Any]:
    """Per pen: the planned points (surface frame, mm), their stroke, each point's distance
    to the nearest ink (ground truth; NaN-free: a point with no ink anywhere gets -1), and per
    stroke how far the pen leaned off the normal (:func:`drawbot.planning.lean.stroke_leans`)."""
    from scipy.spatial import cKDTree

    from drawbot.planning.lean import stroke_leans

    rows: dict[str, Any] = {}
    for pen, plan in plans.items():
        strokes = _plan_on_object(plant, plan)
        pts = np.concatenate(strokes) if strokes else np.zeros((0, 3))
        ink = plant.ink.traces[pen].array()
        dev = cKDTree(ink).query(pts)[0] * 1e3 if len(ink) and len(pts) else np.full(len(pts), -1.0)
        rows[pen] = {"points_mm": np.round(pts * 1e3, 3).tolist(),
                     "stroke": [i for i, s in enumerate(strokes) for _ in range(len(s))],
                     "ink_dev_mm": np.round(dev, 3).tolist(),
                     "lean_deg": stroke_leans(events, pen, len(plan.strokes))}
    return rows


def _drawing_realtime_factor(events: list[dict[str, Any]]) -> float | None:
    """Sim seconds per wall second inside the drawing control loops (approach, trace, lift)."""
    loops = [e for e in events if e["kind"] == "contact" and e.get("loop_wall_s")]
    wall = sum(e["loop_wall_s"] for e in loops)
    return round(sum(e["loop_sim_s"] for e in loops) / wall, 2) if wall > 0 else None


def _given_up_checks(given_up: dict[str, str]) -> list[dict[str, Any]]:
    """A pen the tree gave up (GiveUpPen): its layer is not drawn, and the reason why."""
    return [{"name": f"layer '{pen}' drawn", "ok": False, "pen": pen, "given_up": True,
             "detail": f"given up: {reason}", "limits": "every layer drawn"} for pen, reason in given_up.items()]


def _layer_checks(layers: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [{"name": f"layer '{row['pen']}' coverage", "ok": row["coverage"] >= COVERAGE_TARGET, "pen": row["pen"],
             "detail": f"{100 * row['coverage']:.1f} % of {row['planned_mm']:.0f} mm inked",
             "limits": f">= {100 * COVERAGE_TARGET:.0f} %"} for row in layers]


def _pen_checks(placement: list[dict[str, Any]], events: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Ground-truth checks of the run: nothing left in the hand, every pen upright in its slot."""
    checks = []
    for row in placement:
        handled = any(e.get("pen") == row["pen"] and e["kind"] == "grasp_chosen" for e in events)
        ok = (not row["held"] and row["slot_pos_err_mm"] <= SLOT_TOLERANCE_MM
              and row["tilt_deg"] <= UPRIGHT_TOLERANCE_DEG)
        detail = ("still in the hand" if row["held"] else
                  f"{row['slot_pos_err_mm']:.1f} mm from its slot, {row['tilt_deg']:.1f} deg from upright")
        checks.append({"name": f"pen '{row['pen']}' back in its slot", "ok": ok, "handled": handled,
                       "detail": detail, "limits": f"<= {SLOT_TOLERANCE_MM} mm, <= {UPRIGHT_TOLERANCE_DEG} deg"})
    return checks


def _failure_reason(root: py_trees.behaviour.Behaviour) -> str:
    """The feedback of the deepest failed leaf, which says why the tree failed."""
    reason = ""
    for node in root.iterate():
        if node.status == py_trees.common.Status.FAILURE and not node.children and node.feedback_message \
                and not under_inverter(node):
            reason = f"{node.name}: {node.feedback_message}"
    return reason


def _last_skill_failure(events: list[dict[str, Any]]) -> str:
    """The reason of the last skill that failed, when no failed leaf kept one."""
    failed = [e for e in events if e["kind"] == "skill_failed" and e.get("reason")]
    return f"{failed[-1]['skill']}: {failed[-1]['reason']}" if failed else ""


def _draws(root: py_trees.behaviour.Behaviour) -> bool:
    """Whether the tree means to draw: it holds a MapStrokes skill."""
    return any(type(node).__name__ == "MapStrokes" for node in root.iterate())


def _timing(timing: dict[str, dict[str, float]], wall: float) -> dict[str, Any]:
    """Wall time split: planning (computation before a skill moves the plant: reasoning,
    motion planning, perception, mapping), executing (the plant stepping and the control
    between its steps), and the run's own overhead (set-up, tree ticks, snapshots, renders)."""
    planning = sum(t["planning"] for t in timing.values())
    executing = sum(t["executing"] for t in timing.values())
    return {
        "planning_s": round(planning, 2),
        "executing_s": round(executing, 2),
        "overhead_s": round(max(0.0, wall - planning - executing), 2),
        "total_s": round(wall, 2),
        "by_pen": {pen or "-": {"planning_s": round(t["planning"], 2), "executing_s": round(t["executing"], 2)}
                   for pen, t in sorted(timing.items())},
    }


def _skill_timing(per_skill: dict[str, dict[str, float]]) -> dict[str, dict[str, float]]:
    """Per skill class: its updates, wall seconds planning and executing, CPU seconds."""
    return {name: {"updates": int(t["updates"]), "planning_s": round(t["planning"], 3),
                   "executing_s": round(t["executing"], 3), "cpu_s": round(t["cpu"], 3)}
            for name, t in per_skill.items()}


def _pen_rows(placement: list[dict[str, Any]], grips: list[dict[str, Any]],
              events: list[dict[str, Any]], in_hand_truth: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per pen, from ground truth and events (deterministic per seed: wall times are in
    ``metrics["timing"]``). ``in_hand_errors``: after each applied in-hand estimate, how far the
    belief's grasp was from the pen's true pose in the hand (:func:`sim.evaluate.in_hand_error`)."""
    rows = []
    for row in placement:
        pen = row["pen"]
        chosen = [e for e in events if e["kind"] == "grasp_chosen" and e["pen"] == pen]
        rejected = [e for e in events if e["kind"] == "grasp_rejected" and e["pen"] == pen]
        seen = [e for e in events if e["kind"] == "inspection" and e["pen"] == pen]
        in_hand = [e for e in events if e["kind"] == "in_hand_estimate" and e["pen"] == pen]
        rows.append({
            **row,
            "picks": len(chosen),
            "grasps": [e["grasp"] for e in chosen],
            "grasps_rejected": len(rejected),
            "inspection_points": seen[-1]["points"] if seen else None,
            "in_hand_correction_mm": round(in_hand[-1]["tip_correction_mm"], 3) if in_hand else None,
            "grip_displacements": [{"axial_mm": g["axial_mm"], "tilt_deg": g["tilt_deg"]}
                                   for g in grips if g["pen"] == pen],
            "invalidated_grasps": sum(1 for e in events if e["kind"] == "grasp_invalidated" and e["pen"] == pen),
            "in_hand_errors": [{k: v for k, v in e.items() if k != "pen"} for e in in_hand_truth if e["pen"] == pen],
        })
    return rows


class _Progress:
    """Live progress on a terminal (rich); silent otherwise."""

    def __init__(self, enabled: bool) -> None:
        self._live = None
        if not enabled:
            return
        from rich.console import Console
        from rich.live import Live

        console = Console(stderr=True)
        if not console.is_terminal:
            return
        self._live = Live(console=console, refresh_per_second=8, transient=True)
        self._live.start()

    def update(self, tick: int, sim_time: float, skill: str, pen: str | None,
               tip: py_trees.behaviour.Behaviour | None) -> None:
        if self._live is None:
            return
        from rich.text import Text

        feedback = tip.feedback_message if tip is not None else ""
        line = Text.assemble(("tick ", "dim"), f"{tick:6d}  ", ("sim ", "dim"), f"{sim_time:7.2f} s  ",
                             ("skill ", "dim"), (skill, "bold cyan"), "  ", ("pen ", "dim"),
                             (pen or "-", "bold"), "  ", (feedback[:70], "italic"))
        self._live.update(line)

    def close(self) -> None:
        if self._live is not None:
            self._live.stop()
