import numpy as np
import pytest
from mapsurfaces import surface as _surface
from mapsurfaces import top

from drawbot.errors import MappingError
from drawbot.mapping import MAPPERS, get_mapper, map_drawing
from drawbot.mapping.metrics import evaluate, global_errors_m, local_errors
from drawbot.strokes import shapes
from drawbot.strokes.model import Drawing, Stroke
from drawbot.surfaces import procedural


def surface(name):
    """The box at 50 cells a side (the default is finer than these tests need)."""
    return _surface(name, cells_per_side=50) if name == "box_mesh" else _surface(name)


SMALL = shapes.lattice_drawing(0.030, 4, 31)
X = np.array([1.0, 0.0, 0.0])
FAST = ["baseline", "di_sparse", "ei", "si", "ii", "arcwalk", "chebyshev", "geodesic"]


@pytest.mark.parametrize("name", ["box_mesh", "cylinder_mesh", "sphere_mesh", "cylinder_cloud"])
@pytest.mark.parametrize("method", FAST)
def test_every_method_stays_on_the_surface(name, method):
    s = surface(name)
    mapped = map_drawing(SMALL, s, top(s), X, method=method)
    m = evaluate(mapped, s)
    tolerance = 1e-4 if name.endswith("mesh") else 3e-4  # 0.1 mm on meshes
    assert m.off_surface_max_m < tolerance
    for _, path in mapped.paths():
        assert np.allclose(np.linalg.norm(path.normals, axis=1), 1.0)


def unrolled_cylinder(page, radius=0.05):
    a = page[:, 1] / radius
    return np.column_stack([page[:, 0], radius * np.sin(a), radius * np.cos(a)])


@pytest.mark.parametrize("method", ["chebyshev", "arcwalk", "ii", "ei", "geodesic"])
def test_cylinder_matches_the_analytic_unrolling(method):
    s = surface("cylinder_mesh")
    drawing = shapes.lattice_drawing(0.080, 9, 81)
    mapped = map_drawing(drawing, s, top(s), X, method=method)
    worst = max(np.linalg.norm(path.points_m - unrolled_cylinder(stroke.points_m), axis=1).max()
                for stroke, path in mapped.paths())
    assert worst < 5e-5  # 0.05 mm


def exp_map_sphere(page, radius=0.05):
    r = np.linalg.norm(page, axis=1)
    safe = np.where(r > 0, r, 1.0)
    d = page / safe[:, None]
    s = np.sin(r / radius) * radius
    return np.column_stack([d[:, 0] * s, d[:, 1] * s, radius * np.cos(r / radius)])


@pytest.mark.parametrize("method", ["chebyshev", "arcwalk", "geodesic"])
def test_sphere_axes_follow_the_exact_exponential_map(method):
    s = surface("sphere_mesh")
    t = np.linspace(-0.03, 0.03, 61)
    axes = Drawing.single([Stroke(np.column_stack([t, 0 * t])), Stroke(np.column_stack([0 * t, t]))])
    mapped = map_drawing(axes, s, top(s), X, method=method)
    for stroke, path in mapped.paths():
        err = np.linalg.norm(path.points_m - exp_map_sphere(stroke.points_m), axis=1)
        assert err.max() < 5e-5


def test_chebyshev_lattice_on_sphere_keeps_lengths_and_crossings():
    s = surface("sphere_mesh")
    mapped = map_drawing(shapes.lattice_drawing(0.060, 7, 61), s, top(s), X, "chebyshev")
    assert np.abs(local_errors(mapped)).mean() < 1e-5
    g = np.abs(global_errors_m(mapped))
    assert len(g) == 49 and g.mean() < 5e-4


def test_ei_has_the_known_floor_and_arcwalk_removes_it():
    s = surface("sphere_mesh")
    d = shapes.lattice_drawing(0.060, 7, 61)
    ei = np.abs(local_errors(map_drawing(d, s, top(s), X, "ei"))).mean()
    arc = np.abs(local_errors(map_drawing(d, s, top(s), X, "arcwalk"))).mean()
    assert 5e-5 < ei < 2e-4
    assert arc < 1e-5


@pytest.mark.parametrize("method", ["baseline", "ei", "arcwalk", "chebyshev", "ii", "geodesic"])
def test_drawing_too_large_names_the_stroke(method):
    s = surface("sphere_mesh")
    big = shapes.lattice_drawing(0.200, 3, 201)
    with pytest.raises(MappingError, match=r"stroke \d+ of layer 'lattice'.* mm"):
        map_drawing(big, s, top(s), X, method=method)


def test_anchor_off_surface_and_bad_orientation():
    s = surface("sphere_mesh")
    with pytest.raises(MappingError, match="off surface"):
        map_drawing(SMALL, s, [0.0, 0.0, 0.08], X)
    with pytest.raises(MappingError, match="parallel"):
        map_drawing(SMALL, s, top(s), [0.0, 0.0, 1.0])
    with pytest.raises(MappingError, match="no strokes"):
        map_drawing(Drawing(()), s, top(s), X)


def test_unknown_method_lists_known_ones():
    with pytest.raises(MappingError, match="chebyshev"):
        get_mapper("nope")
    assert {"baseline", "di", "di_sparse", "ei", "si", "ii"} <= set(MAPPERS)


def test_layers_are_kept():
    s = surface("cylinder_mesh")
    face = shapes.pig_face(0.04)
    mapped = map_drawing(face, s, top(s), X)
    assert [layer.name for layer in mapped.layers] == [layer.name for layer in face.layers]
    assert [len(layer.paths) for layer in mapped.layers] == [len(layer) for layer in face.layers]
    for stroke, path in mapped.paths():
        assert len(path) == len(stroke)
        assert path.arc_length_m[-1] == pytest.approx(stroke.length_m, rel=0.01)


def test_closed_strokes_count_their_closing_gap():
    s = surface("sphere_mesh")
    ring = Drawing.single([shapes.circle(0.030, 188)])
    walked = global_errors_m(map_drawing(ring, s, top(s), X, "arcwalk"))
    decal = global_errors_m(map_drawing(ring, s, top(s), X, "geodesic"))
    assert len(walked) == len(decal) == 1
    assert walked[0] > 5e-4  # the walk does not come back to its start on the sphere
    assert abs(decal[0]) < 1e-9


def test_geodesic_keeps_distances_from_an_anchor_between_vertices():
    s = surface("sphere_mesh")
    theta = 0.2
    anchor = 0.05 * np.array([np.sin(theta) * 0.3, np.sin(theta), np.cos(theta)])
    anchor *= 0.05 / np.linalg.norm(anchor)
    assert np.linalg.norm(s.vertices_m - anchor, axis=1).min() > 1e-4
    mapped = map_drawing(shapes.lattice_drawing(0.040, 5, 41), s, anchor, X, "geodesic")
    a = s.project(anchor[None]).points_m[0]
    for stroke, path in mapped.paths():
        cos = path.points_m @ a / (np.linalg.norm(path.points_m, axis=1) * np.linalg.norm(a))
        geodesic_m = 0.05 * np.arccos(np.clip(cos, -1.0, 1.0))
        assert np.abs(geodesic_m - np.linalg.norm(stroke.points_m, axis=1)).max() < 5e-5


def test_parameterisations_and_ei_work_on_a_cloud():
    s = surface("cylinder_cloud")
    d = shapes.lattice_drawing(0.060, 7, 61)
    ii = evaluate(map_drawing(d, s, top(s), X, "ii"), s)
    si = evaluate(map_drawing(d, s, top(s), X, "si"), s)
    ei = evaluate(map_drawing(d, s, top(s), X, "ei"), s)
    assert ii.local_mean < 5e-4 and ii.global_mean_m < 1e-9
    assert si.local_mean < 0.5  # snaps to vertices 0.9 mm apart: poor, but it maps
    assert ei.local_mean < 5e-4


def test_geodesic_walks_its_rays_where_the_tracer_is_unavailable():
    s = procedural.cylinder_mesh()
    s.__dict__["_geodesic_tracer"] = (s, None)  # as for a mesh geometry-central rejects
    drawing = shapes.lattice_drawing(0.060, 7, 61)
    mapped = map_drawing(drawing, s, top(s), X, method="geodesic")
    worst = max(np.linalg.norm(path.points_m - unrolled_cylinder(stroke.points_m), axis=1).max()
                for stroke, path in mapped.paths())
    assert worst < 5e-5
