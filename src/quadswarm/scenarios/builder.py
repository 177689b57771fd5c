"""Turn a validated paper-000 scenario into the arrays of one batched simulation.

A scenario without a ``comparison`` block is one run.  With one, every combination of
preset x protocol x initial range is a run (deterministic sets, spec 10.2), followed by
the Monte-Carlo draws ``numpy.random.default_rng(seed + d).uniform(a, b, (N, 2))``
(spec 13.1 item 1) for each Monte-Carlo preset, protocol and range.  The same draw is
used for every protocol, so the comparison is paired.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..control.pid import N_TRACK, TRACKING_PRESETS, TrackingGains
from ..coordination import protocols as P
from ..graph import Topology
from ..planning.polynomial import PiecewisePolynomial, piecewise_constant_acceleration
from ..sim import hierarchical as H
from ..vehicles.euler_drag import N_VEHICLE, EulerDragParams
from .loader import range_label, topology_of
from .models import CoordinationConfig, Scenario, TrackingConfig

__all__ = ["RunSet", "build_runs", "plan_vars", "tracking_gains", "coordination_row", "vehicle_params", "leader_of"]


class RunSetBase:
    """What every run set shares: ``x0 (R, N+1, S)`` and the sizes derived from it."""

    x0: np.ndarray

    @property
    def n_runs(self) -> int:
        return self.x0.shape[0]

    @property
    def n_agents(self) -> int:
        return self.x0.shape[1]


@dataclass(frozen=True)
class RunSet(RunSetBase):
    """Everything one batched simulation needs, with per-run labels.

    Arrays have leading axes ``(runs, agents, ...)``; agent 0 is the virtual leader.
    """

    scenario: Scenario
    topology: Topology
    leader: PiecewisePolynomial
    x0: np.ndarray            # (R, N+1, 24) initial states
    offsets: np.ndarray       # (R, N+1, 3) formation offsets r_i, m
    coord: np.ndarray         # (R, N_COORD) coordination rows
    track: np.ndarray         # (R, N_TRACK) tracking rows
    vehicle: np.ndarray       # (R, N_VEHICLE) vehicle rows
    limits: np.ndarray        # (R, 1) divergence attitude limit, rad
    protocol: np.ndarray      # (R,) str
    preset: np.ndarray        # (R,) str
    range: np.ndarray         # (R,) str ("" for a single run)
    draw: np.ndarray          # (R,) int, -1 = deterministic set

    #: fields with one entry per run (sliced by sweeps)
    PER_RUN = ("x0", "offsets", "coord", "track", "vehicle", "limits", "protocol", "preset", "range", "draw")

    @property
    def spec(self):
        """The compiled model (:data:`quadswarm.sim.hierarchical.SPEC`)."""
        return H.SPEC

    def model_tuple(self) -> tuple:
        """Parameter arrays in the order :func:`quadswarm.sim.hierarchical.rhs` unpacks them."""
        indptr, indices, weights = self.topology.csr()
        return (self.leader.breaks, self.leader.coeffs, indptr, indices, weights, self.offsets,
                self.coord, self.track, self.vehicle, self.limits)

    def labels(self) -> dict[str, np.ndarray]:
        """Per-run coordinates of the result."""
        return {"protocol": self.protocol.astype(str), "preset": self.preset.astype(str),
                "range": self.range.astype(str), "draw": self.draw}

    def extra_vars(self) -> dict:
        # the offsets are constant: the formation references are one piece of degree 0
        h_coeffs = self.offsets[0][:, None, :, None].copy()   # (N+1, 1, 3, 1)
        h_breaks = np.array([0.0, self.scenario.simulation.duration])
        return {"formation_offset": (("run", "agent", "axis"), self.offsets.copy()),
                **plan_vars(self.leader, h_breaks, h_coeffs)}


def plan_vars(leader: PiecewisePolynomial, h_breaks: np.ndarray, h_coeffs: np.ndarray) -> dict:
    """The leader plan and the formation references as result-file variables.

    ``plan_breaks (plan_piece_edge,)`` s (the last may be ``inf``: open-ended),
    ``plan_coeffs (plan_piece, axis, plan_power)`` and ``formation_breaks (formation_piece_edge,)``,
    ``formation_coeffs (agent, formation_piece, axis, formation_power)``: ascending powers of time
    local to each piece (:class:`~quadswarm.planning.polynomial.PiecewisePolynomial`), m/s^k.
    """
    return {"plan_breaks": (("plan_piece_edge",), np.asarray(leader.breaks, float).copy()),
            "plan_coeffs": (("plan_piece", "axis", "plan_power"), np.asarray(leader.coeffs, float).copy()),
            "formation_breaks": (("formation_piece_edge",), np.asarray(h_breaks, float).copy()),
            "formation_coeffs": (("agent", "formation_piece", "axis", "formation_power"),
                                 np.asarray(h_coeffs, float).copy())}


def tracking_gains(t: TrackingConfig, preset: str | None = None) -> TrackingGains:
    """Resolve a preset plus explicit overrides (``*_enabled: false`` disables a safeguard)."""
    base = TRACKING_PRESETS[preset or t.preset]
    over = {}
    for name in ("kp", "ki", "kd", "feedforward", "kp_att", "ki_att", "kd_att", "psi_d", "tilt_max_deg",
                 "uz_min_g", "integrator_clamp", "attitude_integrator_clamp"):
        v = getattr(t, name)
        if v is not None:
            over[name] = v
    for flag, name in (("tilt_limit_enabled", "tilt_max_deg"), ("thrust_floor_enabled", "uz_min_g"),
                       ("integrator_clamp_enabled", "integrator_clamp")):
        if getattr(t, flag) is False:
            over[name] = None
    return replace(base, **over)


def vehicle_params(s: Scenario) -> EulerDragParams:
    v = s.vehicle
    return EulerDragParams(mass=v.mass, g=v.g, inertia=tuple(v.inertia),
                           drag_translational=tuple(v.drag_translational),
                           drag_rotational=tuple(v.drag_rotational), arm_length=v.arm_length,
                           yaw_torque_coefficient=v.yaw_torque_coefficient)


def coordination_row(c: CoordinationConfig, protocol: str) -> np.ndarray:
    """Coordination parameter row for ``protocol`` (codes of :mod:`..coordination.protocols`)."""
    cp = np.zeros(P.N_COORD)
    ft, fn, li = c.fixed_time, c.finite_time, c.linear
    if protocol == "fixed-time":
        cp[P.C_PROTOCOL] = P.FIXED_TIME
        if ft.mapping == "M1":
            cp[P.C_GV_MU], cp[P.C_GV_NU], cp[P.C_GP_MU], cp[P.C_GP_NU] = ft.alpha1, ft.beta1, ft.alpha2, ft.beta2
        else:
            cp[P.C_GV_MU], cp[P.C_GV_NU], cp[P.C_GP_MU], cp[P.C_GP_NU] = ft.beta1, ft.alpha1, ft.beta2, ft.alpha2
        cp[P.C_MU] = 1.0 - ft.p / ft.q
    elif protocol == "finite-time":
        cp[P.C_PROTOCOL] = P.FINITE_TIME if fn.variant == "34" else P.FINITE_TIME_B
        cp[P.C_K1], cp[P.C_K2] = fn.k1, fn.k2
        cp[P.C_GAMMA1] = fn.gamma1
        cp[P.C_GAMMA2] = fn.gamma2 if fn.gamma2 is not None else 2.0 * fn.gamma1 / (1.0 + fn.gamma1)
    elif protocol == "linear":
        cp[P.C_PROTOCOL] = P.LINEAR
        cp[P.C_GV_MU], cp[P.C_GP_MU] = li.kv, li.kp
        cp[P.C_MU] = 1.0
    else:  # pragma: no cover - guarded by the pydantic Literal
        raise ValueError(protocol)
    cp[P.C_LEADER_FF] = 1.0 if c.leader_accel_feedforward else 0.0
    return cp


def leader_of(s: Scenario) -> PiecewisePolynomial:
    """The leader trajectory of eqs. (30)-(32)."""
    ld = s.leader
    return piecewise_constant_acceleration(ld.position, ld.velocity, [g.start for g in ld.segments],
                                           [g.acceleration for g in ld.segments])


def _initial_state(s: Scenario, leader: PiecewisePolynomial, positions: np.ndarray) -> np.ndarray:
    n = s.topology.followers
    x = np.zeros((n + 1, H.N_STATE))
    d = leader(0.0, order=1)  # (2, 3): position, velocity
    x[0, H.X_POS:H.X_POS + 3] = d[0]
    x[0, H.X_VEL:H.X_VEL + 3] = d[1]
    x[0, H.X_PHAT:H.X_PHAT + 3] = d[0]
    x[0, H.X_VHAT:H.X_VHAT + 3] = d[1]
    vel = np.zeros((n, 3)) if s.initial.velocities is None else np.asarray(s.initial.velocities, float)
    x[1:, H.X_POS:H.X_POS + 3] = positions
    x[1:, H.X_VEL:H.X_VEL + 3] = vel
    x[1:, H.X_PHAT:H.X_PHAT + 3] = positions   # virtual states start at the real ones (spec 5.4)
    x[1:, H.X_VHAT:H.X_VHAT + 3] = vel
    return x


def build_runs(s: Scenario) -> RunSet:
    """Build the batched run set of a scenario (see module docstring)."""
    topo = topology_of(s)
    leader = leader_of(s)
    n = s.topology.followers
    veh = vehicle_params(s)
    offsets = np.zeros((n + 1, 3))
    offsets[1:] = np.asarray(s.formation.offsets, float)
    cases: list[tuple[str, str, str, int, np.ndarray]] = []
    c = s.comparison
    if c is None:
        cases.append((s.coordination.protocol, s.tracking.preset, "", -1, np.asarray(s.initial.positions, float)))
    else:
        u = np.asarray(c.unit_offsets, float)
        z = np.full((n, 1), c.z0)
        for preset in c.presets:
            for proto in c.protocols:
                for a, b in c.ranges:
                    lab = range_label(a, b)
                    xy = np.asarray(c.special_sets[lab], float) if lab in c.special_sets else a + (b - a) * u
                    cases.append((proto, preset, lab, -1, np.hstack([xy, z])))
        for preset in c.monte_carlo.presets:
            for proto in c.protocols:
                for a, b in c.ranges:
                    lab = range_label(a, b)
                    for d in range(c.monte_carlo.draws):
                        xy = np.random.default_rng(c.monte_carlo.seed + d).uniform(a, b, (n, 2))
                        cases.append((proto, preset, lab, d, np.hstack([xy, z])))
    r = len(cases)
    x0 = np.zeros((r, n + 1, H.N_STATE))
    coord = np.zeros((r, P.N_COORD))
    track = np.zeros((r, N_TRACK))
    vehicle = np.broadcast_to(veh.row(), (r, N_VEHICLE)).copy()
    for k, (proto, preset, _, _, pos) in enumerate(cases):
        x0[k] = _initial_state(s, leader, pos)
        coord[k] = coordination_row(s.coordination, proto)
        track[k] = tracking_gains(s.tracking, preset).row(veh.g)
    return RunSet(
        scenario=s, topology=topo, leader=leader, x0=x0,
        offsets=np.broadcast_to(offsets, (r, n + 1, 3)).copy(), coord=coord, track=track,
        vehicle=vehicle, limits=np.full((r, 1), math.radians(s.simulation.attitude_limit_deg)),
        protocol=np.array([k[0] for k in cases]), preset=np.array([k[1] for k in cases]),
        range=np.array([k[2] for k in cases]), draw=np.array([k[3] for k in cases], dtype=np.int64),
    )
