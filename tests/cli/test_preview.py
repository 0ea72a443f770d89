"""drawbot-exec --preview: the artwork as parsed, fitted and mapped, before any motion."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from matplotlib import image as mpimg

from drawbot.cli.exec import main

SVG_NS = "{http://www.w3.org/2000/svg}"

# Two Inkscape layers; the first's path sits in a translated and scaled group, the second
# layer is translated itself. In SVG user units, after the transforms:
#   outline (red):  (10, 5) -> (50, 5) -> (50, 25)     [translate(10 5) scale(2) of (0,0) (20,0) (20,10)]
#   detail (blue):  (10, 30) -> (50, 30)               [translate(0 30) of (10,0) (50,0)]
ART = """<svg xmlns="http://www.w3.org/2000/svg" xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape"
     width="100" height="50" viewBox="0 0 100 50">
  <g inkscape:groupmode="layer" inkscape:label="outline">
    <g transform="translate(10 5) scale(2)">
      <path d="M 0 0 L 20 0 L 20 10" stroke="#ff0000" fill="none"/>
    </g>
  </g>
  <g inkscape:groupmode="layer" inkscape:label="detail" transform="translate(0 30)">
    <polyline points="10,0 50,0" stroke="#0000ff" fill="none"/>
  </g>
</svg>
"""

# The same points with the page y up (y = -y_svg): x 10..50, y -30..-5, so 40 x 25 units. Fit to
# size 40 mm scales the larger side to 40 mm (1 mm a unit) and centres the bounds' middle
# (30, -17.5) on the page origin:
EXPECTED_MM = {
    "outline": [(-20.0, 12.5), (20.0, 12.5), (20.0, -7.5)],
    "detail": [(-20.0, -12.5), (20.0, -12.5)],
}

TREE = """name: art_preview
scene:
  target: {{shape: cylinder, radius: 40mm, height: 100mm, position: [0.55, -0.12]}}
tree:
  sequence:
    name: art_preview
    memory: true
    children:
      - MapStrokes: {{{mapstrokes}}}
"""


def write_tree(folder: Path, mapstrokes: str, name: str = "tree.yaml") -> Path:
    (folder / "art.svg").write_text(ART)
    path = folder / name
    path.write_text(TREE.format(mapstrokes=mapstrokes))
    return path


def preview(tree: Path, out: Path, capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    status = main([str(tree), "--preview", "--out", str(out)])
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def polyline(corners: list[tuple[float, float]], spacing_mm: float) -> np.ndarray:
    """The corners' polyline sampled every ``spacing_mm`` along it (its length a multiple)."""
    c = np.asarray(corners)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(c, axis=0), axis=1))])
    t = np.arange(0.0, s[-1] + 1e-9, spacing_mm)
    return np.column_stack([np.interp(t, s, c[:, 0]), np.interp(t, s, c[:, 1])])


@pytest.fixture(scope="module")
def art_preview(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    folder = tmp_path_factory.mktemp("art")
    tree = write_tree(folder, "artwork: svg, svg: art.svg, size: 40mm, height: 50mm, pens: {outline: red}")
    out = folder / "out"
    assert main([str(tree), "--preview", "--out", str(out)]) == 0
    return tree, out


def test_strokes_json_has_the_layers_pens_and_fitted_strokes_in_mm(art_preview: tuple[Path, Path]) -> None:
    doc = json.loads((art_preview[1] / "strokes.json").read_text())
    layers = doc["layers"]
    assert [(x["name"], x["colour"], x["pen"], x["how"]) for x in layers] == [
        ("outline", "#ff0000", "red", "named"), ("detail", "#0000ff", "blue", "nearest colour")]
    assert doc["size_mm"] == pytest.approx([40.0, 25.0], abs=1e-3)
    for layer in layers:
        (stroke,) = layer["strokes"]
        # resampled every 1 mm (the default spacing) along the fitted polyline: 60 mm and 40 mm
        assert np.asarray(stroke) == pytest.approx(polyline(EXPECTED_MM[layer["name"]], 1.0), abs=1e-3)
    assert np.asarray(layers[0]["strokes"][0][40]) == pytest.approx([20.0, 12.5], abs=1e-3)  # the corner


def test_strokes_json_has_the_mapping_figures(art_preview: tuple[Path, Path]) -> None:
    doc = json.loads((art_preview[1] / "strokes.json").read_text())
    overall = doc["mapping"]
    assert overall["method"] == "geodesic" and overall["on"] == "target model"
    for figures in [overall, *overall["pens"].values(), *(x["mapping"] for x in doc["layers"])]:
        # a 40 mm drawing on a 40 mm cylinder: lengths kept to 1 %, on the surface to 0.1 mm
        assert 0.0 <= figures["local_mean"] <= figures["local_max"] < 0.01
        assert figures["off_surface_max_mm"] < 0.1
    assert sorted(overall["pens"]) == ["blue", "red"]


def test_preview_svg_has_a_polyline_per_stroke_and_dotted_travel(tmp_path: Path,
                                                                 capsys: pytest.CaptureFixture[str]) -> None:
    # two strokes in one layer, so the pen travels between them
    art = ART.replace('<polyline points="10,0 50,0" stroke="#0000ff" fill="none"/>',
                      '<polyline points="10,0 50,0" stroke="#0000ff" fill="none"/>'
                      '<polyline points="10,5 50,5" stroke="#0000ff" fill="none"/>')
    tree = write_tree(tmp_path, "artwork: svg, svg: art.svg, size: 40mm, height: 50mm")
    (tmp_path / "art.svg").write_text(art)
    status, _, err = preview(tree, tmp_path / "out", capsys)
    assert status == 0, err
    root = ET.parse(tmp_path / "out" / "preview.svg").getroot()
    assert root.get("width", "").endswith("mm") and root.get("viewBox")
    w_mm = float(root.get("width", "")[:-2])
    assert w_mm == pytest.approx(float(root.get("viewBox", "").split()[2]))  # a user unit is 1 mm
    strokes = [g for g in root.iter(f"{SVG_NS}g") if g.get("class") == "strokes"]
    assert [(g.get("data-layer"), g.get("stroke")) for g in strokes] == [
        ("outline", "#d91a1a"), ("detail", "#1a40d9")]  # the pens' colours (red, blue)
    assert [len(g.findall(f"{SVG_NS}polyline")) for g in strokes] == [1, 2]
    travel = [g for g in root.iter(f"{SVG_NS}g") if g.get("class") == "travel"]
    assert len(travel) == 1 and travel[0].get("stroke-dasharray")
    (move,) = travel[0].findall(f"{SVG_NS}line")
    # Page y up: x 10..50, y -35..-5 (40 x 30 units), fitted to 1 mm a unit and centred on
    # (30, -20). The move goes from the end of (10,30)-(50,30) to the start of (10,35)-(50,35),
    # page (20, -10) to (-20, -15), SVG y down.
    assert [float(move.get(k, "nan")) for k in ("x1", "y1", "x2", "y2")] == pytest.approx(
        [20.0, 10.0, -20.0, 15.0], abs=1e-3)
    first = strokes[0].find(f"{SVG_NS}polyline")
    assert first is not None
    start = [float(v) for v in first.get("points", "").split()[0].split(",")]
    assert start == pytest.approx([-20.0, -15.0], abs=1e-3)  # page (-20, 15): y flipped


def test_images_show_the_strokes_in_pen_colours(art_preview: tuple[Path, Path]) -> None:
    for view in ("left", "right"):
        image = mpimg.imread(art_preview[1] / f"preview_{view}.png")
        assert image.shape[:2] == (600, 800)
        rgb = np.round(image[:, :, :3] * 255).astype(int)
        for pen_rgb in ((0.85, 0.1, 0.1), (0.1, 0.25, 0.85)):  # the scene's red and blue pens
            painted = np.all(np.abs(rgb - 255 * np.asarray(pen_rgb)) <= 1.0, axis=2).sum()
            assert painted > 200, (view, pen_rgb, painted)
        assert rgb.std() > 10  # a scene, not a blank image


def test_prints_each_layer_its_pen_the_figures_and_the_files(art_preview: tuple[Path, Path],
                                                           tmp_path: Path,
                                                           capsys: pytest.CaptureFixture[str]) -> None:
    status, out, _ = preview(art_preview[0], tmp_path / "again", capsys)
    assert status == 0
    assert "MapStrokes: layer 'outline' (#ff0000) -> red (named)" in out
    assert "MapStrokes: layer 'detail' (#0000ff) -> blue (nearest colour)" in out
    assert "local mean" in out and "\n  all " in out
    for name in ("strokes.json", "preview.svg", "preview_left.png", "preview_right.png"):
        assert str(tmp_path / "again" / name) in out


def test_text_tree_has_a_layer_per_letter_fitted_to_size(tmp_path: Path,
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    tree = write_tree(tmp_path, "artwork: text, text: DRAW, size: 40mm, height: 50mm")
    status, _, err = preview(tree, tmp_path / "out", capsys)
    assert status == 0, err
    doc = json.loads((tmp_path / "out" / "strokes.json").read_text())
    assert [x["name"] for x in doc["layers"]] == ["0:D", "1:R", "2:A", "3:W"]
    assert [x["pen"] for x in doc["layers"]] == ["red", "blue", "green", "red"]  # by hue
    pts = np.concatenate([np.asarray(s) for x in doc["layers"] for s in x["strokes"]])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    assert hi[0] - lo[0] == pytest.approx(40.0, abs=1e-3)  # the larger side is the size
    assert (lo + hi) / 2 == pytest.approx([0.0, 0.0], abs=1e-3)  # centred on the page origin
    assert doc["size_mm"] == pytest.approx((hi - lo).tolist(), abs=1e-3)


def test_artwork_the_target_cannot_hold_is_refused_at_load(tmp_path: Path,
                                                            capsys: pytest.CaptureFixture[str]) -> None:
    # 30 mm anchored 5 mm above the table: the mapping reaches the bottom face, which the
    # loader's mapping check (skills/map_check.py) finds before anything is previewed.
    tree = write_tree(tmp_path, "artwork: circle, size: 30mm, height: 5mm")
    status, out, err = preview(tree, tmp_path / "out", capsys)
    assert status == 2
    assert err.count("\n") == 1 and "face the target stands on" in err
    assert not (tmp_path / "out").exists()  # nothing half-written


def test_bad_tree_exits_2_with_file_line_col(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    tree = write_tree(tmp_path, "artwork: circel, size: 30mm")
    status, _, err = preview(tree, tmp_path / "out", capsys)
    assert status == 2
    assert err.count("\n") == 1 and f"{tree}:9:" in err and "did you mean 'circle'" in err


def test_a_tree_without_mapstrokes_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    tree = tmp_path / "t.yaml"
    tree.write_text("name: t\ntree:\n  sequence:\n    name: t\n    memory: true\n    children:\n"
                    "      - MoveToJoints: {name: home}\n")
    status, _, err = preview(tree, tmp_path / "out", capsys)
    assert status == 2 and "no MapStrokes" in err


def test_out_rules_of_a_run_folder(art_preview: tuple[Path, Path], tmp_path: Path,
                                   capsys: pytest.CaptureFixture[str]) -> None:
    tree, done = art_preview
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    status, _, err = preview(tree, other, capsys)
    assert status == 2 and "not empty" in err
    status = main([str(tree), "--preview", "--out", str(other), "--overwrite"])
    assert status == 2 and (other / "notes.txt").exists()  # not a run's folder: kept
    status = main([str(tree), "--preview", "--out", str(done), "--overwrite"])  # a preview's: replaced
    assert status == 0 and (done / "strokes.json").exists()


def test_each_mapstrokes_of_a_tree_gets_its_files(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    tree = write_tree(tmp_path, "artwork: circle, size: 20mm, height: 40mm, pens: [red]}\n"
                                "      - MapStrokes: {artwork: star, size: 20mm, height: 70mm, pens: [blue]")
    status, out, err = preview(tree, tmp_path / "out", capsys)
    assert status == 0, err
    assert "2 MapStrokes in the tree, each previewed: _1 MapStrokes" in out
    docs = [json.loads((tmp_path / "out" / f"strokes_{i}.json").read_text()) for i in (1, 2)]
    assert [(d["artwork"], d["layers"][0]["pen"]) for d in docs] == [("circle", "red"), ("star", "blue")]
    for name in ("preview_1.svg", "preview_2.svg", "preview_1_left.png", "preview_2_right.png"):
        assert (tmp_path / "out" / name).stat().st_size > 0
