"""quadswarm: multi-quadrotor formation control, composed from pipeline stages and simulated in compiled kernels.

A scenario composes one component per stage (plan, coordinate, position law, attitude law,
actuate, vehicle); the two papers are presets of it:

* paper 000, fixed-time hierarchical formation control (consensus layer + PID tracking of a
  6-DOF Euler-angle quadrotor with drag);
* paper 002, differential-flatness distributed formation control (distributed law + geometric
  SE(3) control of a rigid body with rotors, MINCO leader planning).

The pipeline, re-exported here::

    import quadswarm as qs
    ds, summary = qs.run(qs.load("paper-000-feasibility"), "out/feasibility")

See ``docs/`` for the mathematics with equation numbers and ``docs/architecture.md`` for adding a
component.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("quadswarm")
except PackageNotFoundError:  # pragma: no cover - running from a source tree without install
    __version__ = "0.0.0+unknown"

from ._jit import njit  # noqa: E402
from ._vmath import select  # noqa: E402
from .components import Component, StateBlock, register  # noqa: E402
from .pipeline import analyse, build, load, present, run, save, simulate  # noqa: E402

__all__ = ["__version__", "load", "build", "simulate", "analyse", "save", "present", "run", "register", "Component",
           "StateBlock", "njit", "select"]
