"""Geometry of a pen built from a :class:`~drawbot.config.scene.PenSpec`.

The pen frame has its origin at the tip apex, +z along the axis toward the cap
and +x toward the clip. :func:`pen_mesh` gives the closed, outward-oriented
surface (for rendering, template sampling and mass properties);
:func:`pen_parts` gives convex collision primitives for a physics engine.
All lengths in m.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Literal

import numpy as np
import numpy.typing as npt

from drawbot.config.scene import PenSpec
from drawbot.geometry.pose import Pose

#: Axial length of the conical shoulder from the tip base up to the barrel [m].
SHOULDER_LENGTH = 0.003
#: Height of the bridge that joins the clip to the top of the cap [m].
CLIP_BRIDGE_HEIGHT = 0.004


@dataclass(frozen=True, eq=False)
class TriangleMesh:
    """A triangle mesh: ``vertices`` (N, 3) [m] and ``faces`` (M, 3) vertex indices.

    Faces are wound counter-clockwise seen from outside (right-hand normals
    point outward) when the mesh is closed.
    """

    vertices: np.ndarray
    faces: np.ndarray

    def __init__(self, vertices: npt.ArrayLike, faces: npt.ArrayLike) -> None:
        v = np.array(vertices, dtype=float)
        f = np.array(faces, dtype=np.int64)
        if v.ndim != 2 or v.shape[1] != 3:
            raise ValueError(f"vertices must have shape (N, 3), got {v.shape}")
        if f.ndim != 2 or f.shape[1] != 3:
            raise ValueError(f"faces must have shape (M, 3), got {f.shape}")
        if f.size and (f.min() < 0 or f.max() >= len(v)):
            raise ValueError(f"face indices must lie in [0, {len(v)}), got [{f.min()}, {f.max()}]")
        if not np.all(np.isfinite(v)):
            raise ValueError("vertices must be finite")
        v.setflags(write=False)
        f.setflags(write=False)
        object.__setattr__(self, "vertices", v)
        object.__setattr__(self, "faces", f)

    def _corners(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        tri = self.vertices[self.faces]
        return tri[:, 0], tri[:, 1], tri[:, 2]

    @cached_property
    def face_normals(self) -> np.ndarray:
        """(M, 3) unit normals (zero for degenerate faces); computed once, read-only."""
        a, b, c = self._corners()
        n = np.cross(b - a, c - a)
        norm = np.linalg.norm(n, axis=1, keepdims=True)
        out = np.divide(n, norm, out=np.zeros_like(n), where=norm > 0)
        out.setflags(write=False)
        return out

    @cached_property
    def face_areas(self) -> np.ndarray:
        """(M,) triangle areas [m²]; computed once, read-only."""
        a, b, c = self._corners()
        out = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
        out.setflags(write=False)
        return out

    @property
    def area(self) -> float:
        """Total surface area [m²]."""
        return float(self.face_areas.sum())

    @property
    def volume(self) -> float:
        """Signed enclosed volume [m³]; positive for a closed, outward-oriented mesh."""
        a, b, c = self._corners()
        return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds (min (3,), max (3,)) [m]."""
        return self.vertices.min(axis=0), self.vertices.max(axis=0)

    @cached_property
    def open_edges(self) -> int:
        """How many edges only one face uses: 0 for a closed surface, more for an open one
        (a shell, a scan), which has two sides to be seen from."""
        return int((edge_use_counts(self.faces, len(self.vertices)) == 1).sum())

    @property
    def is_closed(self) -> bool:
        """Whether every edge is shared by faces on both sides (no boundary)."""
        return self.open_edges == 0

    def sample(self, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """``n`` points uniform over the surface (area-weighted) and their face normals.

        Returns points (n, 3) [m] and unit normals (n, 3), in the mesh frame.
        """
        if n < 0:
            raise ValueError(f"n must be non-negative, got {n}")
        areas = self.face_areas
        idx = rng.choice(len(areas), size=n, p=areas / areas.sum())
        r1 = np.sqrt(rng.random(n))
        r2 = rng.random(n)
        a, b, c = (x[idx] for x in self._corners())
        pts = ((1 - r1)[:, None] * a + (r1 * (1 - r2))[:, None] * b + (r1 * r2)[:, None] * c)
        return pts, self.face_normals[idx]

    def transformed(self, T: Pose) -> TriangleMesh:
        """The mesh with its vertices mapped by ``T`` (child → parent frame)."""
        return TriangleMesh(T.apply(self.vertices), self.faces)

    def mass_properties(self, mass: float) -> tuple[np.ndarray, np.ndarray]:
        """Centre of mass (3,) [m] and inertia tensor (3, 3) [kg·m²] about it, uniform density.

        The mesh must be closed and outward-oriented (positive volume).
        """
        a, b, c = self._corners()
        det = np.einsum("ij,ij->i", a, np.cross(b, c))  # 6 × signed tetra volumes
        vol = det.sum() / 6.0
        if vol <= 0:
            raise ValueError(f"mass properties need a closed outward mesh, volume is {vol:.3e}")
        com = (det[:, None] * (a + b + c)).sum(axis=0) / (24.0 * vol)
        # Second moments ∫ x_i x_j dV over each tetrahedron (origin, a, b, c).
        s = a + b + c
        second = (np.einsum("k,ki,kj->ij", det, s, s)
                  + np.einsum("k,ki,kj->ij", det, a, a)
                  + np.einsum("k,ki,kj->ij", det, b, b)
                  + np.einsum("k,ki,kj->ij", det, c, c)) / 120.0
        density = mass / vol
        cov = density * second - mass * np.outer(com, com)
        inertia = np.trace(cov) * np.eye(3) - cov
        return com, inertia


def edge_use_counts(faces: npt.ArrayLike, n_vertices: int) -> np.ndarray:
    """How many of ``faces`` (M, 3) use each of their distinct undirected edges (an array of
    counts, one per edge): 2 on a closed surface, 1 on a boundary, more where it is non-manifold."""
    f = np.asarray(faces, dtype=np.int64)
    _, counts = np.unique(edge_keys(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), n_vertices),
                          return_counts=True)
    return counts


def edge_keys(edges: npt.ArrayLike, n_vertices: int) -> np.ndarray:
    """One int64 per edge of (E, 2) vertex indices, the same in both directions: the lower
    index times ``n_vertices`` plus the higher (np.unique over rows of pairs sorts a structured
    view, several times slower on a 128 k-face mesh)."""
    e = np.sort(np.asarray(edges, dtype=np.int64), axis=1)
    return e[:, 0] * int(n_vertices) + e[:, 1]


@dataclass(frozen=True, eq=False)
class CollisionPart:
    """One convex collision primitive of a pen, posed in the pen frame.

    ``kind`` is ``"cylinder"`` (``radius``, ``length``, axis along the part's z,
    centred), ``"box"`` (``half_extents``) or ``"hull"`` (convex hull of
    ``vertices`` (K, 3) in the part frame). ``T_pen_part`` places it.
    """

    kind: Literal["cylinder", "box", "hull"]
    T_pen_part: Pose
    radius: float = 0.0
    length: float = 0.0
    half_extents: tuple[float, float, float] = (0.0, 0.0, 0.0)
    vertices: np.ndarray | None = None


def _validate(spec: PenSpec) -> None:
    checks = [
        (spec.tip_apex_radius > 0, "tip_apex_radius must be positive"),
        (spec.tip_apex_radius < spec.tip_base_radius, "tip_apex_radius must be < tip_base_radius"),
        (spec.tip_base_radius <= spec.barrel_radius, "tip_base_radius must be <= barrel_radius"),
        (spec.cap_radius != spec.barrel_radius, "cap_radius must differ from barrel_radius"),
        (spec.tip_length > 0 and spec.cap_length > 0, "tip_length and cap_length must be positive"),
        (spec.tip_length + SHOULDER_LENGTH < spec.length - spec.cap_length,
         "tip, shoulder and cap are longer than the pen"),
        (0 < spec.clip_width < 2 * spec.cap_radius, "clip_width must lie in (0, 2 cap_radius)"),
        (CLIP_BRIDGE_HEIGHT < spec.clip_length <= spec.cap_length,
         f"clip_length must lie in ({CLIP_BRIDGE_HEIGHT}, cap_length]"),
        (spec.clip_thickness > 0 and spec.clip_gap > 0,
         "clip_thickness and clip_gap must be positive"),
    ]
    for ok, message in checks:
        if not ok:
            raise ValueError(f"pen {spec.name!r}: {message}")


def _angles(spec: PenSpec, segments: int) -> tuple[np.ndarray, float]:
    """Ring angles: ±alpha bound the flat chord where the clip joins the cap, the rest uniform."""
    alpha = float(np.arcsin(0.5 * spec.clip_width / spec.cap_radius))
    rest = np.linspace(alpha, 2 * np.pi - alpha, segments)[1:-1]
    return np.concatenate([[-alpha, alpha], rest]), alpha


def _profile(spec: PenSpec) -> list[tuple[float, float]]:
    """(z, r) rings from the apex to the top of the cap."""
    L = spec.length
    z_cap = L - spec.cap_length
    return [
        (0.0, spec.tip_apex_radius),
        (spec.tip_length, spec.tip_base_radius),
        (spec.tip_length + SHOULDER_LENGTH, spec.barrel_radius),
        (z_cap, spec.barrel_radius),
        (z_cap, spec.cap_radius),
        (L - CLIP_BRIDGE_HEIGHT, spec.cap_radius),
        (L, spec.cap_radius),
    ]


def _body_of_revolution(spec: PenSpec, theta: np.ndarray) -> tuple[list[np.ndarray], list]:
    """Vertices and faces of the capped surface of revolution, minus the clip-join quad."""
    profile = _profile(spec)
    n = len(theta)
    cos, sin = np.cos(theta), np.sin(theta)
    verts = [np.array([[0.0, 0.0, 0.0]])]  # 0: bottom centre
    for z, r in profile:
        verts.append(np.column_stack([r * cos, r * sin, np.full(n, z)]))
    top_centre = 1 + n * len(profile)
    verts.append(np.array([[0.0, 0.0, spec.length]]))

    def ring(k: int, j: int) -> int:
        return 1 + k * n + (j % n)

    faces: list[tuple[int, int, int]] = []
    for j in range(n):
        faces.append((0, ring(0, j + 1), ring(0, j)))
    join_ring = len(profile) - 2  # the quad between this ring and the top ring at j = 0
    for k in range(len(profile) - 1):
        for j in range(n):
            if k == join_ring and j == 0:
                continue
            a, b, c, d = ring(k, j), ring(k, j + 1), ring(k + 1, j + 1), ring(k + 1, j)
            faces += [(a, b, c), (a, c, d)]
    last = len(profile) - 1
    for j in range(n):
        faces.append((ring(last, j), ring(last, j + 1), top_centre))
    return verts, faces


def _clip(spec: PenSpec, alpha: float, theta_count: int, profile_len: int,
          offset: int) -> tuple[np.ndarray, list]:
    """The L-shaped clip (bridge + bar) sharing the chord edges of the cap's flat facet."""
    L = spec.length
    x_f = spec.cap_radius * np.cos(alpha)
    x_i = spec.cap_radius + spec.clip_gap
    x_o = x_i + spec.clip_thickness
    z_b = L - spec.clip_length
    z_h = L - CLIP_BRIDGE_HEIGHT
    w = 0.5 * spec.clip_width
    # L outline in (x, z), clockwise seen from +y: A B C D E F, the edge F→A is the join.
    outline = [(x_f, L), (x_o, L), (x_o, z_b), (x_i, z_b), (x_i, z_h), (x_f, z_h)]
    n = theta_count
    # Shared vertices on the cap: ring index of (z_h) and top ring, angles 0 (y=-w) and 1 (y=+w).
    top, mid = 1 + (profile_len - 1) * n, 1 + (profile_len - 2) * n
    shared = {(0, -1): top, (0, +1): top + 1, (5, -1): mid, (5, +1): mid + 1}
    new_verts: list[tuple[float, float, float]] = []
    index: dict[tuple[int, int], int] = dict(shared)
    for i, (x, z) in enumerate(outline):
        for s in (-1, +1):
            if (i, s) not in index:
                index[(i, s)] = offset + len(new_verts)
                new_verts.append((x, s * w, z))
    faces: list[tuple[int, int, int]] = []
    plus = [index[(i, +1)] for i in range(6)]
    minus = [index[(i, -1)] for i in range(6)]
    for a, b, c in ((0, 1, 4), (0, 4, 5), (1, 2, 3), (1, 3, 4)):
        faces.append((plus[a], plus[b], plus[c]))
        faces.append((minus[c], minus[b], minus[a]))
    for i in range(5):  # strips for edges A→B … E→F (not F→A)
        a_m, b_m, a_p, b_p = minus[i], minus[i + 1], plus[i], plus[i + 1]
        faces += [(a_m, b_m, b_p), (a_m, b_p, a_p)]
    return np.array(new_verts), faces


def pen_mesh(spec: PenSpec, segments: int = 32) -> TriangleMesh:
    """The closed, outward-oriented surface of the pen, in the pen frame.

    A flat of ``tip_apex_radius`` at the apex (z = 0), a cone to
    ``tip_base_radius`` at ``tip_length``, a conical shoulder of
    :data:`SHOULDER_LENGTH` to ``barrel_radius``, the barrel, a radius step to
    ``cap_radius`` for the top ``cap_length`` and a clip bar on +x standing
    ``clip_gap`` off the cap, joined to it over the top :data:`CLIP_BRIDGE_HEIGHT`.
    ``segments`` is the number of vertices per ring (≥ 8).
    """
    if segments < 8:
        raise ValueError(f"segments must be >= 8, got {segments}")
    _validate(spec)
    theta, alpha = _angles(spec, segments)
    verts, faces = _body_of_revolution(spec, theta)
    body = np.concatenate(verts)
    clip_verts, clip_faces = _clip(spec, alpha, len(theta), len(_profile(spec)), len(body))
    return TriangleMesh(np.concatenate([body, clip_verts]), np.array(faces + clip_faces))


def _cone_hull(z0: float, r0: float, z1: float, r1: float, n: int = 32) -> np.ndarray:
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    ring0 = np.column_stack([r0 * np.cos(t), r0 * np.sin(t), np.full(n, z0)])
    ring1 = np.column_stack([r1 * np.cos(t), r1 * np.sin(t), np.full(n, z1)])
    return np.concatenate([ring0, ring1])


#: The collision margin physics engines inflate convex hulls by [m]; :func:`pen_parts` shrinks
#: the hulls by it, so the tip's apex is a flat of ``tip_apex_radius - HULL_MARGIN_M`` rounded
#: by this radius (where a leaning pen touches: :func:`tip_contact_radii`).
HULL_MARGIN_M = 0.001


def tip_contact_radii(spec: PenSpec) -> tuple[float, float]:
    """(flat radius, rounding radius) [m] of the apex the collision model touches with: a flat
    disc, HULL_MARGIN_M up the axis, swept by a ball of HULL_MARGIN_M (see :func:`pen_parts`)."""
    return max(spec.tip_apex_radius - HULL_MARGIN_M, 1e-4), HULL_MARGIN_M


def pen_parts(spec: PenSpec, hull_margin: float = HULL_MARGIN_M) -> list[CollisionPart]:
    """Convex collision primitives of the pen, posed in the pen frame.

    Tip and shoulder are convex hulls (cone frusta); barrel and cap cylinders;
    the clip two boxes. Physics engines inflate hulls by a collision margin:
    the hulls are shrunk by ``hull_margin`` [m] (radially, and the apex flat
    raised by it) so that hull + margin matches the nominal surface and the
    tip enters a narrow slot. Cylinders and boxes are nominal size.
    """
    _validate(spec)
    m = hull_margin
    L = spec.length
    z_cap = L - spec.cap_length
    z_sh = spec.tip_length + SHOULDER_LENGTH
    apex_r = max(spec.tip_apex_radius - m, 1e-4)
    tip = _cone_hull(m, apex_r, spec.tip_length, max(spec.tip_base_radius - m, apex_r))
    shoulder = _cone_hull(spec.tip_length, max(spec.tip_base_radius - m, apex_r),
                          z_sh, spec.barrel_radius - m)
    x_i = spec.cap_radius + spec.clip_gap
    bar_x = x_i + 0.5 * spec.clip_thickness
    bridge_x0 = 0.5 * spec.cap_radius
    w = 0.5 * spec.clip_width
    return [
        CollisionPart("hull", Pose(), vertices=tip),
        CollisionPart("hull", Pose(), vertices=shoulder),
        CollisionPart("cylinder", Pose((0, 0, 0.5 * (z_sh + z_cap))),
                      radius=spec.barrel_radius, length=z_cap - z_sh),
        CollisionPart("cylinder", Pose((0, 0, z_cap + 0.5 * spec.cap_length)),
                      radius=spec.cap_radius, length=spec.cap_length),
        CollisionPart("box", Pose((bar_x, 0, L - 0.5 * spec.clip_length)),
                      half_extents=(0.5 * spec.clip_thickness, w, 0.5 * spec.clip_length)),
        CollisionPart("box", Pose((0.5 * (bridge_x0 + x_i), 0, L - 0.5 * CLIP_BRIDGE_HEIGHT)),
                      half_extents=(0.5 * (x_i - bridge_x0), w, 0.5 * CLIP_BRIDGE_HEIGHT)),
    ]
