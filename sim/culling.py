"""Arm links far from a mesh target do not collide with it.

On a triangle-mesh target every arm link whose bounding box overlaps some
triangles' boxes runs a convex-against-triangle test for each of them, every
step, however far the link itself is: while drawing on the bunny, the hand 8 mm
from it cost 517 of the 774 µs of a plant step. :class:`TargetCulling` switches a
link's collision pair with the target off while the link certainly cannot touch
it before the next check, and on again otherwise; PyBullet applies no contact
force at a positive distance, so the physics is the same.

"Certainly" rests on two lower bounds of a link's distance to the target:

- spheres covering the link (the belief's broad-phase cover,
  :func:`sim.sphere_model.link_cover`) against a grid of distances to the target
  (:data:`GRID_STEP_M` cells, built once from points no farther than
  :data:`POINT_SPACING_M` from any point of the surface; both coarser for a target so large
  that the grid would exceed :data:`MAX_GRID_CELLS` cells or the points
  :data:`MAX_SURFACE_POINTS`);
- where the spheres cannot tell (nearer than :data:`EXACT_RANGE_M`), an exact
  gap from PyBullet's closest points, less how far any point of the link has
  moved since (its spheres' centres, and its turn times their radii).

A link is left off while that distance exceeds how far it can move before the
next check: ``v T + a T^2 / 2``, with v its speed bound (centre of mass plus spin
times reach) and a :data:`MAX_ACCEL`. Each link is checked again when it could
have closed its distance (between :data:`CULL_CHECK_STEPS` and
:data:`MAX_INTERVAL_STEPS` steps), so one exact query stands for many steps while
the hand moves slowly, as it does while drawing, and the links far away are
looked at every :data:`MAX_INTERVAL_STEPS` steps only (a check took 255 µs of
Python for all eleven links while the hand's four near ones needed one every
six steps).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import pybullet as p
import trimesh
from scipy.ndimage import distance_transform_edt
from scipy.spatial import cKDTree

from drawbot.geometry import Pose
from drawbot.pen_model import TriangleMesh
from sim.bodies import Target
from sim.panda import Panda
from sim.sphere_model import LINK_SPHERES, link_covers


class CulledWorld(Protocol):
    """What culling reads of the world it runs in (:class:`sim.plant.Plant`): its client, arm,
    target and the target's true pose, the step count and the step [s]."""

    client: int
    panda: Panda
    target: Target
    T_world_target: Pose
    steps: int
    dt: float

#: Plant steps between checks, at least and at most; the grid reaches this far [m] round the
#: target (farther counts as that far).
CULL_CHECK_STEPS = 2
MAX_INTERVAL_STEPS = 48
#: A check also takes the links due within this many steps after it.
CULL_BATCH_STEPS = 3
GRID_REACH_M = 0.3
#: The target's surface is sampled by the vertices of its mesh subdivided to edges this long [m];
#: every surface point lies within one edge of such a vertex.
POINT_SPACING_M = 0.005
#: Cell size [m] of the distance grid around the target.
GRID_STEP_M = 0.01
#: The grid and the surface points stay about this small: a larger target gets coarser cells and
#: points. A 1 m cube at 10 mm cells and 5 mm points (4.2 M cells, 786 k points) took 457 s to
#: build, at 16 mm and 23 mm 4.7 s; the trees' mesh targets (the bunny, the helmet: 0.44 M
#: cells, under 0.08 m^2, so a few thousand points by the estimate) keep 10 mm and 5 mm.
MAX_GRID_CELLS = 1_000_000
MAX_SURFACE_POINTS = 50_000
#: Grid values are exact distances to the surface points up to this far [m], lower bounds beyond
#: (:func:`point_distances`); a link farther than this is checked again within a few steps of
#: the longest wait anyway.
NEAR_EXACT_M = 0.1
#: Bound on the acceleration of any point of an arm link [m/s^2] (Franka's Cartesian limit for
#: the Panda's flange is 13 m/s^2), and the gap [m] kept in hand when a link is left off after
#: an exact check.
MAX_ACCEL = 13.0
EXACT_PAD_M = 0.002
#: An exact check finds links this far [m] or nearer; steps before a link found touching is
#: checked exactly again, and the longest one exact check stands for.
EXACT_RANGE_M = 0.02
EXACT_RETRY_STEPS = 8
EXACT_MAX_STEPS = 240


class TargetCulling:
    """Keeps the collision pairs (arm link, target) on only where the link may be near the target."""

    def __init__(self, plant: CulledWorld) -> None:
        c, arm = plant.client, plant.panda.body
        self.plant = plant
        self.links = [link for link in LINK_SPHERES if p.getCollisionShapeData(arm, link, physicsClientId=c)]
        covers = link_covers(c, arm, {link: LINK_SPHERES[link] for link in self.links})
        self._build_grid(GRID_REACH_M)
        # per link (row of ``links``): its spheres' centres (link frame), radii, and slack: a sphere
        # centre d from the nearest grid value is at least d - slack from the surface
        slack = self.point_spacing_m + 0.5 * math.sqrt(3.0) * self.grid_step_m
        self._local_of = [[tuple(v) for v in cv.centres.tolist()] for cv in covers]
        self._radii_of = [cv.radii.tolist() for cv in covers]
        self._slack_of = [(cv.radii + slack).tolist() for cv in covers]
        self.next_step = 0  # the plant step of the next update
        # reach of each link about its centre of mass (spheres in the URDF frame, COM offset there)
        self._reach_com = {}
        for link, cv in zip(self.links, covers, strict=True):
            com = np.asarray(p.getDynamicsInfo(arm, link, physicsClientId=c)[3])
            self._reach_com[link] = float(np.max(np.linalg.norm(cv.centres - com, axis=1) + cv.radii))
        self._T_target: Pose | None = None
        self._ow: tuple[float, ...] = ()  # the world-to-object transform: 3x3 row-major, then the offset
        self.enabled = dict.fromkeys(self.links, True)
        self._due = [0] * len(self.links)  # the plant step of each link's next check
        # Each near link's last exact check: its gap less the pad [m], its spheres' centres and its
        # orientation then, and the step after which it is checked again even if it has not moved.
        self._gap: dict[int, float] = {}
        self._ref_world: dict[int, list[tuple[float, float, float]]] = {}
        self._ref_quat: dict[int, tuple[float, ...]] = {}
        self._expires: dict[int, int] = {}
        self.exact_checks = 0

    def _build_grid(self, reach: float) -> None:
        """The target's :func:`distance_grid`, unpacked into plain floats for the lookups."""
        grid = distance_grid(self.plant.target.mesh, reach)
        self.grid_step_m, self.point_spacing_m = grid.step_m, grid.spacing_m
        self._grid_flat = grid.values.ravel().tolist()  # C order: x, then y, then z
        self._grid_lo = tuple(grid.lo_m.tolist())
        self._grid_max = tuple((np.asarray(grid.values.shape) - 1).tolist())
        self._grid_inv = 1.0 / grid.step_m

    def _distances(self, points_obj: np.ndarray) -> np.ndarray:
        """:meth:`_grid_lookup` of each of (N, 3) points in the object frame."""
        return np.array([self._grid_lookup(x, y, z) for x, y, z in np.asarray(points_obj, dtype=float).tolist()])

    def _grid_lookup(self, ox: float, oy: float, oz: float) -> float:
        """Distance [m] to the target's surface points at the cell centre nearest an object-frame
        point (off the grid: a border cell's, GRID_REACH_M)."""
        (lx, ly, lz), (mx, my, mz), inv = self._grid_lo, self._grid_max, self._grid_inv
        ix = min(mx, max(0, round((ox - lx) * inv)))
        iy = min(my, max(0, round((oy - ly) * inv)))
        iz = min(mz, max(0, round((oz - lz) * inv)))
        return self._grid_flat[(ix * (my + 1) + iy) * (mz + 1) + iz]

    def update(self) -> None:
        """Every link afresh (at the start, and after the arm was set somewhere)."""
        self._update(list(range(len(self.links))))

    def update_due(self) -> None:
        """The links whose check is due, with those due within the next CULL_BATCH_STEPS (one
        query for all of them costs less than one each)."""
        soon = self.plant.steps + CULL_BATCH_STEPS
        self._update([i for i, due in enumerate(self._due) if due <= soon])

    def _update(self, rows: list[int]) -> None:
        """Switch the pairs of links ``rows`` (indices into ``links``) on or off for where the arm
        is now, and schedule each one's next check. Plain floats: a few links of two to four
        spheres each, where numpy's per-call overhead was four fifths of the time."""
        plant = self.plant
        c, arm, target, step = plant.client, plant.panda.body, plant.target.body_id, plant.steps
        links = [self.links[i] for i in rows]
        child = [link for link in links if link >= 0]
        states = list(p.getLinkStates(arm, child, computeLinkVelocity=True, computeForwardKinematics=True,
                                      physicsClientId=c)) if child else []
        if links[0] == -1:
            base = p.getBasePositionAndOrientation(arm, physicsClientId=c)
            states.insert(0, (None, None, None, None, base[0], base[1]))
        if self._T_target is not plant.T_world_target:  # the target moved (a fault): invert once
            self._T_target = plant.T_world_target
            inv = self._T_target.inverse()
            self._ow = (*inv.R.ravel().tolist(), *inv.position.tolist())
        dt = plant.dt
        t_min = CULL_CHECK_STEPS * dt
        for i, link, state in zip(rows, links, states, strict=True):
            (px, py, pz), quat = state[4], state[5]
            r = p.getMatrixFromQuaternion(quat)  # row-major 3x3
            world = [(r[0] * x + r[1] * y + r[2] * z + px, r[3] * x + r[4] * y + r[5] * z + py,
                      r[6] * x + r[7] * y + r[8] * z + pz) for x, y, z in self._local_of[i]]
            speed = point_speed(state, self._reach_com[link]) if link >= 0 else 0.0
            gap = self._gap.get(link)
            if gap is not None and step < self._expires[link]:  # the last exact gap, less the motion since
                turn = turn_angle(self._ref_quat[link], quat)
                gap -= max(math.dist(w, w0) + turn * rad
                           for w, w0, rad in zip(world, self._ref_world[link], self._radii_of[i], strict=True))
            else:
                gap = None
            if gap is not None and gap > travel(speed, t_min):
                clear = gap  # enough to stay off: the spheres need not be looked up
            else:
                clear = min(self._grid_distance(x, y, z) - k
                            for (x, y, z), k in zip(world, self._slack_of[i], strict=True))
                if clear < EXACT_RANGE_M:  # the spheres cannot tell: measure the gap
                    if gap is None or gap <= travel(speed, t_min):
                        gap = self._exact(link, world, quat, step)
                    clear = max(clear, gap)
                else:
                    self._gap.pop(link, None)
            on = clear <= travel(speed, t_min)
            # An off link is checked again when it could have closed its distance; an on one
            # soon, to switch it off once it has left.
            wait = EXACT_RETRY_STEPS if on else int(time_to_travel(speed, clear) / dt)
            self._due[i] = step + min(MAX_INTERVAL_STEPS, max(CULL_CHECK_STEPS, wait))
            if on != self.enabled[link]:
                p.setCollisionFilterPair(arm, target, link, -1, int(on), physicsClientId=c)
                self.enabled[link] = on
        self.next_step = min(self._due)

    def _grid_distance(self, x: float, y: float, z: float) -> float:
        """:meth:`_grid_lookup` of a world point."""
        o = self._ow
        return self._grid_lookup(o[0] * x + o[1] * y + o[2] * z + o[9], o[3] * x + o[4] * y + o[5] * z + o[10],
                                 o[6] * x + o[7] * y + o[8] * z + o[11])

    def due(self, link: int) -> int:
        """The plant step at which ``link`` is checked again."""
        return self._due[self.links.index(link)]

    def _exact(self, link: int, world: list[tuple[float, float, float]], quat: tuple[float, ...], step: int) -> float:
        """The link's gap to the target less the pad [m], from PyBullet's closest points; where
        the link is now (its spheres' centres ``world``) is kept, to bound how far it moves from here."""
        plant = self.plant
        self.exact_checks += 1
        pts = p.getClosestPoints(plant.panda.body, plant.target.body_id, EXACT_RANGE_M,
                                 linkIndexA=link, physicsClientId=plant.client)
        gap = min((cp[8] for cp in pts), default=EXACT_RANGE_M) - EXACT_PAD_M
        self._ref_world[link] = world
        self._gap[link], self._ref_quat[link] = gap, tuple(quat)
        self._expires[link] = step + (EXACT_RETRY_STEPS if gap <= 0.0 else EXACT_MAX_STEPS)
        return gap

    def culled(self) -> list[int]:
        """The links whose pair with the target is off now."""
        return [link for link, on in self.enabled.items() if not on]


@dataclass(frozen=True, eq=False)
class DistanceGrid:
    """Distances ``values`` [m] from the centres of cells ``step_m`` apart, the first at
    ``lo_m`` (object frame), to points no farther than ``spacing_m`` from any point of the
    target's surface: a cell's value less ``spacing_m`` and half its diagonal is a lower bound
    on the distance from anywhere in it to the surface."""

    values: np.ndarray
    lo_m: np.ndarray
    step_m: float
    spacing_m: float


def distance_grid(mesh: TriangleMesh, reach: float) -> DistanceGrid:
    """The grid over the mesh's box grown by ``reach`` [m]; values saturate at twice ``reach``
    and the border cells read ``reach`` (every point beyond the box is at least that far from
    the mesh, and a point off the grid reads a border cell). Cells of :data:`GRID_STEP_M` and
    points :data:`POINT_SPACING_M` apart, unless the target is so large that they would exceed
    about :data:`MAX_GRID_CELLS` and :data:`MAX_SURFACE_POINTS`: then coarser ones."""
    lo, hi = mesh.vertices.min(axis=0) - reach, mesh.vertices.max(axis=0) + reach
    step = max(GRID_STEP_M, float(np.prod(hi - lo) / MAX_GRID_CELLS) ** (1.0 / 3.0))
    # Subdivision leaves edges between half the spacing and the spacing: about 4.6 area /
    # spacing^2 vertices for well-shaped triangles (slivers give more: the 128-section
    # cylinder 39 k where this says 6 k).
    spacing = max(POINT_SPACING_M, math.sqrt(4.6 * mesh.area / MAX_SURFACE_POINTS))
    v, spacing = bounded_surface_points(mesh.vertices, mesh.faces, spacing, MAX_SURFACE_POINTS)
    shape = np.ceil((hi - lo) / step).astype(int) + 1
    grid = np.minimum(point_distances(v, lo, step, tuple(shape.tolist())), 2.0 * reach)
    grid[[0, -1], :, :] = grid[:, [0, -1], :] = grid[:, :, [0, -1]] = reach
    return DistanceGrid(grid, lo, step, spacing)


def point_distances(points: np.ndarray, lo: np.ndarray, step: float, shape: tuple[int, int, int]) -> np.ndarray:
    """Distances [m] from the centres ``lo + step * (i, j, k)`` of a grid of ``shape`` cells to
    the nearest of ``points`` (K, 3), exact where they are under :data:`NEAR_EXACT_M`, a lower
    bound farther out.

    Far cells are what made exact nearest-point queries slow: seen from afar all the points
    lie at about one distance, and a k-d tree prunes little (the bunny's 0.44 M cells took
    8-12 s, the 2 % within 10 cm 0.5 s). So each point marks the cell whose centre is nearest
    (within half a cell's diagonal h of it), a Euclidean distance transform gives every centre
    its distance e to the nearest marked one, and e - h bounds the distance to the points
    from below. Cells where that bound is under NEAR_EXACT_M get the exact distance."""
    idx = np.clip(np.rint((points - lo) / step).astype(np.int64), 0, np.asarray(shape) - 1)
    free = np.ones(shape, dtype=bool)
    free[idx[:, 0], idx[:, 1], idx[:, 2]] = False
    h = 0.5 * math.sqrt(3.0) * step
    d = np.maximum(distance_transform_edt(free) * step - h, 0.0).ravel()
    near = np.flatnonzero(d < NEAR_EXACT_M)
    ijk = np.stack(np.unravel_index(near, shape), axis=1)
    bound = NEAR_EXACT_M + 2.0 * h  # a nearest point beyond it cannot be this near a marked cell
    exact, _ = cKDTree(points).query(lo + step * ijk, k=1, distance_upper_bound=bound)
    d[near] = np.where(np.isfinite(exact), exact, bound)
    return d.reshape(shape)


def bounded_surface_points(vertices: np.ndarray, faces: np.ndarray, spacing_m: float, max_points: int
                           ) -> tuple[np.ndarray, float]:
    """Points (K, 3), K at most about ``max_points``, and the spacing [m] they keep: every point
    of the triangles lies within it of one.

    :func:`surface_points` when that stays within ``max_points``. A mesh of many faces (a
    dense scan) or of slivers (a CAD export of a cylinder: 128 k faces 25 mm by 0.13 mm gave
    1.1 M points, and the grid's nearest-point queries then took 270 s) gets
    :func:`cover_points` instead, thinned to one point per cube of side g where there are
    more than ``max_points``: a point dropped is within g sqrt(3) of the one its cube keeps,
    which the spacing returned adds."""
    if len(vertices) <= max_points and _subdivided_vertices(vertices[faces], spacing_m) <= max_points:
        return surface_points(vertices, faces, spacing_m), spacing_m
    pts = cover_points(vertices, faces, spacing_m)
    if len(pts) <= max_points:
        return pts, spacing_m
    lo = pts.min(axis=0)
    g = 0.5 * spacing_m
    while True:
        cube = np.floor((pts - lo) / g).astype(np.int64)
        n = cube.max(axis=0) + 1
        _, keep = np.unique((cube[:, 0] * n[1] + cube[:, 1]) * n[2] + cube[:, 2], return_index=True)
        if len(keep) <= max_points:
            return pts[np.sort(keep)], spacing_m + g * math.sqrt(3.0)
        g *= 1.25


def _subdivided_vertices(tri: np.ndarray, spacing_m: float) -> float:
    """About how many vertices :func:`surface_points` makes of triangles ``tri`` (F, 3, 3): a
    face with an edge over the spacing is split in four until none is, so a face whose longest
    edge is L becomes 4^ceil(log2(L / spacing)) faces at most, with half as many vertices."""
    longest = np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=2).max(axis=1)
    rounds = np.ceil(np.log2(np.maximum(longest / spacing_m, 1.0)))
    return float(0.5 * np.sum(4.0 ** np.minimum(rounds, 30.0)))


def cover_points(vertices: np.ndarray, faces: np.ndarray, spacing_m: float) -> np.ndarray:
    """Points (K, 3) such that every point of the triangles lies within ``spacing_m`` [m] of one,
    in about as many points as the mesh has vertices and edge length over the spacing: the
    vertices, points along every edge at most ``spacing_m`` apart, and the vertices of the faces
    whose inradius exceeds half the spacing subdivided (:func:`surface_points`). A point of a
    thinner face is within its inradius of an edge, and so within the spacing of a point there."""
    f = np.asarray(faces)
    pairs = np.sort(f[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    key = np.unique(pairs[:, 0] * len(vertices) + pairs[:, 1])
    edges = np.stack([key // len(vertices), key % len(vertices)], axis=1)
    a, b = vertices[edges[:, 0]], vertices[edges[:, 1]]
    n = np.ceil(np.linalg.norm(b - a, axis=1) / spacing_m).astype(np.int64)  # segments per edge
    inner = np.repeat(np.arange(len(edges)), np.maximum(n - 1, 0))
    first = np.cumsum(np.maximum(n - 1, 0)) - np.maximum(n - 1, 0)
    j = np.arange(len(inner)) - np.repeat(first, np.maximum(n - 1, 0)) + 1
    t = (j / n[inner])[:, None]
    parts = [np.asarray(vertices, dtype=float), a[inner] * (1.0 - t) + b[inner] * t]
    tri = vertices[f]
    sides = np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=2)
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    wide = 2.0 * area / np.maximum(sides.sum(axis=1), 1e-300) > 0.5 * spacing_m  # inradius
    if wide.any():
        parts.append(surface_points(vertices, f[wide], spacing_m))
    return np.vstack(parts)


def surface_points(vertices: np.ndarray, faces: np.ndarray, spacing_m: float) -> np.ndarray:
    """Points (K, 3) such that every point of the triangles lies within ``spacing_m`` [m] of one:
    the vertices of the mesh subdivided until no edge is longer than that. As many rounds of
    subdivision as the longest edge needs (trimesh's default of ten stopped a 100 m cube at
    5 mm with "max_iter exceeded")."""
    tri = vertices[faces]
    longest = float(np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=2).max(initial=0.0))
    rounds = max(1, math.ceil(math.log2(max(longest / spacing_m, 1.0)))) + 4
    v, _ = trimesh.remesh.subdivide_to_size(vertices, faces, max_edge=spacing_m, max_iter=rounds)
    return np.asarray(v, dtype=float)


def turn_angle(q0: tuple[float, ...], q1: tuple[float, ...]) -> float:
    """The angle [rad] of the rotation from unit quaternion ``q0`` to ``q1`` (x, y, z, w), in
    plain floats: a point r from the rotation's centre moves at most this times r."""
    dot = abs(q0[0] * q1[0] + q0[1] * q1[1] + q0[2] * q1[2] + q0[3] * q1[3])
    return 2.0 * math.acos(min(1.0, dot))


def point_speed(link_state: tuple, reach_m: float) -> float:
    """A bound [m/s] on the speed of any point within ``reach_m`` of a link's centre of mass:
    its linear speed plus its spin times the reach (``link_state`` is a row of
    ``getLinkStates(..., computeLinkVelocity=True)``)."""
    (vx, vy, vz), (wx, wy, wz) = link_state[6], link_state[7]
    return math.sqrt(vx * vx + vy * vy + vz * vz) + math.sqrt(wx * wx + wy * wy + wz * wz) * reach_m


def travel(speed: float, t: float) -> float:
    """How far [m] a point moving at ``speed`` can get in ``t`` [s], accelerating at MAX_ACCEL."""
    return speed * t + 0.5 * MAX_ACCEL * t * t


def time_to_travel(speed: float, dist: float) -> float:
    """The time [s] a point moving at ``speed`` needs to cover ``dist`` [m] at MAX_ACCEL."""
    return (-speed + math.sqrt(speed * speed + 2.0 * MAX_ACCEL * max(0.0, dist))) / MAX_ACCEL
