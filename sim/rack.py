"""The pen rack: a static row of square sleeves with a seat that centres each pen's tip.

Rack frame: origin on the table at the rack's centre, z up, slots along +x.
Every function takes an explicit pybullet client id. Lengths in m.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pybullet as p
from scipy.spatial.transform import Rotation

from drawbot.config.scene import PenSpec, RackSpec
from drawbot.errors import ConfigError
from drawbot.geometry.pose import Pose
from drawbot.pen_model import HULL_MARGIN_M

RACK_COLOUR = (0.35, 0.35, 0.38, 1.0)
#: Bullet's collision margin for boxes and convex hulls created by pybullet [m] (the one the
#: pen model's hulls are shrunk by).
COLLISION_MARGIN = HULL_MARGIN_M
#: The seat hole's half-width as a fraction of the way from the apex flat to the tip base radius.
SEAT_FRACTION = 0.9
#: Rack (lateral, spinning [m], rolling [m]) friction: a grippy seat. A pen balanced on its
#: tip is only marginally stable in Bullet (contact slop exceeds the seat's 0.1 mm energy
#: barrier); rolling friction slows its creep toward a wall, sleeping (sim.bodies.spawn_pen)
#: stops it. Awake for 20 s without sleeping a pen creeps to 2.3°.
RACK_FRICTION = (1.0, 0.005, 0.01)
#: Yaw [rad] of a pen's frame in the rack frame: the clip faces the rack's -y, away from
#: the robot with the default rack yaw, and not along the row where the fingers close.
DEFAULT_PEN_YAW = -0.5 * np.pi
#: Free space [m] between a seated pen's apex and the rack's base plate.
SEAT_CLEARANCE = 0.002


def yaw_pose(x: float, y: float, z: float, yaw: float) -> Pose:
    """A pose at (x, y, z) [m] turned by ``yaw`` [rad] about z."""
    return Pose((x, y, z), Rotation.from_euler("z", yaw).as_quat())


@dataclass(frozen=True, eq=False)
class Rack:
    """A pen rack: ``slot_poses[i]`` is T_world_pen of a pen standing tip-down in slot i.

    Each sleeve has a seat block at its bottom whose top, ``seat_top`` above the
    table, has a square hole of half-width ``seat_half_width``: the pen's tip
    cone rests on the hole's four edges, which centres it and keeps it upright.
    The pen's axis is vertical, its apex :func:`seat_depth` below the seat top,
    its +x (the clip) along the rack's +x turned by ``pen_yaw``.
    :meth:`slot_pose` gives the pose for another pen geometry.
    """

    body_id: int
    slot_poses: tuple[Pose, ...]
    T_world_rack: Pose
    spec: RackSpec
    seat_half_width: float
    seat_top: float
    pen_yaw: float

    def slot_pose(self, i: int, pen: PenSpec) -> Pose:
        """T_world_pen of ``pen`` resting in slot ``i``."""
        n = len(self.slot_poses)
        if not 0 <= i < n:
            raise IndexError(f"slot {i} out of range: the rack has {n} slots")
        return _slot_pose(self.T_world_rack, self.spec, n, i, pen, self.seat_half_width,
                          self.seat_top, self.pen_yaw)


def _slot_pose(T_world_rack: Pose, spec: RackSpec, n_slots: int, i: int, pen: PenSpec,
               seat_half_width: float, seat_top: float, pen_yaw: float) -> Pose:
    x = (i - 0.5 * (n_slots - 1)) * spec.slot_spacing
    z = seat_top - seat_depth(pen, seat_half_width)
    return T_world_rack @ yaw_pose(x, 0.0, z, pen_yaw)


def seat_depth(pen: PenSpec, seat_half_width: float, margin: float = COLLISION_MARGIN) -> float:
    """Depth [m] of the apex below the seat top when the tip rests in a square seat hole.

    The tip cone touches the four hole edges at ``seat_half_width`` from the
    axis. Bullet rounds box edges with a ``margin`` fillet and the tip hull is
    shrunk radially by the margin (see :func:`drawbot.pen_model.pen_parts`);
    both shift the contact, which this accounts for.
    """
    tan_a = (pen.tip_base_radius - pen.tip_apex_radius) / pen.tip_length
    a = np.arctan(tan_a)
    hull_offset = margin * (1.0 - np.cos(a))  # hull + margin lies this far outside the cone
    reach = seat_half_width + margin - pen.tip_apex_radius
    reach -= (margin * (1.0 - np.sin(a)) + hull_offset) / np.cos(a)
    return float(reach / tan_a)


Box = tuple[tuple[float, float, float], tuple[float, float, float]]


def _plate_box(spec: RackSpec, n_slots: int) -> Box:
    hx, hy = spec.plate_half_extents(n_slots)
    return (hx, hy, 0.5 * spec.base_thickness), (0.0, 0.0, 0.5 * spec.base_thickness)


def _sleeve_boxes(spec: RackSpec, seat: float, seat_top: float) -> list[Box]:
    """(half extents, centre) of one sleeve's walls and seat block, in the slot frame.

    The walls rise ``spec.depth`` above the seat top; the seat block fills the
    sleeve from the plate to ``seat_top`` around a square hole of half-width ``seat``.
    """
    outer = spec.slot_inner + 2 * spec.wall
    z0 = spec.base_thickness
    hz_wall = 0.5 * (seat_top + spec.depth - z0)
    off = 0.5 * (spec.slot_inner + spec.wall)
    along_y = (0.5 * spec.wall, 0.5 * outer, hz_wall)
    along_x = (0.5 * spec.slot_inner, 0.5 * spec.wall, hz_wall)
    zc = z0 + hz_wall
    boxes: list[Box] = [(along_y, (-off, 0.0, zc)), (along_y, (off, 0.0, zc)),
                        (along_x, (0.0, -off, zc)), (along_x, (0.0, off, zc))]
    half_in = 0.5 * spec.slot_inner
    hz_seat, zc_seat = 0.5 * (seat_top - z0), 0.5 * (seat_top + z0)
    band = 0.5 * (half_in - seat)
    for sgn in (-1.0, 1.0):
        boxes.append(((band, half_in, hz_seat), (sgn * (seat + band), 0.0, zc_seat)))
        boxes.append(((seat, band, hz_seat), (0.0, sgn * (seat + band), zc_seat)))
    return boxes


def rack_boxes(rack: Rack, n_slots: int) -> list[Box]:
    """The plate and every sleeve of ``rack`` (of ``n_slots``) as (half extents, centre) boxes, rack frame."""
    spec = rack.spec
    boxes = [_plate_box(spec, n_slots)]
    for x in (np.arange(n_slots) - 0.5 * (n_slots - 1)) * spec.slot_spacing:
        boxes += [(h, (c[0] + float(x), c[1], c[2])) for h, c in _sleeve_boxes(spec, rack.seat_half_width, rack.seat_top)]
    return boxes


def _box_compound(client: int, boxes: list[Box]) -> tuple[int, int]:
    """Collision and visual shape ids of a compound of boxes."""
    n = len(boxes)
    half = [list(h) for h, _ in boxes]
    pos = [list(c) for _, c in boxes]
    col = p.createCollisionShapeArray([p.GEOM_BOX] * n, halfExtents=half,
                                      collisionFramePositions=pos, physicsClientId=client)
    # createVisualShapeArray crashes unless every per-shape list is given.
    vis = p.createVisualShapeArray([p.GEOM_BOX] * n, radii=[0.0] * n, halfExtents=half,
                                   lengths=[0.0] * n, fileNames=[""] * n,
                                   meshScales=[[1.0, 1.0, 1.0]] * n, planeNormals=[[0, 0, 1]] * n,
                                   visualFramePositions=pos,
                                   visualFrameOrientations=[[0, 0, 0, 1]] * n,
                                   physicsClientId=client)
    return col, vis


def spawn_rack(client: int, spec: RackSpec, n_slots: int, pens: Sequence[PenSpec] = (),
               pen_yaw: float = DEFAULT_PEN_YAW) -> Rack:
    """A static rack of ``n_slots`` square sleeves along its x, centred on ``spec.position``.

    A base plate lies on the table; each sleeve is four walls of thickness
    ``spec.wall`` around a ``spec.slot_inner`` square, with a seat block at its
    bottom and ``spec.depth`` of pocket above the seat. The seat hole is sized
    for ``pens[0]`` (default :class:`PenSpec`); ``slot_poses[i]`` is for
    ``pens[i]`` (the default pen past the end). ``pen_yaw`` [rad] turns the
    pens' frames about z in the rack frame (default: clips toward the rack's -y).
    The body is the plate (base) with one fixed link per sleeve: pybullet caps
    a compound shape at 16 children.
    """
    if n_slots < 1:
        raise ConfigError(f"rack needs at least one slot, got {n_slots}")
    if spec.slot_spacing < spec.slot_inner + 2 * spec.wall:
        raise ConfigError(f"rack slot_spacing {spec.slot_spacing} m is smaller than a sleeve "
                          f"({spec.slot_inner + 2 * spec.wall} m)")
    pen0 = pens[0] if pens else PenSpec(name="default")
    seat = pen0.tip_apex_radius + SEAT_FRACTION * (pen0.tip_base_radius - pen0.tip_apex_radius)
    depths = [seat_depth(pen, seat) for pen in list(pens) or [pen0]]
    if min(depths) <= 0 or 2 * seat >= spec.slot_inner:
        raise ConfigError(f"rack seat of half-width {seat:.4f} m does not fit the pens' tips "
                          f"or the {spec.slot_inner} m sleeve")
    seat_top = spec.base_thickness + max(depths) + SEAT_CLEARANCE
    xs = (np.arange(n_slots) - 0.5 * (n_slots - 1)) * spec.slot_spacing
    plate_col, plate_vis = _box_compound(client, [_plate_box(spec, n_slots)])
    sleeve_col, sleeve_vis = _box_compound(client, _sleeve_boxes(spec, seat, seat_top))
    T_world_rack = yaw_pose(spec.position[0], spec.position[1], 0.0, spec.yaw)
    body = p.createMultiBody(
        0.0, plate_col, plate_vis, *T_world_rack.as_tuple(),
        linkMasses=[0.0] * n_slots,
        linkCollisionShapeIndices=[sleeve_col] * n_slots,
        linkVisualShapeIndices=[sleeve_vis] * n_slots,
        linkPositions=[[float(x), 0.0, 0.0] for x in xs],
        linkOrientations=[[0.0, 0.0, 0.0, 1.0]] * n_slots,
        linkInertialFramePositions=[[0.0, 0.0, 0.0]] * n_slots,
        linkInertialFrameOrientations=[[0.0, 0.0, 0.0, 1.0]] * n_slots,
        linkParentIndices=[0] * n_slots,
        linkJointTypes=[p.JOINT_FIXED] * n_slots,
        linkJointAxis=[[0.0, 0.0, 1.0]] * n_slots,
        physicsClientId=client)
    for link in range(-1, n_slots):
        p.changeVisualShape(body, link, rgbaColor=list(RACK_COLOUR), physicsClientId=client)
        p.changeDynamics(body, link, lateralFriction=RACK_FRICTION[0],
                         spinningFriction=RACK_FRICTION[1], rollingFriction=RACK_FRICTION[2],
                         physicsClientId=client)
    poses = tuple(_slot_pose(T_world_rack, spec, n_slots, i, pens[i] if i < len(pens) else pen0,
                             seat, seat_top, pen_yaw) for i in range(n_slots))
    return Rack(body_id=body, slot_poses=poses, T_world_rack=T_world_rack, spec=spec,
                seat_half_width=seat, seat_top=seat_top, pen_yaw=pen_yaw)
