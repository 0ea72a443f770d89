"""``drawbot-exec``: run a YAML behaviour tree on the simulated robot.

Exit status: 0 when the task succeeds, 1 when it fails (or runs out of sim
time), 2 on bad input (one line on stderr, no traceback). ``--preview``: 0 when
the artwork maps, 1 when it cannot be mapped (or the target scanned), 2 on bad input.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import logging
import shutil
import signal
import sys
import time
import traceback
from pathlib import Path
from typing import Any, NoReturn

from drawbot.errors import ConfigError, DrawbotError

log = logging.getLogger("drawbot.exec")


class _Parser(argparse.ArgumentParser):
    """argparse with a bad option value as one line and exit 2 (not the usage block)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="drawbot-exec", description=__doc__.splitlines()[0])
    ap.add_argument("tree", help="a tree YAML file, e.g. trees/multi_pen.yaml")
    ap.add_argument("--seed", type=int, default=0, help="seed of every random choice (default 0)")
    ap.add_argument("--gui", action="store_true", help="show the plant in PyBullet's GUI (needs a display)")
    ap.add_argument("--max-sim-time", type=float, default=None, metavar="S",
                    help="stop after S seconds of sim time (default: the tree's run.max_sim_time)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="overrides",
                    help="replace a value of the tree file, e.g. scene.target.radius=45mm or "
                         "faults.camera.offset=[2mm,1mm,0mm] (repeatable; validated like the file)")
    ap.add_argument("--check", action="store_true", help="validate the tree file and exit")
    ap.add_argument("--render", action="store_true", help="write the tree as text and SVG, no simulation")
    ap.add_argument("--preview", action="store_true",
                    help="map the artwork and write strokes.json, preview.svg and images of it on the "
                         "target, no robot motion (default folder runs/<date-time>-<tree>-preview/)")
    ap.add_argument("--out", type=Path, default=None, metavar="DIR",
                    help="run folder (default runs/<date-time>-<tree>/); must be new or empty")
    ap.add_argument("--overwrite", action="store_true",
                    help="clear --out first when it holds an earlier run")
    ap.add_argument("--no-svg", action="store_true", help="skip the per-snapshot SVG files")
    ap.add_argument("--quiet", action="store_true", help="no live progress")
    ap.add_argument("--rerun", nargs="?", const=True, default=None, metavar="FILE",
                    help="record the run for Rerun's viewer: the 3D scene, belief and truth, ink, plots "
                         "and the tree on the sim-time timeline (default FILE: run.rrd in the run folder; "
                         "also the tree's run.rerun); open it with 'rerun FILE'")
    return ap


def _import_skills() -> None:
    """Import the skills (registering them) with pybullet's import banner kept off the terminal."""
    from drawbot.native_output import quiet_native_output

    with quiet_native_output():
        import skills  # noqa: F401


def _fail(message: str, status: int = 2) -> int:
    print(f"drawbot-exec: {message}", file=sys.stderr)
    return status


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from drawbot.cli.warned import WarningCollector

    previous = signal.signal(signal.SIGTERM, _sigterm_as_interrupt)
    try:
        with WarningCollector() as warned:
            return _main(args, warned)
    except KeyboardInterrupt as exc:  # while loading or checking, before a run folder exists
        which = exc.args[0] if exc.args else "SIGINT"
        return _fail(f"interrupted by {which} before the run started", INTERRUPTED_STATUS.get(which, 130))
    finally:
        signal.signal(signal.SIGTERM, previous)


def _sigterm_as_interrupt(signum: int, frame: Any) -> None:
    """SIGTERM before the run starts stops drawbot-exec the way Ctrl-C does: one line, exit 143."""
    raise KeyboardInterrupt("SIGTERM")


def _main(args: argparse.Namespace, warned: Any) -> int:
    try:
        _import_skills()
        from drawbot.bt.loader import load_tree_file
        from drawbot.bt.overrides import Override

        overrides = tuple(Override.parse(arg) for arg in args.overrides)
        tree_file = load_tree_file(args.tree, overrides)
    except ConfigError as exc:
        return _fail(str(exc))
    if args.check:
        from drawbot.bt.loader import build_tree

        root = build_tree(tree_file)
        n = sum(1 for _ in root.iterate())
        if tree_file.scene.target.shape == "mesh":
            from drawbot.surfaces.targets import target_facts

            print(f"target: {target_facts(tree_file.scene.target).describe()}")
        for line in _pen_lines(tree_file):
            print(line)
        for message in warned.messages:
            print(f"drawbot-exec: warning: {message}", file=sys.stderr)
        print(f"{args.tree}: OK ({n} nodes)")
        return 0
    stem = Path(args.tree).stem
    if args.render:
        from drawbot.bt.loader import build_tree
        from drawbot.bt.render import render_tree

        out = args.out or Path("runs") / f"{_stamp()}-{stem}-render"
        out.mkdir(parents=True, exist_ok=True)
        for path in render_tree(build_tree(tree_file), out, stem):
            print(path)
        return 0
    if args.preview:
        return _preview(tree_file, args, args.out or Path("runs") / f"{_stamp()}-{stem}-preview", warned)
    if args.max_sim_time is not None and args.max_sim_time <= 0:
        return _fail(f"--max-sim-time must be positive, got {args.max_sim_time}")
    out = args.out or Path("runs") / f"{_stamp()}-{stem}"
    try:
        _prepare_run_folder(out, args.overwrite)
    except ConfigError as exc:
        return _fail(str(exc))
    except OSError as exc:
        return _fail(f"cannot create run folder {out}: {exc.strerror}")
    return run(tree_file, args, out, warned)


def _pen_lines(tree_file: Any) -> list[str]:
    """Which pen draws which layer, per MapStrokes of the tree (what ``--check`` prints)."""
    lines = []
    for spec in tree_file.root.walk():
        choose = getattr(spec.options, "pen_choices", None)
        if spec.kind == "skill" and callable(choose):
            for choice in choose(tree_file.scene):
                lines.append(f"{spec.name}: {choice.describe()}")
    return lines


def _preview(tree_file: Any, args: argparse.Namespace, out: Path, warned: Any) -> int:
    """``--preview``: map the artwork and write its files into ``out`` (a new or empty folder,
    or one holding a run with ``--overwrite``); a folder this made is removed when the
    mapping fails."""
    from drawbot.errors import MappingError, PerceptionError

    existed = out.exists()
    try:
        _prepare_run_folder(out, args.overwrite)
    except ConfigError as exc:
        return _fail(str(exc))
    except OSError as exc:
        return _fail(f"cannot create run folder {out}: {exc.strerror}")
    try:
        from drawbot.cli.preview import preview
        from drawbot.native_output import quiet_native_output

        with quiet_native_output():
            lines = preview(tree_file, out, seed=args.seed)
    except (MappingError, PerceptionError, ConfigError) as exc:
        if not existed and not any(out.iterdir()):
            out.rmdir()
        return _fail(f"preview: {exc}", 2 if isinstance(exc, ConfigError) else 1)
    for message in warned.messages:
        print(f"drawbot-exec: warning: {message}", file=sys.stderr)
    for line in lines:
        print(line)
    return 0


#: Files only a run folder (or a preview's) holds: ``--overwrite`` clears a folder with one of
#: them, never another.
RUN_FOLDER_MARKS = ("run.log", "metrics.json", "timeline.json", "snapshots.txt", "strokes.json")


def _prepare_run_folder(out: Path, overwrite: bool) -> None:
    """Make ``out`` an empty run folder: created when absent; a non-empty one is refused
    (its old snapshots would mix with the new ones) unless ``overwrite`` and it holds a run."""
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {out}: not a folder")
    if out.is_dir() and any(out.iterdir()):
        if not overwrite:
            raise ConfigError(f"--out {out}: the folder is not empty (pass --overwrite to replace the run in it)")
        if not any((out / name).exists() for name in RUN_FOLDER_MARKS):
            raise ConfigError(f"--out {out}: the folder holds no run ({', '.join(RUN_FOLDER_MARKS)}); "
                              "it is not cleared")
        for entry in out.iterdir():
            if entry.is_dir() and not entry.is_symlink():
                shutil.rmtree(entry)
            else:
                entry.unlink()
    out.mkdir(parents=True, exist_ok=True)


def _stamp() -> str:
    return _dt.datetime.now().strftime("%Y%m%d-%H%M%S")


def _setup_logging(out: Path) -> logging.Handler:
    handler = logging.FileHandler(out / "run.log", mode="w")
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    root = logging.getLogger()
    root.setLevel(logging.INFO)
    root.addHandler(handler)
    for noisy in ("toppra", "matplotlib", "PIL"):
        logging.getLogger(noisy).setLevel(logging.WARNING)
    return handler


#: Exit statuses of a run stopped by a signal (the shell's 128 + the signal's number).
INTERRUPTED_STATUS = {"SIGINT": 130, "SIGTERM": 143}


def run(tree_file: Any, args: argparse.Namespace, out: Path, warned: Any) -> int:
    handler = _setup_logging(out)
    from drawbot.cli.runner import StopRequest

    stop = StopRequest()  # SIGINT and SIGTERM stop the run at the next tick, with its folder written
    stop.install()
    try:
        from drawbot.cli.rerun_log import recording_path
        from drawbot.cli.runner import execute

        # --rerun FILE is relative to the working directory, the tree's run.rerun to the run folder
        rerun = recording_path(tree_file.run.rerun if args.rerun is None else
                               (True if args.rerun is True else Path(args.rerun).resolve()), out)
        result = execute(tree_file, out, seed=args.seed, gui=args.gui, max_sim_time=args.max_sim_time,
                         svg=not args.no_svg, live=not args.quiet, stop=stop, rerun=rerun)
    except DrawbotError as exc:
        log.error("run failed: %s", exc)
        return _fail(str(exc))
    except KeyboardInterrupt as exc:  # before the first tick or while the folder was written
        which = exc.args[0] if exc.args else "SIGINT"
        log.error("interrupted by %s outside the tick loop", which)
        return _fail(f"interrupted by {which} before the run folder {out} was complete",
                     INTERRUPTED_STATUS.get(which, 130))
    except Exception as exc:  # an internal error: one line here, the traceback in run.log
        log.error("internal error:\n%s", traceback.format_exc())
        return _fail(f"internal error: {type(exc).__name__}: {exc} (traceback in {out / 'run.log'})", 1)
    else:
        result.metrics["warnings"] = warned.messages
        (out / "metrics.json").write_text(json.dumps(result.metrics, indent=2))
        w0, c0 = time.perf_counter(), time.process_time()
        report = _write_report(out)
        phases = result.metrics["timing"].setdefault("phases", {})
        phases["report"] = {"wall_s": round(time.perf_counter() - w0, 3), "cpu_s": round(time.process_time() - c0, 3)}
        (out / "metrics.json").write_text(json.dumps(result.metrics, indent=2))
    finally:
        logging.getLogger().removeHandler(handler)
        handler.close()
    from drawbot.cli.summary import print_summary

    print_summary(result.metrics, out, report)
    signal_name = result.metrics.get("interrupted_by")
    if signal_name:
        print(f"drawbot-exec: {result.metrics['failure_reason']}", file=sys.stderr)
        return INTERRUPTED_STATUS.get(signal_name, 130)
    return 0 if result.metrics["success"] else 1


def _write_report(out: Path) -> Path | None:
    """Write ``out/report.html``; a failure is logged (traceback in run.log) and never changes the exit status."""
    try:
        from drawbot.report import write_report

        return write_report(out)
    except Exception as exc:  # noqa: BLE001 -- the run's result stands without its report
        log.error("report.html not written:\n%s", traceback.format_exc())
        print(f"drawbot-exec: report.html not written: {type(exc).__name__}: {exc} (see {out / 'run.log'})",
              file=sys.stderr)
        return None


if __name__ == "__main__":
    sys.exit(main())
