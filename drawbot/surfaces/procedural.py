"""Procedural test surfaces sized as in the paper's Table I.

Every surface is centred on the object-frame origin with its drawing area on
top (around +z), so the natural anchor is the top point and the page x axis
runs along object x.

* ``box_mesh``: a closed 100 mm cube, its sides tessellated at 1 mm.
* ``cylinder_mesh``: an open half-cylinder shell, R 50 mm, 100 mm long along x,
  1 degree facets as in Table I (bounding box 100 x 100 x 50 mm), each facet
  split into 1 mm cells along the axis.
* ``sphere_mesh``: an open UV hemisphere shell, R 50 mm, 180 x 180 bands -
  32,401 vertices and 64,440 faces as in Table I; its poles lie on the rim
  (on the x axis), away from the drawing area.
* ``cylinder_cloud``: a top-down scan of a cylinder, R 48 mm, 101 mm long
  (about 89 x 101 x 30 mm, ~12k points).
* ``helmet_cloud``: a top-down scan of a helmet-like shell, about
  166 x 199 x 72 mm (~44k points).

The scans are taken on a regular pixel grid seen from above (so slopes get
sparser), with Gaussian depth noise along the view axis and depth
quantisation, like a structured-light scanner. The 0.1 mm noise is of the
order of such a scanner's depth noise at this range, and is kept: it is
what a plane through 10 raw points (the paper's EI) cannot average out
(0.4 deg of tilt, local error 1e-3); the cloud surface therefore fits its
quadrics over 5 point spacings and EI samples the smoothed mesh.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from drawbot.surfaces.base import Surface
from drawbot.surfaces.cloud import PointCloudSurface
from drawbot.surfaces.mesh import MeshSurface


def box_mesh(size_m: float = 0.100, cells_per_side: int = 100) -> MeshSurface:
    """Closed cube; each side a grid of ``cells_per_side``^2 squares (1 mm by default),
    so the flat sides are finely tessellated for the parameterisation methods."""
    n = cells_per_side
    t = np.linspace(-size_m / 2, size_m / 2, n + 1)
    uu, vv = np.meshgrid(t, t, indexing="ij")
    u, v = uu.ravel(), vv.ravel()
    h = np.full_like(u, size_m / 2)
    sides = [np.column_stack(c) for c in (
        (u, v, h), (v, u, -h), (h, u, v), (-h, v, u), (v, h, u), (u, -h, v))]
    grid = _grid_faces(n, n)
    verts = np.vstack(sides)
    faces = np.vstack([grid + k * len(u) for k in range(6)])
    verts_q = np.round(verts / (size_m * 1e-9)).astype(np.int64)
    _, first, inverse = np.unique(verts_q, axis=0, return_index=True, return_inverse=True)
    mesh = MeshSurface(verts[first], inverse.ravel()[faces], name="box_mesh")
    return _outward(mesh, np.zeros(3))


def _grid_faces(n_rows: int, n_cols: int) -> np.ndarray:
    """Two triangles per cell of a (n_rows+1) x (n_cols+1) vertex grid (row-major)."""
    r, c = np.meshgrid(np.arange(n_rows), np.arange(n_cols), indexing="ij")
    a = (r * (n_cols + 1) + c).ravel()
    b, d = a + 1, a + n_cols + 1
    e = d + 1
    return np.concatenate([np.column_stack([a, d, e]), np.column_stack([a, e, b])])


def cylinder_mesh(radius_m: float = 0.050, length_m: float = 0.100,
                  n_segments: int = 180, n_rings: int = 100) -> MeshSurface:
    """Half-cylinder shell, axis along x, the top line at z = radius_m.

    The facets (``n_segments`` over the half turn) define the geometry; each
    flat facet is split along the axis into ``n_rings`` cells, which leaves the
    surface unchanged but keeps triangles small for parameterisation."""
    theta = np.linspace(-np.pi / 2, np.pi / 2, n_segments + 1)  # angle from +z towards +y
    x = np.linspace(-length_m / 2, length_m / 2, n_rings + 1)
    xx, tt = np.meshgrid(x, theta, indexing="ij")
    v = np.column_stack([xx.ravel(), radius_m * np.sin(tt.ravel()), radius_m * np.cos(tt.ravel())])
    f = _grid_faces(n_rings, n_segments)
    return _outward(MeshSurface(v, f, name="cylinder_mesh"), np.array([0.0, 0.0, -1.0]))


def sphere_mesh(radius_m: float = 0.050, n_bands: int = 180) -> MeshSurface:
    """UV hemisphere shell (z >= 0) with the pole axis along x."""
    polar = np.linspace(0.0, np.pi, n_bands + 1)[1:-1]  # from the +x pole
    azimuth = np.linspace(0.0, np.pi, n_bands + 1)  # 0: +y, pi/2: +z, pi: -y
    pp, aa = np.meshgrid(polar, azimuth, indexing="ij")
    ring = np.column_stack([np.cos(pp.ravel()), np.sin(pp.ravel()) * np.cos(aa.ravel()),
                            np.sin(pp.ravel()) * np.sin(aa.ravel())])
    n_rings, n_cols = len(polar), n_bands
    v = np.vstack([ring, [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]]]) * radius_m
    north, south = len(ring), len(ring) + 1
    body = _grid_faces(n_rings - 1, n_cols)
    cols = np.arange(n_cols)
    cap_n = np.column_stack([np.full(n_cols, north), cols, cols + 1])
    last = (n_rings - 1) * (n_cols + 1)
    cap_s = np.column_stack([np.full(n_cols, south), last + cols + 1, last + cols])
    f = np.vstack([body, cap_n, cap_s])
    return _outward(MeshSurface(v, f, name="sphere_mesh"), np.zeros(3))


def _outward(mesh: MeshSurface, inside_m: np.ndarray) -> MeshSurface:
    """Wind all faces so their normals point away from ``inside_m``."""
    v, f = mesh.vertices_m, mesh.faces.copy()
    centre = v[f].mean(axis=1)
    flip = np.einsum("ni,ni->n", mesh.face_normals, centre - inside_m) < 0
    f[flip] = f[flip][:, ::-1]
    return MeshSurface(v, f, name=mesh.name)


def _scan(height_fn: Callable[[np.ndarray, np.ndarray], np.ndarray], half_x_m: float, half_y_m: float, pixel_m: float,
          noise_m: float, seed: int, name: str, quantum_m: float = 2e-5) -> PointCloudSurface:
    """Top-down scan of z = height_fn(x, y) (NaN where there is no surface)."""
    rng = np.random.default_rng(seed)
    xs = np.arange(-half_x_m, half_x_m + 1e-12, pixel_m)
    ys = np.arange(-half_y_m, half_y_m + 1e-12, pixel_m)
    xx, yy = np.meshgrid(xs, ys, indexing="ij")
    xx = xx + rng.uniform(-0.1, 0.1, xx.shape) * pixel_m
    yy = yy + rng.uniform(-0.1, 0.1, yy.shape) * pixel_m
    zz = height_fn(xx, yy)
    keep = np.isfinite(zz)
    z = zz[keep] + rng.normal(0.0, noise_m, keep.sum())
    z = np.round(z / quantum_m) * quantum_m
    pts = np.column_stack([xx[keep], yy[keep], z])
    return PointCloudSurface(pts, name=name, viewpoint_m=np.array([0.0, 0.0, 1.0]))


def cylinder_cloud(radius_m: float = 0.048, length_m: float = 0.101, half_width_m: float = 0.0445,
                   pixel_m: float = 0.00087, noise_m: float = 1e-4, seed: int = 0
                   ) -> PointCloudSurface:
    """Scan of a cylinder lying along x; its top line at z = 0."""
    def height(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        with np.errstate(invalid="ignore"):
            z = np.sqrt(radius_m**2 - y**2) - radius_m
        return np.where(np.abs(y) <= half_width_m, z, np.nan)

    return _scan(height, length_m / 2, half_width_m, pixel_m, noise_m, seed, "cylinder_cloud")


def helmet_cloud(half_length_m: float = 0.0995, half_width_m: float = 0.083,
                 height_m: float = 0.072, pixel_m: float = 0.00078, noise_m: float = 1e-4,
                 seed: int = 1) -> PointCloudSurface:
    """Scan of a helmet-like shell: a squarish ellipsoidal dome (front along +y),
    slightly flattened at the back, 166 x 199 x 72 mm, its crown at z = 0."""
    def height(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        back = np.where(y < 0, 1.0 - 0.08 * (y / half_length_m) ** 2, 1.0)
        r = (np.abs(x / half_width_m) ** 2.3 + np.abs(y / half_length_m) ** 2.3) ** (1 / 2.3)
        with np.errstate(invalid="ignore"):
            z = height_m * back * np.sqrt(1.0 - np.minimum(r, 1.0) ** 2) - height_m
        return np.where(r <= 0.985, z, np.nan)

    return _scan(height, half_width_m, half_length_m, pixel_m, noise_m, seed, "helmet_cloud")


SURFACES: dict[str, Callable[..., Surface]] = {
    "box_mesh": box_mesh,
    "cylinder_mesh": cylinder_mesh,
    "sphere_mesh": sphere_mesh,
    "cylinder_cloud": cylinder_cloud,
    "helmet_cloud": helmet_cloud,
}
