"""A cache on disk for what a run builds the same way every time from the robot model.

The Panda's sphere model (:func:`sim.sphere_model.panda_spheres`) takes 2-5 s of CPU to
build, in every ``drawbot-exec`` and bench process, from inputs that rarely change. It is
kept as a pickle under ``$DRAWBOT_CACHE_DIR`` (default ``$XDG_CACHE_HOME/drawbot``, else
``~/.cache/drawbot``), named by a SHA-256 of what it was built from: the caller's key (the
robot's joints and collision shapes, the settings) and the source text of the modules that
build it, so a change to either builds it again. A file that cannot be read or written is
built again or left unwritten (logged at debug level): the cache only ever saves time.
"""

from __future__ import annotations

import hashlib
import logging
import os
import pickle
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, TypeVar

log = logging.getLogger(__name__)

T = TypeVar("T")


def cache_dir() -> Path:
    """The cache folder (see the module docstring); not created here."""
    explicit = os.environ.get("DRAWBOT_CACHE_DIR")
    if explicit:
        return Path(explicit)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "drawbot"


def cache_key(key: Any, sources: Sequence[Path]) -> str:
    """The hex SHA-256 of ``repr(key)`` and the bytes of every file of ``sources``."""
    h = hashlib.sha256(repr(key).encode("utf-8"))
    for path in sources:
        h.update(Path(path).read_bytes())
    return h.hexdigest()


def cached(name: str, key: Any, sources: Sequence[Path], build: Callable[[], T]) -> T:
    """``build()``'s result, from ``<cache dir>/<name>-<hash>.pkl`` when an earlier process
    built it from the same ``key`` and ``sources``, else built now and written there."""
    path = cache_dir() / f"{name}-{cache_key(key, sources)[:32]}.pkl"
    try:
        with path.open("rb") as fh:
            value: T = pickle.load(fh)
        return value
    except FileNotFoundError:
        pass
    except Exception as exc:  # noqa: BLE001 -- a damaged or foreign file: build again
        log.debug("cache file %s not read (%s): building again", path, exc)
    value = build()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path.parent, prefix=path.name, suffix=".partial", delete=False) as out:
            pickle.dump(value, out, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(out.name, path)
    except OSError as exc:
        log.debug("cache file %s not written: %s", path, exc)
    return value
