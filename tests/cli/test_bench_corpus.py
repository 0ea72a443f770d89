"""The object corpus: seeded, regenerable, of the kinds and awkward files it promises."""

from __future__ import annotations

import hashlib
import re
from pathlib import Path

import numpy as np
import pytest
import trimesh

from drawbot.bench.corpus import SIZE_RANGE_M, build_corpus, object_height


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_the_corpus_is_seeded_and_holds_what_it_promises(tmp_path: Path) -> None:
    a = build_corpus(tmp_path / "a", seed=0)
    some = {"vase", "blob_b", "random_urdf_b", "duck"}
    b = build_corpus(tmp_path / "b", seed=0, only=some)
    assert len(a) >= 24
    assert [c.name for c in b] == [c.name for c in a if c.name in some]
    assert [digest(c.mesh) for c in a if c.name in some] == [digest(c.mesh) for c in b]  # same seed, same files
    kinds = " ".join(c.kind for c in a)
    for kind in ("revolved", "torus", "capsule", "cone", "frustum", "superquadric", "rounded box", "blob",
                 "random_urdfs", "soccerball", "teddy", "duck"):
        assert kind in kinds, kind
    notes = [n for c in a for n in c.notes]
    for note in ("mm", "y-up", "seams", "open"):
        assert note in notes, note
    assert {c.mesh.suffix for c in a} >= {".obj", ".stl", ".ply", ".off", ".glb"}
    assert {c.artwork["artwork"] for c in a} == {"circle", "text", "star"}
    for case in a:
        mesh = trimesh.load(case.mesh, force="mesh", process=False)
        factor = (1e-3 if case.units == "mm" else 1.0) * case.scale
        assert SIZE_RANGE_M[0] - 1e-6 <= float(np.max(mesh.extents)) * factor <= SIZE_RANGE_M[1] + 1e-6, case.name
        assert object_height(case) > 0.02, case.name
    other = build_corpus(tmp_path / "c", seed=1, only={"vase", "blob_b"})
    assert [digest(c.mesh) for c in other] != [digest(c.mesh) for c in a if c.name in ("vase", "blob_b")]


def test_files_are_as_awkward_as_their_notes_say(tmp_path: Path) -> None:
    cases = {c.name: c for c in build_corpus(tmp_path, seed=0, only={"bottle", "bottle_yup", "capsule_standing",
                                                                      "bowl"})}
    bottle, upright = cases["bottle_yup"], cases["bottle"]
    v = trimesh.load(bottle.mesh, force="mesh", process=False).vertices
    assert np.ptp(v[:, 1]) > np.ptp(v[:, 2])  # written y-up: tall along y
    assert bottle.rpy_deg == (90.0, 0.0, 0.0) and bottle.units == "mm"
    assert np.max(trimesh.load(upright.mesh, force="mesh", process=False).extents) > 50  # millimetres
    seamed = trimesh.load(cases["capsule_standing"].mesh, force="mesh", process=False)
    assert len(seamed.vertices) == 3 * len(seamed.faces)  # every face its own vertices
    bowl = trimesh.load(cases["bowl"].mesh, force="mesh", process=False)
    assert not bowl.is_watertight  # an open shell


def test_a_down_facing_anchor_fails_the_check_and_the_placement_moves_it(tmp_path: Path,
                                                                        capsys: pytest.CaptureFixture[str]) -> None:
    """The bowl's drawn anchor sits on its outside where it flares under: ``--check`` names the
    normal and the height in one line; the corpus's placement rule moves it up to where the
    tree passes."""
    from drawbot.bench.objects import write_trees
    from drawbot.cli.exec import main as exec_main

    [(case, drawn)] = write_trees(tmp_path / "drawn", 0, ["bowl"], as_drawn=True)
    assert exec_main(["--check", str(drawn)]) != 0
    line = [ln for ln in capsys.readouterr().err.splitlines() if "pen cannot reach" in ln]
    assert len(line) == 1 and re.search(r"normal elevation -\d+ deg at height \d+ mm", line[0]), line
    [(_, placed)] = write_trees(tmp_path / "placed", 0, ["bowl"])
    assert "placement: bowl: " in capsys.readouterr().out
    assert exec_main(["--check", str(placed)]) == 0


def test_an_object_side_on_to_the_robot_is_drawn_on_a_side_turned_toward_it(tmp_path: Path,
                                                                            capsys: pytest.CaptureFixture[str]) -> None:
    """The teddy meets the anchor ray side-on at every height from the robot's side: the
    placement turns to a side off it, writes that side as MapStrokes' ``azimuth``, and the
    tree passes ``--check``."""
    import yaml

    from drawbot.bench.objects import write_trees
    from drawbot.cli.exec import main as exec_main

    [(case, path)] = write_trees(tmp_path, 0, ["teddy"])
    assert re.search(r"placement: teddy: .* deg off the robot's", capsys.readouterr().out)
    tree = yaml.safe_load(path.read_text())
    mapping = next(c["MapStrokes"] for c in tree["tree"]["sequence"]["children"] if "MapStrokes" in c)
    x, y = case.target()["position"]
    turned = float(mapping["azimuth"].removesuffix("deg")) - np.degrees(np.arctan2(-y, -x))
    assert 14.0 < abs(turned) < 46.0
    assert exec_main(["--check", str(path)]) == 0
