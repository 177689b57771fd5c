"""Error types of quadswarm.

``ConfigError`` is raised for bad input and always names the offending field, so the
CLI can print a one-line message and exit with code 2.  ``DivergenceError`` is raised by
``simulate(..., strict=True)`` (``quadswarm run --strict``) when a run diverged.
"""

from __future__ import annotations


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

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        self.message = message
        super().__init__(f"{field}: {message}" if field else message)


class DivergenceError(QuadswarmError, RuntimeError):
    """A simulation diverged (non-finite state or attitude beyond its limit)."""

    def __init__(self, message: str, *, run: int | None = None, agent: int | None = None,
                 time: float | None = None) -> None:
        self.run, self.agent, self.time = run, agent, time
        super().__init__(message)
