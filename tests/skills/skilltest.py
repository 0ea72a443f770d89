"""Helpers for skill unit tests: scripted leaves and a tick loop that records statuses."""

from __future__ import annotations

from collections.abc import Sequence

import py_trees

from drawbot.config.scene import FaultsConfig, GraspFault, SceneConfig
from sim.session import Session
from skills.context import SkillContext

Status = py_trees.common.Status


class Scripted(py_trees.behaviour.Behaviour):
    """A leaf that returns ``statuses`` one per tick (then repeats the last one)."""

    def __init__(self, name: str, statuses: Sequence[Status]) -> None:
        super().__init__(name)
        self.statuses = list(statuses)
        self.ticks = 0

    def update(self) -> Status:
        status = self.statuses[min(self.ticks, len(self.statuses) - 1)]
        self.ticks += 1
        return status


def make_session(seed: int = 0, axial: float = 0.0, tilt: float = 0.0) -> Session:
    return Session(SceneConfig(), FaultsConfig(grasp=GraspFault(axial=axial, tilt=tilt)), seed=seed)


def context(session: Session, steps_per_tick: int = 24) -> SkillContext:
    return SkillContext(robot=session.robot, camera=session.camera, belief=session.belief,
                        scene=session.scene, steps_per_tick=steps_per_tick, seed=session.seed)


def tick_tree(root: py_trees.behaviour.Behaviour, ctx: SkillContext,
              max_ticks: int = 5000) -> list[dict[str, Status]]:
    """Tick ``root`` until it leaves RUNNING; return every node's status after each tick."""
    tree = py_trees.trees.BehaviourTree(root)
    tree.setup(context=ctx)
    history: list[dict[str, Status]] = []
    for _ in range(max_ticks):
        tree.tick()
        history.append({node.name: node.status for node in root.iterate()})
        if root.status != Status.RUNNING:
            break
    return history


def blackboard(key: str) -> object:
    """Read a blackboard key (None when it was never written)."""
    storage = py_trees.blackboard.Blackboard.storage
    return storage.get(key)
