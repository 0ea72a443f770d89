import numpy as np
import pytest
from mapsurfaces import surface, top

from drawbot.mapping.base import tangent_frame
from drawbot.mapping.chebyshev import _cone_and, build_net


def queries(s, n=400, seed=0):
    """Points near the surface, well off it and beyond its edge."""
    rng = np.random.default_rng(seed)
    pts, _ = s.samples(n, seed)
    pts = pts[rng.choice(len(pts), n, replace=False)]
    lo, hi = s.bounds_m
    return np.vstack([pts + rng.normal(0, 2e-4, pts.shape), pts + rng.normal(0, 5e-3, pts.shape),
                      rng.uniform(lo - 0.02, hi + 0.02, (n, 3))])


@pytest.mark.parametrize("name", ["cylinder_mesh", "sphere_mesh"])
def test_mesh_project_points_is_project(name):
    s = surface(name)
    q = queries(s)
    pts, nrm, on = s.project_points(q)
    proj = s.project(q)
    assert np.array_equal(pts, proj.points_m) and np.array_equal(nrm, proj.normals)
    assert np.array_equal(on, proj.on_surface) and not on.all()
    assert np.allclose(proj.distance_m, np.linalg.norm(q - pts, axis=1), rtol=0, atol=0)
    empty = s.project_points(np.zeros((0, 3)))
    assert [a.shape for a in empty] == [(0, 3), (0, 3), (0,)]


def test_cloud_project_points_matches_project():
    s = surface("cylinder_cloud")
    q = queries(s)
    pts, nrm, on = s.project_points(q)
    proj = s.project(q)
    assert np.abs(pts - proj.points_m).max() < 1e-12
    assert np.abs(nrm - proj.normals).max() < 1e-12
    assert np.array_equal(on, proj.on_surface) and not on.all()


def test_cone_and_is_the_predecessor_recursion():
    rng = np.random.default_rng(3)
    good = rng.random((9, 11)) > 0.08
    i0, j0 = 4, 6
    good[i0, j0] = True
    want = np.zeros_like(good)
    order = sorted(np.ndindex(good.shape), key=lambda ij: abs(ij[0] - i0) + abs(ij[1] - j0))
    for i, j in order:
        si, sj = np.sign(i - i0), np.sign(j - j0)
        preds = [(i - si, j) if si else (i, j - sj), (i, j - sj) if sj else (i - si, j)]
        want[i, j] = good[i, j] and ((i, j) == (i0, j0) or all(want[p] for p in preds))
    assert np.array_equal(_cone_and(good, i0, j0), want)


@pytest.mark.parametrize("name", ["sphere_mesh", "cylinder_cloud"])
def test_net_edges_keep_the_spacing_and_stop_at_the_edge(name):
    s = surface(name)
    frame = tangent_frame(s, top(s), [1.0, 0.0, 0.0])
    h = 1e-3
    net = build_net(s, frame, h, (-30, 25), (-70, 65))
    x, ok = net.nodes_m, net.ok
    along_i = np.linalg.norm(np.diff(x, axis=0), axis=2)[ok[1:] & ok[:-1]]
    along_j = np.linalg.norm(np.diff(x, axis=1), axis=2)[ok[:, 1:] & ok[:, :-1]]
    assert np.abs(along_i - h).max() < 1e-12 and np.abs(along_j - h).max() < 1e-12
    assert ok[30, 70] and not ok.all()  # the anchor; the ends of the j range are off the surface
    # every good node is reached through good nodes only
    assert np.array_equal(_cone_and(ok, 30, 70), ok)
    assert np.allclose(np.linalg.norm(net.normals[ok], axis=1), 1.0)
