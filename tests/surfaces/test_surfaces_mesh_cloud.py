import numpy as np
import pytest

from drawbot.errors import MappingError
from drawbot.surfaces import MeshSurface, PointCloudSurface, procedural
from drawbot.surfaces.reconstruct import smooth_mesh


@pytest.fixture(scope="module")
def sphere():
    return procedural.sphere_mesh()


def test_table_one_sphere_counts(sphere):
    assert sphere.vertices_m.shape == (32401, 3)
    assert sphere.faces.shape == (64440, 3)
    lo, hi = sphere.bounds_m
    assert np.allclose(hi - lo, [0.1, 0.1, 0.05], atol=1e-6)


def test_projection_is_exact_and_normals_outward(sphere):
    rng = np.random.default_rng(0)
    d = rng.normal(size=(500, 3))
    d[:, 2] = np.abs(d[:, 2]) + 0.2
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    proj = sphere.project(d * 0.052)
    # the faceted sphere lies within its chord sagitta (~2 um) of the true sphere
    assert np.abs(np.linalg.norm(proj.points_m, axis=1) - 0.05).max() < 5e-6
    assert np.all(np.einsum("ni,ni->n", proj.normals, d) > 0.99)
    assert proj.on_surface.all()


def test_beyond_the_rim_is_off_surface():
    cyl = procedural.cylinder_mesh()
    proj = cyl.project(np.array([[0.0, 0.0, 0.05], [0.08, 0.0, 0.05]]))
    assert proj.on_surface.tolist() == [True, False]


def test_box_is_closed_with_sharp_edges():
    box = procedural.box_mesh(cells_per_side=10)
    assert not box.boundary_edges.any()
    proj = box.project(np.array([[0.049, 0.0, 0.06]]))
    assert np.allclose(proj.normals[0], [0, 0, 1])


@pytest.mark.parametrize("vertices,faces,match", [
    (np.zeros((0, 3)), np.zeros((0, 3), dtype=int), "empty"),
    ([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, -1]],
     [[0, 1, 2], [0, 1, 3], [0, 1, 4]], "non-manifold"),
    ([[0, 0, 0], [1, 0, 0], [np.nan, 1, 0]], [[0, 1, 2]], "NaN"),
    ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 7]], "indices"),
])
def test_bad_meshes_are_clear_errors(vertices, faces, match):
    with pytest.raises(MappingError, match=match):
        MeshSurface(vertices, faces)


def test_mesh_file_round_trip_and_errors(tmp_path):
    import trimesh

    path = tmp_path / "cyl.ply"
    cyl = procedural.cylinder_mesh(n_rings=4)
    trimesh.Trimesh(cyl.vertices_m * 1e3, cyl.faces).export(path)
    loaded = MeshSurface.load(path, scale_to_m=1e-3)
    assert np.allclose(loaded.bounds_m[1], cyl.bounds_m[1], atol=1e-9)
    with pytest.raises(MappingError, match="not found"):
        MeshSurface.load(tmp_path / "missing.obj")
    empty = tmp_path / "empty.obj"
    empty.write_text("# nothing\n")
    with pytest.raises(MappingError):
        MeshSurface.load(empty)


def test_cloud_validation():
    rng = np.random.default_rng(0)
    with pytest.raises(MappingError, match="at least 100"):
        PointCloudSurface(rng.random((50, 3)))
    pts = rng.random((200, 3))
    pts[3, 1] = np.nan
    with pytest.raises(MappingError, match="NaN"):
        PointCloudSurface(pts)


def test_cloud_surface_is_near_truth_and_outward():
    cloud = procedural.cylinder_cloud()
    lo, hi = cloud.bounds_m
    assert np.allclose((hi - lo) * 1e3, [101, 89, 30.5], atol=1.5)
    y = np.linspace(-0.03, 0.03, 50)
    q = np.column_stack([np.zeros_like(y), y, np.zeros_like(y)])
    proj = cloud.project(q)
    r = np.linalg.norm(proj.points_m[:, 1:] - [0.0, -0.048], axis=1)
    assert np.abs(r - 0.048).max() < 1e-4  # noise is 0.1 mm per point
    assert np.all(proj.normals[:, 2] > 0.7)
    far = cloud.project(np.array([[0.0, 0.08, 0.0]]))
    assert not far.on_surface[0]


@pytest.fixture(scope="module")
def cylinder_cloud():
    return procedural.cylinder_cloud()


def test_ball_pivoting_builds_a_manifold_mesh(cylinder_cloud):
    import igl
    import potpourri3d as pp3d

    mesh = cylinder_cloud.as_mesh()
    assert len(mesh.faces) > 15000
    z = mesh.face_normals[:, 2]
    assert np.mean(z > 0) > 0.99
    # oriented 2-manifold with the scan's rim as its only boundary
    directed = np.concatenate([mesh.faces[:, [0, 1]], mesh.faces[:, [1, 2]],
                               mesh.faces[:, [2, 0]]])
    assert len(np.unique(directed, axis=0)) == len(directed)
    assert len(igl.boundary_loop_all(mesh.faces)) == 1
    pp3d.GeodesicTracer(mesh.vertices_m, mesh.faces)  # geometry-central accepts it


def test_smooth_mesh_lies_on_the_cloud_surface(cylinder_cloud):
    mesh = smooth_mesh(cylinder_cloud)
    r = np.linalg.norm(mesh.vertices_m[:, 1:] - [0.0, -0.048], axis=1)
    inner = np.abs(mesh.vertices_m[:, 1]) < 0.035
    assert np.abs(r[inner] - 0.048).std() < 3e-5  # raw points scatter by 1e-4
    assert np.all(mesh.face_normals[:, 2] > 0.0)  # no folded faces
