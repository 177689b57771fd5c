"""The scenario schema: one section per pipeline stage, built from the component registry.

::

    name, description, category
    vehicle        {model: euler-drag | rigid-body | <registered>, ...}          (vehicle stage)
    actuation      {model: ideal | rotors | <registered>, ...}                   (actuate stage)
    topology       followers, edges, leader_links, directed
    leader         {kind: piecewise-constant-acceleration | min-jerk-line | minco | hover, mode, ...}  (plan)
    formation      offsets h_i* (r_i), transition (Cor. 1), yaw, adjacent pairs
    obstacles      optional cylinder forest
    initial        follower positions (explicit, or from an initial range)
    coordination   {protocol: fixed-time | finite-time | linear | none | <registered>, ...}
    network        optional: delay, jitter, loss (Bernoulli, Gilbert-Elliott), message rate, range (quadswarm.network)
    wind           optional: constant wind and Dryden turbulence (quadswarm.wind)
    faults         optional: agents dropping out in flight, their neighbours re-wired (quadswarm.faults)
    sensors        optional: noise and bias of the state the controllers see (quadswarm.sensors)
    safety         optional: CBF filter keeping the agents apart (quadswarm.safety_filter)
    position_law   {law: pid | distributed-formation | se3-tracking | <registered>, ...}
    attitude_law   {law: euler-pid | se3 | <registered>, ...}
    simulation     dt, duration, rates, recording, controller mode, backend, divergence limits
    batch          blocks of runs: axes varying any field, Monte-Carlo draws
    metrics, certificates

Each stage section is a pydantic discriminated union of the registered components' parameter
blocks (:mod:`quadswarm.components`), so a component registered from outside the package is
accepted by the schema at once (:func:`scenario_model` rebuilds the model when the registry
changes).  Every model forbids unknown keys and refuses inf/NaN in float fields.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal, Union

from pydantic import Field, create_model, field_validator, model_validator

from ..components import DISCRIMINATORS, SECTIONS, components, registry_version
from ..config import FiniteFloat, NonNegFloat, PositiveFloat, Strict, Vec2, Vec3
from ..faults import FaultsConfig, TopologySwitch
from ..network import NetworkConfig
from ..planning.components import ForestConfig
from ..safety_filter import SafetyConfig
from ..sensors import SensorConfig
from ..wind import WindConfig

__all__ = ["scenario_model", "TopologyConfig", "FormationConfig", "InitialConfig", "SimulationConfig",
           "BatchBlock", "BatchAxis", "MetricsConfig", "CertificateConfig", "ScenarioBase"]

# defaults of the stage sections (a consistent composition: PID tracking of the plan on paper 000's vehicle)
_DEFAULTS = {"plan": "hover", "coordinate": "none", "position": "pid", "attitude": "euler-pid",
             "actuate": "ideal", "vehicle": "euler-drag"}


class TopologyConfig(Strict):
    """Communication graph: follower edges (undirected unless ``directed``) and leader links ``(i, w)``."""

    followers: Annotated[int, Field(ge=1)]
    edges: list[list[FiniteFloat]] = []
    leader_links: list[list[FiniteFloat]] = []
    directed: bool = False
    require_undirected: bool = True   # the theorems of paper 000 and 002 need an undirected follower graph
    switches: list[TopologySwitch] = []   # scheduled graph changes in flight (quadswarm.faults)


class FormationTransition(Strict):
    """Formation change in flight: ``h*`` moves from ``offsets`` to ``to`` on [start, end] (Cor. 1)."""

    start: NonNegFloat
    end: PositiveFloat
    to: list[Vec3]

    @model_validator(mode="after")
    def _order(self) -> FormationTransition:
        if self.end <= self.start:
            raise ValueError("end must be after start")
        return self


class FormationConfig(Strict):
    """Formation offsets ``h_i*`` (``r_i`` of paper 000, m) from the leader, one per follower."""

    offsets: list[Vec3]
    transition: FormationTransition | None = None
    yaw: FiniteFloat = 0.0                            # psi_i* of every agent, rad
    adjacent_pairs: list[tuple[int, int]] = []        # pairs whose distance is monitored (Table 2)
    adjacent_distance: PositiveFloat | None = None    # d*, m


class InitialConfig(Strict):
    """Initial follower states (at rest unless ``velocities``; virtual states start at the real ones).

    Either ``positions`` (one per follower), or an initial ``range`` ``[a, b]`` (m): follower i
    starts at ``(x, y) = a + (b - a) u_i`` with the ``unit_offsets`` ``u_i`` at height ``z0`` (or at the
    ``special_sets`` entry of that range); in a batch block with ``draws``, at
    ``numpy.random.default_rng(seed + d).uniform(a, b, (N, 2))``.  ``leader_position`` is a tracked
    leader's start (default: its plan at t = 0).
    """

    positions: list[Vec3] | None = None
    velocities: list[Vec3] | None = None
    range: tuple[FiniteFloat, FiniteFloat] | None = None
    unit_offsets: list[Vec2] | None = None
    special_sets: dict[str, list[Vec2]] = {}
    z0: FiniteFloat = 0.0
    leader_position: Vec3 | None = None

    @model_validator(mode="after")
    def _one_source(self) -> InitialConfig:
        if self.range is None and self.positions is None:
            raise ValueError("needs positions or a range")
        if self.range is not None:
            a, b = self.range
            if not a < b:
                raise ValueError(f"range ({a}, {b}) must have a < b")
            if self.unit_offsets is None:
                raise ValueError("a range needs unit_offsets")
        return self


class DivergenceConfig(Strict):
    """Failures found in the recording of a run the kernel kept running (``null`` switches a check off):
    the attitude error ``Psi`` above 1 for ``attitude_loss_s`` (s), every rotor of a vehicle saturated for
    ``saturation_s`` (s), the formation error above ``formation_error_m`` (m)."""

    attitude_loss_s: NonNegFloat | None = 0.5
    saturation_s: NonNegFloat | None = 1.0
    formation_error_m: PositiveFloat | None = 100.0


class SimulationConfig(Strict):
    """Integration, recording and divergence limits."""

    dt: Annotated[float, Field(gt=0, le=0.01)] = 0.002            # s, RK4 step
    duration: Annotated[float, Field(gt=0, le=3600)] = 20.0       # s
    control_rate_hz: PositiveFloat | None = None                  # None: every step (see `controller`)
    # "continuous": the controller is part of the ODE (evaluated at every RK4 stage); with
    # control_rate_hz set, only the thrust and torque commands are held between ticks.
    # "sampled": a digital controller (coordinate, position and attitude laws once per tick, their
    # outputs and memory derivatives held; the plant integrated under them: quadswarm.sim.sampled).
    controller: Literal["continuous", "sampled"] = "continuous"
    record_rate_hz: PositiveFloat = 100.0
    record: list[str] | Literal["all"] = "all"                    # channel names (checked against the composition)
    record_dtype: Literal["float32", "float64"] = "float64"
    attitude_limit_deg: Annotated[float, Field(gt=0, le=180)] = 120.0   # Euler-angle vehicle: |phi|, |theta| beyond
    position_bound_m: PositiveFloat = 1e4                         # |p| beyond: diverged
    extend_to_plan_s: NonNegFloat | None = 2.0                    # a planned (minco) leader: duration >= plan + this
    backend: Literal["auto", "reference"] = "auto"                # reference: the composed per-run engine
    divergence: DivergenceConfig = DivergenceConfig()             # run statuses found in the recording

    @model_validator(mode="after")
    def _rates(self) -> SimulationConfig:
        if self.record_rate_hz * self.dt > 1.0 + 1e-9:
            raise ValueError("record_rate_hz must not exceed the integration rate 1/dt")
        if self.control_rate_hz is not None and self.control_rate_hz * self.dt > 1.0 + 1e-9:
            raise ValueError("control_rate_hz must not exceed the integration rate 1/dt")
        return self


class BatchAxis(Strict):
    """One axis of a batch block: a label name and its values.

    With ``field`` (a dotted path), ``values`` are that field's values (a list, labelled by
    ``labels`` or by the values themselves; a two-number list is labelled ``(a,b)``) or a mapping
    ``label -> value``.  Without ``field``, ``values`` maps each label to an overlay
    ``{dotted path: value}`` (a mapping value replaces the whole section it names, so
    ``{coordination: {protocol: linear, kv: 3}}`` switches the protocol).
    """

    name: Annotated[str, Field(pattern=r"^[a-z][a-z0-9_]*$")]
    field: str | None = None
    values: list[Any] | dict[str, Any]
    labels: list[str] | None = None

    @model_validator(mode="after")
    def _shape(self) -> BatchAxis:
        n = len(self.values)
        if n == 0:
            raise ValueError("values: needs at least one value")
        if n > 100000:
            raise ValueError(f"values: at most 100000 per axis, got {n}")
        if self.field is None and not isinstance(self.values, dict):
            raise ValueError("values: without `field`, a mapping label -> overlay is needed")
        if self.field is None:
            for k, v in self.values.items():
                if not isinstance(v, dict):
                    raise ValueError(f"values.{k}: must be a mapping of dotted field paths to values")
        if self.labels is not None and (isinstance(self.values, dict) or len(self.labels) != n):
            raise ValueError("labels: one per value, and only with a list of values")
        return self


class DrawsConfig(Strict):
    """Monte-Carlo draws of a batch block: each run of the block is repeated ``count`` times with
    random initial positions drawn with seed ``seed + d`` (``d`` = the draw label)."""

    count: Annotated[int, Field(ge=0, le=1000000)] = 0
    seed: Annotated[int, Field(ge=0)] = 0


class BatchBlock(Strict):
    """A block of runs: the product of its axes (first axis outermost), each run of it with the
    block-wide overlay ``set``, repeated over the ``draws``."""

    axes: list[BatchAxis] = []
    set: dict[str, Any] = {}
    draws: DrawsConfig | None = None

    @field_validator("axes")
    @classmethod
    def _unique(cls, v: list[BatchAxis]) -> list[BatchAxis]:
        names = [a.name for a in v]
        if len(set(names)) != len(names):
            raise ValueError(f"axis names must be unique, got {names}")
        return v


class Patch(Strict):
    """A dotted-path overlay applied to the runs whose labels match ``where``, after their batch values.

    ``where`` maps a run label (a batch axis name, or ``protocol``, ``preset``, ``range``) to a label or
    a list of labels; an empty ``where`` matches every run.  ``quadswarm tune`` writes its best setting
    as patches: ``{where: {protocol: fixed-time}, set: {coordination.alpha1: 2.0}}`` changes the
    fixed-time runs of a comparison even though the batch's protocol axis sets the whole section.
    """

    where: dict[str, str | list[str]] = {}
    set: Annotated[dict[str, Any], Field(min_length=1)]

    @field_validator("set")
    @classmethod
    def _fields(cls, v: dict[str, Any]) -> dict[str, Any]:
        for k in v:
            if str(k).split(".")[0] in ("name", "batch", "patches"):
                raise ValueError(f"{k!r}: a patch changes a run's fields, not name, batch or patches")
        return v


class MetricsConfig(Strict):
    epsilons: Annotated[list[PositiveFloat], Field(min_length=1)] = [0.05, 0.02]  # m; the first is primary
    velocity_epsilon: PositiveFloat = 0.05              # m/s
    # radius of the sphere a vehicle occupies, m (two vehicles collide when their centres come closer than
    # twice it); None: each run's vehicle.arm_length
    vehicle_radius_m: PositiveFloat | None = None


class CertificateConfig(Strict):
    """Inputs of paper 002's Theorems 1-2 / Algorithm 1 that the scenario does not fix (docs/paper-002.md)."""

    Omega1: Annotated[float, Field(gt=0, lt=1)] = 1e-5
    D: PositiveFloat | None = None          # None: D_i = 1.05 max_t ||c_i*|| from the plan
    v_sign: Literal[1, -1] = 1


class ScenarioBase(Strict):
    """Base of the ``Scenario`` model; its fields are added by :func:`scenario_model` (section order below)."""


_COMMON: dict[str, Any] = {
    "name": (Annotated[str, Field(min_length=1, max_length=200)], ...),
    "description": (str, ""),
    "category": (str, "example"),           # how `quadswarm list` groups scenarios
    "reproduces": (str | None, None),       # e.g. "paper 000, Sec. 5.2, Table 2" (a label only)
    "topology": (TopologyConfig, ...),
    "formation": (FormationConfig, ...),
    "obstacles": (ForestConfig | None, None),
    "initial": (InitialConfig, ...),
    "network": (NetworkConfig | None, None),
    "wind": (WindConfig | None, None),
    "faults": (FaultsConfig | None, None),
    "sensors": (SensorConfig | None, None),
    "safety": (SafetyConfig | None, None),
    "simulation": (SimulationConfig, SimulationConfig()),
    "batch": (list[BatchBlock] | None, None),
    "patches": (list[Patch] | None, None),
    "metrics": (MetricsConfig, MetricsConfig()),
    "certificates": (CertificateConfig, CertificateConfig()),
}
#: the order of the sections in a scenario file
SECTION_ORDER = ("name", "description", "category", "reproduces", "vehicle", "actuation", "topology", "leader",
                 "formation", "obstacles", "initial", "coordination", "position_law", "attitude_law", "network",
                 "wind", "faults", "sensors", "safety", "simulation", "batch", "patches", "metrics", "certificates")


_CACHE: dict[str, Any] = {"version": -1, "model": None}


def _union(stage: str):
    classes = tuple(c.config for c in components(stage).values())
    disc = DISCRIMINATORS[stage]
    default = components(stage)[_DEFAULTS[stage]].config()
    if len(classes) == 1:
        return classes[0], default
    return Annotated[Union[classes], Field(discriminator=disc)], default  # noqa: UP007 - a runtime tuple


def scenario_model() -> type[ScenarioBase]:
    """The ``Scenario`` model of the current registry (rebuilt after a registration)."""
    v = registry_version()
    if _CACHE["version"] != v:
        stage_fields = {SECTIONS[stage]: _union(stage) for stage in SECTIONS}
        fields = {k: (_COMMON[k] if k in _COMMON else stage_fields[k]) for k in SECTION_ORDER}
        _CACHE["model"] = create_model("Scenario", __base__=ScenarioBase, **fields)
        _CACHE["version"] = v
    return _CACHE["model"]
