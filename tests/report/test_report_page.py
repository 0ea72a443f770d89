"""report.html from a synthetic run folder: content, offline, embedded data, absent files, size."""

from __future__ import annotations

import base64
import gzip
import json
import re
import shutil
from pathlib import Path
from typing import Any

from reportfolder import REASONS, SNAPSHOTS

from drawbot.report import write_report
from drawbot.report.rundata import image_caption
from drawbot.report.timeline import timeline_payload


def _embedded(html: str, element_id: str) -> Any:
    match = re.search(rf'<script type="application/json" id="{element_id}">(.*?)</script>', html, re.S)
    assert match, f"no #{element_id}"
    return json.loads(match[1])


def test_report_lists_every_reason_and_the_metrics(run_folder: Path) -> None:
    path = write_report(run_folder)
    assert path == run_folder / "report.html"
    html = path.read_text()
    for reason in REASONS.values():
        assert reason in html
    assert "pen &#x27;red&#x27; was dropped at 2.4 s" in html  # the failure reason, escaped
    # layer: coverage %, mean/max dev, spurious, force in band %, recoveries; pen: in-hand, slot error
    for cell in ("81.2", "0.44", "3.14", "1.5", "93.2", "0.79", "0.12", "4, 9"):
        assert f"<td>{cell}</td>" in html, cell
    assert "Checks: 1/2 passed" in html
    assert "after red: drawn side, from the left" in html
    assert not (run_folder / "report.html.tmp").exists()


def test_report_is_offline(run_folder: Path) -> None:
    html = write_report(run_folder).read_text()
    assert "http://" not in html and "https://" not in html
    assert "<link" not in html
    sources = re.findall(r'\ssrc="([^"]*)"', html)
    assert sources and all(s.startswith("data:image/") for s in sources)
    assert re.search(r"<script\s[^>]*src=", html) is None


def test_embedded_json_holds_the_compact_timeline(run_folder: Path) -> None:
    html = write_report(run_folder).read_text()
    data = _embedded(html, "run-data")
    tl = data["timeline"]
    assert tl["tick"] == [s[0] for s in SNAPSHOTS]
    assert tl["status"] == [s[2] for s in SNAPSHOTS]
    assert [n["depth"] for n in tl["nodes"]] == [0, 1, 1, 1]
    assert [n["leaf"] for n in tl["nodes"]] == [False, True, True, True]
    assert [tl["feedback"][i] for i in tl["fb"][2]] == SNAPSHOTS[2][3]
    assert tl["pen"] == ["red"] * 4
    assert tl["held"] == ["", "red", "red", "red"]
    assert tl["where"] == ["", "stroke 0, index 4 (approach)", "stroke 1, index 26 (trace)",
                           "stroke 1, index 0, done"]
    assert tl["bb"][0] == [[1, "/current_pen", "Pick", "WRITE", "'red'"]]
    assert [e[1] for e in data["events"]].count("recovery") == 1
    graphs = _embedded(html, "graph-data")
    assert len(graphs) == 4 and graphs[1:] == [None, None, None]  # 0001_tick999.svg is stale: tick 20
    svg = gzip.decompress(base64.b64decode(graphs[0])).decode()
    assert svg.startswith("<svg") and "RUNNING" in svg and "xmlns" not in svg


def test_report_of_an_empty_folder_says_what_is_absent(tmp_path: Path) -> None:
    html = write_report(tmp_path).read_text()
    for name in ("metrics.json is absent", "timeline.json is absent", "samples.json is absent",
                 "no rendered images"):
        assert name in html
    assert "No tree snapshot timeline" in html
    assert _embedded(html, "run-data") == {"timeline": None, "events": []}


def test_report_of_an_older_folder_without_samples_or_svgs(run_folder: Path) -> None:
    (run_folder / "samples.json").unlink()
    (run_folder / "after_red_drawing_left.png").unlink()
    shutil.rmtree(run_folder / "snapshots")
    (run_folder / "metrics.json").write_text("{not json")
    html = write_report(run_folder).read_text()
    assert "metrics.json is unreadable" in html
    assert "No drawing samples" in html and "no after_&lt;pen&gt;_*.png images" in html
    assert "no snapshot SVGs" in html
    assert _embedded(html, "run-data")["timeline"]["where"][3] == "stroke 1, index 0, done"


def test_a_500_snapshot_timeline_of_60_nodes_stays_under_a_megabyte(tmp_path: Path) -> None:
    nodes = [{"id": f"n{i}", "name": f"node {i}", "path": "root" + "".join(f"/node {j}" for j in range(1, i + 1)),
              "type": "Sequence", "status": "INVALID", "feedback": ""} for i in range(60)]
    snaps = []
    for k in range(500):
        state = [dict(n, status="SUCCESS" if i < k % 60 else "RUNNING", feedback=f"step {k // 7} of node {i}")
                 for i, n in enumerate(nodes)]
        bb = [{"tick": k, "key": "/draw_progress", "client": "DrawWithImpedance", "activity": "WRITE",
               "previous": "x" * 200, "current": "y" * 200}]
        snaps.append({"index": k, "tick": 3 * k, "sim_time": 0.3 * k, "wall_time": 0.1 * k, "nodes": state,
                      "blackboard": bb})
    timeline = {"tree": "big", "snapshots": snaps, "unattached_blackboard": []}
    (tmp_path / "timeline.json").write_text(json.dumps(timeline))
    size = write_report(tmp_path).stat().st_size
    assert size < 1_000_000, f"{size / 1e6:.2f} MB"
    assert len(json.dumps(timeline_payload(timeline, []))) < 0.1 * len(json.dumps(timeline))


def test_image_captions() -> None:
    assert image_caption("start_front.png") == "start: front view"
    assert image_caption("after_blue_drawing_right.png") == "after blue: drawn side, from the right"
    assert image_caption("final_side.png") == "final: side view"
    assert image_caption("odd.png") == "odd"
