import json
import subprocess
import sys

from drawbot.cli.bench import SUBCOMMANDS, main


def test_bench_writes_rows_and_charts(tmp_path, capsys):
    out, js = tmp_path / "charts", tmp_path / "rows.json"
    code = main(["mapping", "--surfaces", "cylinder_mesh", "--methods", "baseline,chebyshev",
                 "--repeat", "1", "--out", str(out), "--json", str(js)])
    assert code == 0
    printed = capsys.readouterr().out
    assert "cylinder_mesh" in printed and "0.0795" in printed  # the paper's baseline number
    rows = json.loads(js.read_text())
    assert [r["method"] for r in rows] == ["baseline", "chebyshev"]
    assert set(rows[0]) == {"surface", "method", "time_s", "local_mean", "local_max",
                            "global_mean", "max_off_surface_mm"}
    assert (out / "cylinder_mesh_local_error.png").stat().st_size > 1000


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
