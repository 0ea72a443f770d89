"""Read a recording back with Rerun's own tools: its entities with their row and instance
counts and the span of each timeline (``rerun.chunk.RrdReader``), and ``rerun rrd verify``.

Every Rerun program this starts runs with ``CI=1`` and without ``FORCE_RERUN_ANALYTICS``:
the installed Rerun (0.46) sends no usage data on CI, and its command line otherwise looks
up its analytics host even for ``rrd verify`` (seen with strace); the SDK writing a file
opens no connection.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


def no_analytics_env() -> dict[str, str]:
    """The environment for a Rerun program: this one's, with Rerun's usage analytics off."""
    env = {k: v for k, v in os.environ.items() if k != "FORCE_RERUN_ANALYTICS"}
    env["CI"] = "1"
    return env


def rerun_cli() -> str | None:
    """The ``rerun`` command beside this Python (the rerun-sdk wheel's), else on the PATH."""
    beside = Path(sys.executable).parent / "rerun"
    return str(beside) if beside.is_file() else shutil.which("rerun")


def verify(path: Path, timeout_s: float = 120.0) -> subprocess.CompletedProcess[str]:
    """``rerun rrd verify path`` (returncode 0 when the recording is sound)."""
    cli = rerun_cli()
    if cli is None:
        raise FileNotFoundError("no rerun command (pip install rerun-sdk)")
    return subprocess.run([cli, "rrd", "verify", str(path)], capture_output=True, text=True,
                          timeout=timeout_s, env=no_analytics_env(), stdin=subprocess.DEVNULL)


@dataclass
class EntitySummary:
    """Per entity: temporal rows, static rows, instances per component (summed over rows)."""

    rows: int = 0
    static_rows: int = 0
    instances: dict[str, int] = field(default_factory=dict)


@dataclass
class RecordingSummary:
    entities: dict[str, EntitySummary]
    #: timeline -> (min, max): seconds for ``sim_time``, counts for ``tick``
    timelines: dict[str, tuple[float, float]]


def summarise(path: Path) -> RecordingSummary:
    """Entities, their rows and instances, and each timeline's span, of the recording at ``path``."""
    from rerun.chunk import RrdReader

    entities: dict[str, EntitySummary] = {}
    spans: dict[str, list[float]] = {}
    for chunk in RrdReader(path).stream():
        if chunk.entity_path.startswith("/__"):
            continue
        entry = entities.setdefault(chunk.entity_path.lstrip("/"), EntitySummary())
        if chunk.is_static:
            entry.static_rows += chunk.num_rows
        else:
            entry.rows += chunk.num_rows
        batch = chunk.to_record_batch()
        for name in batch.schema.names:
            column = batch.column(name)
            if name in chunk.timeline_names:
                values = column.cast("int64").to_numpy(zero_copy_only=False)
                scale = 1e-9 if name == "sim_time" else 1.0
                lo, hi = float(np.min(values)) * scale, float(np.max(values)) * scale
                span = spans.setdefault(name, [lo, hi])
                span[0], span[1] = min(span[0], lo), max(span[1], hi)
            elif ":" in name and hasattr(column, "value_lengths"):
                lengths = column.value_lengths().to_numpy(zero_copy_only=False)
                entry.instances[name] = entry.instances.get(name, 0) + int(np.nansum(lengths))
    return RecordingSummary(entities, {k: (v[0], v[1]) for k, v in spans.items()})
