"""Mesh files as targets: every format loads, units and rpy stand a file upright at its size,
seams are welded, inverted normals turned out, open shells kept open with outward normals,
and what cannot be repaired is one error naming the file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

from drawbot.config.scene import TargetSpec
from drawbot.errors import ConfigError
from drawbot.surfaces.targets import load_mesh_file, target_facts, target_mesh

R, H = 0.04, 0.10  # the cylinder of trees/circle_cylinder.yaml [m]


def cylinder() -> trimesh.Trimesh:
    return trimesh.creation.cylinder(radius=R, height=H, sections=64)


def write_seamed_obj(mesh: trimesh.Trimesh, path: Path) -> None:
    """An OBJ as texture-mapping tools write one: the side unrolled into one UV chart with a
    seam where the angle wraps, each cap in a chart of its own; a reader splits the vertices
    along the seam and the rims."""
    corners = mesh.vertices[mesh.faces]  # (F, 3, 3)
    u = (np.arctan2(corners[..., 1], corners[..., 0]) % (2 * np.pi)) / (2 * np.pi)
    wraps = (u.max(axis=1) - u.min(axis=1)) > 0.5
    u[wraps] = np.where(u[wraps] < 0.5, u[wraps] + 1.0, u[wraps])
    uv = np.stack([u, corners[..., 2] / H + 0.5], axis=-1)
    cap = np.abs(mesh.face_normals[:, 2]) > 0.9
    top = (mesh.face_normals[:, 2] > 0)[:, None]
    uv[cap] = 0.25 * corners[cap][..., :2] / R + np.where(top[cap], 2.5, 3.5)[..., None]
    lines = [f"v {x:.9f} {y:.9f} {z:.9f}" for x, y, z in mesh.vertices]
    lines += [f"vt {a:.6f} {b:.6f}" for a, b in uv.reshape(-1, 2)]
    for i, (a, b, c) in enumerate(mesh.faces + 1):
        lines.append(f"f {a}/{3 * i + 1} {b}/{3 * i + 2} {c}/{3 * i + 3}")
    path.write_text("\n".join(lines) + "\n")


def outward_fraction(mesh: trimesh.Trimesh) -> float:
    """Area share of faces whose normal points away from the mesh's centre (1 for a convex
    shape with outward normals)."""
    centre = 0.5 * (mesh.bounds[0] + mesh.bounds[1])
    out = np.einsum("ij,ij->i", mesh.face_normals, mesh.triangles_center - centre) > 0
    return float(mesh.area_faces[out].sum() / mesh.area)


def test_an_obj_split_along_texture_seams_is_welded_watertight(tmp_path: Path) -> None:
    path = tmp_path / "seamed.obj"
    write_seamed_obj(cylinder(), path)
    split = trimesh.load(path, force="mesh")  # trimesh's default keeps the seams
    assert not split.is_watertight and len(split.vertices) > len(cylinder().vertices)
    mesh, facts = load_mesh_file(TargetSpec(shape="mesh", mesh=str(path)))
    assert len(mesh.vertices) == len(cylinder().vertices) < len(split.vertices)
    assert mesh.is_watertight and facts.watertight and facts.open_edges == 0
    welded = [int(r.split()[1]) for r in facts.repairs if r.startswith("welded ")]
    assert welded and welded[0] >= len(split.vertices) - len(mesh.vertices)
    assert mesh.volume == pytest.approx(cylinder().volume, rel=1e-6)


def test_inverted_normals_are_turned_outward(tmp_path: Path) -> None:
    inverted = cylinder()
    inverted.invert()
    assert inverted.volume < 0
    inverted.export(tmp_path / "inverted.ply")
    mesh, facts = load_mesh_file(TargetSpec(shape="mesh", mesh=str(tmp_path / "inverted.ply")))
    assert mesh.volume > 0 and mesh.volume == pytest.approx(cylinder().volume, rel=1e-5)
    assert outward_fraction(mesh) == pytest.approx(1.0)
    assert facts.repairs == (f"turned outward the {len(mesh.faces)} faces of closed parts whose normals pointed in",)


def test_faces_wound_against_their_neighbours_are_rewound(tmp_path: Path) -> None:
    m = cylinder()
    faces = m.faces.copy()
    faces[::7] = faces[::7, ::-1]
    trimesh.Trimesh(m.vertices, faces, process=False).export(tmp_path / "mixed.off")
    mesh, facts = load_mesh_file(TargetSpec(shape="mesh", mesh=str(tmp_path / "mixed.off")))
    assert mesh.is_winding_consistent and mesh.volume > 0 and outward_fraction(mesh) == pytest.approx(1.0)
    assert any(r.startswith("re-wound") for r in facts.repairs)


def test_a_y_up_file_in_millimetres_stands_upright_at_its_size(tmp_path: Path) -> None:
    # A box 40 mm wide (x), 100 mm tall along y, 60 mm deep (z), written in millimetres.
    trimesh.creation.box(extents=(40.0, 100.0, 60.0)).export(tmp_path / "yup.stl")
    spec = TargetSpec(shape="mesh", mesh=str(tmp_path / "yup.stl"), units="mm", rpy=(np.pi / 2, 0.0, 0.0))
    mesh = target_mesh(spec)
    lo, hi = mesh.bounds
    # Roll +90 deg about x takes +y to +z and +z to -y: 40 x 60 x 100 mm, resting on z = 0.
    np.testing.assert_allclose(hi - lo, [0.040, 0.060, 0.100], atol=1e-9)
    assert lo[2] == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(0.5 * (lo[:2] + hi[:2]), 0.0, atol=1e-12)
    assert target_facts(spec).extents_m == pytest.approx((0.040, 0.060, 0.100))
    # units and scale multiply: inches at scale 0.5
    inches = TargetSpec(shape="mesh", mesh=str(tmp_path / "yup.stl"), units="in", scale=0.5)
    np.testing.assert_allclose(np.ptp(target_mesh(inches).vertices, axis=0),
                               np.array([40.0, 100.0, 60.0]) * 0.0254 * 0.5, rtol=1e-9)


@pytest.mark.parametrize("suffix", ["obj", "stl", "ply", "off", "glb"])
def test_every_format_loads_the_same_surface(tmp_path: Path, suffix: str) -> None:
    path = tmp_path / f"cylinder.{suffix}"
    cylinder().export(path)
    mesh, facts = load_mesh_file(TargetSpec(shape="mesh", mesh=str(path)))
    assert facts.watertight and facts.faces == len(cylinder().faces) and facts.parts == 1
    np.testing.assert_allclose(facts.extents_m, [2 * R, 2 * R, H], atol=1e-6)
    assert mesh.volume == pytest.approx(cylinder().volume, rel=1e-5)


def test_the_meshes_of_a_glb_scene_are_joined_in_their_poses(tmp_path: Path) -> None:
    scene = trimesh.Scene()
    scene.add_geometry(trimesh.creation.box(extents=(0.05, 0.05, 0.02)), node_name="base")
    scene.add_geometry(cylinder(), node_name="post",
                       transform=trimesh.transformations.translation_matrix([0.0, 0.0, 0.06]))
    scene.export(tmp_path / "two.glb")
    mesh, facts = load_mesh_file(TargetSpec(shape="mesh", mesh=str(tmp_path / "two.glb")))
    assert facts.parts == 2 and "2 meshes joined" in facts.describe()
    assert len(mesh.faces) == 12 + len(cylinder().faces)
    np.testing.assert_allclose(facts.extents_m, [2 * R, 2 * R, 0.06 + 0.5 * H + 0.01], atol=1e-6)


def test_an_open_shell_stays_open_with_its_normals_facing_out(tmp_path: Path) -> None:
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.06)
    bowl = trimesh.Trimesh(sphere.vertices, sphere.faces[sphere.triangles_center[:, 2] < 0])
    bowl.remove_unreferenced_vertices()
    bowl.invert()  # normals into the bowl: the loader turns them out
    bowl.export(tmp_path / "bowl.ply")
    mesh, facts = load_mesh_file(TargetSpec(shape="mesh", mesh=str(tmp_path / "bowl.ply")))
    assert not facts.watertight and facts.open_edges > 0 and "open (" in facts.describe()
    assert outward_fraction(mesh) == pytest.approx(1.0)
    assert any("open parts" in r for r in facts.repairs)


def test_faces_given_twice_or_without_area_are_dropped(tmp_path: Path) -> None:
    m = cylinder()
    # a two-sided export (each face also reversed) and a face of three points in a line
    v = np.vstack([m.vertices, [[0.0, 0.0, 0.0], [0.01, 0.0, 0.0], [0.02, 0.0, 0.0]]])
    n = len(m.vertices)
    faces = np.vstack([m.faces, m.faces[:, ::-1], [[n, n + 1, n + 2]]])
    trimesh.Trimesh(v, faces, process=False).export(tmp_path / "doubled.ply")
    mesh, facts = load_mesh_file(TargetSpec(shape="mesh", mesh=str(tmp_path / "doubled.ply")))
    assert len(mesh.faces) == len(m.faces) and len(mesh.vertices) == n and mesh.is_watertight
    assert f"removed {len(m.faces)} duplicate faces" in facts.repairs
    assert "removed 1 degenerate faces" in facts.repairs


def test_what_cannot_be_repaired_is_one_error_naming_the_file(tmp_path: Path) -> None:
    fin = tmp_path / "fin.obj"  # three triangles on one edge
    fin.write_text("v 0 0 0\nv 0.05 0 0\nv 0 0.05 0\nv 0 0 0.05\nv 0 0 -0.05\nf 1 2 3\nf 1 2 4\nf 1 2 5\n")
    with pytest.raises(ConfigError, match=r"fin\.obj' is non-manifold: 1 edges are each shared"):
        load_mesh_file(TargetSpec(shape="mesh", mesh=str(fin)))
    empty = tmp_path / "empty.obj"
    empty.write_text("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n")
    with pytest.raises(ConfigError, match="no triangles of any area"):
        load_mesh_file(TargetSpec(shape="mesh", mesh=str(empty)))
    (tmp_path / "junk.stl").write_bytes(b"\x00\x01 not a mesh")
    with pytest.raises(ConfigError, match=r"junk\.stl"):
        load_mesh_file(TargetSpec(shape="mesh", mesh=str(tmp_path / "junk.stl")))


def test_a_changed_file_is_read_again(tmp_path: Path) -> None:
    path = tmp_path / "block.stl"
    trimesh.creation.box(extents=(0.02, 0.02, 0.02)).export(path)
    spec = TargetSpec(shape="mesh", mesh=str(path))
    assert target_facts(spec).extents_m == pytest.approx((0.02, 0.02, 0.02))
    trimesh.creation.box(extents=(0.03, 0.02, 0.04)).export(path)
    assert target_facts(spec).extents_m == pytest.approx((0.03, 0.02, 0.04))
