"""sweep.html, a study's robustness envelope: its plots, failure reasons and links, in headless Chromium."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import pytest

from drawbot.cli.report_check import dump_dom, find_chromium, screenshot
from drawbot.report.envelope import grid_keys, render, write_envelope

AXIAL, TILT = "faults.grasp.axial", "faults.grasp.tilt"


def _rows() -> list[dict[str, Any]]:
    """Two trees x axial 0/1/2 mm x tilt 0/2 deg x 3 seeds: axial 2 mm fails (two reasons, numbers
    apart), one case timed out; the first case of each tree has a run folder with report.html."""
    rows = []
    for tree in ("trees/circle_cylinder.yaml", "trees/star_cylinder.yaml"):
        for axial in ("0mm", "1mm", "2mm"):
            for tilt in ("0deg", "2deg"):
                for seed in range(3):
                    case = f"{Path(tree).stem}-{axial}-{tilt}-seed-{seed:03d}"
                    fail = axial == "2mm"
                    rows.append({"case": case, "tree": tree, AXIAL: axial, TILT: tilt, "seed": seed,
                                 "success": not fail, "coverage_min": 0.4 + 0.1 * seed if fail else 1.0,
                                 "mean_dev_mm": 0.2 + 0.1 * seed, "wall_s": 20.0 + seed + (50 if fail else 0),
                                 "invalidated_grasps": 0, "recoveries": 1, "given_up": ["black"] if fail else [],
                                 "pens_put_back_unfinished": int(fail), "warnings": 0, "exit": 1 if fail else 0,
                                 "reason": (f"layer black drawn: coverage {40 + 10 * seed} %" if tilt == "0deg"
                                            else "a <b>grasp</b> slipped") if fail else "",
                                 "timed_out": False, "run": f"runs/{case}"})
    rows[-1].update(timed_out=True, reason="case timeout: killed after 60 s wall")
    return rows


def _study(tmp_path: Path) -> tuple[Path, list[dict[str, Any]]]:
    rows = _rows()
    for r in rows[:: 18]:
        (tmp_path / r["run"]).mkdir(parents=True)
        (tmp_path / r["run"] / "report.html").write_text("<p>run</p>")
    return write_envelope(tmp_path, rows), rows


def test_the_envelope_groups_reasons_and_links_runs(tmp_path: Path) -> None:
    page, rows = _study(tmp_path)
    html = page.read_text()
    assert grid_keys(rows) == [AXIAL, TILT]
    assert html.count('<figure class="plot"') == 2  # one per grid key
    assert "12 of 36 cases failed, for 3 reasons (numbers aside)" in html
    assert "a &lt;b&gt;grasp&lt;/b&gt; slipped" in html and "<b>grasp</b>" not in html
    assert f'href="{rows[0]["run"]}/report.html"' in html
    assert f'href="{rows[1]["run"]}' not in html  # no folder: no link
    assert re.search(r"<td>5</td><td><span class=\"reason\">a &lt;b&gt;grasp", html)  # 6 minus the timed-out one
    assert "data:image/png;base64," in html and "http" not in html.replace("http://www.w3.org", "")
    assert render(tmp_path, rows) == html  # the same rows give the same page


def test_an_envelope_without_a_grid_plots_against_the_trees(tmp_path: Path) -> None:
    rows = [{k: v for k, v in r.items() if k not in (AXIAL, TILT)} for r in _rows()[:6]]
    html = write_envelope(tmp_path, rows).read_text()
    assert html.count('<figure class="plot" data-key="tree"') == 1


@pytest.mark.skipif(find_chromium() is None, reason="no chromium binary on PATH: install the Debian package "
                    "'chromium' (make deps) to check pages")
def test_chromium_renders_the_envelope_with_its_plots(tmp_path: Path) -> None:
    page, _ = _study(tmp_path)
    dom = dump_dom(page)
    body = re.search(r"<body[^>]*>", dom)
    assert body, dom[:500]
    assert 'data-ready="1"' in body[0]
    assert 'data-plots="2"' in body[0] and 'data-plots-loaded="2"' in body[0]  # both PNGs decoded
    png = screenshot(page, tmp_path / "sweep.png", window=(1400, 2400))
    assert png.stat().st_size > 60_000  # a blank page compresses to a few kB
