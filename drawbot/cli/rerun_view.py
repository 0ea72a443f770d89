"""A screenshot of a recording as Rerun's web viewer shows it, in headless Chromium.

``rerun --serve-web FILE`` serves the viewer and the recording on 127.0.0.1; Chromium, headless
with SwiftShader for WebGL (no GPU needed: the viewer says "Software rasterizer"), opens it and
is driven over the DevTools protocol on a pipe (``--remote-debugging-pipe``: messages on fds 3
and 4, each ended by a NUL byte), so no extra package is needed. The viewer streams the file in
and draws it slowly without a GPU: the screenshot is taken once two in a row, some seconds
apart, are the same (or at the time limit). Both programs run with Rerun's analytics off and are
ended when done.
"""

from __future__ import annotations

import base64
import contextlib
import json
import os
import signal
import socket
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

from drawbot.errors import DrawbotError

WINDOW = (1600, 1000)
FIRST_LOOK_S = 20.0
LOOK_EVERY_S = 6.0


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class _DevTools:
    """The DevTools protocol over Chromium's pipe (fds 3 in, 4 out in the child)."""

    def __init__(self, binary: str, profile: str, window: tuple[int, int]) -> None:
        to_chrome_r, self._to_chrome = os.pipe()
        self._from_chrome, from_chrome_w = os.pipe()

        def child_fds() -> None:
            os.dup2(to_chrome_r, 3)
            os.dup2(from_chrome_w, 4)

        self.proc = subprocess.Popen(
            [binary, "--headless", "--no-sandbox", "--disable-dev-shm-usage", "--no-first-run",
             "--hide-scrollbars", f"--user-data-dir={profile}", "--use-angle=swiftshader",
             "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist", f"--window-size={window[0]},{window[1]}",
             "--remote-debugging-pipe", "about:blank"],
            preexec_fn=child_fds, pass_fds=(3, 4), start_new_session=True, stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL)
        os.close(to_chrome_r)
        os.close(from_chrome_w)
        self._buffer = b""
        self._id = 0

    def call(self, method: str, params: dict[str, Any] | None = None, session: str | None = None,
             timeout_s: float = 60.0) -> dict[str, Any]:
        self._id += 1
        message: dict[str, Any] = {"id": self._id, "method": method, "params": params or {}}
        if session:
            message["sessionId"] = session
        os.write(self._to_chrome, json.dumps(message).encode() + b"\0")
        deadline = time.monotonic() + timeout_s
        while True:
            while b"\0" not in self._buffer:
                if time.monotonic() > deadline or self.proc.poll() is not None:
                    raise DrawbotError(f"Chromium did not answer {method}")
                chunk = os.read(self._from_chrome, 1 << 20)
                if not chunk:
                    raise DrawbotError(f"Chromium closed its pipe during {method}")
                self._buffer += chunk
            raw, self._buffer = self._buffer.split(b"\0", 1)
            reply = json.loads(raw)
            if reply.get("id") == self._id:
                if "error" in reply:
                    raise DrawbotError(f"Chromium: {method}: {reply['error'].get('message')}")
                return dict(reply.get("result", {}))

    def close(self) -> None:
        for fd in (self._to_chrome, self._from_chrome):
            os.close(fd)
        _end_group(self.proc)


def screenshot(rrd: Path, png: Path, *, wait_s: float = 180.0, window: tuple[int, int] = WINDOW) -> Path:
    """Write ``png``: the web viewer showing the recording ``rrd``; returns ``png``."""
    from drawbot.cli.report_check import find_chromium
    from drawbot.recording.readback import no_analytics_env, rerun_cli

    cli, chromium = rerun_cli(), find_chromium()
    if cli is None or chromium is None:
        raise DrawbotError("a screenshot needs the rerun command (rerun-sdk) and Chromium (see the Makefile)")
    web, grpc = _free_port(), _free_port()
    # in a process group of its own: the rerun command is a Python wrapper that runs the viewer
    # binary as its child, which ending the wrapper alone would leave running
    viewer = subprocess.Popen([cli, "--serve-web", "--bind", "127.0.0.1", "--web-viewer-port", str(web),
                               "--port", str(grpc), str(rrd)], env=no_analytics_env(), start_new_session=True,
                              stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        _wait_for_port(web, viewer)
        url = f"http://127.0.0.1:{web}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{grpc}%2Fproxy"
        with tempfile.TemporaryDirectory(prefix="drawbot-chromium-") as profile:
            tools = _DevTools(chromium, profile, window)
            try:
                target = tools.call("Target.createTarget", {"url": url})["targetId"]
                session = tools.call("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
                png.write_bytes(_settled_screenshot(tools, session, wait_s))
            finally:
                tools.close()
    finally:
        _end_group(viewer)
    return png


def _end_group(proc: subprocess.Popen[bytes]) -> None:
    """End ``proc`` and whatever it started in its process group (one this module made)."""
    try:
        os.killpg(proc.pid, signal.SIGTERM)
    except ProcessLookupError:
        return
    with contextlib.suppress(subprocess.TimeoutExpired):
        proc.wait(timeout=10)
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, signal.SIGKILL)  # what is left of the group
    proc.wait(timeout=10)


def _wait_for_port(port: int, proc: subprocess.Popen[bytes], timeout_s: float = 30.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise DrawbotError(f"rerun --serve-web ended with status {proc.returncode}")
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.2)
    raise DrawbotError(f"the web viewer did not listen on port {port} within {timeout_s:.0f} s")


def _settled_screenshot(tools: _DevTools, session: str, wait_s: float) -> bytes:
    """A screenshot once two in a row are the same, or the last one at ``wait_s``."""
    started = time.monotonic()
    time.sleep(FIRST_LOOK_S)
    previous = b""
    while True:
        # a software-rendered frame of a large recording can take minutes
        reply = tools.call("Page.captureScreenshot", {"format": "png"}, session, timeout_s=max(60.0, wait_s))
        shot = base64.b64decode(reply["data"])
        if shot == previous or time.monotonic() - started > wait_s:
            return shot
        previous = shot
        time.sleep(LOOK_EVERY_S)
