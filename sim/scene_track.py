"""The plant as a recording sees it: its bodies' geometry once, their poses over time.

:func:`scene_geometry` reads what is drawn (the Panda's URDF visuals, the pens' and the
target's meshes, the rack's and the table's boxes, the camera); :class:`PoseSampler` reads
the robot's link frames, the gripper opening, the TCP, the pens' and the target's true poses
(ground truth: only a recording and the evaluator read them), and says whether anything moved.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pybullet as p
import pybullet_data

from drawbot.recording.content import CameraModel, MeshPart, SceneGeometry, pose7
from drawbot.recording.urdf import urdf_visuals
from sim import bodies
from sim.panda import FINGER_JOINTS, PANDA_URDF, TCP_LINK
from sim.plant import Plant
from sim.rack import RACK_COLOUR, rack_boxes

#: A sample is kept when a coordinate moved more than this since the last kept one [m or quaternion units].
MOVED = 1e-6
#: The table drawn as one slab under z = 0 [m] (half sizes, centre).
TABLE_THICKNESS_M = 0.02


def panda_urdf() -> Path:
    return Path(pybullet_data.getDataPath()) / PANDA_URDF


def scene_geometry(plant: Plant) -> SceneGeometry:
    """What a recording draws of ``plant``, read once at the start of a run."""
    from drawbot.pen_model import pen_mesh

    pens = {name: MeshPart(pen_mesh(spec).vertices.astype(np.float32), pen_mesh(spec).faces.astype(np.uint32),
                           tuple(spec.colour)) for name, spec in plant.pen_specs.items()}
    target = plant.target.mesh
    half = (0.5 * bodies.TABLE_SIZE[0], 0.5 * bodies.TABLE_SIZE[1], 0.5 * TABLE_THICKNESS_M)
    cam = plant.camera
    k = cam.intrinsics
    return SceneGeometry(
        robot=urdf_visuals(panda_urdf()), pens=pens,
        pen_lengths={name: float(spec.length) for name, spec in plant.pen_specs.items()},
        target=MeshPart(target.vertices.astype(np.float32), target.faces.astype(np.uint32),
                        tuple(plant.scene.target.colour)),
        rack_boxes=np.array(rack_boxes(plant.rack, len(plant.scene.pens)), dtype=float), rack_colour=tuple(RACK_COLOUR),
        T_world_rack=pose7(plant.rack.T_world_rack.position, plant.rack.T_world_rack.quaternion),
        table_box=np.array([half, (bodies.TABLE_CENTRE_X, 0.0, -half[2])]),
        camera=CameraModel(pose7(cam.T_world_camera.position, cam.T_world_camera.quaternion),
                           k.fx, k.fy, k.cx, k.cy, k.width, k.height))


class PoseSampler:
    """Samples the plant's poses; :meth:`sample` returns None when nothing moved since the last.

    Plain floats and PyBullet's own transform products throughout: a sample costs about
    0.1 ms (with Pose objects for the pens it took 0.57 ms, 2 s of a multi_pen run)."""

    def __init__(self, plant: Plant) -> None:
        self.plant = plant
        c, body = plant.client, plant.panda.body
        names = {p.getJointInfo(body, j, physicsClientId=c)[12].decode(): j
                 for j in range(p.getNumJoints(body, physicsClientId=c))}
        base = p.getBodyInfo(body, physicsClientId=c)[0].decode()
        drawn = [v.link for v in urdf_visuals(panda_urdf())]
        self.link_names = [n for n in dict.fromkeys(drawn) if n == base or n in names]
        self._has_base = base in self.link_names
        self._links = [names[n] for n in self.link_names if n != base]
        local = p.getDynamicsInfo(body, -1, physicsClientId=c)[3:5]  # base inertial frame in the link frame
        self._T_inertial_link = p.invertTransform(local[0], local[1])
        self.pen_names = list(plant.pens)
        # T_com_pen of each pen body (its base frame is its centre of mass, see bodies.pen_pose)
        T_com_pen = [bodies.pen_inertial_frame(plant.pen_specs[n])[0].inverse() for n in self.pen_names]
        self._pen_frames = [(plant.pens[n], T.position.tolist(), T.quaternion.tolist())
                            for n, T in zip(self.pen_names, T_com_pen, strict=True)]
        self._target_pose: object = None
        self._target: list[float] = []
        self._last: list[float] | None = None

    def sample(self) -> tuple[list[list[float]], float, list[float], list[list[float]], list[float]] | None:
        """(link frames (L, 7), gripper opening [m], TCP (7,), pens (P, 7), target (7,)) or None."""
        plant = self.plant
        c, body = plant.client, plant.panda.body
        states = p.getLinkStates(body, [*self._links, TCP_LINK], computeForwardKinematics=True,
                                 physicsClientId=c)
        links = [[*s[4], *s[5]] for s in states[:-1]]
        if self._has_base:
            pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=c)
            base_pos, base_orn = p.multiplyTransforms(pos, orn, *self._T_inertial_link)
            links.insert(0, [*base_pos, *base_orn])
        tcp = [*states[-1][4], *states[-1][5]]
        gripper = sum(s[0] for s in p.getJointStates(body, FINGER_JOINTS, physicsClientId=c))
        pens = []
        for pen_body, T_pos, T_orn in self._pen_frames:
            pos, orn = p.getBasePositionAndOrientation(pen_body, physicsClientId=c)
            pen_pos, pen_orn = p.multiplyTransforms(pos, orn, T_pos, T_orn)
            pens.append([*pen_pos, *pen_orn])
        if plant.T_world_target is not self._target_pose:
            self._target_pose = T = plant.T_world_target
            self._target = [*T.position.tolist(), *T.quaternion.tolist()]
        flat = [x for row in links for x in row] + [gripper] + [x for row in pens for x in row] + self._target
        last = self._last
        if last is not None and max(abs(a - b) for a, b in zip(flat, last, strict=True)) <= MOVED:
            return None
        self._last = flat
        return links, gripper, tcp, pens, list(self._target)
