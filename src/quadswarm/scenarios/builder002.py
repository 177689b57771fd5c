"""Turn a validated paper-002 scenario into the arrays of one batched simulation.

One run per gain preset in ``controller.run_presets`` (so ``paper`` and ``hummingbird``
are simulated side by side in one batch).  Agents start at rest, level, with their rotors
at hover speed (spec 002 Sec. 8.1).
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..control.flatness import YAW_EXACT, YAW_MELLINGER
from ..control.formation import N_GAINS, thrust_reference_norm
from ..errors import ConfigError
from ..graph import Topology
from ..planning.polynomial import PiecewisePolynomial
from ..sim import flatness_formation as FF
from ..vehicles.motors import RotorParams, hover_rpm
from ..vehicles.rigid_body import N_STATE, S_POS, S_ROT, S_ROTOR, RigidBodyParams
from .builder import RunSetBase, plan_vars
from .loader import topology_of
from .models002 import Scenario002

__all__ = ["RunSet002", "build_runs_002", "leader_plan", "formation_plan", "rigid_body_params"]

_MIN_JERK = np.array([0.0, 0.0, 0.0, 10.0, -15.0, 6.0])  # s(sigma) = 10 s^3 - 15 s^4 + 6 s^5


def _quintic_blend(a: np.ndarray, b: np.ndarray, t0: float, t1: float) -> PiecewisePolynomial:
    """Rest-to-rest minimum-jerk move from ``a`` to ``b`` on ``[t0, t1]`` (held outside)."""
    T = t1 - t0
    d = np.asarray(b, float) - np.asarray(a, float)
    coeffs = np.zeros((1, 3, 6))
    for n in range(6):
        coeffs[0, :, n] = d * _MIN_JERK[n] / T**n
    coeffs[0, :, 0] += np.asarray(a, float)
    return PiecewisePolynomial(np.array([t0, t1]), coeffs)


def obstacles_of(s: Scenario002) -> np.ndarray:
    """The scenario's cylinders ``(K, 3)`` rows ``(x, y, r)`` (empty without obstacles)."""
    from ..planning.forest import ForestSpec, random_forest
    ob = s.obstacles
    if ob is None:
        return np.zeros((0, 3))
    if ob.kind == "cylinders":
        return np.asarray(ob.cylinders, float).reshape(-1, 3)
    spec = ForestSpec(count=ob.count, x_range=ob.x_range, y_range=ob.y_range, min_distance=ob.min_distance,
                      keep_out=ob.keep_out, width_range=ob.width_range, inflation_range=ob.inflation_range,
                      height=ob.height, seed=ob.seed)
    start = np.asarray(s.leader.start, float)
    goal = np.asarray(s.leader.goal, float)
    try:
        return random_forest(spec, start[:2], goal[:2])
    except ValueError as e:
        raise ConfigError("obstacles.count", str(e)) from None


def plan_of(s: Scenario002):
    """Plan the leader through the scenario's obstacles: ``(PlanResult, Corridor, cylinders)``."""
    from ..planning.corridor import CorridorSpec, build_corridor
    from ..planning.leader import PlannerSpec, plan_leader, warm_up
    warm_up()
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
    from dataclasses import replace as _replace
    return _replace(res, planning_time_s=total), corridor, cyl


def leader_plan(s: Scenario002) -> PiecewisePolynomial:
    """The leader reference ``p0*(t)``: a quintic (C^4 inside, held after the end) or the MINCO plan."""
    ld = s.leader
    if ld.kind == "minco":
        return plan_of(s)[0].trajectory
    return _quintic_blend(np.asarray(ld.start), np.asarray(ld.goal), 0.0, ld.duration)


def formation_plan(s: Scenario002) -> tuple[np.ndarray, np.ndarray]:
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
    from ..planning.formation_shape import transition
    h1 = np.asarray(tr.to, float)
    plans = [transition(h0[i], h1[i], tr.start, tr.end) for i in range(n)]
    breaks = plans[0].breaks
    coeffs = np.zeros((n + 1, *plans[0].coeffs.shape))
    for i, pp in enumerate(plans):
        coeffs[i + 1] = pp.coeffs
    return breaks, coeffs


def rigid_body_params(s: Scenario002) -> RigidBodyParams:
    v = s.vehicle
    j = np.asarray(v.inertia, float)
    if j.shape == (3,):
        j = np.diag(j)
    rotor = RotorParams(kF=v.kF, kM=v.kM, arm_length=v.arm_length, time_constant=v.motor_time_constant,
                        rpm_min=v.rpm_min, rpm_max=v.rpm_max)
    return RigidBodyParams(mass=v.mass, g=v.g, inertia=tuple(map(tuple, j)), drag=v.drag, floor=v.floor,
                           motors=v.motors, rotor=rotor)


@dataclass(frozen=True)
class RunSet002(RunSetBase):
    """Arrays of one batched paper-002 simulation (runs = gain presets)."""

    scenario: Scenario002
    topology: Topology
    leader: PiecewisePolynomial
    h_breaks: np.ndarray      # (K+1,)
    h_coeffs: np.ndarray      # (N+1, K, 3, 6)
    psi_ref: np.ndarray       # (N+1, 3) yaw references and derivatives
    x0: np.ndarray            # (R, N+1, 22)
    gains: np.ndarray         # (R, 4) kp, kv, kR, kw
    body: np.ndarray          # (R, N_BODY)
    rotor: np.ndarray         # (R, N_ROTOR)
    opts: np.ndarray          # (R, N_OPT)
    preset: np.ndarray        # (R,) str
    params: RigidBodyParams
    plan: object | None = None            # planning.leader.PlanResult for a planned leader
    corridor: object | None = None        # planning.corridor.Corridor
    cylinders: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))

    #: fields with one entry per run (sliced by sweeps)
    PER_RUN = ("x0", "gains", "body", "rotor", "opts", "preset")

    @property
    def spec(self):
        return FF.SPEC

    def model_tuple(self) -> tuple:
        indptr, indices, weights = self.topology.csr()
        return (self.leader.breaks, self.leader.coeffs, self.h_breaks, self.h_coeffs, self.psi_ref, indptr, indices,
                weights, self.gains, self.body, self.rotor, self.opts)

    def labels(self) -> dict[str, np.ndarray]:
        return {"preset": self.preset.astype(str)}

    def extra_vars(self) -> dict:
        g = self.gains
        out = {"gain_kp": (("run",), g[:, 0].copy()), "gain_kv": (("run",), g[:, 1].copy()),
               "gain_kR": (("run",), g[:, 2].copy()), "gain_kw": (("run",), g[:, 3].copy())}
        out.update(plan_vars(self.leader, self.h_breaks, self.h_coeffs))
        return out

    def extra_attrs(self) -> dict:
        """Obstacle map, corridor and plan summary for the result file (JSON strings)."""
        out = {"obstacles": json.dumps(self.cylinders.tolist())}
        if self.corridor is not None:
            out["corridor_path"] = json.dumps(self.corridor.path.tolist())
            out["corridor_polytopes"] = json.dumps([h.tolist() for h in self.corridor.polytopes])
            out["corridor_inflation_m"] = float(self.scenario.leader.corridor.inflation)
        if self.plan is not None:
            p = self.plan
            out["plan"] = json.dumps({"duration_s": p.total_duration, "pieces": int(len(p.durations)),
                                      "converged": p.converged, "iterations": p.iterations,
                                      "evaluations": p.evaluations, "message": p.message, "cost": p.cost,
                                      "planning_time_s": p.planning_time_s, "cost_terms": p.cost_terms})
        return out

    def thrust_bound(self, n_samples: int = 2001) -> np.ndarray:
        """``D_i = 1.05 max_t ||h_i*'' + p0*'' + g e3||`` per follower (Assumption 5, spec 9.1 #23)."""
        t = np.linspace(0.0, self.scenario.simulation.duration, n_samples)
        lead_acc = self.leader(t, order=2)[2]
        out = []
        hp = PiecewisePolynomial
        for i in range(1, self.n_agents):
            h = hp(self.h_breaks, self.h_coeffs[i])(t, order=2)[2]
            out.append(1.05 * thrust_reference_norm(lead_acc, h, self.params.g).max())
        return np.asarray(out)


def build_runs_002(s: Scenario002) -> RunSet002:
    """Build the batched run set of a paper-002 scenario (one run per preset)."""
    topo = topology_of(s)
    plan = corridor = None
    cyl = obstacles_of(s)
    if s.leader.kind == "minco":
        plan, corridor, cyl = plan_of(s)
        leader = plan.trajectory
        ext = s.simulation.extend_to_plan_s
        if ext is not None and plan.total_duration + ext > s.simulation.duration:
            s = s.model_copy(update={"simulation": s.simulation.model_copy(
                update={"duration": float(np.ceil(plan.total_duration + ext))})})
    else:
        leader = leader_plan(s)
    hb, hc = formation_plan(s)
    n = s.topology.followers
    params = rigid_body_params(s)
    c = s.controller
    psi = np.zeros((n + 1, 3))
    psi[:, 0] = c.yaw
    runs = c.run_presets
    r = len(runs)
    x0 = np.zeros((r, n + 1, N_STATE))
    pos = np.asarray(s.initial.positions, float)
    w_h = hover_rpm(params.mass, params.g, params.rotor)
    rot0 = np.array([[math.cos(c.yaw), -math.sin(c.yaw), 0], [math.sin(c.yaw), math.cos(c.yaw), 0], [0, 0, 1]])
    for k in range(r):
        x0[k, :, S_POS:S_POS + 3] = pos
        x0[k, :, S_ROT:S_ROT + 9] = rot0.ravel()
        x0[k, :, S_ROTOR:S_ROTOR + 4] = w_h if params.motors else 0.0
    gains = np.zeros((r, N_GAINS))
    for k, name in enumerate(runs):
        gs = c.presets[name]
        gains[k] = (gs.kp, gs.kv, gs.kR, gs.kw)
    opts = np.zeros((r, FF.N_OPT))
    opts[:, FF.O_LEADER_IDEAL] = 1.0 if c.leader_mode == "ideal" else 0.0
    opts[:, FF.O_YAW_MODE] = YAW_EXACT if c.yaw_rate_mode == "exact" else YAW_MELLINGER
    opts[:, FF.O_POS_BOUND] = s.simulation.position_bound_m
    return RunSet002(
        scenario=s, topology=topo, leader=leader, h_breaks=hb, h_coeffs=hc, psi_ref=psi, x0=x0, gains=gains,
        body=np.broadcast_to(params.row(), (r, params.row().size)).copy(),
        rotor=np.broadcast_to(params.rotor.row(), (r, params.rotor.row().size)).copy(),
        opts=opts, preset=np.array(runs), params=params, plan=plan, corridor=corridor, cylinders=cyl)
