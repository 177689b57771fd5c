"""Run status codes: why a run stopped (``status`` in every result file).

A run that ends normally has ``OK``; every other code names the failure, with the time and the
agent stored next to it (``status_time``, ``status_agent``).  The names are written into the
result file (``status_codes`` attribute) so a reader needs no code to interpret them.
"""

from __future__ import annotations

__all__ = ["RUNNING", "OK", "DIVERGED_NONFINITE", "DIVERGED_ATTITUDE", "DIVERGED_BOUND", "DIVERGED_RECORD_NONFINITE",
           "DIVERGED_POSITION", "DIVERGED_ATTITUDE_LOST", "DIVERGED_FORMATION", "DIVERGED_SATURATION",
           "STATUS_NAMES", "status_name"]

RUNNING = 0
OK = 0
DIVERGED_NONFINITE = 1
DIVERGED_ATTITUDE = 2
DIVERGED_BOUND = 3
# set after the kernel, from the recording (quadswarm.sim.runner.check_recording)
DIVERGED_RECORD_NONFINITE = 4   # a run the kernel reported ok recorded a non-finite value
DIVERGED_POSITION = 5           # ... or a position beyond the recording's bound (1e6 m)
DIVERGED_ATTITUDE_LOST = 6      # the attitude error Psi stayed above 1 (90 deg) for longer than allowed
DIVERGED_FORMATION = 7          # the formation error exceeded its bound (a runaway formation)
DIVERGED_SATURATION = 8         # every rotor of a vehicle saturated for longer than allowed

#: code -> message
STATUS_NAMES = {OK: "ok", DIVERGED_NONFINITE: "diverged: non-finite state",
                DIVERGED_ATTITUDE: "diverged: attitude beyond limit",
                DIVERGED_BOUND: "diverged: state beyond bound",
                DIVERGED_RECORD_NONFINITE: "diverged: non-finite record",
                DIVERGED_POSITION: "diverged: position beyond bound",
                DIVERGED_ATTITUDE_LOST: "diverged: attitude lost (Psi > 1)",
                DIVERGED_FORMATION: "diverged: formation error beyond bound",
                DIVERGED_SATURATION: "diverged: all rotors saturated"}


def status_name(code: int) -> str:
    """The message of a status code (``"unknown status N"`` for a code this version does not know)."""
    return STATUS_NAMES.get(int(code), f"unknown status {int(code)}")
