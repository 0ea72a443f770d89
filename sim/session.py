"""A run's worlds: the plant, the belief, and the handles skills get."""

from __future__ import annotations

from drawbot.config.scene import FaultsConfig, SceneConfig
from drawbot.trajectory.rrt import seed_ompl
from sim.belief import Belief
from sim.camera import CameraView
from sim.plant import Plant
from sim.robot import RobotInterface


class Session:
    """Plant + belief for one run; ``robot``/``camera``/``belief`` are what skills may use
    (the robot and camera protocols of :mod:`drawbot.interfaces`, the planning world)."""

    def __init__(self, scene: SceneConfig, faults: FaultsConfig, seed: int = 0, gui: bool = False) -> None:
        seed_ompl(seed)
        self.scene = scene
        self.faults = faults
        self.seed = seed
        self.plant = Plant(scene, faults, seed=seed, gui=gui)
        self.belief = Belief(scene, seed=seed)
        self.robot = RobotInterface(self.plant)
        self.camera = CameraView(self.plant.camera)
        self.belief.set_q(self.robot.joint_positions())

    def close(self) -> None:
        self.belief.close()
        self.plant.close()

    def __enter__(self) -> Session:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
