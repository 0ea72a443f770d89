"""report.html in headless Chromium: it renders to a screenshot and its script fills in the scrubber."""

from __future__ import annotations

import re
import struct
from pathlib import Path

import pytest

from drawbot.cli.report_check import WINDOW_SIZE, check_report, dump_dom, find_chromium
from drawbot.report import write_report

pytestmark = pytest.mark.skipif(
    find_chromium() is None,
    reason="no chromium binary on PATH: install the Debian package 'chromium' (make deps) to check reports",
)


def _text(dom: str, element_id: str) -> str:
    match = re.search(rf'id="{element_id}"[^>]*>([^<]*)<', dom)
    assert match, f"#{element_id} not in the DOM"
    return match[1]


def test_chromium_renders_the_report_and_runs_its_script(run_folder: Path, tmp_path: Path) -> None:
    result = check_report(write_report(run_folder), tmp_path / "report.png")
    head = result.screenshot.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    assert struct.unpack(">II", head[16:24]) == WINDOW_SIZE
    assert result.screenshot_bytes > 30_000  # a blank 1400x2400 page compresses to a few kB
    assert result.ready
    assert result.snapshot_count == "4"


def test_a_link_to_a_snapshot_shows_its_skill_pen_and_stroke(run_folder: Path) -> None:
    dom = dump_dom(write_report(run_folder), fragment="snap=2")
    assert _text(dom, "snap-index") == "2"
    assert _text(dom, "cur-tick") == "31"
    assert _text(dom, "cur-sim") == "2.300"
    assert _text(dom, "cur-skill") == "RecoverError"
    assert _text(dom, "cur-pen") == "red"
    assert _text(dom, "cur-where") == "stroke 1, index 26 (trace)"
    assert dom.count('class="node-row') == 4
    assert dom.count('class="st st-f"') == 1  # DrawWithImpedance FAILURE
