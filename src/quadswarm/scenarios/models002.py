"""Validated scenario files for paper 002 (differential-flatness distributed formation control).

Field names follow the paper's symbols (``kp``, ``kv``, ``kR``, ``kw``, ``inertia``, ``kF``,
``kM``, ``h`` offsets ...).  ``paper: "002"`` selects this model when a file is loaded.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, field_validator, model_validator

from .models import FiniteFloat, MetricsConfig, NonNegFloat, PositiveFloat, Strict, TopologyConfig, Vec3

RECORD_CHANNELS_002 = (
    "position", "velocity", "rotation", "angular_velocity", "rotor_speed", "position_error_local",
    "velocity_error_local", "attitude_error", "rate_error", "attitude_error_psi", "thrust_vector",
    "thrust_acceleration", "torque", "rotor_command_raw", "reference_position", "reference_velocity", "thrust",
    "formation_reference",
)


class RigidBodyConfig(Strict):
    """Vehicle of eq. (3) and its rotors (paper 002 Sec. 5; spec 002 Sec. 2)."""

    model: Literal["rigid-body"] = "rigid-body"
    mass: PositiveFloat = 0.98                                  # kg
    g: PositiveFloat = 9.81                                     # m/s^2
    inertia: list[FiniteFloat] | list[list[FiniteFloat]] = [2.64e-3, 2.64e-3, 4.96e-3]  # diag or 3x3, kg m^2
    arm_length: PositiveFloat = 0.2                             # d, m
    kF: PositiveFloat = 8.98e-9                                 # N / rpm^2
    kM: PositiveFloat = 2.5e-9                                  # N m / rpm^2
    motor_time_constant: PositiveFloat = 0.033                  # s
    rpm_min: NonNegFloat = 1200.0
    rpm_max: PositiveFloat = 35000.0
    motors: bool = True
    drag: bool = False
    floor: bool = False

    @field_validator("inertia")
    @classmethod
    def _inertia(cls, v):
        import numpy as np
        j = np.asarray(v, float)
        if j.shape == (3,):
            j = np.diag(j)
        if j.shape != (3, 3):
            raise ValueError("must be 3 diagonal entries or a 3x3 matrix")
        if not np.allclose(j, j.T) or np.linalg.eigvalsh((j + j.T) / 2)[0] <= 0:
            raise ValueError("must be symmetric positive definite (all principal moments > 0)")
        return v

    @model_validator(mode="after")
    def _rpm(self) -> RigidBodyConfig:
        if self.rpm_min >= self.rpm_max:
            raise ValueError("rpm_min must be < rpm_max")
        return self


class GainSet(Strict):
    """Gains of eqs. (17)-(18)."""

    kp: PositiveFloat
    kv: PositiveFloat
    kR: PositiveFloat
    kw: PositiveFloat


DEFAULT_PRESETS = {
    "paper": GainSet(kp=2.0, kv=1.8, kR=1.0, kw=0.7),          # Sec. 5 as printed
    "hummingbird": GainSet(kp=2.0, kv=1.8, kR=1.0, kw=0.07),   # ZJU so3_control gains_hummingbird.yaml
}


class ControllerConfig(Strict):
    """Which gain presets to run (one run each) and how the leader and yaw are handled."""

    presets: dict[str, GainSet] = dict(DEFAULT_PRESETS)
    run_presets: list[str] = ["paper", "hummingbird"]
    leader_mode: Literal["tracked", "ideal"] = "tracked"
    yaw_rate_mode: Literal["exact", "mellinger"] = "exact"
    yaw: FiniteFloat = 0.0                                      # psi_i* for every agent, rad

    @model_validator(mode="after")
    def _known(self) -> ControllerConfig:
        for p in self.run_presets:
            if p not in self.presets:
                raise ValueError(f"run_presets: {p!r} is not defined in presets {sorted(self.presets)}")
        if not self.run_presets:
            raise ValueError("run_presets: needs at least one preset")
        return self


class FormationTransition(Strict):
    """Optional formation change in flight: ``h*`` moves from ``offsets`` to ``to`` on [start, end]."""

    start: NonNegFloat
    end: PositiveFloat
    to: list[Vec3]

    @model_validator(mode="after")
    def _order(self) -> FormationTransition:
        if self.end <= self.start:
            raise ValueError("end must be after start")
        return self


class Formation002Config(Strict):
    """Formation vectors ``h_i*`` (m) from the leader, one per follower."""

    offsets: list[Vec3]
    transition: FormationTransition | None = None


class MinJerkLeader(Strict):
    """Straight minimum-jerk reference (one quintic piece, rest to rest)."""

    kind: Literal["min-jerk-line"] = "min-jerk-line"
    start: Vec3 = (-15.0, 0.0, 1.0)
    goal: Vec3 = (15.0, 0.0, 1.0)
    duration: PositiveFloat = 30.0                              # s


class ForestConfig(Strict):
    """Seeded random cylinder forest (spec 002 Sec. 8.5) or explicit cylinders ``[x, y, r]``."""

    kind: Literal["random-forest", "cylinders"] = "random-forest"
    count: Annotated[int, Field(ge=0)] = 100
    x_range: tuple[FiniteFloat, FiniteFloat] = (-13.0, 13.0)
    y_range: tuple[FiniteFloat, FiniteFloat] = (-10.0, 10.0)
    min_distance: NonNegFloat = 0.8
    keep_out: NonNegFloat = 3.5
    width_range: tuple[PositiveFloat, PositiveFloat] = (0.5, 0.7)
    inflation_range: tuple[PositiveFloat, PositiveFloat] = (0.5, 1.5)
    height: PositiveFloat = 3.0
    seed: Annotated[int, Field(ge=0)] = 1
    cylinders: list[tuple[FiniteFloat, FiniteFloat, PositiveFloat]] = []


class CorridorConfig(Strict):
    """Corridor construction (spec 002 Sec. 3.9)."""

    inflation: PositiveFloat = 1.75          # r_inf, m: formation circumradius + drone radius + margin
    resolution: Annotated[float, Field(gt=0, le=1.0)] = 0.1
    bounds: tuple[FiniteFloat, FiniteFloat, FiniteFloat, FiniteFloat] = (-25.0, 25.0, -25.0, 25.0)
    z_range: tuple[FiniteFloat, FiniteFloat] = (0.5, 2.5)
    progress: PositiveFloat = 7.0
    box_range: PositiveFloat = 3.0


class PlannerConfig(Strict):
    """Problem (6) parameters (spec 002 Sec. 3.10)."""

    v_max: PositiveFloat = 1.5
    omega_max: PositiveFloat = 2.1
    theta_max: Annotated[float, Field(gt=0, lt=3.14159)] = 1.05
    f_min: NonNegFloat = 2.0
    f_max: PositiveFloat = 20.0
    weight_T: NonNegFloat = 20.0
    chi: tuple[PositiveFloat, PositiveFloat, PositiveFloat, PositiveFloat, PositiveFloat] = (1e4, 1e4, 1e4, 1e4, 1e5)
    mu: PositiveFloat = 1e-2
    kappa: Annotated[int, Field(ge=2, le=256)] = 16
    rel_cost_tol: PositiveFloat = 1e-5
    max_iter: Annotated[int, Field(ge=1, le=100000)] = 3000
    piece_length: PositiveFloat = 3.0
    initial_speed: PositiveFloat = 1.0


class PlannedLeader(Strict):
    """Leader planned by MINCO (s = 3) through the corridor of the obstacle map (problem 6)."""

    kind: Literal["minco"] = "minco"
    start: Vec3 = (-15.0, 0.0, 1.0)
    goal: Vec3 = (15.0, 0.0, 1.0)
    planner: PlannerConfig = PlannerConfig()
    corridor: CorridorConfig = CorridorConfig()


class Initial002Config(Strict):
    """Initial positions of all agents, leader first (rest, level, rotors at hover)."""

    positions: list[Vec3]


class Simulation002Config(Strict):
    dt: Annotated[float, Field(gt=0, le=0.01)] = 0.001
    duration: Annotated[float, Field(gt=0, le=3600)] = 35.0
    control_rate_hz: PositiveFloat | None = None
    record_rate_hz: PositiveFloat = 100.0
    record: list[Literal[RECORD_CHANNELS_002]] | Literal["all"] = "all"  # type: ignore[valid-type]
    record_dtype: Literal["float32", "float64"] = "float64"
    position_bound_m: PositiveFloat = 1e4                       # |p| beyond: diverged
    extend_to_plan_s: NonNegFloat | None = 2.0                  # duration >= plan duration + this (None: off)

    @model_validator(mode="after")
    def _rates(self) -> Simulation002Config:
        if self.record_rate_hz * self.dt > 1.0 + 1e-9:
            raise ValueError("record_rate_hz must not exceed the integration rate 1/dt")
        if self.control_rate_hz is not None and self.control_rate_hz * self.dt > 1.0 + 1e-9:
            raise ValueError("control_rate_hz must not exceed the integration rate 1/dt")
        return self


class CertificateConfig(Strict):
    """Inputs of Theorems 1-2 / Algorithm 1 that the scenario does not fix (spec 002 Sec. 7)."""

    Omega1: Annotated[float, Field(gt=0, lt=1)] = 1e-5
    D: PositiveFloat | None = None          # None: D_i = 1.05 max_t ||c_i*|| from the plan (spec 9.1 #23)
    v_sign: Literal[1, -1] = 1


class Scenario002(Strict):
    """A complete paper-002 scenario."""

    name: Annotated[str, Field(min_length=1)]
    paper: Literal["002"] = "002"
    description: str = ""
    vehicle: RigidBodyConfig = RigidBodyConfig()
    topology: TopologyConfig
    formation: Formation002Config
    leader: Annotated[MinJerkLeader | PlannedLeader, Field(discriminator="kind")] = MinJerkLeader()
    obstacles: ForestConfig | None = None
    initial: Initial002Config
    controller: ControllerConfig = ControllerConfig()
    simulation: Simulation002Config = Simulation002Config()
    certificates: CertificateConfig = CertificateConfig()
    metrics: MetricsConfig = MetricsConfig(epsilons=[0.05])
