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


def test_a_stop_request_notes_the_first_signal_and_raises_at_the_second() -> None:
    import signal

    import pytest

    from drawbot.cli.runner import StopRequest

    stop = StopRequest()
    with pytest.raises(KeyboardInterrupt, match="SIGINT"):  # not armed: at once, as Ctrl-C does
        stop.handler(signal.SIGINT, None)
    stop.armed = True
    stop.handler(signal.SIGTERM, None)  # noted: the run stops at its next tick
    assert stop.signal == "SIGTERM"
    with pytest.raises(KeyboardInterrupt, match="SIGINT"):  # a second signal does not wait
        stop.handler(signal.SIGINT, None)
