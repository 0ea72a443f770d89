"""``drawbot-exec --check`` on input that used to pass it and fail (or mislead) later: each
is exit 2 and one ``file:line:col: key.path: reason`` line, before the robot moves."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from drawbot.cli.exec import main

TREE = """\
name: check_case
scene:
  target: {shape: cylinder, radius: 40mm, height: 100mm, position: [0.55, -0.12]}
subtrees:
  draw_with:
    params: {pen: null}
    root:
      sequence:
        memory: true
        children:
          - Pick: {pen: $pen}
          - DrawWithImpedance: {pen: $pen, force: 3N, speed: 20mm/s}
          - PlacePen: {pen: $pen}
tree:
  sequence:
    memory: true
    children:
      - MapStrokes: {artwork: circle, size: 30mm, height: 50mm, pens: [black]}
      - subtree: draw_with
        with: {pen: black}
"""

LINE = re.compile(r"^drawbot-exec: (?P<file>[^:]+):(?P<line>\d+):(?P<col>\d+): (?P<path>[^:]+): (?P<reason>.+)$")


def check(tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str) -> tuple[int, str, str]:
    tree = tmp_path / "tree.yaml"
    tree.write_text(text)
    status = main(["--check", str(tree)])
    out = capsys.readouterr()
    return status, out.out, out.err


def one_error(tmp_path: Path, capsys: pytest.CaptureFixture[str], old: str, new: str
              ) -> tuple[re.Match[str], str]:
    """The tree with ``old`` replaced by ``new`` fails --check with one line at ``new``'s line."""
    assert old in TREE
    text = TREE.replace(old, new, 1)
    status, _, err = check(tmp_path, capsys, text)
    lines = [line for line in err.splitlines() if line.strip()]
    assert status == 2 and len(lines) == 1, err
    match = LINE.match(lines[0])
    assert match is not None, lines[0]
    assert "Traceback" not in err
    return match, text


def line_of(text: str, needle: str) -> int:
    return next(i for i, line in enumerate(text.splitlines(), 1) if needle in line)


def test_the_template_passes_and_prints_its_pens(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    status, out, err = check(tmp_path, capsys, TREE)
    assert status == 0, err
    assert "layer 'circle' (#000000) -> black (listed)" in out
    assert re.search(r"tree\.yaml: OK \(\d+ nodes\)$", out.strip()), out


@pytest.mark.parametrize(("old", "new", "key"), [
    ("pens: [black]", "pens: [purple]", "MapStrokes.pens[0]"),
    ("- Pick: {pen: $pen}", "- Pick: {pen: purple}", "Pick.pen"),
    ("with: {pen: black}", "with: {pen: purple}", "Pick.pen"),  # through a subtree's parameter
])
def test_a_pen_the_rack_does_not_hold(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                     old: str, new: str, key: str) -> None:
    match, text = one_error(tmp_path, capsys, old, new)
    assert match["path"].endswith(key)
    assert int(match["line"]) == line_of(text, "purple")
    assert "no pen 'purple' in the rack; the rack holds: red, green, blue, black" in match["reason"]


def test_missing_svg_and_mesh_files_are_named_relative_to_the_tree(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    match, _ = one_error(tmp_path, capsys, "artwork: circle,", "artwork: svg, svg: art/none.svg,")
    assert match["path"].endswith("MapStrokes.svg")
    assert f"looked for {tmp_path / 'art' / 'none.svg'}" in match["reason"]
    match, text = one_error(tmp_path, capsys, "shape: cylinder,", "shape: mesh, mesh: none.obj,")
    assert match["path"] == "scene.target.mesh" and int(match["line"]) == line_of(text, "none.obj")
    assert "mesh file 'none.obj' does not exist" in match["reason"]


def test_paths_resolve_against_the_tree_file_not_the_working_directory(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "art").mkdir()
    (tmp_path / "art" / "a.svg").write_text(
        '<svg xmlns="http://www.w3.org/2000/svg" width="20mm" height="20mm" viewBox="0 0 20 20">'
        '<path d="M 2 2 L 18 18" stroke="#000000" fill="none"/></svg>')
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    status, out, err = check(tmp_path, capsys, TREE.replace("artwork: circle,", "artwork: svg, svg: art/a.svg,"))
    assert status == 0, err
    assert "-> black (listed)" in out


@pytest.mark.parametrize(("old", "new", "key", "reason"), [
    ("size: 30mm", "size: 30", "MapStrokes.size",
     "30 m is over the limit of 1 m for an artwork's size (a bare number is read in SI units, m; "
     "write '30mm' if you meant mm)"),
    ("radius: 40mm", "radius: 40", "scene.target.radius",
     "40 m is over the limit of 500 mm for a target's radius"),
    ("height: 100mm", "height: 1.5", "scene.target.height", "1.5 m is over the limit of 1 m"),
    ("force: 3N", "force: 60N", "DrawWithImpedance.force", "60 N is over the limit of 50 N for the drawing force"),
    ("speed: 20mm/s", "speed: 0.5", "DrawWithImpedance.speed", "500 mm/s is over the limit of 200 mm/s"),
    ("force: 3N", "force: -1N", "DrawWithImpedance.force", "-1 N is under the limit of 0.1 N for the drawing force"),
    ("force: 3N", "force: 0N", "DrawWithImpedance.force", "0 N is under the limit of 0.1 N for the drawing force"),
    ("speed: 20mm/s", "speed: 0mm/s", "DrawWithImpedance.speed",
     "0 m/s is under the limit of 0.5 mm/s for the drawing speed"),
])
def test_implausible_quantities_state_the_limit_and_the_unit(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], old: str, new: str, key: str, reason: str) -> None:
    match, text = one_error(tmp_path, capsys, old, new)
    assert match["path"].endswith(key)
    assert int(match["line"]) == line_of(text, new)
    assert reason in match["reason"]


def test_a_mesh_file_in_the_wrong_unit_is_refused_naming_its_size_and_units(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A 100 mm cube written in millimetres: read as metres it is 100 m (before, this ran and
    stopped with "internal error: ValueError: max_iter exceeded!"); with ``units: mm`` it
    passes and --check prints what the mesh is; ``units: mm`` on a file in metres makes it
    0.1 mm."""
    import trimesh

    trimesh.creation.box(extents=(100.0, 100.0, 100.0)).export(tmp_path / "cube_mm.stl")
    trimesh.creation.box(extents=(0.1, 0.1, 0.1)).export(tmp_path / "cube_m.stl")
    match, text = one_error(tmp_path, capsys, "shape: cylinder,", "shape: mesh, mesh: cube_mm.stl,")
    assert match["path"] == "scene.target.mesh" and int(match["line"]) == line_of(text, "cube_mm.stl")
    assert match["reason"].startswith("the mesh, read in metres at scale 1, is 100 x 100 x 100 m: over the "
                                      "limit of 1 m")
    assert "give the file's unit with 'units:' (m, cm, mm or in)" in match["reason"]
    status, out, err = check(tmp_path, capsys, TREE.replace("shape: cylinder,", "shape: mesh, mesh: cube_mm.stl, "
                                                            "units: mm,"))
    assert status == 0, err
    assert "target: mesh 'cube_mm.stl': 12 faces, 100 x 100 x 100 mm, watertight" in out
    match, _ = one_error(tmp_path, capsys, "shape: cylinder,", "shape: mesh, mesh: cube_m.stl, units: mm,")
    assert match["path"] == "scene.target.units"
    assert "read in millimetres at scale 1, is 0.1 x 0.1 x 0.1 mm: under the limit of 10 mm" in match["reason"]


def test_mesh_keys_on_a_primitive_and_a_mesh_beyond_repair_are_one_line(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    match, _ = one_error(tmp_path, capsys, "shape: cylinder,", "shape: cylinder, units: mm,")
    assert match["path"] == "scene.target.units"
    assert "'units' applies to a mesh file (shape: mesh), not to a cylinder" in match["reason"]
    (tmp_path / "fin.obj").write_text("v 0 0 0\nv 0.05 0 0\nv 0 0.05 0\nv 0 0 0.05\nv 0 0 -0.05\n"
                                      "f 1 2 3\nf 1 2 4\nf 1 2 5\n")
    match, _ = one_error(tmp_path, capsys, "shape: cylinder,", "shape: mesh, mesh: fin.obj,")
    assert match["path"] == "scene.target.mesh"
    assert match["reason"].startswith(f"{str(tmp_path / 'fin.obj')!r} is non-manifold: 1 edges")


def test_an_artwork_larger_than_the_target_can_hold(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    match, _ = one_error(tmp_path, capsys, "size: 30mm", "size: 600mm")
    assert match["path"].endswith("MapStrokes.size")
    # Half the girth of a 40 mm cylinder is pi * 40 = 126 mm.
    assert "the artwork is 600 x 600 mm" in match["reason"] and "at most 126 mm across" in match["reason"]
    match, _ = one_error(tmp_path, capsys, "height: 50mm", "height: 150mm")
    assert match["path"].endswith("MapStrokes.height")
    assert "anchor height 150 mm is outside the target (100 mm tall)" in match["reason"]


@pytest.mark.parametrize(("text", "named"), [("DRÄW", "'Ä' (U+00C4)"), ("D😀W", "'😀' (U+1F600)")])
def test_characters_the_font_lacks_are_named(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                            text: str, named: str) -> None:
    match, _ = one_error(tmp_path, capsys, "artwork: circle,", f'artwork: text, text: "{text}",')
    assert match["path"].endswith("MapStrokes.text")
    assert match["reason"] == f"font futural has no glyph for {named}"


def test_fewer_pens_than_layers_names_both_lists(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    match, _ = one_error(tmp_path, capsys, "artwork: circle, size: 30mm, height: 50mm, pens: [black]",
                         "artwork: face, size: 30mm, height: 50mm, pens: [black, red]")
    assert match["path"].endswith("MapStrokes.pens")
    assert "3 layers (outline, eyes, cheek) but 2 pen(s) are listed (black, red)" in match["reason"]


def test_a_drawing_pen_without_a_layer(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    match, _ = one_error(tmp_path, capsys, "pens: [black]", "pens: [red]")
    assert match["path"].endswith("DrawWithImpedance.pen")
    assert "works on pen 'black', but MapStrokes gives it no layer (layers by pen: red: circle)" in match["reason"]


def test_warnings_are_printed_at_check(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "fill.svg").write_text(
        '<svg xmlns="http://www.w3.org/2000/svg" width="40mm" height="40mm" viewBox="0 0 40 40">'
        '<rect id="box" x="2" y="2" width="10" height="10" fill="red"/>'
        '<circle cx="25" cy="25" r="8" stroke="#000000" fill="none"/></svg>')
    status, _, err = check(tmp_path, capsys, TREE.replace("artwork: circle,", "artwork: svg, svg: fill.svg,")
                           .replace("pens: [black]", "pens: [black, blue]"))
    assert status == 0, err
    assert "warning: " in err and "skipped 1 fill-only shape(s) with no stroke: box" in err
    assert "pens blue are listed but the artwork has only 1 layer(s)" in err


def test_a_target_out_of_the_arms_reach_and_a_negative_time_limit_are_refused(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    match, text = one_error(tmp_path, capsys, "position: [0.55, -0.12]", "position: [1.5, 0.0]")
    assert match["path"] == "scene.target.position" and int(match["line"]) == line_of(text, "[1.5, 0.0]")
    assert match["reason"].startswith("the target's nearest side is 1.46 m from the robot base, beyond what "
                                      "the arm reaches with a pen (1 m)")
    match, text = one_error(tmp_path, capsys, "scene:\n", "run: {max_sim_time: -5s}\nscene:\n")
    assert match["path"] == "run.max_sim_time" and int(match["line"]) == line_of(text, "-5s")
    assert "-5 s is under the limit of 1 ms for the run's sim-time limit" in match["reason"]


def test_a_target_standing_on_the_pen_rack_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    match, text = one_error(tmp_path, capsys, "position: [0.55, -0.12]", "position: [0.45, 0.25]")
    assert match["path"] == "scene.target" and int(match["line"]) == line_of(text, "[0.45, 0.25]")
    assert match["reason"].startswith("the target at (0.450, 0.250) m stands on the pen rack at (0.420, 0.300) m")
    status, _, err = check(tmp_path, capsys, TREE.replace("position: [0.55, -0.12]", "position: [0.5, 0.15]"))
    assert status == 0, err  # beside the rack, not on it


@pytest.mark.parametrize(("old", "new", "key", "reason"), [
    ("position: [0.55, -0.12]", "position: [0.4, 0.8]", "scene.target",
     "the target at (0.400, 0.800) m overhangs the table's +y edge by 340 mm"),
    ("position: [0.55, -0.12]", "position: [0.1, 0.0]", "scene.target",
     "the target at (0.100, 0.000) m stands on the robot's base"),
    ("name: check_case\nscene:\n", "name: check_case\nscene:\n  rack: {position: [0.42, 0.7]}\n", "scene.rack",
     "the pen rack at (0.420, 0.700) m overhangs the table's +y edge by"),
    ("scene:\n", "faults: {target: {offset: [80cm, 0mm, 0mm]}}\nscene:\n", "faults.target.offset",
     "the fault moves the target where it cannot stand: the target at (1.350, -0.120) m overhangs the table's +x "
     "edge by 140 mm"),
    ("scene:\n", "faults: {target: {offset: [0mm, 0mm, 5cm]}}\nscene:\n", "faults.target.offset",
     "a target fault moves the object on the table: its z must be 0, got 50 mm"),
    ("scene:\n", "faults: {grasp: {axial: -2mm}}\nscene:\n", "faults.grasp.axial",
     "-2 mm is under the limit of 0 m for a grasp fault's axial range"),
    ("scene:\n", "faults: {grasp: {axial: 30mm}}\nscene:\n", "faults.grasp.axial",
     "a slide of up to 30 mm would take the grip off pen 'red': it is held from 44.9 to 118.0 mm up its "
     "140 mm, 22.0 mm from its tip cone or top at the nearest"),
])
def test_a_scene_or_fault_that_puts_an_object_where_it_cannot_stand(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], old: str, new: str, key: str, reason: str) -> None:
    """Off the table, on the robot's base, or moved there by a fault (and a fault that would
    lift the object off the table, a negative fault range, or a slide off the pen): one line at the key."""
    match, _ = one_error(tmp_path, capsys, old, new)
    assert match["path"] == key, match[0]
    assert match["reason"].startswith(reason), match["reason"]


@pytest.mark.parametrize(("old", "new", "key", "reason"), [
    ("name: check_case\nscene:\n", "name: check_case\nscene:\n  rack: {slot_spacing: 10mm}\n", "scene.rack.slot_spacing",
     "the sleeves overlap: 10 mm is under a sleeve's outside width (23 mm"),
    ("name: check_case\nscene:\n", "name: check_case\nscene:\n  rack: {slot_inner: 5mm}\n", "scene.rack",
     "pen 'red' (12 mm across) does not fit in a sleeve of slot_inner 5 mm"),
    ("name: check_case\nscene:\n", "name: check_case\nscene:\n  rack: {depth: 200mm}\n", "scene.rack",
     "a sleeve 200 mm deep hides the barrel of pen 'red'"),
    ("scene:\n", "faults: {contact: {tip_friction: -1}}\nscene:\n", "faults.contact.tip_friction",
     "tip_friction must be at least 0"),
    ("scene:\n", "faults: {contact: {hold_force: 0N}}\nscene:\n", "faults.contact.hold_force",
     "the grip must hold with a positive force"),
    ("position: [0.55, -0.12]}", "position: [0.55, -0.12], colour: [2, 0, 0, 1]}", "scene.target.colour",
     "a colour is 4 values (RGBA) from 0 to 1"),
    ("position: [0.55, -0.12]}", "position: [0.55, -0.12], lateral_friction: -0.5}", "scene.target.lateral_friction",
     "a friction coefficient is at least 0"),
])
def test_a_rack_or_contact_no_pen_could_use(tmp_path: Path, capsys: pytest.CaptureFixture[str], old: str, new: str,
                                            key: str, reason: str) -> None:
    """Overlapping sleeves, a sleeve too narrow or too deep for the pens, negative friction, a
    grip without force, a colour outside 0..1: one line at the key."""
    match, _ = one_error(tmp_path, capsys, old, new)
    assert match["path"] == key, match[0]
    assert match["reason"].startswith(reason), match["reason"]


@pytest.mark.parametrize(("camera", "reason"), [
    ("{position: [0.5, 0.05, 0.05]}", "the camera at (0.500, 0.050, 0.050) m looking at (0.500, 0.050, 0.000) m does "
                                      "not see the target at (0.550, -0.120) m: it is 0.05 m from the camera"),
    ("{fov_y: 5deg}", "the camera at (0.500, 0.050, 1.000) m looking at (0.500, 0.050, 0.000) m does not see the "
                      "target at (0.550, -0.120) m: it projects to pixel"),
    ("{look_at: [0.5, 0.05, 1.0]}", "camera position and look_at must differ"),
])
def test_a_camera_that_cannot_see_the_target_or_rack(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                     camera: str, reason: str) -> None:
    match, _ = one_error(tmp_path, capsys, "name: check_case\nscene:\n", f"name: check_case\nscene:\n  camera: {camera}\n")
    assert match["path"] == "scene.camera", match[0]
    assert match["reason"].startswith(reason), match["reason"]


def test_an_artwork_that_runs_onto_the_face_the_target_stands_on(tmp_path: Path,
                                                                  capsys: pytest.CaptureFixture[str]) -> None:
    """A 30 mm circle anchored 8 mm up the cylinder maps round its bottom edge: MapStrokes
    would fail when the robot got there; --check maps it on the modelled target and says so."""
    match, text = one_error(tmp_path, capsys, "size: 30mm, height: 50mm", "size: 30mm, height: 8mm")
    assert match["path"].endswith(".MapStrokes") and int(match["line"]) == line_of(text, "height: 8mm")
    assert match["reason"].startswith("MapStrokes cannot map the artwork on the target: the mapped drawing runs "
                                      "onto the face the target stands on"), match["reason"]
    status, _, err = check(tmp_path, capsys, TREE.replace("height: 50mm", "height: 20mm"))
    assert status == 0, err
