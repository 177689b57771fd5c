"""Validated scenario files (pydantic models) for paper 000.

Field names follow the paper's symbols where it has one (``mass``, ``inertia``,
``protocol``, ``p``, ``q``, ``alpha1``, ``beta1``, ``kp`` ...).  Every model forbids
unknown keys, so a typo is refused with the field it names.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegFloat = Annotated[float, Field(ge=0, allow_inf_nan=False)]
FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
Vec3 = tuple[FiniteFloat, FiniteFloat, FiniteFloat]
Vec2 = tuple[FiniteFloat, FiniteFloat]

PROTOCOLS = ("fixed-time", "finite-time", "linear")
TRACKING_PRESETS = ("repro", "paper-literal")


class Strict(BaseModel):
    """Base: unknown keys are errors, instances are immutable."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class VehicleConfig(Strict):
    """Euler-angle quadrotor with drag, paper 000 eqs. (3)-(4) (spec Sec. 2 defaults)."""

    model: Literal["euler-drag"] = "euler-drag"
    mass: PositiveFloat = 2.0                                    # kg
    g: PositiveFloat = 9.8                                       # m/s^2
    inertia: tuple[PositiveFloat, PositiveFloat, PositiveFloat] = (1.25, 1.25, 2.5)  # kg m^2
    drag_translational: tuple[NonNegFloat, NonNegFloat, NonNegFloat] = (0.01, 0.01, 0.01)  # K1..K3
    drag_rotational: tuple[NonNegFloat, NonNegFloat, NonNegFloat] = (0.012, 0.012, 0.012)  # K4..K6
    arm_length: PositiveFloat = 0.2                              # l, m
    yaw_torque_coefficient: PositiveFloat = 1.0                  # c


class TopologyConfig(Strict):
    """Communication graph: follower edges (undirected unless ``directed``) and leader links."""

    followers: Annotated[int, Field(ge=1)]
    edges: list[list[float]] = []
    leader_links: list[list[float]] = []
    directed: bool = False
    require_undirected: bool = True   # the theorems of paper 000 need an undirected follower graph


class FormationConfig(Strict):
    """Desired offsets ``r_i`` from the leader and the pairs whose distance is monitored."""

    offsets: list[Vec3]
    adjacent_pairs: list[tuple[int, int]] = []
    adjacent_distance: PositiveFloat | None = None  # d*, m


class LeaderSegment(Strict):
    start: NonNegFloat                 # s
    acceleration: Vec3                 # m/s^2


class LeaderConfig(Strict):
    """Virtual leader: piecewise-constant acceleration, eqs. (30)-(32)."""

    kind: Literal["piecewise-constant-acceleration"] = "piecewise-constant-acceleration"
    position: Vec3 = (0.0, 0.0, 0.0)
    velocity: Vec3 = (0.0, 0.0, 0.0)
    segments: list[LeaderSegment] = [LeaderSegment(start=0.0, acceleration=(0.0, 0.0, 0.0))]

    @field_validator("segments")
    @classmethod
    def _increasing(cls, v: list[LeaderSegment]) -> list[LeaderSegment]:
        if not v:
            raise ValueError("needs at least one segment")
        if v[0].start != 0.0:
            raise ValueError("the first segment must start at 0")
        if any(b.start <= a.start for a, b in zip(v, v[1:], strict=False)):
            raise ValueError("segment starts must be strictly increasing")
        return v


class FixedTimeConfig(Strict):
    """Protocol (8): gains and the exponents ``1 -/+ p/q`` (p even, q odd, p < q)."""

    alpha1: PositiveFloat = 3.0
    beta1: PositiveFloat = 0.6
    alpha2: PositiveFloat = 3.5
    beta2: PositiveFloat = 0.7
    p: int = 4
    q: int = 5
    mapping: Literal["M1", "M3"] = "M1"

    @field_validator("p")
    @classmethod
    def _p_even(cls, v: int) -> int:
        if v <= 0 or v % 2:
            raise ValueError(f"must be a positive even integer, got {v}")
        return v

    @field_validator("q")
    @classmethod
    def _q_odd(cls, v: int) -> int:
        if v <= 0 or v % 2 == 0:
            raise ValueError(f"must be a positive odd integer, got {v}")
        return v

    @model_validator(mode="after")
    def _p_less_q(self) -> FixedTimeConfig:
        if self.p >= self.q:
            raise ValueError(f"p must be < q (got p={self.p}, q={self.q})")
        return self


class FiniteTimeConfig(Strict):
    """Protocol (34) (``variant: "34"``) or its cascade alternative (``"34-B"``)."""

    variant: Literal["34", "34-B"] = "34"
    k1: PositiveFloat = 3.0
    k2: PositiveFloat = 3.0
    gamma1: Annotated[float, Field(gt=0, lt=1)] = 0.5
    gamma2: Annotated[float, Field(gt=0, lt=1)] | None = None  # default 2 gamma1 / (1 + gamma1)


class LinearConfig(Strict):
    """Linear consensus baseline: the cascade of (8) with ``sig^1`` terms."""

    kv: PositiveFloat = 3.6   # velocity layer gain (default alpha1 + beta1)
    kp: PositiveFloat = 4.2   # position layer gain (default alpha2 + beta2)


class CoordinationConfig(Strict):
    protocol: Literal["fixed-time", "finite-time", "linear"] = "fixed-time"
    fixed_time: FixedTimeConfig = FixedTimeConfig()
    finite_time: FiniteTimeConfig = FiniteTimeConfig()
    linear: LinearConfig = LinearConfig()
    leader_accel_feedforward: bool = False


class TrackingConfig(Strict):
    """PID tracking layer (9)-(14): a named preset plus optional overrides.

    A field left out (or ``null``) keeps the preset's value.  The safeguards are switched
    off with ``tilt_limit_enabled: false``, ``thrust_floor_enabled: false`` and
    ``integrator_clamp_enabled: false``.
    """

    preset: Literal["repro", "paper-literal"] = "repro"
    kp: PositiveFloat | None = None
    ki: NonNegFloat | None = None
    kd: NonNegFloat | None = None
    feedforward: bool | None = None
    kp_att: PositiveFloat | None = None
    ki_att: NonNegFloat | None = None
    kd_att: NonNegFloat | None = None
    tilt_max_deg: Annotated[float, Field(gt=0, lt=90)] | None = None
    tilt_limit_enabled: bool | None = None
    uz_min_g: Annotated[float, Field(gt=0, lt=1)] | None = None
    thrust_floor_enabled: bool | None = None
    integrator_clamp: PositiveFloat | None = None
    integrator_clamp_enabled: bool | None = None
    attitude_integrator_clamp: PositiveFloat | None = None
    psi_d: FiniteFloat | None = None


class InitialConfig(Strict):
    """Initial follower states; virtual states start at the real ones (spec 5.4)."""

    positions: list[Vec3]
    velocities: list[Vec3] | None = None


RECORD_CHANNELS = (
    "position", "velocity", "attitude", "attitude_rate", "virtual_position", "virtual_velocity",
    "position_integral", "attitude_integral", "virtual_acceleration", "virtual_input", "thrust",
    "attitude_desired", "torque", "reference_position", "leader_velocity",
)


class SimulationConfig(Strict):
    dt: Annotated[float, Field(gt=0, le=0.01)] = 0.002            # s, RK4 step
    duration: Annotated[float, Field(gt=0, le=3600)] = 20.0       # s
    control_rate_hz: PositiveFloat | None = None                  # None: every step (see `controller`)
    # "continuous": the controller is part of the ODE (evaluated at every RK4 stage); with
    # control_rate_hz set, only the actuator commands are held between ticks.
    # "sampled": a digital controller: coordination + tracking once per tick (control_rate_hz,
    # default 1/dt), outputs held, virtual states and integrators updated by their exact-hold /
    # rectangular discretisation (sim/hierarchical_sampled.py); the fast run x agent kernel.
    controller: Literal["continuous", "sampled"] = "continuous"
    record_rate_hz: PositiveFloat = 100.0
    record: list[Literal[RECORD_CHANNELS]] | Literal["all"] = "all"  # type: ignore[valid-type]
    record_dtype: Literal["float32", "float64"] = "float64"
    attitude_limit_deg: Annotated[float, Field(gt=0, le=180)] = 120.0  # |phi|, |theta| beyond: diverged

    @model_validator(mode="after")
    def _rates(self) -> SimulationConfig:
        if self.record_rate_hz * self.dt > 1.0 + 1e-9:
            raise ValueError("record_rate_hz must not exceed the integration rate 1/dt")
        if self.control_rate_hz is not None and self.control_rate_hz * self.dt > 1.0 + 1e-9:
            raise ValueError("control_rate_hz must not exceed the integration rate 1/dt")
        return self


class MonteCarloConfig(Strict):
    draws: Annotated[int, Field(ge=0)] = 0
    seed: Annotated[int, Field(ge=0)] = 0
    presets: list[Literal["repro", "paper-literal"]] = ["repro"]


class ComparisonConfig(Strict):
    """Batch of the Sec. 5.2 comparison: ranges x protocols x presets (+ Monte-Carlo draws).

    Follower i starts at ``(x, y) = a + (b - a) u_i`` with the unit offsets ``u_i``
    (spec 10.2), at height ``z0``; ``special_sets`` replaces a range's set (eq. 36).
    """

    ranges: list[tuple[FiniteFloat, FiniteFloat]]
    protocols: list[Literal["fixed-time", "finite-time", "linear"]] = ["fixed-time", "finite-time"]
    presets: list[Literal["repro", "paper-literal"]] = ["repro"]
    unit_offsets: list[Vec2]
    special_sets: dict[str, list[Vec2]] = {}
    z0: FiniteFloat = 0.0
    monte_carlo: MonteCarloConfig = MonteCarloConfig()

    @field_validator("ranges")
    @classmethod
    def _ranges(cls, v: list[tuple[float, float]]) -> list[tuple[float, float]]:
        if not v:
            raise ValueError("needs at least one range")
        for a, b in v:
            if not a < b:
                raise ValueError(f"range ({a}, {b}) must have a < b")
        return v


class MetricsConfig(Strict):
    epsilons: Annotated[list[PositiveFloat], Field(min_length=1)] = [0.05, 0.02]  # m; the first is primary
    velocity_epsilon: PositiveFloat = 0.05              # m/s


class Scenario(Strict):
    """A complete paper-000 scenario."""

    name: Annotated[str, Field(min_length=1)]
    paper: Literal["000"] = "000"
    description: str = ""
    vehicle: VehicleConfig = VehicleConfig()
    topology: TopologyConfig
    formation: FormationConfig
    leader: LeaderConfig = LeaderConfig()
    initial: InitialConfig
    coordination: CoordinationConfig = CoordinationConfig()
    tracking: TrackingConfig = TrackingConfig()
    simulation: SimulationConfig = SimulationConfig()
    comparison: ComparisonConfig | None = None
    metrics: MetricsConfig = MetricsConfig()
