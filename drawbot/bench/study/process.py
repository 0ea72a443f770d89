"""One ``drawbot-exec`` run in its own process, with a wall-clock limit and a stop signal.

The process runs in a session of its own, so a Ctrl-C at the terminal reaches the study,
which stops the process itself: SIGTERM (``drawbot-exec`` stops at the next tick and writes
its folder), SIGKILL to its process group when it has not ended after ``KILL_GRACE_S``.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

#: How often a running process is looked at for its end, the time limit and the stop signal [s].
POLL_S = 0.1
#: Time a process gets after SIGTERM before SIGKILL [s] (drawbot-exec stops in about 2 s).
KILL_GRACE_S = 3.0


@dataclass(frozen=True)
class ExecResult:
    """What one ``drawbot-exec`` run left: its metrics (None when it wrote none), its exit
    status (negative: the signal that ended it), its wall time [s], the last line it wrote on
    stderr, and whether it was killed at the time limit or by the stop signal."""

    metrics: dict[str, Any] | None
    status: int
    wall_s: float
    last_line: str
    timed_out: bool = False
    stopped: bool = False


def exec_command(tree: str | Path, seed: int, folder: Path, max_sim_time: float | None = None,
                 overrides: Sequence[str] = ()) -> list[str]:
    """The ``drawbot-exec`` command line of one run into ``folder``."""
    cmd = [sys.executable, "-m", "drawbot.cli.exec", str(tree), "--seed", str(seed), "--out", str(folder),
           "--quiet", "--no-svg", "--overwrite"]
    for override in overrides:
        cmd += ["--set", override]
    if max_sim_time is not None:
        cmd += ["--max-sim-time", str(max_sim_time)]
    return cmd


def read_metrics(folder: Path) -> dict[str, Any] | None:
    """``folder/metrics.json``, or None when it is absent or was cut short (a killed run)."""
    try:
        return dict(json.loads((folder / "metrics.json").read_text()))
    except (OSError, ValueError):
        return None


def _end(proc: subprocess.Popen[bytes]) -> None:
    """SIGTERM to ``proc``; SIGKILL to its process group after KILL_GRACE_S."""
    if proc.poll() is not None:
        return
    try:
        proc.terminate()
        proc.wait(timeout=KILL_GRACE_S)
    except subprocess.TimeoutExpired:
        pass
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    proc.wait()


def exec_tree(tree: str | Path, seed: int, folder: Path, max_sim_time: float | None = None,
              overrides: Sequence[str] = (), timeout_s: float | None = None,
              stop: threading.Event | None = None, cwd: str | Path | None = None,
              env: Mapping[str, str] | None = None) -> ExecResult:
    """Run ``tree`` at ``seed`` into ``folder`` (``overrides`` as ``--set``), in ``cwd`` with
    ``env`` (default: this process's); the process is ended after ``timeout_s`` wall seconds,
    when ``stop`` is set, or when this thread is interrupted (KeyboardInterrupt is re-raised)."""
    cmd = exec_command(tree, seed, folder, max_sim_time, overrides)
    timed_out = stopped = False
    with tempfile.TemporaryFile() as stderr:
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=stderr,
                                cwd=cwd, env=None if env is None else dict(env), start_new_session=True)
        try:
            while True:
                try:
                    proc.wait(timeout=POLL_S)
                    break
                except subprocess.TimeoutExpired:
                    pass
                if stop is not None and stop.is_set():
                    stopped = True
                elif timeout_s is not None and time.perf_counter() - t0 > timeout_s:
                    timed_out = True
                if stopped or timed_out:
                    _end(proc)
                    break
        except BaseException:
            _end(proc)
            raise
        wall = time.perf_counter() - t0
        stderr.seek(0)
        lines = stderr.read().decode("utf-8", "replace").strip().splitlines()
    metrics = read_metrics(Path(cwd or ".") / folder)
    return ExecResult(metrics, proc.returncode, wall, (lines or ["no metrics written"])[-1], timed_out, stopped)
