"""ShowToCamera: hold the pen up to the depth camera and check that it is seen."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import py_trees
from scipy.spatial.transform import Rotation

from drawbot.bt.registry import pen_name, quantity, register_skill
from drawbot.errors import ExecutionError, PerceptionError
from drawbot.geometry import Pose
from skills import keys
from skills.base import Skill, SkillRun, set_entry
from skills.execution import follow, hold
from skills.planning import ik_checked, joint_motion

# TCP z (approach) along world +x, TCP x (the pen axis) along world +y, fingers opening vertically.
_INSPECT_RPY = tuple(Rotation.from_matrix(np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]))
                     .as_euler("xyz").tolist())


@dataclass(frozen=True)
class ShowToCameraParams:
    pen: str = pen_name()
    position: tuple[float, float, float] = quantity("length", (0.45, 0.05, 0.40))
    rpy: tuple[float, float, float] = quantity("angle", _INSPECT_RPY)
    radius: float = quantity("length", 0.015)  # points within this distance of the assumed axis count
    min_points: int = 150


@register_skill("ShowToCamera", params=ShowToCameraParams)
class ShowToCamera(Skill):
    """Move the held pen to an inspection pose under the camera, capture a cloud and count
    the points around the pen's *assumed* axis (no pose estimation).

    Writes ``/inspections[pen]`` = {"points", "sim_time"}. FAILURE when the robot does not
    hold ``pen``, the pose is unreachable, or fewer than ``min_points`` points are seen.
    """

    def __init__(self, name: str, params: ShowToCameraParams) -> None:
        super().__init__(name, params)
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(keys.INSPECTIONS, access=py_trees.common.Access.WRITE)

    def run(self) -> SkillRun:
        ctx, prm = self.ctx, self.params
        att = ctx.belief.attachment
        if att is None or att.pen != prm.pen:
            raise ExecutionError(f"cannot show '{prm.pen}' to the camera: it is not in the hand")
        T = Pose(prm.position, Rotation.from_euler("xyz", prm.rpy).as_quat())
        q0 = ctx.robot.joint_positions()
        q1 = ik_checked(ctx, T, q0, "inspection pose")
        plan = joint_motion(ctx, q0, q1)
        self.feedback_message = "moving to the inspection pose"
        yield from follow(ctx, plan.trajectory, "move to inspection")
        yield from hold(ctx, 0.2)
        ctx.belief.set_q(q1)
        cloud = ctx.camera.capture()
        yield
        T_world_pen = ctx.belief.panda.tcp_pose() @ att.T_tcp_pen
        spec = ctx.belief.pen_specs[prm.pen]
        local = T_world_pen.inverse().apply(cloud.points)
        radial = np.linalg.norm(local[:, :2], axis=1)
        near = (radial < prm.radius) & (local[:, 2] > -0.01) & (local[:, 2] < spec.length + 0.01)
        n = int(np.count_nonzero(near))
        set_entry(self.bb, keys.INSPECTIONS, prm.pen, {"points": n, "sim_time": ctx.robot.sim_time})
        ctx.log_event("inspection", pen=prm.pen, points=n)
        if n < prm.min_points:
            raise PerceptionError(f"pen '{prm.pen}' not visible: {n} points within "
                                  f"{prm.radius * 1e3:.0f} mm of its assumed axis (need {prm.min_points})")
        self.feedback_message = f"'{prm.pen}' seen: {n} points"
