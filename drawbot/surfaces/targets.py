"""The target object's surface from its spec: primitives, the helmet-like shell, the bunny
and mesh files, in the object frame (footprint centre at the origin, lowest point at z = 0).

Pure geometry (trimesh): the plant and the belief build their bodies from it, and the tree
loader measures a target with it before anything runs.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

from drawbot.config.scene import TargetSpec
from drawbot.errors import ConfigError
from drawbot.pen_model import TriangleMesh

#: Height [m] of the Stanford bunny at ``scale`` = 1.
BUNNY_HEIGHT = 0.15


def target_mesh(spec: TargetSpec, bunny_file: Path | None = None) -> TriangleMesh:
    """The target's surface in the object frame (footprint centre at the origin, z up).

    ``bunny_file`` is the Stanford bunny's OBJ (pybullet_data's), needed for ``shape: bunny``.
    Raises ConfigError for a mesh file that is missing, unreadable or holds no triangles."""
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
    else:
        m = _load_mesh(spec, bunny_file)
    v = np.asarray(m.vertices, dtype=float)
    lo, hi = v.min(axis=0), v.max(axis=0)
    v = v - np.array([0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), lo[2]])
    return TriangleMesh(v, np.asarray(m.faces))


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


def _load_mesh(spec: TargetSpec, bunny_file: Path | None) -> trimesh.Trimesh:
    """The bunny (stood upright, ``BUNNY_HEIGHT`` × scale tall) or a z-up mesh file × scale."""
    if spec.shape == "bunny":
        if bunny_file is None:
            raise ConfigError("target: the bunny's mesh file was not given")
        path = bunny_file
    else:
        if not spec.mesh:
            raise ConfigError("target.mesh: a mesh target needs a file name")
        path = Path(spec.mesh)
        if not path.is_file():
            raise ConfigError(f"target.mesh: no such file {str(path)!r}")
    try:
        m = trimesh.load(path, force="mesh", process=True)
    except Exception as exc:  # trimesh raises many kinds on bad files
        raise ConfigError(f"target.mesh: cannot read {str(path)!r}: {exc}") from exc
    if not isinstance(m, trimesh.Trimesh) or len(m.faces) == 0:
        raise ConfigError(f"target.mesh: {str(path)!r} holds no triangles")
    if spec.shape == "bunny":
        # bunny.obj is y-up: turn +y to +z, then scale to BUNNY_HEIGHT.
        m.apply_transform(trimesh.transformations.rotation_matrix(0.5 * np.pi, [1, 0, 0]))
        m.apply_scale(BUNNY_HEIGHT / float(np.ptp(m.vertices[:, 2])))
    m.apply_scale(spec.scale)
    return m
