"""The one error hierarchy of drawbot.

Library code raises these; only the command-line layer turns them into a
message and an exit status.
"""

from __future__ import annotations


class DrawbotError(Exception):
    """Base class of every error drawbot raises on purpose."""


class ConfigError(DrawbotError):
    """A tree, scene or parameter file is invalid.

    The message starts with ``file:line:col`` and names the key path, e.g.
    ``trees/x.yaml:12:9: tree.sequence.children[2]: unknown skill 'Pikc' (did you mean 'Pick'?)``.
    """

    def __init__(
        self,
        message: str,
        *,
        file: str | None = None,
        line: int | None = None,
        col: int | None = None,
        key_path: str | None = None,
    ) -> None:
        self.file = file
        self.line = line
        self.col = col
        self.key_path = key_path
        self.reason = message
        where = ""
        if file is not None:
            where = file
            if line is not None:
                where += f":{line}"
                if col is not None:
                    where += f":{col}"
            where += ": "
        if key_path:
            where += f"{key_path}: "
        super().__init__(where + message)


class MappingError(DrawbotError):
    """Strokes cannot be mapped onto the surface (off the surface, too large, bad input)."""


class PerceptionError(DrawbotError):
    """Perception could not produce a trustworthy estimate."""


class PlanningFailed(DrawbotError):
    """No plan exists under the current belief; ``reason`` says why."""

    def __init__(self, reason: str) -> None:
        self.reason = reason
        super().__init__(reason)


class ExecutionError(DrawbotError):
    """The plant did not do what was commanded (dropped pen, lost contact, ...)."""
