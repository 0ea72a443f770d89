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
    """Samples the plant's poses; :meth:`sample` returns None when nothing moved since the last."""

    def __init__(self, plant: Plant) -> None:
        self.plant = plant
        c, body = plant.client, plant.panda.body
        names = {p.getJointInfo(body, j, physicsClientId=c)[12].decode(): j
                 for j in range(p.getNumJoints(body, physicsClientId=c))}
        base = p.getBodyInfo(body, physicsClientId=c)[0].decode()
        drawn = [v.link for v in urdf_visuals(panda_urdf())]
        self.link_names = [n for n in dict.fromkeys(drawn) if n == base or n in names]
        self._base = base
        self._links = [names[n] for n in self.link_names if n != base]
        local = p.getDynamicsInfo(body, -1, physicsClientId=c)[3:5]  # base inertial frame in the link frame
        self._T_inertial_link = p.invertTransform(local[0], local[1])
        self.pen_names = list(plant.pens)
        self._last: np.ndarray | None = None

    def sample(self) -> tuple[np.ndarray, float, np.ndarray, np.ndarray, np.ndarray] | None:
        """(link frames (L, 7), gripper opening [m], TCP (7,), pens (P, 7), target (7,)) or None."""
        plant = self.plant
        c, body = plant.client, plant.panda.body
        states = p.getLinkStates(body, [*self._links, TCP_LINK], computeForwardKinematics=True,
                                 physicsClientId=c)
        rows = {self.link_names[i + (1 if self._base in self.link_names else 0)]: pose7(s[4], s[5])
                for i, s in enumerate(states[:-1])}
        if self._base in self.link_names:
            pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=c)
            rows[self._base] = pose7(*p.multiplyTransforms(pos, orn, *self._T_inertial_link))
        links = np.array([rows[n] for n in self.link_names])
        tcp = pose7(states[-1][4], states[-1][5])
        fingers = p.getJointStates(body, list(FINGER_JOINTS), physicsClientId=c)
        gripper = float(sum(s[0] for s in fingers))
        pens = np.array([_pose7(plant.true_pen_pose(name)) for name in self.pen_names]).reshape(-1, 7)
        target = _pose7(plant.T_world_target)
        flat = np.concatenate([links.ravel(), [gripper], pens.ravel(), target])
        if self._last is not None and np.max(np.abs(flat - self._last)) <= MOVED:
            return None
        self._last = flat
        return links, gripper, tcp, pens, target


def _pose7(T: object) -> np.ndarray:
    return pose7(T.position, T.quaternion)  # type: ignore[attr-defined]
