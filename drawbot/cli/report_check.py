"""Write a run folder's report.html and, optionally, check it in headless Chromium.

``drawbot-bench report RUN_DIR [--screenshot PNG]``: (re)writes the report from
what the folder holds; with ``--screenshot`` Chromium renders it to a PNG and
its DOM is dumped to confirm the page's script ran (the scrubber shows the
snapshot count).
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

from drawbot.errors import DrawbotError

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
WINDOW_SIZE = (1400, 2400)
#: Time the page's script gets in Chromium's virtual clock before the capture [ms].
SCRIPT_BUDGET_MS = 5000
_SNAP_COUNT = re.compile(r'id="snap-count"[^>]*>([^<]*)<')
_READY = re.compile(r'<body[^>]*data-ready="1"')


@dataclass(frozen=True)
class ReportCheck:
    """What headless Chromium made of a report: the screenshot, whether the script
    finished (``ready``), and the snapshot count the scrubber shows ("" without a timeline)."""

    screenshot: Path
    screenshot_bytes: int
    ready: bool
    snapshot_count: str


def find_chromium() -> str | None:
    """The path of a Chromium (or Chrome) binary on PATH, or ``None``."""
    return next((p for p in map(shutil.which, CHROMIUM_NAMES) if p), None)


def _chromium(html: Path, extra: list[str], timeout_s: float, fragment: str = "") -> str:
    binary = find_chromium()
    if binary is None:
        raise DrawbotError("no Chromium found (install the Debian package 'chromium', see the Makefile)")
    with tempfile.TemporaryDirectory(prefix="drawbot-chromium-") as profile:
        cmd = [binary, "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
               "--no-first-run", "--hide-scrollbars", f"--user-data-dir={profile}",
               f"--virtual-time-budget={SCRIPT_BUDGET_MS}", *extra, html.resolve().as_uri() + (f"#{fragment}" if fragment else "")]
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s)
        except subprocess.TimeoutExpired as exc:
            raise DrawbotError(f"Chromium did not finish {html} within {timeout_s:.0f} s") from exc
    if proc.returncode != 0:
        tail = (proc.stderr.strip().splitlines() or ["no message"])[-1]
        raise DrawbotError(f"Chromium failed on {html} (exit {proc.returncode}): {tail}")
    return proc.stdout


def screenshot(html: Path, png: Path, window: tuple[int, int] = WINDOW_SIZE, timeout_s: float = 90,
               fragment: str = "") -> Path:
    """Render ``html`` to ``png`` at ``window`` (width, height) [px] in headless Chromium;
    ``fragment`` (e.g. ``snap=12&graph``) selects a snapshot and opens its drawing."""
    png = Path(png).resolve()
    png.unlink(missing_ok=True)
    _chromium(html, [f"--screenshot={png}", f"--window-size={window[0]},{window[1]}"], timeout_s, fragment)
    if not png.is_file():
        raise DrawbotError(f"Chromium wrote no screenshot of {html}")
    return png


def dump_dom(html: Path, timeout_s: float = 90, fragment: str = "") -> str:
    """The DOM of ``html`` (at ``#fragment``) after its scripts ran, as serialised by headless Chromium."""
    return _chromium(html, ["--dump-dom"], timeout_s, fragment)


def check_report(html: Path, png: Path, timeout_s: float = 90) -> ReportCheck:
    """Screenshot ``html`` into ``png`` and read its DOM; see :class:`ReportCheck`."""
    shot = screenshot(html, png, timeout_s=timeout_s)
    dom = dump_dom(html, timeout_s=timeout_s)
    count = _SNAP_COUNT.search(dom)
    return ReportCheck(shot, shot.stat().st_size, bool(_READY.search(dom)), count[1] if count else "")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run_dir", type=Path, help="a run folder written by drawbot-exec")
    parser.add_argument("--screenshot", type=Path, default=None, metavar="PNG",
                        help="also render the report in headless Chromium to PNG and check its script ran")


def run(args: argparse.Namespace) -> int:
    from drawbot.report import write_report

    if not args.run_dir.is_dir():
        raise DrawbotError(f"{args.run_dir} is not a folder")
    path = write_report(args.run_dir)
    print(f"{path}  ({path.stat().st_size / 1e6:.2f} MB)")
    if args.screenshot is None:
        return 0
    result = check_report(path, args.screenshot)
    shown = f"{result.snapshot_count} snapshots" if result.snapshot_count else "no timeline"
    print(f"{result.screenshot}  ({result.screenshot_bytes / 1e3:.0f} kB), script "
          f"{'ran' if result.ready else 'did NOT finish'}, scrubber shows {shown}")
    return 0 if result.ready else 1
