"""The target object's surface from its spec: primitives, the helmet-like shell, the bunny
and mesh files, in the object frame (footprint centre at the origin, lowest point at z = 0).

Pure geometry (trimesh): the plant and the belief build their bodies from it, and the tree
loader measures a target with it before anything runs. A mesh file is read and repaired by
:func:`load_mesh_file`, which also says what it repaired (:class:`MeshFacts`, kept in a run's
metrics).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from drawbot.config.scene import MESH_UNITS_M, TargetSpec
from drawbot.errors import ConfigError
from drawbot.pen_model import TriangleMesh, edge_use_counts

#: Height [m] of the Stanford bunny at ``scale`` = 1.
BUNNY_HEIGHT = 0.15


@dataclass(frozen=True)
class MeshFacts:
    """What a target's surface is: its ``shape`` and mesh ``file`` ("" for the built-in
    shapes), its triangles and vertices, ``extents_m`` (x, y, z) [m] in the object frame,
    whether it is ``watertight`` (closed, consistently wound) and how many ``open_edges`` it
    has (edges of one face only), how many meshes the file held (``parts``, joined into one),
    and the ``repairs`` loading made, each a sentence ("welded 169 vertices ...")."""

    shape: str
    file: str
    faces: int
    vertices: int
    extents_m: tuple[float, float, float]
    watertight: bool
    open_edges: int
    parts: int = 1
    repairs: tuple[str, ...] = ()

    def describe(self) -> str:
        """One line: "mesh 'duck.obj': 4212 faces, 82.7 x 77 x 57.6 mm, watertight; welded ..."."""
        sides = " x ".join(f"{e * 1e3:.3g}" for e in self.extents_m)
        closed = "watertight" if self.watertight else f"open ({self.open_edges} boundary edges)"
        parts = f", {self.parts} meshes joined" if self.parts > 1 else ""
        name = f"mesh {Path(self.file).name!r}" if self.file else self.shape
        return f"{name}: {self.faces} faces, {sides} mm, {closed}{parts}" + "".join(f"; {r}" for r in self.repairs)

    def as_dict(self) -> dict[str, Any]:
        """The facts for metrics.json (extents in mm)."""
        return {"shape": self.shape, "file": self.file or None, "faces": self.faces, "vertices": self.vertices,
                "extents_mm": [round(e * 1e3, 2) for e in self.extents_m], "watertight": self.watertight,
                "open_edges": self.open_edges, "parts": self.parts, "repairs": list(self.repairs)}


def target_mesh(spec: TargetSpec, bunny_file: Path | None = None) -> TriangleMesh:
    """The target's surface in the object frame (footprint centre at the origin, z up).

    ``bunny_file`` is the Stanford bunny's OBJ (pybullet_data's), needed for ``shape: bunny``.
    Raises ConfigError for a mesh file that is missing, unreadable, holds no triangles or
    cannot be repaired (:func:`load_mesh_file`)."""
    return _target(spec, bunny_file if spec.shape == "bunny" else None, _stamp(spec))[0]


def target_facts(spec: TargetSpec, bunny_file: Path | None = None) -> MeshFacts:
    """What :func:`target_mesh` gives for ``spec`` is made of, and what loading it repaired."""
    return _target(spec, bunny_file if spec.shape == "bunny" else None, _stamp(spec))[1]


def _stamp(spec: TargetSpec) -> tuple[int, int] | None:
    """A mesh file's modification time and size: a changed file is read again."""
    if spec.shape != "mesh" or not spec.mesh:
        return None
    try:
        st = Path(spec.mesh).stat()
    except OSError:
        return None
    return st.st_mtime_ns, st.st_size


@functools.lru_cache(maxsize=16)
def _target(spec: TargetSpec, bunny_file: Path | None, stamp: tuple[int, int] | None
            ) -> tuple[TriangleMesh, MeshFacts]:
    """The mesh and its facts, once per spec and file version (the tree loader, MapStrokes, the
    plant and the belief each ask, some with the bunny's file, which only the bunny's key
    keeps; the mesh is immutable)."""
    facts: MeshFacts | None = None
    if spec.shape == "cylinder":
        m = trimesh.creation.cylinder(radius=spec.radius, height=spec.height, sections=128)
        if spec.lying:  # the axis along the object's x
            m.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0.0, 1.0, 0.0]))
    elif spec.shape == "box":
        m = trimesh.creation.box(extents=spec.size)
    elif spec.shape == "sphere":
        m = trimesh.creation.icosphere(subdivisions=5, radius=spec.radius)
    elif spec.shape == "helmet":
        m = _helmet_mesh(spec.size)
    elif spec.shape == "bunny":
        m = _load_bunny(spec, bunny_file)
    else:
        m, facts = load_mesh_file(spec)
    v = np.asarray(m.vertices, dtype=float)
    lo, hi = v.min(axis=0), v.max(axis=0)
    v = v - np.array([0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), lo[2]])
    mesh = TriangleMesh(v, np.asarray(m.faces))
    if facts is None:
        facts = _facts(mesh, spec.shape)
    return mesh, facts


def _facts(mesh: TriangleMesh, shape: str, file: str = "", parts: int = 1, repairs: tuple[str, ...] = ()
           ) -> MeshFacts:
    lo, hi = mesh.bounds
    tm = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    return MeshFacts(shape=shape, file=file, faces=len(mesh.faces), vertices=len(mesh.vertices),
                     extents_m=tuple(float(e) for e in hi - lo),  # type: ignore[arg-type]
                     watertight=bool(tm.is_watertight), open_edges=mesh.open_edges, parts=parts,
                     repairs=repairs)


def _helmet_mesh(size: tuple[float, float, float], n_ring: int = 12, n_around: int = 32) -> trimesh.Trimesh:
    """A helmet-like shell resting on its rim: a squarish ellipsoidal dome (``size`` = width x,
    length y, height z; front toward +y, the back slightly flattened), closed at the bottom.
    Convex, so it collides as its own hull.

    12 rings of 32 (385 vertices): PyBullet's convex-hull contact visits every vertex, and
    trees/circle_helmet_cloud.yaml drew at 6.4x real time with 48 of 128 (6,145), 8.4x with
    24 of 64, 8.8x with 16 of 32 and 9.1x with 12 of 32, with the same ink each time
    (coverage 100 %, deviation 0.35-0.37 mm). The chord of a facet sags at most 0.24 mm below
    a smooth dome, and the camera, the ink and the metrics all see this polyhedron."""
    a, b, h = 0.5 * size[0], 0.5 * size[1], size[2]
    k = 2.3
    t = np.linspace(0.0, 2 * np.pi, n_around, endpoint=False)
    c, s_ = np.cos(t), np.sin(t)
    rim = 1.0 / (np.abs(c) ** k + np.abs(s_) ** k) ** (1 / k)  # unit superellipse radius
    verts = [[0.0, 0.0, h]]
    for i in range(1, n_ring + 1):
        r = i / n_ring  # normalised radius; the dome's height falls as sqrt(1 - r^2)
        x, y = a * r * rim * c, b * r * rim * s_
        back = np.where(y < 0, 1.0 - 0.08 * (y / b) ** 2, 1.0)
        z = h * back * np.sqrt(max(0.0, 1.0 - r * r))
        verts += np.column_stack([x, y, z]).tolist()
    verts.append([0.0, 0.0, 0.0])
    v = np.array(verts)
    return trimesh.convex.convex_hull(v)


def _load_bunny(spec: TargetSpec, bunny_file: Path | None) -> trimesh.Trimesh:
    """The bunny, stood upright, ``BUNNY_HEIGHT`` × scale tall."""
    if bunny_file is None:
        raise ConfigError("target: the bunny's mesh file was not given")
    m = trimesh.load(bunny_file, force="mesh", process=True)
    if not isinstance(m, trimesh.Trimesh) or len(m.faces) == 0:
        raise ConfigError(f"target: the bunny's file {str(bunny_file)!r} holds no triangles")
    # bunny.obj is y-up: turn +y to +z, then scale to BUNNY_HEIGHT.
    m.apply_transform(trimesh.transformations.rotation_matrix(0.5 * np.pi, [1, 0, 0]))
    m.apply_scale(BUNNY_HEIGHT / float(np.ptp(m.vertices[:, 2])))
    m.apply_scale(spec.scale)
    return m


def load_mesh_file(spec: TargetSpec) -> tuple[trimesh.Trimesh, MeshFacts]:
    """The mesh file ``spec.mesh`` in metres, turned by ``spec.rpy`` (not yet rested on the
    table), repaired, and what it is made of.

    Read by trimesh (OBJ, STL, PLY, OFF, GLB/glTF, ...; the meshes of a scene file are joined
    in their scene poses), without its texture coordinates and normals. Repairs, each
    reported in :attr:`MeshFacts.repairs`: vertices at one position welded (an OBJ splits
    them along texture and normal seams, an STL repeats them per face), degenerate and
    duplicate faces dropped (a face given with both windings, as two-sided exports do, is
    kept once), the faces of each connected part wound alike, a closed part whose normals
    point in turned out, an open part's normals turned away from its centre. Coordinates are
    multiplied by ``units`` (in metres) and ``scale``.

    Raises ConfigError, one line naming the file, for a missing or unreadable file, one
    without triangles, with NaN or infinite coordinates, with edges of more than two faces
    (non-manifold), or whose faces cannot be wound alike (a one-sided surface)."""
    if not spec.mesh:
        raise ConfigError("target.mesh: a mesh target needs a file name")
    path = Path(spec.mesh)
    if not path.is_file():
        raise ConfigError(f"target.mesh: no such file {str(path)!r}")
    name = repr(str(path))
    m, parts = _read(path, name)
    repairs = _repair(m, name)
    m.apply_scale(MESH_UNITS_M[spec.units] * spec.scale)
    if any(spec.rpy):
        T = np.eye(4)
        T[:3, :3] = Rotation.from_euler("xyz", spec.rpy).as_matrix()
        m.apply_transform(T)
    mesh = TriangleMesh(m.vertices, m.faces)
    return m, _facts(mesh, "mesh", str(path), parts, tuple(repairs))


def _read(path: Path, name: str) -> tuple[trimesh.Trimesh, int]:
    """The file's triangles as one mesh (positions only) and how many meshes it held."""
    try:
        loaded = trimesh.load(path, process=False)
    except Exception as exc:  # trimesh raises many kinds on bad files
        raise ConfigError(f"target.mesh: cannot read {name}: {exc}") from exc
    geometry = loaded.dump() if isinstance(loaded, trimesh.Scene) else [loaded]
    meshes = [g for g in geometry if isinstance(g, trimesh.Trimesh) and len(g.faces)]
    if not meshes:
        raise ConfigError(f"target.mesh: {name} holds no triangles")
    v = np.concatenate([np.asarray(g.vertices, dtype=float) for g in meshes])
    offsets = np.cumsum([0] + [len(g.vertices) for g in meshes[:-1]])
    f = np.concatenate([np.asarray(g.faces, dtype=np.int64) + o for g, o in zip(meshes, offsets, strict=True)])
    if not np.all(np.isfinite(v)):
        bad = int((~np.isfinite(v)).any(axis=1).sum())
        raise ConfigError(f"target.mesh: {name} has {bad} vertices with NaN or infinite coordinates")
    return trimesh.Trimesh(v, f, process=False), len(meshes)


def _repair(m: trimesh.Trimesh, name: str) -> list[str]:
    """Repair ``m`` in place (see :func:`load_mesh_file`); the repairs made, as sentences."""
    repairs = []
    n = len(m.vertices)
    m.merge_vertices(merge_tex=True, merge_norm=True)
    if n > len(m.vertices):
        repairs.append(f"welded {n - len(m.vertices)} vertices that repeat a position (texture or normal "
                       "seams, or a format without shared vertices)")
    for what, keep in (("degenerate", m.nondegenerate_faces), ("duplicate", m.unique_faces)):
        mask = keep()
        if not mask.all():
            m.update_faces(mask)
            repairs.append(f"removed {int((~mask).sum())} {what} faces")
    m.remove_unreferenced_vertices()
    if len(m.faces) == 0:
        raise ConfigError(f"target.mesh: {name} holds no triangles of any area")
    counts = edge_use_counts(m.faces, len(m.vertices))
    if (counts > 2).any():
        raise ConfigError(f"target.mesh: {name} is non-manifold: {int((counts > 2).sum())} edges are each "
                          "shared by more than two faces (a surface to draw on needs one outside): repair it "
                          "in a mesh editor")
    rewound = _wind_alike(m)
    if not m.is_winding_consistent:
        raise ConfigError(f"target.mesh: {name} cannot be wound consistently (a one-sided surface): its "
                          "outside is undefined")
    if rewound:
        repairs.append(f"re-wound {rewound} faces to agree with their neighbours")
    before = m.faces.copy()
    trimesh.repair.fix_inversion(m, multibody=True)
    inverted = int((m.faces != before).any(axis=1).sum())
    if inverted:
        repairs.append(f"turned outward the {inverted} faces of closed parts whose normals pointed in")
    turned = _orient_open_parts(m)
    if turned:
        repairs.append(f"turned {turned} faces of open parts to face away from their part's centre")
    return repairs


def _wind_alike(m: trimesh.Trimesh) -> int:
    """Flip faces of ``m`` (manifold) so that every two neighbours run their shared edge in
    opposite directions, each connected part wound as most of its faces are (a breadth-first
    walk, as trimesh.repair.fix_winding does, on scipy's graphs: trimesh's needs networkx);
    returns how many were flipped."""
    if m.is_winding_consistent:
        return 0
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import breadth_first_order, connected_components

    faces = np.asarray(m.faces)
    pairs, shared = np.asarray(m.face_adjacency), np.asarray(m.face_adjacency_edges)

    def runs_forward(f: np.ndarray) -> np.ndarray:  # whether face f goes from shared[:, 0] to [:, 1]
        at = np.argmax(faces[f] == shared[:, :1], axis=1)
        return faces[f, (at + 1) % 3] == shared[:, 1]

    # 1 where the two faces run their edge the same way: one of them must be flipped
    differ = (runs_forward(pairs[:, 0]) == runs_forward(pairs[:, 1])).astype(np.int8)
    n = len(faces)
    graph = coo_matrix((np.concatenate([differ, differ]) + 1,
                        (np.concatenate([pairs[:, 0], pairs[:, 1]]), np.concatenate([pairs[:, 1], pairs[:, 0]]))),
                       shape=(n, n)).tocsr()
    flip = np.zeros(n, dtype=bool)
    _, label = connected_components(graph, directed=False)
    _, first, sizes = np.unique(label, return_index=True, return_counts=True)
    for start in first[sizes > 1].tolist():
        order, pred = breadth_first_order(graph, start, directed=False)
        step = np.asarray(graph[order[1:], pred[order[1:]]]).ravel() == 2
        for face, parent, d in zip(order[1:].tolist(), pred[order[1:]].tolist(), step.tolist(), strict=True):
            flip[face] = flip[parent] != d
        if 2 * int(flip[order].sum()) > len(order):  # flip the fewer: the odd faces, not the rest
            flip[order] = ~flip[order]
    if flip.any():
        rewound = faces.copy()
        rewound[flip] = rewound[flip][:, ::-1]
        m.faces = rewound
    return int(flip.sum())


def _orient_open_parts(m: trimesh.Trimesh) -> int:
    """Wind each open part of ``m`` (consistently wound already) so that its normals point,
    area-weighted, away from the part's centroid; returns how many faces were flipped."""
    parts = trimesh.graph.connected_components(m.face_adjacency, nodes=np.arange(len(m.faces)))
    areas, centres, normals = m.area_faces, m.triangles_center, m.face_normals
    edges = m.edges.reshape(-1, 6)  # a face's three edges, in its winding
    flip = np.zeros(len(m.faces), dtype=bool)
    for part in parts:
        tight, _ = trimesh.graph.is_watertight(edges[part].reshape(-1, 2))
        if tight:
            continue
        w = areas[part]
        centroid = (centres[part] * w[:, None]).sum(axis=0) / max(float(w.sum()), 1e-300)
        outward = float((w * np.einsum("ij,ij->i", normals[part], centres[part] - centroid)).sum())
        if outward < 0.0:
            flip[part] = True
    if flip.any():
        faces = m.faces.copy()
        faces[flip] = faces[flip][:, ::-1]
        m.faces = faces
    return int(flip.sum())


#: A turned target counts as unchanged while every sampled surface point lands this close [m]
#: to the surface: ten times finer than the 1 mm coverage radius ink is scored with.
SAME_SURFACE_M = 1e-4


def turns_into_itself(mesh: TriangleMesh, axis: np.ndarray, angle_rad: float,
                      tolerance_m: float = SAME_SURFACE_M, samples: int = 4000) -> bool:
    """Whether turning ``mesh`` (object frame [m]) by ``angle_rad`` about the line through the
    object origin along the unit ``axis`` leaves its surface where it was (a body of
    revolution about that line, or a shape the turn maps onto itself): its vertices and
    ``samples`` surface points (seeded) land within ``tolerance_m`` of the surface."""
    from scipy.spatial.transform import Rotation

    from drawbot.surfaces import MeshSurface

    surface = MeshSurface(mesh.vertices, mesh.faces, name="target")
    points, _ = surface.samples(samples, seed=0)
    turned = Rotation.from_rotvec(np.asarray(axis, dtype=float) * angle_rad).apply(points)
    return bool(np.max(surface.project(turned).distance_m) <= tolerance_m)
