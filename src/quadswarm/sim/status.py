"""Run status codes: why a run stopped (``status`` in every result file).

A run that ends normally has ``OK``; every other code names the failure, with the time and the
agent stored next to it (``status_time``, ``status_agent``).  The names are written into the
result file (``status_codes`` attribute) so a reader needs no code to interpret them.
"""

from __future__ import annotations

__all__ = ["RUNNING", "OK", "DIVERGED_NONFINITE", "DIVERGED_ATTITUDE", "DIVERGED_BOUND", "STATUS_NAMES",
           "status_name"]

RUNNING = 0
OK = 0
DIVERGED_NONFINITE = 1
DIVERGED_ATTITUDE = 2
DIVERGED_BOUND = 3

#: code -> message
STATUS_NAMES = {OK: "ok", DIVERGED_NONFINITE: "diverged: non-finite state",
                DIVERGED_ATTITUDE: "diverged: attitude beyond limit",
                DIVERGED_BOUND: "diverged: state beyond bound"}


def status_name(code: int) -> str:
    """The message of a status code (``"unknown status N"`` for a code this version does not know)."""
    return STATUS_NAMES.get(int(code), f"unknown status {int(code)}")
