"""Detecting the pens standing in a known rack.

Priors: the rack's pose and slots are known, the pens stand tip-down in them.
The pen area is the rack's footprint above its sleeves (only what sticks out
is visible); its DBSCAN clusters are assigned to slots, named by colour when
the pens' colours differ (else by slot), and registered with the slot pose as
the prior and the seat pinning the apex. Every failure names the pen and the
slot: missing, occluded, touching a neighbour, or not trustworthy.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Protocol

import numpy as np
import numpy.typing as npt

from drawbot.config.scene import PenSpec, RackSpec
from drawbot.geometry.pose import Pose
from drawbot.perception.cloud import PointCloud
from drawbot.perception.pens import RegistrationConfig, register_pen
from drawbot.perception.register import PositionPrior, Registration
from drawbot.perception.segment import Plane, Segment, clusters
from drawbot.perception.templates import TemplateMode

log = logging.getLogger(__name__)

#: The pen area starts this far above the sleeves' top and ends this far above the pens [m].
ABOVE_RACK_M = 0.003
ABOVE_PENS_M = 0.015
#: Seated-apex prior: 1-sigma [m], and the gate beyond which a pen counts as not seated.
SEAT_SIGMA_M = 0.0003
SEAT_GATE_M = 0.003


@dataclass(frozen=True, eq=False)
class RackLayout:
    """What perception knows about the rack: its pose, footprint, sleeve top, slots, pens.

    ``slots[i]`` is T_world_pen of ``pens[i]`` seated in slot i (world frame,
    [m]); ``half_extents_m`` is the footprint (x, y) in the rack frame;
    ``top_z_m`` the sleeves' top above the table.
    """

    T_world_rack: Pose
    half_extents_m: tuple[float, float]
    top_z_m: float
    slot_spacing_m: float
    slots: tuple[Pose, ...]
    pens: tuple[PenSpec, ...]

    def in_footprint(self, points: npt.ArrayLike, margin_m: float = 0.0) -> np.ndarray:
        local = self.T_world_rack.inverse().apply(np.asarray(points, dtype=float))
        hx, hy = self.half_extents_m
        return (np.abs(local[:, 0]) <= hx + margin_m) & (np.abs(local[:, 1]) <= hy + margin_m)

    @property
    def pens_top_z_m(self) -> float:
        """Height [m] of the highest seated pen's top."""
        return max(float(T.apply([0.0, 0.0, p.length])[2]) for T, p in zip(self.slots, self.pens, strict=True))

    def slot_of(self, pen: str) -> int:
        names = [p.name for p in self.pens]
        return names.index(pen)


class KnownRack(Protocol):
    """A rack whose placement is known (the belief's, :class:`sim.rack.Rack`): its spec,
    T_world_rack, ``slot_poses[i]`` = T_world_pen of the rack's own pen model seated in slot
    i, and ``seat_top`` [m], the height of the seats above the table."""

    @property
    def spec(self) -> RackSpec: ...

    @property
    def T_world_rack(self) -> Pose: ...

    @property
    def slot_poses(self) -> tuple[Pose, ...]: ...

    @property
    def seat_top(self) -> float: ...


def rack_layout(rack: KnownRack, pens: Sequence[PenSpec]) -> RackLayout:
    """What perception may know about ``rack`` holding ``pens`` (one per slot, in order):
    the plate's footprint, the sleeves' top and the slot poses."""
    spec = rack.spec
    return RackLayout(
        rack.T_world_rack,
        spec.plate_half_extents(len(rack.slot_poses)),
        rack.seat_top + spec.depth,
        spec.slot_spacing,
        tuple(rack.slot_poses[: len(pens)]),
        tuple(pens),
    )


@dataclass(frozen=True, eq=False)
class PenDetection:
    """One pen found in the rack: pose, slot, measured colour, registration quality."""

    pen: str
    slot: int
    T_world_pen: Pose
    colour: tuple[float, float, float]
    registration: Registration
    seated: bool
    time_s: float

    @property
    def fitness(self) -> float:
        return self.registration.score


@dataclass(frozen=True, eq=False)
class RackDetection:
    """Pens found (by name) and, for every pen not found, the reason."""

    pens: dict[str, PenDetection]
    failures: dict[str, str] = field(default_factory=dict)


#: A seated pen's registration: the coarse ICP from the slot's roll, then 16 turns scored on the
#: coarse subsample; RANSAC only when that fits poorly (cost above 0.15; seated pens cost
#: 0.05-0.10); the fine ICP on 1500 scene points polished on all of them, from the 2 best; the
#: roll profile on 1000 points. Measured against the full search (every roll from RANSAC and
#: 12 turns, fine from 3 on all points) on 100 rack pens: the same success and apex p95,
#: a third of the CPU.
RACK_REGISTRATION = RegistrationConfig(
    roll_scan=16,
    global_above_cost=0.15,
    keep_best=2,
    prune_to=3,
    fine_points=1500,
    polish_iterations=4,
    roll_points=1000,
)


def rack_registration(template: TemplateMode, seed: int) -> RegistrationConfig:
    """:data:`RACK_REGISTRATION` with the run's ``template`` mode and ``seed``."""
    return replace(RACK_REGISTRATION, template=template, seed=seed)


@dataclass(frozen=True)
class RackDetectConfig:
    registration: RegistrationConfig = RACK_REGISTRATION
    min_points: int = 80
    min_score: float = 0.6
    max_rmse_m: float = 0.0012
    colour_margin: float = 0.15


def _distinct_colours(pens: tuple[PenSpec, ...], margin: float) -> bool:
    rgb = np.array([p.colour[:3] for p in pens])
    d = np.linalg.norm(rgb[:, None] - rgb[None], axis=2) + np.eye(len(pens)) * 1e9
    return bool(d.min() > 2 * margin) if len(pens) > 1 else True


def nearest_colour(rgb: npt.ArrayLike, pens: tuple[PenSpec, ...]) -> tuple[str, float]:
    """The pen whose nominal colour is nearest the measured mean ``rgb`` (3,), and the distance."""
    c = np.asarray(rgb, dtype=float)
    d = [float(np.linalg.norm(c - np.asarray(p.colour[:3]))) for p in pens]
    i = int(np.argmin(d))
    return pens[i].name, d[i]


def _occluder(
    cloud: PointCloud, eye: np.ndarray, target: np.ndarray, radius_m: float = 0.01
) -> float | None:
    """Distance [m] from ``target`` toward the eye of the nearest cloud point on that ray, if any."""
    ray = eye - target
    length = float(np.linalg.norm(ray))
    u = ray / length
    rel = cloud.points - target
    along = rel @ u
    off = np.linalg.norm(rel - along[:, None] * u, axis=1)
    hit = (along > 0.02) & (along < length - 0.05) & (off < radius_m)
    return float(along[hit].min()) if hit.any() else None


def detect_rack_pens(
    cloud: PointCloud,
    plane: Plane,
    layout: RackLayout,
    wanted: tuple[str, ...] = (),
    config: RackDetectConfig = RackDetectConfig(),
) -> RackDetection:
    """Find and register the pens of ``layout`` (or only ``wanted``) in ``cloud`` (world frame).

    ``plane`` is the table. Returns every pen found and a reason for each pen
    not found; never guesses a pose.
    """
    eye = cloud.T_world_camera.position
    names = [p.name for p in layout.pens]
    wanted = wanted or tuple(names)
    h = plane.height(cloud.points)
    ceiling = layout.pens_top_z_m + ABOVE_PENS_M
    area = cloud.select(
        (h > layout.top_z_m + ABOVE_RACK_M) & (h < ceiling) & layout.in_footprint(cloud.points)
    )
    segs = clusters(area, min_size=10) if len(area) else []
    by_slot: dict[int, list[Segment]] = {}
    failures: dict[str, str] = {}
    slot_xy = np.array([s.position[:2] for s in layout.slots])
    cell = 0.5 * layout.slot_spacing_m
    for seg in segs:
        d = np.linalg.norm(seg.points[:, None, :2] - slot_xy[None], axis=2)
        owner = d.argmin(axis=1)
        near = d.min(axis=1) < cell
        counts = np.bincount(owner[near], minlength=len(layout.slots))
        share = counts / max(len(seg), 1)
        big = np.flatnonzero(share > 0.15)
        if len(big) > 1:
            pens = " and ".join(f"'{names[i]}'" for i in big)
            for i in big:
                failures[names[i]] = (
                    f"pens {pens} touch: one cluster of {len(seg)} points spans "
                    f"slots {', '.join(str(j) for j in big)}"
                )
            continue
        if len(big) == 1:
            by_slot.setdefault(int(big[0]), []).append(seg)
    by_colour = _distinct_colours(layout.pens, config.colour_margin)
    found: dict[str, PenDetection | None] = {}
    for slot, spec in enumerate(layout.pens):
        segs_here = by_slot.get(slot, [])
        pts = np.concatenate([s.points for s in segs_here]) if segs_here else np.zeros((0, 3))
        cols = np.concatenate([s.colours for s in segs_here]) if segs_here else np.zeros((0, 3))
        if spec.name in failures and not segs_here:  # already explained (touching)
            continue
        if len(pts) < config.min_points:
            top = layout.slots[slot].apply([0.0, 0.0, spec.length])
            occ = _occluder(cloud, eye, top)
            why = (
                f"occluded: something {occ * 1e3:.0f} mm above its top on the camera ray"
                if occ
                else "missing"
            )
            failures.setdefault(
                spec.name,
                f"pen '{spec.name}' in slot {slot}: {why} "
                f"({len(pts)} points above the rack, need {config.min_points})",
            )
            continue
        name = spec.name
        if by_colour:
            name, _ = nearest_colour(cols.mean(axis=0), layout.pens)
            if name != spec.name:
                log.info("slot %d holds '%s', not '%s'", slot, name, spec.name)
        if name not in wanted:
            continue
        if name in found:
            first = found[name]
            where = f"slots {first.slot} and {slot}" if first is not None else f"slot {slot} too"
            failures[name] = f"pen '{name}': seen in {where}"
            continue
        found[name] = _register_in_slot(name, slot, pts, cols, layout, config, eye, failures)
    detections: dict[str, PenDetection] = {
        k: v for k, v in found.items() if v is not None and k not in failures
    }
    for name in wanted:
        if name not in detections and name not in failures:
            failures[name] = f"pen '{name}': not found in the rack"
    return RackDetection(detections, {k: v for k, v in failures.items() if k in wanted})


def _register_in_slot(
    name: str,
    slot: int,
    pts: np.ndarray,
    cols: np.ndarray,
    layout: RackLayout,
    config: RackDetectConfig,
    eye: np.ndarray,
    failures: dict[str, str],
) -> PenDetection | None:
    t0 = time.perf_counter()
    spec = next(p for p in layout.pens if p.name == name)
    T_slot = layout.slots[slot]
    top = layout.top_z_m + ABOVE_RACK_M
    prior = PositionPrior(tuple(T_slot.position), (SEAT_SIGMA_M,) * 3)

    def visible(pw: np.ndarray) -> np.ndarray:
        return pw[:, 2] > top

    reg = register_pen(
        pts, spec, eye, T_slot, config.registration, prior, visible, f"pen '{name}' in slot {slot}"
    )
    seated = reg.T_world_obj.distance_to(T_slot) < SEAT_GATE_M
    if not seated:
        reg = register_pen(
            pts,
            spec,
            eye,
            T_slot,
            config.registration,
            None,
            visible,
            f"pen '{name}' in slot {slot}",
        )
    if reg.score < config.min_score or reg.rmse_m > config.max_rmse_m:
        failures[name] = (
            f"pen '{name}' in slot {slot}: registration not trustworthy (score "
            f"{reg.score:.2f}, need {config.min_score}; rmse {reg.rmse_m * 1e3:.2f} mm)"
        )
        return None
    c = cols.mean(axis=0)
    return PenDetection(
        name,
        slot,
        reg.T_world_obj,
        (float(c[0]), float(c[1]), float(c[2])),
        reg,
        seated,
        time.perf_counter() - t0,
    )


#: A re-scanned pen stands in its slot while its axis is within this angle [rad] of the slot's
#: and its tip within this distance [m] of the seat; further, it was knocked out (or over).
IN_SLOT_TILT_RAD = float(np.radians(10.0))
IN_SLOT_SEAT_M = 0.010


def out_of_slot(det: PenDetection, layout: RackLayout) -> str | None:
    """Why the detected pen ``det`` does not stand upright in its own slot of ``layout`` (tilted
    past IN_SLOT_TILT_RAD, or its tip more than IN_SLOT_SEAT_M from the seat), None when it does."""
    T_slot = layout.slots[layout.slot_of(det.pen)]
    if det.slot != layout.slot_of(det.pen):
        return f"pen '{det.pen}' is in slot {det.slot}, not in its own slot {layout.slot_of(det.pen)}"
    axis, slot_axis = det.T_world_pen.R[:, 2], T_slot.R[:, 2]
    tilt = float(np.arccos(np.clip(axis @ slot_axis, -1.0, 1.0)))
    if tilt > IN_SLOT_TILT_RAD:
        return f"pen '{det.pen}' leans {np.degrees(tilt):.0f} deg out of slot {det.slot}"
    off = det.T_world_pen.distance_to(T_slot)
    if off > IN_SLOT_SEAT_M:
        return f"pen '{det.pen}' stands {off * 1e3:.0f} mm from its seat in slot {det.slot}"
    return None
