"""Recording a run for Rerun's viewer (``drawbot-exec --rerun``), and ``drawbot-bench rerun``.

:class:`LiveRecorder` hooks into one run: the plant calls it every 0.05 s of sim time (poses,
kept where anything moved), the camera at each capture, the skills' context at each motion
they start (the planned TCP path), and the tick loop after each tick (what the belief holds:
perceived pens and target, in-hand estimates, the drawing's plans). At the end it leaves
``scene.npz`` in the run folder and writes the recording from what it saw and what the run
recorded (snapshots, samples, events, ink, the plan on the object).

``drawbot-bench rerun RUN_DIR [--out FILE] [--screenshot PNG]`` makes the same recording from a
run folder (and a screenshot of it in the web viewer, :mod:`drawbot.cli.rerun_view`): all
of it for a folder recorded with ``--rerun`` (it holds ``scene.npz``), the tree, plots, events,
ink and plan for any other (no robot, camera or belief).
"""

from __future__ import annotations

import argparse
import logging
import time
from pathlib import Path
from typing import Any

import numpy as np
import py_trees

from drawbot.recording.content import (
    POSE_PERIOD_S,
    BeliefRecord,
    InkTrace,
    PoseTrack,
    RunContent,
    SceneRecord,
    pose7,
    thin_capture,
)

log = logging.getLogger("drawbot.exec")
DEFAULT_FILE = "run.rrd"
#: Points along a planned motion's TCP path.
PATH_SAMPLES = 40


def recording_path(option: bool | str | Path | None, out: Path) -> Path | None:
    """Where a run's recording goes: None for no recording, ``out/run.rrd`` for ``True``, a
    relative name inside ``out``, an absolute path as it is."""
    if option is None or option is False:
        return None
    if option is True:
        return out / DEFAULT_FILE
    path = Path(str(option))
    return path if path.is_absolute() else out / path


class LiveRecorder:
    """Watches one run (see the module docstring); ``session`` is the run's
    :class:`sim.session.Session`, ``ctx`` its :class:`skills.context.SkillContext`."""

    def __init__(self, session: Any, ctx: Any) -> None:
        from sim.panda import reference_chain
        from sim.scene_track import PoseSampler, scene_geometry

        started = time.perf_counter()
        self.plant = session.plant
        self.belief_world = session.belief
        self.geometry = scene_geometry(self.plant)
        self.sampler = PoseSampler(self.plant)
        self.poses = PoseTrack(self.sampler.link_names, self.sampler.pen_names)
        self.captures: list[Any] = []
        self.belief = BeliefRecord()
        self.tick = 0
        self._chain = reference_chain()
        self._seen: dict[str, Any] = {}
        self._objects: dict[str, Any] = {}
        #: wall seconds spent in the hooks (what recording adds to the run before it is written)
        self.hooks_s = 0.0
        self.plant.observe_every_steps = max(1, round(POSE_PERIOD_S * self.plant.rate_hz))
        self.plant.step_observer = self._on_step
        self.plant.camera.capture_observer = self._on_capture
        ctx.on_motion = self._on_motion
        self._ctx = ctx
        self._on_step()
        for pen in self.sampler.pen_names:
            T = self.belief_world.slot_pose(pen)
            self._add_pen("pen", pen, pose7(T.position, T.quaternion))
        self._check_target()
        self.hooks_s = time.perf_counter() - started

    # ---- hooks ---------------------------------------------------------------
    def _on_step(self) -> None:
        t0 = time.perf_counter()
        row = self.sampler.sample()
        if row is not None:
            self.poses.append(self.plant.sim_time, self.tick, *row)
        self.hooks_s += time.perf_counter() - t0

    def _on_capture(self, depth_m: np.ndarray, cloud: Any) -> None:
        t0 = time.perf_counter()
        self.captures.append(thin_capture(self.plant.sim_time, self.tick, depth_m, cloud.points, cloud.colours,
                                          seed=len(self.captures)))
        self.hooks_s += time.perf_counter() - t0

    def _on_motion(self, what: str, trajectory: Any) -> None:
        t0 = time.perf_counter()
        ts = np.linspace(0.0, trajectory.duration, PATH_SAMPLES)
        q = np.array([trajectory.sample(float(t))[0] for t in ts])
        path = self._chain.fk(q)[:, :3, 3]
        self.belief.add(self.plant.sim_time, self.tick, "transfer", label=what,
                        path=np.round(path, 6).tolist())
        self.hooks_s += time.perf_counter() - t0

    def on_tick(self, tick: int) -> None:
        """After tick ``tick``: what the belief holds now, where it changed."""
        t0 = time.perf_counter()
        self._read_belief(tick)
        self.hooks_s += time.perf_counter() - t0

    def _read_belief(self, tick: int) -> None:
        from skills import keys

        self.tick = tick
        storage = py_trees.blackboard.Blackboard.storage
        for pen, entry in (storage.get(keys.PENS) or {}).items():
            if self._same_object(f"pen/{pen}", entry.get("T_world_pen")):
                continue
            pose = _pose_of(entry.get("T_world_pen"))
            if pose is not None:
                self._add_pen("pen", pen, pose)
        for pen, entry in (storage.get(keys.IN_HAND) or {}).items():
            if self._same_object(f"in_hand/{pen}", entry.get("T_tcp_pen")):
                continue
            T_tcp_pen = _pose_of(entry.get("T_tcp_pen"))
            if T_tcp_pen is not None and self._changed(f"in_hand/{pen}", T_tcp_pen):
                from drawbot.geometry import Pose

                T = self.plant.panda.tcp_pose() @ Pose(T_tcp_pen[:3], T_tcp_pen[3:])
                self.belief.add(self.plant.sim_time, tick, "in_hand", pen=pen,
                                pose=pose7(T.position, T.quaternion).tolist())
        self._check_target()
        for pen, plan in (storage.get(keys.DRAWING) or {}).items():
            if self._seen.get(f"plan/{pen}") is not plan:
                self._seen[f"plan/{pen}"] = plan
                self.belief.add(self.plant.sim_time, tick, "plan", pen=pen,
                                colour=list(self.plant.pen_specs[pen].colour),
                                strokes=[np.round(s.points_m, 6).tolist() for s in plan.strokes])

    # ---- belief ------------------------------------------------------------------
    def _same_object(self, key: str, value: Any) -> bool:
        """Whether ``value`` is the very object seen last under ``key`` (a blackboard entry not
        written again): then nothing changed, and no pose need be compared (ticks are many)."""
        if value is not None and self._objects.get(key) is value:
            return True
        self._objects[key] = value
        return False

    def _changed(self, key: str, value: np.ndarray) -> bool:
        last = self._seen.get(key)
        if last is not None and np.allclose(last, value, atol=1e-9, rtol=0.0):
            return False
        self._seen[key] = value
        return True

    def _add_pen(self, kind: str, pen: str, pose: np.ndarray) -> None:
        if self._changed(f"{kind}/{pen}", pose):
            self.belief.add(self.plant.sim_time, self.tick, kind, pen=pen, pose=pose.tolist())

    def _check_target(self) -> None:
        from skills import keys

        target = py_trees.blackboard.Blackboard.storage.get(keys.TARGET)
        if isinstance(target, dict) and target.get("kind") == "cloud":
            if self._seen.get("target_scan") is not target:
                self._seen["target_scan"] = target
                mesh = target["mesh"]
                self.belief.add(self.plant.sim_time, self.tick, "target", pose=pose7([0, 0, 0], [0, 0, 0, 1]).tolist(),
                                cloud=self.belief.add_array(target["cloud"]),
                                mesh_v=self.belief.add_array(mesh.vertices_m),
                                mesh_f=self.belief.add_array(mesh.faces, np.uint32))
            return
        T = self.belief_world.target_pose()
        if self._same_object("target", T):
            return
        pose = pose7(T.position, T.quaternion)
        if self._changed("target", pose):
            self.belief.add(self.plant.sim_time, self.tick, "target", pose=pose.tolist())

    # ---- the end -----------------------------------------------------------------
    def close(self) -> SceneRecord:
        """Detach the hooks; the record of what was seen (the last pose row at the run's end)."""
        self.plant.step_observer = None
        self.plant.camera.capture_observer = None
        self._ctx.on_motion = None
        last = self.sampler.sample()
        if last is not None:
            self.poses.append(self.plant.sim_time, self.tick, *last)
        elif len(self.poses) and self.poses.t[-1] < self.plant.sim_time:
            a = self.poses
            a.append(self.plant.sim_time, self.tick, a.links[-1], a.gripper_m[-1], a.tcp[-1], a.pens[-1],
                     a.target[-1])
        return SceneRecord(self.geometry, self.poses, self.captures, self.belief)


def _pose_of(value: Any) -> np.ndarray | None:
    """A blackboard pose ([position, quaternion] lists, or a Pose) as a (7,) array."""
    if value is None:
        return None
    if hasattr(value, "position"):
        return pose7(value.position, value.quaternion)
    position, quaternion = value
    return pose7(position, quaternion)


def live_content(name: str, sim_time: float, recorder: Any, ctx: Any, plant: Any,
                 plans_on_object: dict[str, list[np.ndarray]], scene: SceneRecord) -> RunContent:
    """The recording's content from the run in memory (what the run folder's files hold)."""
    from drawbot.recording.folder import snapshots_from_timeline

    ink = {pen: InkTrace(tuple(t.colour), t.array(), np.asarray(t.time, dtype=float))
           for pen, t in plant.ink.traces.items()}
    return RunContent(name=name, sim_time_s=sim_time,
                      snapshots=snapshots_from_timeline(recorder.snapshots, dict(enumerate(recorder.texts))),
                      samples=list(ctx.samples.get("draw", [])), events=list(ctx.events), ink=ink,
                      plan_on_object=plans_on_object, scene=scene)


def write_live(content: RunContent, scene_dir: Path, path: Path, hooks_s: float = 0.0) -> dict[str, Any]:
    """Write ``scene.npz`` into the run folder and the recording to ``path``; what
    ``metrics.json`` says of them."""
    from drawbot.recording.content import SCENE_FILE
    from drawbot.recording.writer import write_recording

    assert content.scene is not None
    t0 = time.perf_counter()
    content.scene.save(scene_dir / SCENE_FILE)
    write_recording(content, path)
    wall = time.perf_counter() - t0
    log.info("recording %s written in %.1f s (%d pose rows, %d captures)", path, wall, len(content.scene.poses),
             len(content.scene.captures))
    return {"file": str(path), "bytes": path.stat().st_size, "scene": SCENE_FILE, "write_s": round(wall, 2),
            "hooks_s": round(hooks_s, 2),
            "pose_rows": len(content.scene.poses), "captures": len(content.scene.captures)}


# ---- drawbot-bench rerun -------------------------------------------------------------
def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run_dir", type=Path, metavar="RUN_DIR", help="a run folder (drawbot-exec's --out)")
    parser.add_argument("--out", type=Path, default=None, metavar="FILE",
                        help=f"the recording to write (default: RUN_DIR/{DEFAULT_FILE})")
    parser.add_argument("--screenshot", type=Path, default=None, metavar="PNG",
                        help="also a screenshot of the recording in Rerun's web viewer (headless Chromium)")
    parser.add_argument("--wait", type=float, default=180.0, metavar="S",
                        help="longest wait for the web viewer to settle before the screenshot (default 180 s)")


def run(args: argparse.Namespace) -> int:
    """``drawbot-bench rerun``: the recording of a run folder; prints what it holds."""
    from drawbot.recording.folder import content_from_folder
    from drawbot.recording.writer import write_recording

    content = content_from_folder(args.run_dir)
    path = write_recording(content, args.out or args.run_dir / DEFAULT_FILE)
    held = "robot, camera and belief from scene.npz" if content.scene is not None else \
        "no scene.npz: no robot, camera or belief (record with drawbot-exec --rerun for them)"
    points = sum(len(t.points) for t in content.ink.values())
    print(f"{path}: {path.stat().st_size / 1e6:.1f} MB, {len(content.snapshots)} snapshots, "
          f"{len(content.samples)} samples, {len(content.events)} events, {points} ink points; {held}")
    print(f"open it with: rerun {path}   (or in a browser: rerun --web-viewer {path})")
    if args.screenshot is not None:
        from drawbot.cli.rerun_view import screenshot

        print(f"screenshot: {screenshot(path, args.screenshot, wait_s=args.wait)}")
    return 0
