"""Stage components: the contract every protocol, controller, actuator and vehicle fulfils.

A closed loop is a *composition*: one component per stage of the pipeline

    plan -> coordinate -> position -> attitude -> actuate -> vehicle -> integrate -> record

(``docs/architecture.md``, "Stages and signals").  ``plan`` components are Python-side (they
build the leader's piecewise-polynomial reference before the simulation); the other five
supply one compiled *lane function* with the same signature for every stage::

    fn(i, t, x, dx, sg, par, s0, indptr, indices, weights, vp, wk) -> None

=========  ============  ===================================================================
argument   shape         meaning
=========  ============  ===================================================================
i          int           agent (0 = leader, 1..N followers)
t          float, s      time of this evaluation (an RK4 stage time)
x          (N+1, S)      every agent's state in this run (read only)
dx         (N+1, S)      time derivative: the component writes ``dx[i, s0:s0+width]``
sg         (N+1, G)      signal bus (:mod:`quadswarm.signals`): reads its inputs, writes outputs
par        (P,)          the component's parameter row for this run
s0         int           first state column of the component's own state (see ``state``)
indptr..   CSR           neighbour lists of the graph (``weights[k] = a_ij``); a coupling law
                         reads only rows ``j`` in ``indices[indptr[i]:indptr[i+1]]`` (locality)
vp         (V,)          the vehicle's parameter row; columns 0, 1 are mass (kg) and g (m/s^2)
wk         (W,)          scratch (:data:`N_WORK` floats), for intermediate vectors
=========  ============  ===================================================================

Optional hooks (compiled, same conventions):

* coordinate/actuate ``prescribe(i, t, x, sg, par, s0, vp, wk)``: set the component's state of an
  agent whose motion is prescribed (the leader in ``mode: prescribed``) from the plan signals;
* vehicle ``prescribe(i, t, x, sg, par, s0, vp, wk)``: set the vehicle state from the plan signals
  (differential flatness for the rigid body) and write the flat wrench into
  ``actuator.thrust/torque`` (the actuator's ``prescribe`` reads it);
* vehicle ``post(i, x, par)``: algebraic constraints after a step (re-orthonormalise R, floor);
* vehicle ``check(i, x, par, limits) -> int``: a run status code (:mod:`quadswarm.sim.status`);
* position ``leader_fn``: the single-agent law a *tracked* leader runs (same signature).

A component declares what it reads and writes (signal names of :mod:`quadswarm.signals`), its
state blocks (record channel names with units), the record channels it exposes from the bus,
the vehicle capabilities it needs (``requires``) or provides (``provides``), its parameter
block (a pydantic model whose discriminator field carries the component's name) and a builder
of its parameter row.  :func:`register` adds it to the registry; the scenario schema, the
compatibility checks and the composed kernel are all derived from the registry, so a
component defined outside the package (``docs/architecture.md``, "Adding a protocol") is a
first-class citizen.  ``tests/contracts/test_components.py`` checks every registered component
against this contract.
"""

from __future__ import annotations

import functools
import hashlib
import inspect
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .signals import SIGNALS

__all__ = ["STAGES", "DISCRIMINATORS", "StateBlock", "LaneLaw", "Component", "register", "lookup", "components",
           "registry_version", "component_hash"]

#: floats of the scratch vector ``wk`` every lane function may use
N_WORK = 64
#: stages with components, in pipeline order
STAGES = ("plan", "coordinate", "position", "attitude", "actuate", "vehicle")
#: the field of a stage's scenario section that names its component
DISCRIMINATORS = {"plan": "kind", "coordinate": "protocol", "position": "law", "attitude": "law",
                  "actuate": "model", "vehicle": "model"}
#: the scenario section of each stage
SECTIONS = {"plan": "leader", "coordinate": "coordination", "position": "position_law",
            "attitude": "attitude_law", "actuate": "actuation", "vehicle": "vehicle"}


@dataclass(frozen=True)
class StateBlock:
    """A block of a component's state columns, recorded as channel ``name``.

    Attributes
    ----------
    name
        Record channel name (e.g. ``virtual_position``).
    width
        Columns (3, 4 or 9 get the ``axis``, ``rotor``, ``(row, col)`` dimensions in results).
    unit
        SI unit.
    doc
        Meaning.
    """

    name: str
    width: int
    unit: str
    doc: str = ""


@dataclass(frozen=True)
class LaneLaw:
    """A component's law as a function of scalars: the form the generated kernel composes.

    The generated backend (:mod:`quadswarm.sim.generated`) evaluates every stage of every lane
    (one agent of one run) in one fused loop over lanes, with the lane's values in registers.  A
    component takes part when it supplies its law in this form; its reference lane function
    (``Component.fn``) calls the same law on array rows (one law, two layouts).

    ``fn(*inputs) -> tuple`` is compiled with ``quadswarm.njit_inline`` and is branch-free (choices
    as ``quadswarm.select(c, a, b)``, one LLVM select; ``a if c else b`` gives the same values but three
    basic blocks, which numba's inliner copies at every call site: docs/architecture.md, "Selects without
    basic blocks"): it reads its inputs by index, so it accepts array rows (the reference engine) and
    tuples of lane values (the generated kernel) alike.

    Input names (``inputs``, the arguments in order):

    * a signal name (:data:`quadswarm.signals.SIGNALS`): a float if its width is 1, else a tuple;
    * ``"state"``: the component's own state columns (a tuple); ``"x"``: the lane's whole state row
      (columns from 0, the vehicle's first);
    * ``"par"``: the component's parameter row (a tuple); ``"vpar"``: the vehicle's;
    * ``"t"``: time (s); ``"pair"``: the weighted neighbour sum of ``pair`` (a tuple);
    * ``"fault"``: the lane's rotor-fault values (a tuple of
      :data:`quadswarm.vehicles.motors.N_ROTOR_FAULT`; :data:`~quadswarm.vehicles.motors.NO_FAULT` when
      none is scheduled; ``faults.rotors``).

    Outputs (``outputs``, the returned tuple flattened in order): signal names (each its width of
    floats) and ``"dstate"`` (the derivative of the component's own state).

    Attributes
    ----------
    fn
        The law (above).
    inputs, outputs
        Names as above.
    leader_fn
        The law of a tracked leader (same inputs and outputs), if it differs (``Component.leader_fn``).
    pair
        Neighbour coupling: ``pair(*own, *neighbour, par) -> tuple`` of ``pair_width`` floats, summed
        over the CSR neighbours with weights ``a_ij`` into the input ``"pair"``; its arguments are the
        values of ``pair_inputs`` (``"x"``, ``"pv"`` -- the vehicle's position and velocity, state columns
        0:6, which every vehicle's state begins with --, ``"state"`` and plan signals only, which every lane
        has before the stage loop) for the agent, then for the neighbour, then the parameter row.  A pair
        term should ask for the narrowest input it reads: the generated kernel copies every column of
        its inputs per neighbour and stage, and a network carries them in every packet.
    pair_inputs, pair_width
        See ``pair``.
    pair_antisymmetric
        ``pair(b, a) == -pair(a, b)`` bit for bit for all inputs (e.g. a sum of odd functions of the
        disagreements ``(x_a - h_a) - (x_b - h_b)``: IEEE subtraction and ``sign(x) |x|^g`` are exactly odd).
        The generated kernel then evaluates each undirected edge once for the batches it runs, and gives
        each endpoint ``+/-`` the value: the same bits as one evaluation per neighbour
        (:mod:`quadswarm.sim.generated`, the edge pass); ``tests/test_pair_laws.py`` checks the property
        of every built-in law that declares it.
    post, post_inputs
        Vehicle only: ``post(*post_inputs) -> tuple`` of the new own state after a step (``"state"``,
        ``"par"`` inputs), e.g. the projection of R onto SO(3).
    check
        Vehicle only: ``check(state, par, limits) -> float`` run status code
        (:mod:`quadswarm.sim.status`) after a step.
    measure
        Vehicle only: ``measure(state, errors) -> tuple`` the measured own state that the position and
        attitude laws read (:mod:`quadswarm.sensors`), ``errors`` 9 floats (position, velocity, attitude);
        zero errors must give the state bit for bit.
    prescribe, prescribe_inputs, prescribe_outputs
        The component's ``Component.prescribe`` hook in lane form (the hook calls it):
        ``prescribe(*prescribe_inputs) -> tuple``, inputs ``"state"``, ``"par"``, ``"vpar"``, ``"t"`` and plan
        signals; outputs ``"state"`` (the component's whole own state) and signal names.  The generated kernel
        runs a composition's prescribed leaders in one vectorised loop when every hook it calls has this
        form, else run by run through the hooks.
    """

    fn: Any
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    leader_fn: Any = None
    pair: Any = None
    pair_inputs: tuple[str, ...] = ()
    pair_width: int = 0
    pair_antisymmetric: bool = False
    post: Any = None
    post_inputs: tuple[str, ...] = ("state", "par")
    check: Any = None
    measure: Any = None
    prescribe: Any = None
    prescribe_inputs: tuple[str, ...] = ()
    prescribe_outputs: tuple[str, ...] = ()


@dataclass(frozen=True)
class Component:
    """One stage component (see the module docstring for the lane-function contract).

    Attributes
    ----------
    stage
        One of :data:`STAGES`.
    name
        The value of the stage section's discriminator that selects it (``fixed-time``).
    config
        Pydantic model of the parameter block (its discriminator field is a ``Literal[name]``).
    row
        ``row(cfg, ctx) -> (P,) float``: the parameter row of one run (``ctx`` is a
        :class:`quadswarm.scenarios.build.BuildContext`).
    fn
        Compiled lane function (``None`` for ``plan`` components, whose work is ``plan``).
    reads, writes
        Signal names read and written (:data:`quadswarm.signals.SIGNALS`).
    state
        State blocks owned by the component, in column order.
    channels
        Record channels exposed from the bus: ``{channel name: signal name}``.
    requires, provides
        Vehicle capabilities needed / offered (``"euler"``: Euler angles and rates at columns
        6:12; ``"rotation"``: R row-major at 6:15 and body rates at 15:18; ``"wrench"``: a body
        thrust + torque input in N, N m; ``"euler-torque"``: the torques of paper 000 eq. (4)).
    equations
        The equations it implements, e.g. ``"paper 000 eq. (8)"``.
    init
        ``init(cfg, ctx, x0)``: writes the component's initial state into ``x0 (N+1, S)``
        given its column offset in ``ctx.offsets[stage]`` (default: zeros).
    prescribe, post, check, leader_fn
        Optional compiled hooks (module docstring).
    plan
        ``plan(cfg, ctx) -> PiecewisePolynomial``: the leader reference (plan stage only).
    kernel_key
        Components with the same key share compiled code (e.g. the consensus protocols, one
        function with the protocol in the parameter row); default: the component's name.
    channel_units, axis_labels
        Unit overrides and component labels of record channels (e.g. ``"roll phi"``).
    lane
        The law as a function of scalars (:class:`LaneLaw`): lets the generated backend compose it.
    integrates
        Pairs ``(i, j)`` of the component's own state columns with ``d x_i / dt = x_j + (the rest)``
        (a double integrator: a virtual position and its velocity).  Used by the sampled controller
        (``simulation.controller: sampled``, :mod:`quadswarm.sim.sampled`): it holds ``the rest`` over a
        controller tick instead of the whole derivative, so the memory advances by the exact hold
        discretisation ``x_i += h (x_j + c) + h^2/2 x_j'``, not the rectangular rule.  Controller stages only.
    """

    stage: str
    name: str
    config: type
    row: Callable[[Any, Any], np.ndarray]
    fn: Any = None
    reads: tuple[str, ...] = ()
    writes: tuple[str, ...] = ()
    state: tuple[StateBlock, ...] = ()
    channels: dict[str, str] = field(default_factory=dict)
    requires: tuple[str, ...] = ()
    provides: tuple[str, ...] = ()
    equations: str = ""
    init: Callable[[Any, Any, np.ndarray], None] | None = None
    prescribe: Any = None
    post: Any = None
    check: Any = None
    leader_fn: Any = None
    plan: Callable[[Any, Any], Any] | None = None
    kernel_key: str | None = None
    channel_units: dict[str, str] = field(default_factory=dict)
    axis_labels: dict[str, tuple[str, ...]] = field(default_factory=dict)
    lane: LaneLaw | None = None
    integrates: tuple[tuple[int, int], ...] = ()

    def __post_init__(self) -> None:
        if self.stage not in STAGES:
            raise ValueError(f"component {self.name!r}: stage must be one of {STAGES}, got {self.stage!r}")
        for s in (*self.reads, *self.writes, *self.channels.values()):
            if s not in SIGNALS:
                raise ValueError(f"component {self.name!r}: unknown signal {s!r}")
        for c, s in self.channels.items():
            if s not in self.writes:
                raise ValueError(f"component {self.name!r}: channel {c!r} exposes {s!r}, which it does not write")
        disc = DISCRIMINATORS[self.stage]
        fields = getattr(self.config, "model_fields", {})
        if disc not in fields:
            raise ValueError(f"component {self.name!r}: its config needs the discriminator field {disc!r}")
        if self.stage == "plan":
            if self.plan is None:
                raise ValueError(f"plan component {self.name!r} needs a plan() function")
        elif self.fn is None:
            raise ValueError(f"component {self.name!r} needs a compiled lane function fn")
        if self.lane is not None:
            self._check_lane(self.lane)
        if self.integrates and self.stage not in ("coordinate", "position", "attitude"):
            raise ValueError(f"component {self.name!r}: integrates is for the controller's stages (coordinate, "
                             f"position, attitude), not {self.stage!r}")
        for i, j in self.integrates:
            if not (0 <= i < self.n_state and 0 <= j < self.n_state and i != j):
                raise ValueError(f"component {self.name!r}: integrates pair ({i}, {j}) must name two different own "
                                 f"state columns in 0..{self.n_state - 1}")
        if len({i for i, _ in self.integrates}) != len(self.integrates):
            raise ValueError(f"component {self.name!r}: integrates names a column twice")

    def _check_lane(self, lane: LaneLaw) -> None:
        """The lane law names only known inputs and outputs, and outputs only what the component writes."""
        known = {"state", "x", "par", "vpar", "t", "pair", "fault"}
        for n in lane.inputs:
            if n not in known and n not in SIGNALS:
                raise ValueError(f"component {self.name!r}: lane input {n!r} is not a signal or one of {sorted(known)}")
        if "pair" in lane.inputs and (lane.pair is None or lane.pair_width <= 0):
            raise ValueError(f"component {self.name!r}: lane input 'pair' needs a pair function and pair_width > 0")
        for n in lane.pair_inputs:
            if n not in ("x", "pv", "state") and not n.startswith("plan."):
                raise ValueError(f"component {self.name!r}: pair input {n!r} must be 'x', 'pv', 'state' or a plan.* "
                                 "signal")
        for n in lane.outputs:
            if n == "dstate":
                continue
            if n not in SIGNALS:
                raise ValueError(f"component {self.name!r}: lane output {n!r} is not a signal or 'dstate'")
            if n not in self.writes:
                raise ValueError(f"component {self.name!r}: lane output {n!r} is not among the signals it writes")
        if self.n_state and "dstate" not in lane.outputs:
            raise ValueError(f"component {self.name!r}: its lane law must output 'dstate' (it owns state)")
        if lane.prescribe is not None:
            if self.prescribe is None:
                raise ValueError(f"component {self.name!r}: a lane prescribe law needs the prescribe hook it is the "
                                 "lane form of")
            for n in lane.prescribe_inputs:
                if n not in ("state", "par", "vpar", "t") and n not in SIGNALS:
                    raise ValueError(f"component {self.name!r}: prescribe input {n!r} is not a signal or one of "
                                     "'state', 'par', 'vpar', 't'")
            for n in lane.prescribe_outputs:
                if n != "state" and n not in SIGNALS:
                    raise ValueError(f"component {self.name!r}: prescribe output {n!r} is not a signal or 'state'")

    @property
    def n_state(self) -> int:
        """Number of state columns the component owns."""
        return sum(b.width for b in self.state)

    @property
    def key(self) -> str:
        """Identity of the compiled code (see ``kernel_key``)."""
        return self.kernel_key or f"{self.stage}:{self.name}"


_REGISTRY: dict[str, dict[str, Component]] = {s: {} for s in STAGES}
_VERSION = [0]


def register(component: Component, *, replace: bool = False) -> Component:
    """Add ``component`` to the registry (``replace=True`` to redefine a name) and return it.

    ``plan.*`` signals belong to the plan stage (the composed loop evaluates them once per stage
    time, :mod:`quadswarm.sim.composed`): a component that declares it writes one is refused.
    """
    owned = [w for w in component.writes if w.startswith("plan.")]
    if owned:
        raise ValueError(f"{component.stage} component {component.name!r} writes {', '.join(owned)}: plan.* signals "
                         f"are written by the plan stage only")
    reg = _REGISTRY[component.stage]
    if component.name in reg and not replace and reg[component.name] is not component:
        raise ValueError(f"a {component.stage} component named {component.name!r} is already registered "
                         f"(pass replace=True to redefine it)")
    reg[component.name] = component
    _VERSION[0] += 1
    return component


def _ensure_builtins() -> None:
    from . import builtin_components  # noqa: F401  (registers the package's own components)


def lookup(stage: str, name: str) -> Component:
    """The registered component ``name`` of ``stage`` (KeyError lists the known names)."""
    _ensure_builtins()
    try:
        return _REGISTRY[stage][name]
    except KeyError:
        raise KeyError(f"no {stage} component named {name!r}; known: {sorted(_REGISTRY[stage])}") from None


def components(stage: str) -> dict[str, Component]:
    """Every registered component of ``stage``, by name (registration order)."""
    _ensure_builtins()
    return dict(_REGISTRY[stage])


def registry_version() -> int:
    """Counter bumped on every registration (schemas built from the registry are cached by it)."""
    _ensure_builtins()
    return _VERSION[0]


@functools.cache
def _fn_source(f: Any) -> str:
    """Source text of a stage function (tokenising it costs ~2 ms: cached per function object)."""
    py = getattr(f, "py_func", f)
    try:
        return inspect.getsource(py)
    except (OSError, TypeError):   # no source file (exec, a notebook): its bytecode and constants
        code = getattr(py, "__code__", None)
        return repr(py) if code is None else repr((code.co_code, code.co_consts, code.co_names))


def component_hash(c: Component) -> str:
    """Hash of a component's compiled code (its functions' sources): part of a kernel's cache key.

    The package's own sources already key the cache directory (:mod:`quadswarm._jit`); this makes a
    component defined outside the package recompile when its source changes.
    """
    h = hashlib.sha256(c.key.encode())
    lane = c.lane
    lane_fns = () if lane is None else (lane.fn, lane.leader_fn, lane.pair, lane.post, lane.check, lane.measure,
                                        lane.prescribe)
    for f in (c.fn, c.prescribe, c.post, c.check, c.leader_fn, *lane_fns):
        if f is not None:
            h.update(_fn_source(f).encode())
    h.update(repr(c.integrates).encode())
    return h.hexdigest()[:12]
