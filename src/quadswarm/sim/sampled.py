"""The sampled (digital) controller: what it computes at a tick and what it holds until the next.

With ``simulation.controller: sampled`` a flight computer runs the controller's stages -- coordinate,
position, attitude -- once per tick of period ``h`` (``simulation.control_rate_hz``; every physics step
when unset) on the state at the tick, and holds their outputs; the plant -- actuate, vehicle -- is
integrated by RK4 at ``dt`` under the held values.  Held over a tick:

* every signal the controller's stages write (the commands the actuator reads, and the references and
  commands a result records, which then show what the flight computer sent);
* the derivative of every controller state column (virtual states, integrators), so the controller's
  memory advances by the hold discretisation: ``x += h x'`` (the rectangular rule) for an integrator,
  and for a column that integrates another (``Component.integrates``: ``x_i' = x_j + c``) the rest
  ``c`` only, so a virtual position and velocity advance exactly, ``p += h (v + c) + h^2/2 v'``
  (RK4 integrates that polynomial in time exactly).

The generated backend (:mod:`quadswarm.sim.generated`) and the reference (:mod:`quadswarm.sim.composed`)
implement the same hold; ``tests/sim/test_sampled.py`` checks that they agree.  Its error against the
continuous-time loop is ``O(h)`` (measured there).
"""

from __future__ import annotations

from ..errors import ConfigError
from ..signals import SIGNALS

#: the controller's stages (evaluated at a tick); the plant's (actuate, vehicle) run at every RK4 stage
CONTROL_STAGES = ("coordinate", "position", "attitude")
#: the plan signals that do not change within a step (static rows; the wind's gust is drawn per step): all the
#: plant may read under the sampled controller, whose generated kernel integrates a whole plant step in one loop
STEP_CONSTANT_PLAN = ("plan.wind", "plan.yaw", "plan.yaw_trig")


def check(comp) -> None:
    """Refuse (ConfigError on ``simulation.controller``) a plant that reads a plan signal changing within a step."""
    for st in ("actuate", "vehicle"):
        c = comp.components[st]
        bad = [r for r in c.reads if r.startswith("plan.") and r not in STEP_CONSTANT_PLAN]
        if bad:
            raise ConfigError("simulation.controller", f"'sampled' integrates the plant's whole RK4 step at once: the "
                              f"{st} component {c.name!r} reads {', '.join(bad)}, which change within a step (the "
                              f"plant may read {', '.join(STEP_CONSTANT_PLAN)}); use controller: continuous")


def memory(comp) -> tuple[list[int], list[int]]:
    """The controller's state columns ``cols`` of composition ``comp`` (in column order) and, for each, the
    column it integrates (``Component.integrates``) or -1."""
    cols: list[int] = []
    src: list[int] = []
    for st in CONTROL_STAGES:
        c = comp.components[st]
        o = comp.offsets[st]
        chain = dict(c.integrates)
        for k in range(c.n_state):
            cols.append(o + k)
            src.append(o + chain[k] if k in chain else -1)
    return cols, src


def lane_signals(comp) -> list[tuple[str, int]]:
    """The signals the controller's lane laws output (``(name, width)``, in pipeline order): what the
    generated kernel holds (the safety filter, where on, rewrites two of them in place)."""
    out: list[tuple[str, int]] = []
    for st in CONTROL_STAGES:
        for name in comp.components[st].lane.outputs:
            if name != "dstate" and name not in dict(out):
                out.append((name, SIGNALS[name].width))
    return out


def bus_columns(comp) -> list[int]:
    """The bus columns of every signal the controller's stages write (``Component.writes``): what the
    reference holds."""
    cols: list[int] = []
    for st in CONTROL_STAGES:
        for name in comp.components[st].writes:
            s = SIGNALS[name]
            cols += [c for c in range(s.offset, s.offset + s.width) if c not in cols]
    return cols
