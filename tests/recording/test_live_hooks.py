"""The live recorder's hooks watch and never touch: a plant moved with them attached ends
exactly where its twin without them does, while they keep a pose row per 0.05 s of motion,
each capture and each planned motion's TCP path."""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

import numpy as np
import py_trees

import skills  # noqa: F401  (registers the skills the tree names)
from drawbot.bt.loader import load_tree_file
from drawbot.cli.rerun_log import LiveRecorder
from drawbot.recording.content import DEPTH_STRIDE
from drawbot.trajectory.timing import StillTrajectory
from sim.session import Session
from skills.context import SkillContext

TREE = Path(__file__).resolve().parents[2] / "trees" / "circle_cylinder.yaml"
STEPS = 600  # 2.5 s at 240 Hz


def _run(hooked: bool) -> tuple[str, LiveRecorder | None, np.ndarray]:
    tree = load_tree_file(TREE)
    py_trees.blackboard.Blackboard.clear()
    with Session(tree.scene, tree.faults, seed=0) as session:
        ctx = SkillContext(robot=session.robot, camera=session.camera, belief=session.belief, scene=tree.scene)
        recorder = LiveRecorder(session, ctx) if hooked else None
        plant = session.plant
        q0 = plant.joint_positions()
        for k in range(STEPS):
            plant.command_arm(q0 + 0.25 * np.sin(k / 120.0))
            plant.step(1)
            if recorder is not None and k % 24 == 23:
                recorder.on_tick(k // 24 + 1)
        if ctx.on_motion is not None:
            ctx.on_motion("hold", StillTrajectory(q0))
        cloud = session.camera.capture()
        state: list[Any] = [plant.joint_positions(), plant.joint_velocities(), plant.finger_positions()]
        state += [plant.true_pen_pose(pen).position for pen in plant.pens]
        digest = hashlib.sha256(np.concatenate(state).tobytes()).hexdigest()
        if recorder is not None:
            recorder.close()
        return digest, recorder, cloud.points


def test_the_hooks_leave_the_plant_as_it_would_be() -> None:
    plain, _, plain_cloud = _run(hooked=False)
    watched, recorder, cloud = _run(hooked=True)
    assert watched == plain
    np.testing.assert_array_equal(cloud, plain_cloud)
    assert recorder is not None
    # one row per 12 steps while the arm moves (and one at the start), never more
    assert STEPS // 12 - 2 <= len(recorder.poses) <= STEPS // 12 + 2
    assert len(recorder.captures) == 1
    k = recorder.geometry.camera
    assert recorder.captures[0].depth_mm.shape == (-(-k.height // DEPTH_STRIDE), -(-k.width // DEPTH_STRIDE))
    kinds = [item["kind"] for item in recorder.belief.items]
    assert kinds.count("pen") == 4 and kinds.count("target") == 1 and kinds.count("transfer") == 1
    assert recorder.plant.step_observer is None and recorder.plant.camera.capture_observer is None
