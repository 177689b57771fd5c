"""quadswarm: multi-quadrotor formation control, simulated in one compiled kernel.

Two papers are implemented end to end:

* paper 000, fixed-time hierarchical formation control (coordinating consensus layer
  plus PID tracking of a 6-DOF Euler-angle quadrotor with drag);
* paper 002, differential-flatness distributed formation control (issues 3-4).

See ``docs/`` for the mathematics with equation numbers.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("quadswarm")
except PackageNotFoundError:  # pragma: no cover - running from a source tree without install
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
