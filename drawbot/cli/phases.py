"""Where a run's time goes: wall and CPU seconds per phase of ``drawbot-exec``.

A :class:`PhaseClock` adds up ``time.perf_counter`` (wall) and ``time.process_time`` (CPU of
the whole process, every thread) over the named phases of a run (set-up, ticks, snapshots,
renders, evaluation, files, report). ``metrics.json`` keeps them under ``timing.phases``;
``drawbot-bench profile`` prints them beside the time per skill.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager


class PhaseClock:
    """Wall and CPU seconds per phase name, summed over every time the phase is entered."""

    def __init__(self) -> None:
        self.wall_s: dict[str, float] = {}
        self.cpu_s: dict[str, float] = {}

    @contextmanager
    def phase(self, name: str) -> Iterator[None]:
        """Time the ``with`` body as (part of) phase ``name``."""
        w0, c0 = time.perf_counter(), time.process_time()
        try:
            yield
        finally:
            self.add(name, time.perf_counter() - w0, time.process_time() - c0)

    def add(self, name: str, wall_s: float, cpu_s: float) -> None:
        """Book ``wall_s`` and ``cpu_s`` [s] to phase ``name``."""
        self.wall_s[name] = self.wall_s.get(name, 0.0) + wall_s
        self.cpu_s[name] = self.cpu_s.get(name, 0.0) + cpu_s

    def as_dict(self) -> dict[str, dict[str, float]]:
        """``{phase: {"wall_s": s, "cpu_s": s}}`` in the order the phases were first entered."""
        return {name: {"wall_s": round(w, 3), "cpu_s": round(self.cpu_s[name], 3)}
                for name, w in self.wall_s.items()}
