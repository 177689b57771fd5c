"""Error types of quadswarm.

``ConfigError`` is raised for bad input and always names the offending field, so the
CLI can print a one-line message and exit with code 2.  ``DivergenceError`` is raised by
``simulate(..., strict=True)`` (``quadswarm run --strict``) when a run diverged.
"""

from __future__ import annotations


def _one_line(text: str, limit: int) -> str:
    """``text`` on one line (every kind of line break becomes a space), clipped to ``limit`` characters."""
    lines = text.splitlines()
    t = " ".join(lines) if len(lines) > 1 or text.endswith(("\n", "\r")) else text
    return t if len(t) <= limit else t[:limit - 5] + "[...]"


class QuadswarmError(Exception):
    """Base class of every error quadswarm raises on purpose."""


class ConfigError(QuadswarmError, ValueError):
    """Invalid input: the message names the field and the violated constraint.

    Parameters
    ----------
    field
        Dotted path of the offending field, e.g. ``"coordination.fixed_time.p"``.
    message
        The constraint that was violated, e.g. ``"must be an even positive integer"``.
    """

    #: longest field path and message kept (a huge value quoted in a message stays one short line)
    MAX_FIELD, MAX_MESSAGE = 200, 600

    def __init__(self, field: str, message: str) -> None:
        self.field = _one_line(str(field), self.MAX_FIELD)
        self.message = _one_line(str(message), self.MAX_MESSAGE)
        super().__init__(f"{self.field}: {self.message}" if self.field else self.message)


class DivergenceError(QuadswarmError, RuntimeError):
    """A simulation diverged (non-finite state or attitude beyond its limit)."""

    def __init__(self, message: str, *, run: int | None = None, agent: int | None = None,
                 time: float | None = None) -> None:
        self.run, self.agent, self.time = run, agent, time
        super().__init__(message)
