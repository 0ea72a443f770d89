"""A PyBullet client with explicit ownership: every call names its client."""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Iterator

import pybullet as p
import pybullet_data

log = logging.getLogger(__name__)


@contextlib.contextmanager
def quiet_native_output() -> Iterator[None]:
    """Keep what native code prints (PyBullet's banners, the EGL plugin's GL report) off
    stdout/stderr: both file descriptors go to /dev/null for the duration."""
    import ctypes
    import os
    import sys

    sys.stdout.flush()
    sys.stderr.flush()
    saved = (os.dup(1), os.dup(2))
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 1)
            os.dup2(devnull.fileno(), 2)
            try:
                yield
            finally:
                try:
                    ctypes.CDLL(None).fflush(None)
                except (OSError, AttributeError):
                    pass
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        os.close(saved[0])
        os.close(saved[1])


class World:
    """One PyBullet physics client (DIRECT unless ``gui``), closed with :meth:`close`."""

    def __init__(self, name: str, gui: bool = False) -> None:
        self.name = name
        mode = p.GUI if gui else p.DIRECT
        with quiet_native_output():
            self.client = p.connect(mode)
        if self.client < 0:
            raise RuntimeError(f"cannot connect a PyBullet {'GUI' if gui else 'DIRECT'} client for '{name}'")
        p.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=self.client)
        p.setGravity(0.0, 0.0, -9.81, physicsClientId=self.client)
        self._closed = False

    @contextlib.contextmanager
    def saved_state(self) -> Iterator[None]:
        """Probe the world and restore every body's state afterwards."""
        state = p.saveState(physicsClientId=self.client)
        try:
            yield
        finally:
            p.restoreState(stateId=state, physicsClientId=self.client)
            p.removeState(state, physicsClientId=self.client)

    def close(self) -> None:
        if not self._closed:
            try:
                with quiet_native_output():
                    p.disconnect(physicsClientId=self.client)
            except p.error:  # already gone
                log.debug("client %s was already disconnected", self.client)
            self._closed = True

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
