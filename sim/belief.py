"""The belief world: the planning scene the robot believes in, with its IK and collision checks.

:class:`Belief` is the scene of :mod:`sim.belief_scene` (pens at their estimates, the
target where it was detected, the held pen at the *assumed* grasp) with the arm's IK
(:mod:`sim.ik`) and the collision rule's check of the scene as it stands
(:mod:`sim.collision`). Planners get it as callables (``is_valid(q)``, ``ik(pose)``).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from drawbot.config.scene import SceneConfig
from drawbot.errors import PlanningFailed
from drawbot.geometry import Pose
from sim.belief_scene import BeliefScene
from sim.collision import BeliefCollisions
from sim.ik import TRACK_JACOBIAN_REUSE_RAD, BeliefIK


class Belief(BeliefScene):
    """The robot's planning scene (a DIRECT client of its own), its IK and collision checks.

    ``seed``: the IK's random restarts draw from a generator seeded with it (the run's seed).
    """

    def __init__(self, scene: SceneConfig, gui: bool = False, seed: int = 0) -> None:
        super().__init__(scene, gui=gui)
        self.arm_ik = BeliefIK(self.panda, seed=seed)
        self.checker = BeliefCollisions(self)

    # ---- kinematics ------------------------------------------------------
    def ik(self, T_world_tcp: Pose, seed: npt.ArrayLike, *, tol_m: float = 2e-4,
           tol_rad: float = 2e-3, restarts: int = 12) -> np.ndarray:
        """Joint configuration (7,) [rad] placing the TCP at ``T_world_tcp``, near ``seed``, from
        anywhere (:meth:`sim.ik.BeliefIK.solve`). Raises PlanningFailed with the residual when
        no solution is found."""
        return self.arm_ik.solve(T_world_tcp, seed, tol_m=tol_m, tol_rad=tol_rad, restarts=restarts)

    def ik_local(self, T_world_tcp: Pose, seed: npt.ArrayLike, *, iterations: int = 60,
                 tol_m: float = 1e-4, tol_rad: float = 1e-3, damping: float = 0.01,
                 max_step_rad: float = 0.1) -> np.ndarray:
        """IK that stays on the seed's branch (:meth:`sim.ik.BeliefIK.track`), for tracking paths
        in small steps (no branch flips). Raises PlanningFailed with the residual when it does
        not converge."""
        q, tcp = self.arm_ik.track(T_world_tcp, seed, iterations=iterations, tol_m=tol_m, tol_rad=tol_rad,
                                   damping=damping, max_step_rad=max_step_rad)
        if tcp is not None:
            return q
        pose = self.fk(q)
        raise PlanningFailed(
            f"local IK did not converge: residual {pose.distance_to(T_world_tcp) * 1e3:.2f} mm, "
            f"{np.degrees(pose.angle_to(T_world_tcp)):.2f} deg")

    def ik_track_pose(self, T_world_tcp: Pose, seed: npt.ArrayLike, seed_tcp: Pose | None = None, *,
                      iterations: int = 4, tol_m: float = 1e-4, tol_rad: float = 1e-3,
                      damping: float = 0.01, max_step_rad: float = 0.05) -> tuple[np.ndarray, Pose | None]:
        """Best-effort IK for control loops, never raising (the caller watches the residual):
        :meth:`ik_local`'s steps from ``seed`` (the previous command), at most ``iterations``,
        a pseudo-inverse reused while no joint has moved :data:`TRACK_JACOBIAN_REUSE_RAD`. Also
        returns T_world_tcp at the answer when it was computed (None when not). ``seed_tcp``,
        the TCP at ``seed`` when the caller knows it, saves one forward kinematics."""
        return self.arm_ik.track(T_world_tcp, seed, seed_tcp, iterations=iterations, tol_m=tol_m,
                                 tol_rad=tol_rad, damping=damping, max_step_rad=max_step_rad,
                                 reuse_rad=TRACK_JACOBIAN_REUSE_RAD)

    # ---- collisions -------------------------------------------------------
    def collisions(self, q: npt.ArrayLike, ignore_pens: tuple[str, ...] = (),
                   penetration_m: float = 0.0) -> list[str]:
        """Names of colliding pairs at ``q`` under the belief's rule
        (:meth:`sim.collision.BeliefCollisions.hits`)."""
        return self.checker.hits(q, ignore_pens=ignore_pens, penetration_m=penetration_m)

    def is_valid(self, q: npt.ArrayLike) -> bool:
        return self.panda.within_limits(q, margin=0.0) and not self.collisions(q)

    def first_invalid(self, Q: npt.ArrayLike, ignore_pens: tuple[str, ...] = ()) -> int:
        """The first row of ``Q`` (B, 7) [rad] in collision, in order, or -1
        (:meth:`sim.collision.BeliefCollisions.first_invalid`)."""
        return self.checker.first_invalid(Q, ignore_pens=ignore_pens)

    def first_collision_on_segment(self, q0: npt.ArrayLike, q1: npt.ArrayLike, step_rad: float = 0.006,
                                   ignore_pens: tuple[str, ...] = ()) -> str | None:
        """The first collision along the straight joint segment, as "at s=0.42: a vs b", or None
        (:meth:`sim.collision.BeliefCollisions.first_hit_on_segment`)."""
        return self.checker.first_hit_on_segment(q0, q1, step_rad=step_rad, ignore_pens=ignore_pens)
