"""The ``run:`` section of a tree file: limits of one execution."""

from __future__ import annotations

from dataclasses import dataclass

from drawbot.bt.registry import quantity


@dataclass(frozen=True)
class RunConfig:
    """Limits of one run.

    ``steps_per_tick`` bounds how many plant steps a RUNNING skill may advance
    in one tick, so snapshots stay bound to sim time. ``rerun``: record the run for Rerun's
    viewer (``true``: ``run.rrd`` in the run folder; a file name: that file, relative to the
    run folder), as ``drawbot-exec --rerun`` does.
    """

    max_sim_time: float = quantity("time", 900.0, low=1e-3, what="the run's sim-time limit")
    max_ticks: int = 200_000
    steps_per_tick: int = 24
    rerun: bool | str = False
