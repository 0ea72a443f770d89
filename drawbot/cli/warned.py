"""Warnings a user must see: every WARNING the library logs, kept for the console and
``metrics.json`` ``warnings`` (run.log alone is where nobody looks)."""

from __future__ import annotations

import logging

#: Loggers whose warnings are the user's business: the library, the plant, the skills.
SOURCES = ("drawbot", "sim", "skills")
#: drawbot-exec's own lines (stop reasons, errors), which it prints itself.
OWN = "drawbot.exec"


class WarningCollector(logging.Handler):
    """A logging handler keeping each distinct warning message once, in the order first seen."""

    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self._seen: dict[str, None] = {}

    def emit(self, record: logging.LogRecord) -> None:
        if record.name == OWN or record.name.split(".")[0] not in SOURCES:
            return
        try:
            self._seen.setdefault(record.getMessage(), None)
        except Exception:  # noqa: BLE001 -- a bad format string must not break a run
            self.handleError(record)

    @property
    def messages(self) -> list[str]:
        return list(self._seen)

    def __enter__(self) -> WarningCollector:
        logging.getLogger().addHandler(self)
        return self

    def __exit__(self, *exc: object) -> None:
        logging.getLogger().removeHandler(self)
