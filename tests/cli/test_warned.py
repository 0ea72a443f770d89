"""Warnings reach the user: the collector keeps the library's warnings, once each."""

from __future__ import annotations

import logging

from drawbot.cli.warned import WarningCollector


def test_the_collector_keeps_library_warnings_once_in_order() -> None:
    with WarningCollector() as warned:
        logging.getLogger("drawbot.strokes.svg").warning("skipped %d shape(s)", 2)
        logging.getLogger("skills.mapstrokes").warning("pens unused")
        logging.getLogger("drawbot.strokes.svg").warning("skipped %d shape(s)", 2)
        logging.getLogger("sim.camera").info("not a warning")
        logging.getLogger("drawbot.exec").warning("the CLI prints its own lines")
        logging.getLogger("matplotlib").warning("not the library's")
    logging.getLogger("drawbot").warning("after the block: not kept")
    assert warned.messages == ["skipped 2 shape(s)", "pens unused"]
