"""Coordinate-stage components: the consensus protocols of paper 000 and the plain plan reference.

* ``fixed-time`` -- eq. (8) (eq. (7) with zero offsets), ``finite-time`` -- eq. (34) or (34-B),
  ``linear`` -- the linear consensus baseline: one compiled law
  (:func:`quadswarm.coordination.protocols.coordinate_agent`, the protocol in the parameter row),
  state ``(p_hat, v_hat)`` per agent.  The reference the position law tracks is the virtual
  state: ``reference.position = p_hat``, ``reference.velocity = v_hat``,
  ``reference.acceleration = v_hat_dot``.  Jerk and snap of the reference (the feed-forward of
  a geometric attitude law) are ``feedforward_derivatives: zero`` (default) or ``leader``: the
  formation target's ``p0*''' + h_i*'''`` and ``p0*'''' + h_i*''''``, which the virtual state
  converges to (the analytic derivative of ``v_hat_dot`` is unbounded at consensus because
  ``sig^mu`` with ``mu < 1`` is not Lipschitz; docs/architecture.md measures both choices).
* ``none`` -- no coordinating layer: the reference is the formation target of the plan,
  ``p0*(t) + h_i*(t)`` with all its derivatives (paper 002, and single-agent tracking).

Moving formations (``formation.transition``) enter the consensus laws through the offsets'
derivatives (``coordinate_agent``, RECONSTRUCTED extension, exact for constant offsets).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import field_validator, model_validator

from .._jit import njit, njit_inline
from ..components import Component, LaneLaw, StateBlock, register
from ..config import PositiveFloat, Strict, UnitInterval
from ..signals import (
    PLAN_ACC,
    PLAN_JERK,
    PLAN_OFF,
    PLAN_POS,
    PLAN_SNAP,
    PLAN_VEL,
    REF_ACC,
    REF_JERK,
    REF_POS,
    REF_SNAP,
    REF_VEL,
)
from . import protocols as P

__all__ = ["FixedTimeCoordination", "FiniteTimeCoordination", "LinearCoordination", "PlanReference",
           "init_virtual_state", "consensus_prescribe", "VIRTUAL_STATE",
           "consensus_row", "C_JERK_MODE", "N_CONSENSUS"]

C_JERK_MODE = P.N_COORD      # 0: reference jerk/snap zero, 1: the formation target's
N_CONSENSUS = P.N_COORD + 1
_REF_SIGNALS = ("reference.position", "reference.velocity", "reference.acceleration", "reference.jerk",
                "reference.snap")
_PLAN_READS = ("plan.position", "plan.velocity", "plan.acceleration", "plan.offset", "plan.offset_velocity",
               "plan.offset_accel", "plan.leader_accel")


class _Consensus(Strict):
    leader_accel_feedforward: bool = False     # every follower adds the leader's acceleration a_0 to v_hat_dot
    feedforward_derivatives: Literal["zero", "leader"] = "zero"   # reference jerk and snap (see module)


class FixedTimeCoordination(_Consensus):
    """Protocol (8): gains and the exponents ``1 -/+ p/q`` (p even, q odd, p < q)."""

    protocol: Literal["fixed-time"] = "fixed-time"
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
    def _p_less_q(self) -> FixedTimeCoordination:
        if self.p >= self.q:
            raise ValueError(f"p must be < q (got p={self.p}, q={self.q})")
        return self


class FiniteTimeCoordination(_Consensus):
    """Protocol (34) (``variant: "34"``) or its cascade alternative (``"34-B"``)."""

    protocol: Literal["finite-time"] = "finite-time"
    variant: Literal["34", "34-B"] = "34"
    k1: PositiveFloat = 3.0
    k2: PositiveFloat = 3.0
    gamma1: UnitInterval = 0.5
    gamma2: UnitInterval | None = None  # default 2 gamma1 / (1 + gamma1)


class LinearCoordination(_Consensus):
    """Linear consensus baseline: the cascade of (8) with ``sig^1`` terms (the project's own baseline)."""

    protocol: Literal["linear"] = "linear"
    kv: PositiveFloat = 3.6   # velocity layer gain (default alpha1 + beta1)
    kp: PositiveFloat = 4.2   # position layer gain (default alpha2 + beta2)


class PlanReference(Strict):
    """No coordinating layer: every agent tracks its formation target ``p0*(t) + h_i*(t)``."""

    protocol: Literal["none"] = "none"


def consensus_row(c: FixedTimeCoordination | FiniteTimeCoordination | LinearCoordination, ctx=None) -> np.ndarray:
    """Parameter row ``(N_CONSENSUS,)``: the coordination row of :mod:`.protocols` plus the jerk mode."""
    cp = np.zeros(N_CONSENSUS)
    if c.protocol == "fixed-time":
        cp[P.C_PROTOCOL] = P.FIXED_TIME
        if c.mapping == "M1":
            cp[P.C_GV_MU], cp[P.C_GV_NU], cp[P.C_GP_MU], cp[P.C_GP_NU] = c.alpha1, c.beta1, c.alpha2, c.beta2
        else:
            cp[P.C_GV_MU], cp[P.C_GV_NU], cp[P.C_GP_MU], cp[P.C_GP_NU] = c.beta1, c.alpha1, c.beta2, c.alpha2
        cp[P.C_MU] = 1.0 - c.p / c.q
    elif c.protocol == "finite-time":
        cp[P.C_PROTOCOL] = P.FINITE_TIME if c.variant == "34" else P.FINITE_TIME_B
        cp[P.C_K1], cp[P.C_K2] = c.k1, c.k2
        cp[P.C_GAMMA1] = c.gamma1
        cp[P.C_GAMMA2] = c.gamma2 if c.gamma2 is not None else 2.0 * c.gamma1 / (1.0 + c.gamma1)
    elif c.protocol == "linear":
        cp[P.C_PROTOCOL] = P.LINEAR
        cp[P.C_GV_MU], cp[P.C_GP_MU] = c.kv, c.kp
        cp[P.C_MU] = 1.0
    else:  # pragma: no cover - guarded by the discriminated union
        raise ValueError(c.protocol)
    cp[P.C_LEADER_FF] = 1.0 if c.leader_accel_feedforward else 0.0
    cp[C_JERK_MODE] = 1.0 if c.feedforward_derivatives == "leader" else 0.0
    return cp


@njit
def consensus_lane(i, t, x, dx, sg, par, s0, indptr, indices, weights, vp, wk):
    """Virtual layer of follower ``i``, eqs. (7)/(8)/(34)/(34-B)/linear: ``dx`` of ``(p_hat, v_hat)``
    and the reference signals (see the module docstring)."""
    phat = x[:, s0:s0 + 3]
    vhat = x[:, s0 + 3:s0 + 6]
    out = dx[i, s0:s0 + 6]
    P.coordinate_agent(i, phat, vhat, sg[:, PLAN_OFF:PLAN_OFF + 9], sg[0, PLAN_POS:PLAN_POS + 3],
                       sg[0, PLAN_VEL:PLAN_VEL + 3], sg[0, PLAN_ACC:PLAN_ACC + 3], indptr, indices, weights, par,
                       out)
    jm = par[C_JERK_MODE]
    for k in range(3):
        sg[i, REF_POS + k] = phat[i, k]
        sg[i, REF_VEL + k] = vhat[i, k]
        sg[i, REF_ACC + k] = out[3 + k]
        sg[i, REF_JERK + k] = jm * sg[i, PLAN_JERK + k]
        sg[i, REF_SNAP + k] = jm * sg[i, PLAN_SNAP + k]


@njit_inline
def consensus_pair_t(si, hi, hvi, sj, hj, hvj, cp):
    """The neighbour terms of the consensus laws (lane form): for each axis ``k``, :func:`consensus_terms
    <quadswarm.coordination.protocols.consensus_terms>` of ``dp = (p_hat_i - h_i) - (p_hat_j - h_j)`` and
    ``dv = (v_hat_i - h_i') - (v_hat_j - h_j')`` (``s = (p_hat, v_hat)``; the leader ``j = 0`` has
    ``p_hat_0 = p0*``, ``v_hat_0 = p0*'`` and ``h_0 = 0``); 12 floats, axis-major."""
    proto = int(cp[P.C_PROTOCOL])
    a = P.consensus_terms((si[0] - hi[0]) - (sj[0] - hj[0]), (si[3] - hvi[0]) - (sj[3] - hvj[0]), proto, cp)
    b = P.consensus_terms((si[1] - hi[1]) - (sj[1] - hj[1]), (si[4] - hvi[1]) - (sj[4] - hvj[1]), proto, cp)
    c = P.consensus_terms((si[2] - hi[2]) - (sj[2] - hj[2]), (si[5] - hvi[2]) - (sj[5] - hvj[2]), proto, cp)
    return a[0], a[1], a[2], a[3], b[0], b[1], b[2], b[3], c[0], c[1], c[2], c[3]


@njit_inline
def consensus_t(s, sums, off_acc, lead_acc, jerk, snap, cp):
    """The virtual layer of one follower (lane form) from its neighbour sums (:func:`consensus_pair_t`):
    ``p_hat_dot, v_hat_dot`` (:func:`consensus_rates <quadswarm.coordination.protocols.consensus_rates>`)
    and the reference signals ``p_hat, v_hat, v_hat_dot`` and jerk/snap (the formation target's or 0)."""
    proto = int(cp[P.C_PROTOCOL])
    px, vx = P.consensus_rates(s[3], sums[0], sums[1], sums[2], sums[3], lead_acc[0], off_acc[0], proto, cp)
    py, vy = P.consensus_rates(s[4], sums[4], sums[5], sums[6], sums[7], lead_acc[1], off_acc[1], proto, cp)
    pz, vz = P.consensus_rates(s[5], sums[8], sums[9], sums[10], sums[11], lead_acc[2], off_acc[2], proto, cp)
    jm = cp[C_JERK_MODE]
    return (px, py, pz, vx, vy, vz, s[0], s[1], s[2], s[3], s[4], s[5], vx, vy, vz,
            jm * jerk[0], jm * jerk[1], jm * jerk[2], jm * snap[0], jm * snap[1], jm * snap[2])


@njit_inline
def consensus_prescribe_t(pos, vel):
    """A prescribed agent's virtual state (lane form): ``p_hat = p0* + h*``, ``v_hat`` its derivative."""
    return pos[0], pos[1], pos[2], vel[0], vel[1], vel[2]


@njit
def consensus_prescribe(i, t, x, sg, par, s0, vp, wk):
    """A prescribed agent's virtual state is its plan: :func:`consensus_prescribe_t`."""
    y = consensus_prescribe_t(sg[i, PLAN_POS:PLAN_POS + 3], sg[i, PLAN_VEL:PLAN_VEL + 3])
    for k in range(6):
        x[i, s0 + k] = y[k]


@njit_inline
def plan_reference_t(pos, vel, acc, jerk, snap):
    """The reference is the formation target (lane form): ``reference.* = plan.*``, position .. snap (15 floats)."""
    return (pos[0], pos[1], pos[2], vel[0], vel[1], vel[2], acc[0], acc[1], acc[2], jerk[0], jerk[1], jerk[2],
            snap[0], snap[1], snap[2])


@njit
def plan_reference_lane(i, t, x, dx, sg, par, s0, indptr, indices, weights, vp, wk):
    """The reference is the formation target: ``reference.* = plan.*`` (position .. snap)."""
    for k in range(15):
        sg[i, REF_POS + k] = sg[i, PLAN_POS + k]


def init_virtual_state(cfg, ctx, x0: np.ndarray) -> None:
    """Virtual states start at the real ones (paper 000, Sec. 5.4 reading)."""
    s0 = ctx.offsets["coordinate"]
    x0[:, s0:s0 + 6] = x0[:, 0:6]


VIRTUAL_STATE = (StateBlock("virtual_position", 3, "m", "virtual position p_hat"),
                  StateBlock("virtual_velocity", 3, "m/s", "virtual velocity v_hat"))

for _name, _cfg, _eq in (("fixed-time", FixedTimeCoordination, "paper 000 eqs. (7)-(8)"),
                         ("finite-time", FiniteTimeCoordination, "paper 000 eq. (34) / (34-B)"),
                         ("linear", LinearCoordination, "linear consensus (the cascade of (8) with sig^1)")):
    register(Component(
        stage="coordinate", name=_name, config=_cfg, row=consensus_row, fn=consensus_lane,
        reads=_PLAN_READS + ("plan.jerk", "plan.snap"), writes=_REF_SIGNALS, state=VIRTUAL_STATE,
        channels={"virtual_acceleration": "reference.acceleration"}, equations=_eq, init=init_virtual_state,
        prescribe=consensus_prescribe, kernel_key="coordinate:consensus", integrates=((0, 3), (1, 4), (2, 5)),
        lane=LaneLaw(fn=consensus_t, inputs=("state", "pair", "plan.offset_accel", "plan.leader_accel", "plan.jerk",
                                             "plan.snap", "par"),
                     outputs=("dstate",) + _REF_SIGNALS, pair=consensus_pair_t,
                     pair_inputs=("state", "plan.offset", "plan.offset_velocity"), pair_width=12,
                     pair_antisymmetric=True, prescribe=consensus_prescribe_t,
                     prescribe_inputs=("plan.position", "plan.velocity"), prescribe_outputs=("state",))))

register(Component(
    stage="coordinate", name="none", config=PlanReference, row=lambda cfg, ctx: np.zeros(1),
    fn=plan_reference_lane, reads=("plan.position", "plan.velocity", "plan.acceleration", "plan.jerk", "plan.snap"),
    writes=_REF_SIGNALS, equations="paper 002 eq. (8): p_i* = p0* + h_i*",
    lane=LaneLaw(fn=plan_reference_t, inputs=("plan.position", "plan.velocity", "plan.acceleration", "plan.jerk",
                                              "plan.snap"), outputs=_REF_SIGNALS)))
