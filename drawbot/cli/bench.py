"""``drawbot-bench``: benchmark subcommands, each printing a table against the paper.

Each subcommand is a module exposing ``add_arguments(parser)`` and
``run(args) -> int``; it is imported only when chosen.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from collections.abc import Sequence

from drawbot.errors import DrawbotError

SUBCOMMANDS: dict[str, str] = {
    "mapping": "drawbot.bench.mapping",
    "planning": "drawbot.bench.planning",
    "perception": "drawbot.bench.perception",
    "sweep": "drawbot.bench.sweep",
    "ablations": "drawbot.bench.ablations",
    "digests": "drawbot.bench.digests",
    "objects": "drawbot.bench.objects",
    "report": "drawbot.cli.report_check",
    "rerun": "drawbot.cli.rerun_log",
    "profile": "drawbot.bench.profile",
}
HELP = {"report": "(re)write a run folder's report.html",
        "digests": "every tree's ink and samples digests: did a change alter behaviour?",
        "rerun": "a Rerun recording (.rrd) of a run folder",
        "profile": "where a run's time goes, per phase and per skill (a run folder, or a tree it runs)",
        "objects": "one drawing on each object of a generated corpus no tree was tuned for"}


def build_parser() -> tuple[argparse.ArgumentParser, dict[str, argparse.ArgumentParser]]:
    parser = argparse.ArgumentParser(prog="drawbot-bench",
                                     description="Benchmarks compared with the paper's tables.")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    parsers = {}
    for name in SUBCOMMANDS:
        parsers[name] = sub.add_parser(name, help=HELP.get(name, f"the {name} benchmark"))
    return parser, parsers


def main(argv: Sequence[str] | None = None) -> int:
    parser, parsers = build_parser()
    args_list = list(sys.argv[1:] if argv is None else argv)
    command = next((a for a in args_list if not a.startswith("-")), None)
    if command in SUBCOMMANDS:
        module = importlib.import_module(SUBCOMMANDS[command])
        module.add_arguments(parsers[command])
        parsers[command].description = (module.__doc__ or "").strip().splitlines()[0]
    args = parser.parse_args(args_list)
    if args.command is None:
        parser.print_help(sys.stderr)
        return 2
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        return int(importlib.import_module(SUBCOMMANDS[args.command]).run(args))
    except DrawbotError as exc:
        print(f"drawbot-bench {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"drawbot-bench {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
