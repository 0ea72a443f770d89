"""Engines that run a study's cases: ``local`` (threads, each running one ``drawbot-exec``
process) and ``ray`` (one Ray task per case, each running one ``drawbot-exec`` process).

Both run a case through :func:`run_case`, so the same case gives the same row on either.
A Ray task writes its run folder under the study's folder when the worker sees that folder
(the study marks it with a token file the worker reads back); elsewhere, or with
``ship_runs``, it runs in a temporary folder and returns the run's small files as a gzipped
tar, unpacked under the study's folder. Ray is imported only by :func:`run_ray`.
"""

from __future__ import annotations

import io
import logging
import os
import shutil
import tarfile
import tempfile
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import drawbot
from drawbot.bench.study.cases import Case
from drawbot.bench.study.process import KILL_GRACE_S, ExecResult, exec_tree
from drawbot.bench.study.rows import RUNS_DIR, case_row
from drawbot.errors import ConfigError

log = logging.getLogger(__name__)

ENGINES = ("local", "ray")
#: The file in a study's folder that tells a worker it sees the same folder.
TOKEN_FILE = ".study-token"
#: What a worker without the study's folder sends back of a run folder.
SHIPPED_FILES = ("metrics.json", "report.html", "run.log", "plan.json", "samples.json")
#: Variables Ray sets for its tasks (OMP_NUM_THREADS=1) that a run sees as the study does.
THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
PROJECT = Path(drawbot.__file__).resolve().parents[1]
#: How often the study looks at its running cases [s] (the progress bar's refresh, Ctrl-C).
WAIT_S = 0.5

OnRow = Callable[[Case, dict[str, Any]], None]


@dataclass(frozen=True)
class RunSpec:
    """What every case of a study shares: the study's folder ``out`` and the driver's working
    directory ``cwd`` and project folder (absolute paths on the driver), the per-case wall
    limit [s], whether run folders are always shipped back, the folder's token, and the
    driver's values of THREAD_VARIABLES (None: unset)."""

    out: str
    cwd: str
    project: str
    case_timeout_s: float | None = None
    ship_runs: bool = False
    token: str = ""
    thread_env: tuple[tuple[str, str | None], ...] = ()

    @staticmethod
    def here(out: Path, case_timeout_s: float | None, ship_runs: bool) -> RunSpec:
        """The spec of a study run from this process into ``out``; writes the token file."""
        token = os.urandom(8).hex()
        out.mkdir(parents=True, exist_ok=True)
        (out / TOKEN_FILE).write_text(token)
        return RunSpec(str(out.resolve()), os.getcwd(), str(PROJECT), case_timeout_s, ship_runs, token,
                       tuple((name, os.environ.get(name)) for name in THREAD_VARIABLES))


def _tree_here(tree: str, spec: RunSpec) -> tuple[str, str | None]:
    """(the tree argument, the working directory) that name ``tree`` on this machine: as the
    driver has it when its working directory is here, else by its place in this machine's
    project (a worker with its own copy of the project)."""
    if os.path.isdir(spec.cwd) and os.path.isfile(os.path.join(spec.cwd, tree)):
        return tree, spec.cwd
    rel = os.path.relpath(os.path.abspath(os.path.join(spec.cwd, tree)), spec.project)
    if not rel.startswith("..") and (PROJECT / rel).is_file():
        return rel, str(PROJECT)
    return tree, spec.cwd if os.path.isdir(spec.cwd) else None


def _env(spec: RunSpec) -> dict[str, str] | None:
    """This process's environment with the driver's THREAD_VARIABLES; None when it has them."""
    if all(os.environ.get(name) == value for name, value in spec.thread_env):
        return None
    env = dict(os.environ)
    for name, value in spec.thread_env:
        if value is None:
            env.pop(name, None)
        else:
            env[name] = value
    return env


def error_row(case: Case, reason: str) -> dict[str, Any]:
    """The row of a case that could not be run at all (exit None)."""
    row = case_row(case, ExecResult(None, 0, 0.0, reason), None)
    row["exit"] = None
    return row


def run_case(case: Case, spec: RunSpec, stop: threading.Event | None = None,
             out: Path | None = None) -> dict[str, Any] | None:
    """Run ``case`` into ``<out>/runs/<case id>`` (default out: the study's folder) and return
    its row; None when ``stop`` ended it (a stopped case has no row)."""
    folder = Path(out or spec.out) / RUNS_DIR / case.case_id
    tree, cwd = _tree_here(case.tree, spec)
    result = exec_tree(tree, case.seed, folder, case.max_sim_time, case.all_overrides, spec.case_timeout_s,
                       stop, cwd, _env(spec))
    return None if result.stopped else case_row(case, result, spec.case_timeout_s)


def run_local(cases: Sequence[Case], spec: RunSpec, jobs: int, on_row: OnRow) -> float:
    """Run ``cases`` in ``jobs`` processes at a time, calling ``on_row`` (in this thread) as each
    finishes; returns the engine's start-up time [s] (none). On KeyboardInterrupt the running
    processes are ended, the rest are not started, and it is re-raised."""
    stop = threading.Event()
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        futures: dict[Future[dict[str, Any] | None], Case] = {
            pool.submit(run_case, case, spec, stop): case for case in cases}
        pending = set(futures)
        try:
            while pending:
                done, pending = wait(pending, timeout=WAIT_S, return_when=FIRST_COMPLETED)
                for future in done:
                    case = futures[future]
                    try:
                        row = future.result()
                    except Exception as exc:  # noqa: BLE001 -- one case's failure is its row
                        row = error_row(case, f"the case could not be run: {type(exc).__name__}: {exc}")
                    if row is not None:
                        on_row(case, row)
        except BaseException:
            stop.set()
            for future in pending:
                future.cancel()
            raise
    return 0.0


def pack_run(folder: Path) -> bytes:
    """SHIPPED_FILES of the run folder ``folder`` as a gzipped tar."""
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w:gz") as tar:
        for name in SHIPPED_FILES:
            if (folder / name).is_file():
                tar.add(folder / name, arcname=name)
    return buf.getvalue()


def unpack_run(blob: bytes, folder: Path) -> None:
    """A run folder packed by :func:`pack_run` into ``folder`` (replacing what it held)."""
    if folder.is_dir():
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    with tarfile.open(fileobj=io.BytesIO(blob), mode="r:gz") as tar:
        tar.extractall(folder, filter="data")


def ray_case(case: Case, spec: RunSpec) -> tuple[dict[str, Any] | None, bytes | None]:
    """A Ray task: run ``case`` and return its row, with the packed run folder when this
    worker does not see the study's folder (or the study ships runs)."""
    token = Path(spec.out) / TOKEN_FILE
    if not spec.ship_runs and token.is_file() and token.read_text() == spec.token:
        return run_case(case, spec), None
    with tempfile.TemporaryDirectory(prefix="drawbot-case-") as tmp:
        row = run_case(case, spec, out=Path(tmp))
        if row is not None:
            row["reason"] = str(row["reason"]).replace(tmp, spec.out)
        return row, pack_run(Path(tmp) / RUNS_DIR / case.case_id)


def import_ray() -> Any:
    """The ``ray`` module; ConfigError (one line) when it is not installed."""
    try:
        import ray
    except ImportError:
        raise ConfigError("--engine ray needs Ray, which is not installed: "
                          "pip install -e '.[ray]' (ray==2.61.0)") from None
    return ray


def _start_ray(ray: Any, address: str | None, jobs: int) -> None:
    options: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False,
                               "logging_level": logging.WARNING}
    try:
        if address:
            ray.init(address=address, **options)
        else:
            ray.init(num_cpus=jobs, **options)
    except (ConnectionError, RuntimeError, ValueError) as exc:
        where = f"join the Ray cluster at {address}" if address else "start a local Ray cluster"
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise ConfigError(f"--engine ray: could not {where}: {first}") from None


def run_ray(cases: Sequence[Case], spec: RunSpec, jobs: int, address: str | None, on_row: OnRow) -> float:
    """Run ``cases`` as Ray tasks of one CPU each on a local cluster of ``jobs`` CPUs started
    here, or on the cluster at ``address`` (``HOST:PORT`` or ``auto``), calling ``on_row`` as
    each finishes; returns the time [s] to start or join the cluster. On KeyboardInterrupt the
    tasks are cancelled (each ends its process), and it is re-raised; a cluster started here
    is stopped."""
    ray = import_ray()
    started = time.perf_counter()
    _start_ray(ray, address, jobs)
    start_s = time.perf_counter() - started
    try:
        task = ray.remote(num_cpus=1, max_retries=0)(ray_case)
        pending = {task.remote(case, spec): case for case in cases}
        try:
            while pending:
                ready, _ = ray.wait(list(pending), num_returns=1, timeout=WAIT_S)
                for ref in ready:
                    case = pending.pop(ref)
                    row = _ray_row(ray, ref, case, spec)
                    if row is not None:
                        on_row(case, row)
        except BaseException:
            for ref in pending:
                ray.cancel(ref)
            ray.wait(list(pending), num_returns=len(pending), timeout=KILL_GRACE_S + 2.0)
            raise
    finally:
        ray.shutdown()
    return start_s


def _ray_row(ray: Any, ref: Any, case: Case, spec: RunSpec) -> dict[str, Any] | None:
    """The row a finished Ray task returned (its run folder unpacked when shipped), or the row
    of a task that failed."""
    try:
        row, blob = ray.get(ref)
    except ray.exceptions.RayError as exc:
        first = (str(exc).strip().splitlines() or [""])[0]
        return error_row(case, f"the Ray task failed: {type(exc).__name__}: {first}")
    if blob is not None and row is not None:
        unpack_run(blob, Path(spec.out) / RUNS_DIR / case.case_id)
    return row
