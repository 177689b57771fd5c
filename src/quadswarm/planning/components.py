"""Plan-stage components: the leader's reference ``p0*(t)`` and the formation references ``h_i*(t)``.

A plan component turns its block of the scenario's ``leader`` section into a
:class:`LeaderPlan` (a :class:`~quadswarm.planning.polynomial.PiecewisePolynomial` with
derivatives to order 4, plus what the planner found) before the simulation:

* ``piecewise-constant-acceleration`` -- paper 000 eqs. (30)-(32), open-ended;
* ``min-jerk-line`` -- a rest-to-rest minimum-jerk quintic (paper 002's obstacle-free flight),
  held after its end;
* ``minco`` -- paper 002 Sec. 5: MINCO (s = 3) through the safe flight corridor of the scenario's
  obstacles (problem 6; :mod:`quadswarm.planning.leader`);
* ``hover`` -- a fixed point.

Every leader block has ``mode``: ``prescribed`` (agent 0 follows the plan exactly: paper 000's
virtual leader, paper 002's ideal leader) or ``tracked`` (agent 0 is a vehicle whose position law
tracks the plan, paper 002's reading).  The formation references (:func:`formation_plan`) are
constant offsets or, with ``formation.transition``, the Corollary-1 polynomial shape change.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from dataclasses import replace as _replace
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, field_validator

from ..components import Component, register
from ..config import FiniteFloat, NonNegFloat, PositiveFloat, Strict, Vec3
from ..errors import ConfigError
from .polynomial import PiecewisePolynomial, piecewise_constant_acceleration

__all__ = ["LeaderPlan", "PiecewiseAccelerationLeader", "MinJerkLeader", "MincoLeader", "HoverLeader",
           "ForestConfig", "CorridorConfig", "PlannerConfig", "formation_plan", "obstacles_of", "plan_minco"]

LeaderMode = Literal["prescribed", "tracked"]
_MIN_JERK = np.array([0.0, 0.0, 0.0, 10.0, -15.0, 6.0])  # s(sigma) = 10 s^3 - 15 s^4 + 6 s^5


@dataclass(frozen=True)
class LeaderPlan:
    """What the plan stage produced.

    Attributes
    ----------
    trajectory
        ``p0*(t)``, m.
    result
        The planner's :class:`~quadswarm.planning.leader.PlanResult` (``minco`` only).
    corridor
        The safe flight corridor (``minco`` only).
    cylinders
        Obstacles ``(K, 3)`` rows ``(x, y, r)``, m.
    compile_time_s
        Seconds spent compiling (or loading) the planner's kernels before the timed planning.
    """

    trajectory: PiecewisePolynomial
    result: object | None = None
    corridor: object | None = None
    cylinders: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    compile_time_s: float = 0.0


#: latest accepted segment start (s, ~32 years): the plan's state at a break grows as start^2, which
#: overflows float64 beyond ~1e154 s
MAX_SEGMENT_START_S = 1e9


class LeaderSegment(Strict):
    start: Annotated[float, Field(ge=0.0, le=MAX_SEGMENT_START_S)]   # s
    acceleration: Vec3                                                # m/s^2


class PiecewiseAccelerationLeader(Strict):
    """Paper 000 eqs. (30)-(32): piecewise-constant acceleration from ``position``, ``velocity``."""

    kind: Literal["piecewise-constant-acceleration"] = "piecewise-constant-acceleration"
    mode: LeaderMode = "prescribed"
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


class MinJerkLeader(Strict):
    """Straight minimum-jerk reference (one quintic piece, rest to rest), held after ``duration``."""

    kind: Literal["min-jerk-line"] = "min-jerk-line"
    mode: LeaderMode = "prescribed"
    start: Vec3 = (-15.0, 0.0, 1.0)
    goal: Vec3 = (15.0, 0.0, 1.0)
    duration: PositiveFloat = 30.0                              # s


class HoverLeader(Strict):
    """The leader holds ``position``."""

    kind: Literal["hover"] = "hover"
    mode: LeaderMode = "prescribed"
    position: Vec3 = (0.0, 0.0, 1.0)


class ForestConfig(Strict):
    """Seeded random cylinder forest (docs/paper-002.md) or explicit cylinders ``[x, y, r]``."""

    kind: Literal["random-forest", "cylinders"] = "random-forest"
    count: Annotated[int, Field(ge=0, le=100000)] = 100
    x_range: tuple[FiniteFloat, FiniteFloat] = (-13.0, 13.0)
    y_range: tuple[FiniteFloat, FiniteFloat] = (-10.0, 10.0)
    min_distance: NonNegFloat = 0.8
    keep_out: NonNegFloat = 3.5
    width_range: tuple[PositiveFloat, PositiveFloat] = (0.5, 0.7)
    inflation_range: tuple[PositiveFloat, PositiveFloat] = (0.5, 1.5)
    height: PositiveFloat = 3.0
    seed: Annotated[int, Field(ge=0)] = 1
    cylinders: list[tuple[FiniteFloat, FiniteFloat, PositiveFloat]] = []

    @field_validator("x_range", "y_range", "width_range", "inflation_range")
    @classmethod
    def _ordered(cls, v: tuple[float, float]) -> tuple[float, float]:
        if v[1] < v[0]:
            raise ValueError(f"must be [low, high] with low <= high, got {list(v)}")
        return v


class CorridorConfig(Strict):
    """Corridor construction (docs/paper-002.md, "Corridor")."""

    inflation: PositiveFloat = 1.75          # r_inf, m: formation circumradius + drone radius + margin
    resolution: Annotated[float, Field(gt=0, le=1.0)] = 0.1
    bounds: tuple[FiniteFloat, FiniteFloat, FiniteFloat, FiniteFloat] = (-25.0, 25.0, -25.0, 25.0)
    z_range: tuple[FiniteFloat, FiniteFloat] = (0.5, 2.5)
    progress: PositiveFloat = 7.0
    box_range: PositiveFloat = 3.0


class PlannerConfig(Strict):
    """Problem (6) parameters (docs/paper-002.md, "Leader planning")."""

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


class MincoLeader(Strict):
    """Leader planned by MINCO (s = 3) through the corridor of the obstacle map (problem 6)."""

    kind: Literal["minco"] = "minco"
    mode: LeaderMode = "prescribed"
    start: Vec3 = (-15.0, 0.0, 1.0)
    goal: Vec3 = (15.0, 0.0, 1.0)
    planner: PlannerConfig = PlannerConfig()
    corridor: CorridorConfig = CorridorConfig()


def quintic_blend(a: np.ndarray, b: np.ndarray, t0: float, t1: float) -> PiecewisePolynomial:
    """Rest-to-rest minimum-jerk move from ``a`` to ``b`` (m) on ``[t0, t1]`` (s), held outside."""
    T = t1 - t0
    d = np.asarray(b, float) - np.asarray(a, float)
    coeffs = np.zeros((1, 3, 6))
    for n in range(6):
        # T**n overflows for T > ~1e61 s: such a move never leaves ``a`` (coefficient 0)
        coeffs[0, :, n] = d * _MIN_JERK[n] / (T**n if T < 1e60 else np.inf)
    coeffs[0, :, 0] += np.asarray(a, float)
    return PiecewisePolynomial(np.array([t0, t1]), coeffs)


def obstacles_of(s) -> np.ndarray:
    """The scenario's cylinders ``(K, 3)`` rows ``(x, y, r)`` (empty without obstacles)."""
    from .forest import ForestSpec, random_forest
    ob = s.obstacles
    if ob is None:
        return np.zeros((0, 3))
    if ob.kind == "cylinders":
        return np.asarray(ob.cylinders, float).reshape(-1, 3)
    spec = ForestSpec(count=ob.count, x_range=ob.x_range, y_range=ob.y_range, min_distance=ob.min_distance,
                      keep_out=ob.keep_out, width_range=ob.width_range, inflation_range=ob.inflation_range,
                      height=ob.height, seed=ob.seed)
    ld = s.leader
    start = np.asarray(getattr(ld, "start", getattr(ld, "position", (0.0, 0.0, 0.0))), float)
    goal = np.asarray(getattr(ld, "goal", start), float)
    try:
        return random_forest(spec, start[:2], goal[:2])
    except ValueError as e:
        raise ConfigError("obstacles.count", str(e)) from None


def plan_minco(s) -> LeaderPlan:
    """Plan the leader through the scenario's obstacles (corridor, then problem 6).

    The planner's compiled kernels are warmed up first and that time is reported as
    ``compile_time_s``, so ``planning_time_s`` measures corridor construction and optimisation only.
    """
    from .corridor import CorridorSpec, build_corridor
    from .leader import PlannerSpec, plan_leader, warm_up
    compile_s = warm_up()
    ld = s.leader
    cyl = obstacles_of(s)
    c = ld.corridor
    cspec = CorridorSpec(inflation=c.inflation, resolution=c.resolution, bounds=tuple(c.bounds),
                         z_range=tuple(c.z_range), progress=c.progress, box_range=c.box_range)
    t0 = time.perf_counter()
    corridor = build_corridor(cyl, np.asarray(ld.start, float), np.asarray(ld.goal, float), cspec)
    pl = ld.planner
    pspec = PlannerSpec(v_max=pl.v_max, omega_max=pl.omega_max, theta_max=pl.theta_max, f_min=pl.f_min,
                        f_max=pl.f_max, mass=s.vehicle.mass, g=s.vehicle.g, weight_T=pl.weight_T, chi=tuple(pl.chi),
                        mu=pl.mu, kappa=pl.kappa, rel_cost_tol=pl.rel_cost_tol, max_iter=pl.max_iter,
                        piece_length=pl.piece_length, initial_speed=pl.initial_speed)
    res = plan_leader(corridor, np.asarray(ld.start, float), np.asarray(ld.goal, float), pspec)
    total = time.perf_counter() - t0
    res = _replace(res, planning_time_s=total, compile_time_s=compile_s)
    return LeaderPlan(res.trajectory, result=res, corridor=corridor, cylinders=cyl, compile_time_s=compile_s)


def _plan_piecewise(cfg: PiecewiseAccelerationLeader, ctx) -> LeaderPlan:
    pp = piecewise_constant_acceleration(cfg.position, cfg.velocity, [g.start for g in cfg.segments],
                                         [g.acceleration for g in cfg.segments])
    return LeaderPlan(pp, cylinders=obstacles_of(ctx.scenario))


def _plan_min_jerk(cfg: MinJerkLeader, ctx) -> LeaderPlan:
    return LeaderPlan(quintic_blend(np.asarray(cfg.start), np.asarray(cfg.goal), 0.0, cfg.duration),
                      cylinders=obstacles_of(ctx.scenario))


def _plan_hover(cfg: HoverLeader, ctx) -> LeaderPlan:
    c = np.zeros((1, 3, 1))
    c[0, :, 0] = cfg.position
    return LeaderPlan(PiecewisePolynomial(np.array([0.0, math.inf]), c), cylinders=obstacles_of(ctx.scenario))


def _plan_minco(cfg: MincoLeader, ctx) -> LeaderPlan:
    return plan_minco(ctx.scenario)


def formation_plan(s) -> tuple[np.ndarray, np.ndarray]:
    """Formation references ``h_i*(t)`` as piecewise polynomials on common breaks.

    Returns ``breaks (K+1,)`` and ``coeffs (N+1, K, 3, 6)`` (row 0, the leader, is zero).
    Constant offsets are one piece; a transition is planned by problem (7) / Corollary 1
    (:func:`quadswarm.planning.formation_shape.transition`, K = 1, m = 3: rest to rest on
    ``[start, end]``, held before and after).
    """
    n = s.topology.followers
    h0 = np.asarray(s.formation.offsets, float)
    tr = s.formation.transition
    if tr is None:
        breaks = np.array([0.0, max(s.simulation.duration, 1.0)])
        coeffs = np.zeros((n + 1, 1, 3, 6))
        coeffs[1:, 0, :, 0] = h0
        return breaks, coeffs
    from .formation_shape import transition
    h1 = np.asarray(tr.to, float)
    plans = [transition(h0[i], h1[i], tr.start, tr.end) for i in range(n)]
    breaks = plans[0].breaks
    coeffs = np.zeros((n + 1, *plans[0].coeffs.shape))
    for i, pp in enumerate(plans):
        coeffs[i + 1] = pp.coeffs
    return breaks, coeffs


_EMPTY = lambda cfg, ctx: np.zeros(1)  # noqa: E731 - plan components have no parameter row

for _name, _cfg, _fn, _eq in (
        ("piecewise-constant-acceleration", PiecewiseAccelerationLeader, _plan_piecewise, "paper 000 eqs. (30)-(32)"),
        ("min-jerk-line", MinJerkLeader, _plan_min_jerk, "minimum-jerk quintic (paper 002 obstacle-free flight)"),
        ("minco", MincoLeader, _plan_minco, "paper 002 problem (6), MINCO s = 3"),
        ("hover", HoverLeader, _plan_hover, "constant reference")):
    register(Component(stage="plan", name=_name, config=_cfg, row=_EMPTY, plan=_fn, equations=_eq))
