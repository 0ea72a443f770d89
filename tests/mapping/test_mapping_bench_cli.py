import json
import subprocess
import sys

import numpy as np

from drawbot.bench.mapping import FIGURES, figure_drawing
from drawbot.cli.bench import SUBCOMMANDS, main


def test_bench_writes_rows_and_charts(tmp_path, capsys):
    out, js = tmp_path / "charts", tmp_path / "rows.json"
    code = main(["mapping", "--surfaces", "cylinder_mesh", "--methods", "baseline,chebyshev",
                 "--repeat", "1", "--out", str(out), "--json", str(js)])
    assert code == 0
    printed = capsys.readouterr().out
    assert "cylinder_mesh" in printed and "0.0795" in printed  # the paper's baseline number
    assert "lattice30 loc" in printed and "circle glb" in printed
    rows = json.loads(js.read_text())
    lattice = [r for r in rows if r["figure"] == "lattice"]
    assert [r["method"] for r in lattice] == ["baseline", "chebyshev"]
    assert set(lattice[0]) == {"surface", "method", "time_s", "local_mean", "local_max",
                               "global_mean", "max_off_surface_mm", "figure"}
    assert {(r["method"], r["figure"]) for r in rows} == {
        (m, f) for m in ("baseline", "chebyshev") for f in ("lattice", "lattice30", "circle",
                                                             "star")}
    cheb = {r["figure"]: r for r in rows if r["method"] == "chebyshev"}
    assert cheb["circle"]["global_mean"] < 1e-6  # a decal closes the circle
    assert cheb["lattice30"]["local_mean"] < 1e-4  # the unrolled cylinder is isometric
    assert (out / "cylinder_mesh_local_error.png").stat().st_size > 1000


def test_figures_fill_the_drawn_area():
    for surface, side in (("sphere_mesh", 0.060), ("helmet_cloud", 0.080)):
        for figure in FIGURES:
            size = figure_drawing(figure, surface).size_m()
            assert np.allclose(size, side, atol=2e-5) or figure == "star", (figure, size)
            spacing = np.concatenate([s.segment_lengths_m for _, _, s in
                                      figure_drawing(figure, surface).strokes()])
            assert spacing.max() < 1.05e-3


def test_bad_input_is_one_line_and_exit_2(capsys):
    assert main(["mapping", "--surfaces", "teapot"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "teapot" in err[0] and "Traceback" not in err[0]
    assert "mapping" in SUBCOMMANDS


def test_core_imports_without_pybullet():
    code = ("import sys; sys.modules['pybullet'] = None; "
            "import drawbot.strokes.svg, drawbot.strokes.text, drawbot.surfaces.procedural, "
            "drawbot.mapping, drawbot.mapping.metrics, drawbot.bench.mapping")
    subprocess.run([sys.executable, "-c", code], check=True)
