"""A PyBullet client with explicit ownership: every call names its client."""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Iterator

import pybullet as p
import pybullet_data

from drawbot.native_output import quiet_native_output

log = logging.getLogger(__name__)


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
