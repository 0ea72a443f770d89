"""A progress bar over a study's cases (rich), with the count of failures and the time left."""

from __future__ import annotations

import sys
from types import TracebackType
from typing import Any

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)


class CaseProgress:
    """``total`` cases of which ``done`` finished before; shown on stderr when it is a terminal
    and ``enabled``; :meth:`advance` once per finished case."""

    def __init__(self, total: int, done: int = 0, enabled: bool = True) -> None:
        shown = enabled and sys.stderr.isatty()
        self._progress = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                                  TextColumn("{task.fields[failed]} failed"), TimeElapsedColumn(),
                                  TextColumn("ETA"), TimeRemainingColumn(),
                                  console=Console(stderr=True), disable=not shown, transient=False)
        self._task = self._progress.add_task("cases", total=total, completed=done, failed=0)
        self._failed = 0

    def __enter__(self) -> CaseProgress:
        self._progress.start()
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self._progress.stop()

    def advance(self, row: dict[str, Any]) -> None:
        self._failed += 0 if row.get("success") else 1
        self._progress.update(self._task, advance=1, failed=self._failed)
