"""Position-stage components: reference -> desired thrust vector ``A`` (m/s^2, mass-normalised).

* ``pid`` -- paper 000 eqs. (9)-(10): the position PID on the reference (the virtual state when a
  consensus layer runs), ``U = kp e + ki int e + kd e_dot + ff v_hat_dot`` with ``e = p_ref - p``,
  then ``A = U + (K/m) v + g e3`` with the safeguards (thrust floor, tilt cone, integrator clamp;
  RECONSTRUCTED, docs/paper-000.md).  The drag compensation ``K/m`` is the Euler-angle vehicle's
  (zero on a vehicle without linear drag).  Presets ``repro`` and ``paper-literal``.
* ``distributed-formation`` -- paper 002 eq. (18): ``A_i = -kp e_pi - kv e_vi + c_i*`` from the
  neighbours' errors (CSR, the leader with ``h_0* = 0`` and its actual state).
* ``se3-tracking`` -- the single-agent law of the same form on the agent's own reference,
  ``A = -kp (p - p_ref) - kv (v - v_ref) + a_ref + g e3`` (the leader's law in paper 002; with a
  consensus layer in front it tracks the virtual state).

A tracked leader runs each law's ``leader_fn``: the single-agent form on its plan.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Annotated, Literal

import numpy as np
from pydantic import Field

from .._jit import njit, njit_inline
from ..components import Component, LaneLaw, StateBlock, register
from ..config import NonNegFloat, PositiveFloat, Strict
from ..signals import CMD_A, CMD_ACC, CMD_EP, CMD_EV, PLAN_OFF, PLAN_OFF_VEL, REF_ACC, REF_POS, REF_VEL
from .formation import formation_pair_t, formation_thrust_vector, thrust_vector_t
from .pid import TRACKING_PRESETS, TrackingGains, clamped_rate, pid_thrust_vector_t

__all__ = ["PidPosition", "FormationPosition", "Se3Position", "pid_gains", "pid_row", "N_PID"]

# columns of the pid parameter row
Q_KP, Q_KI, Q_KD, Q_FF, Q_TILT, Q_UZ_MIN, Q_CLAMP, Q_TAN_TILT, Q_K1D, Q_K2D, Q_K3D = range(11)
N_PID = 11


class PidPosition(Strict):
    """Position PID (9)-(10): a named preset plus optional overrides.

    A field left out (or ``null``) keeps the preset's value.  The safeguards are switched off
    with ``tilt_limit_enabled: false``, ``thrust_floor_enabled: false`` and
    ``integrator_clamp_enabled: false``.
    """

    law: Literal["pid"] = "pid"
    preset: Literal["repro", "paper-literal", "paper-literal-ff"] = "repro"
    kp: PositiveFloat | None = None
    ki: NonNegFloat | None = None
    kd: NonNegFloat | None = None
    feedforward: bool | None = None
    tilt_max_deg: Annotated[float, Field(gt=0, lt=90)] | None = None
    tilt_limit_enabled: bool | None = None
    uz_min_g: Annotated[float, Field(gt=0, lt=1)] | None = None
    thrust_floor_enabled: bool | None = None
    integrator_clamp: PositiveFloat | None = None
    integrator_clamp_enabled: bool | None = None


class FormationPosition(Strict):
    """Distributed formation law (18): gains ``kp`` (1/s^2) and ``kv`` (1/s)."""

    law: Literal["distributed-formation"] = "distributed-formation"
    kp: PositiveFloat = 2.0
    kv: PositiveFloat = 1.8


class Se3Position(Strict):
    """Single-agent tracking law with flatness feed-forward: gains ``kp`` (1/s^2), ``kv`` (1/s)."""

    law: Literal["se3-tracking"] = "se3-tracking"
    kp: PositiveFloat = 2.0
    kv: PositiveFloat = 1.8


def pid_gains(cfg: PidPosition) -> TrackingGains:
    """Resolve the preset plus explicit overrides (``*_enabled: false`` disables a safeguard)."""
    base = TRACKING_PRESETS[cfg.preset]
    over = {}
    for name in ("kp", "ki", "kd", "feedforward", "tilt_max_deg", "uz_min_g", "integrator_clamp"):
        v = getattr(cfg, name)
        if v is not None:
            over[name] = v
    for flag, name in (("tilt_limit_enabled", "tilt_max_deg"), ("thrust_floor_enabled", "uz_min_g"),
                       ("integrator_clamp_enabled", "integrator_clamp")):
        if getattr(cfg, flag) is False:
            over[name] = None
    return replace(base, **over)


def pid_row(cfg: PidPosition, ctx) -> np.ndarray:
    """Parameter row ``(N_PID,)``: gains, safeguards (rad, m/s^2, m s) and the drag compensation ``K/m`` (1/s)."""
    tg = pid_gains(cfg)
    v = ctx.scenario.vehicle
    g = v.g
    drag = getattr(v, "drag_translational", (0.0, 0.0, 0.0))
    return np.array([
        tg.kp, tg.ki, tg.kd, 1.0 if tg.feedforward else 0.0,
        math.radians(tg.tilt_max_deg) if tg.tilt_max_deg else 0.0,
        tg.uz_min_g * g if tg.uz_min_g is not None else -np.inf,
        tg.integrator_clamp if tg.integrator_clamp is not None else np.inf,
        math.tan(math.radians(tg.tilt_max_deg)) if tg.tilt_max_deg else np.inf,
        drag[0] / v.mass, drag[1] / v.mass, drag[2] / v.mass,
    ])


@njit_inline
def pid_t(x, ip, rp, rv, ra, par, vp):
    """Eqs. (9)-(10) of one agent (lane form): the position PID on the reference and the thrust vector.

    ``x`` the lane's state row (p at 0:3 m, v at 3:6 m/s), ``ip`` the integrator ``int e`` (m s),
    ``rp, rv, ra`` the reference position (m), velocity (m/s, the D-reference) and acceleration (m/s^2,
    the feed-forward weighted by ``par[Q_FF]``), ``par`` the pid row, ``vp`` the vehicle row (g at 1).
    ``U = kp e + ki int e + kd e_dot + ff a_ref`` with ``e = p_ref - p`` (9), then
    :func:`quadswarm.control.pid.pid_thrust_vector_t` (10).  Returns ``U (3)``, ``A (3)`` and the
    integrator rates (3; conditional integration, :func:`quadswarm.control.pid.clamped_rate`).
    """
    kp, ki, kd, ff, clamp = par[Q_KP], par[Q_KI], par[Q_KD], par[Q_FF], par[Q_CLAMP]
    ex, ey, ez = rp[0] - x[0], rp[1] - x[1], rp[2] - x[2]          # e = p_hat - p (docs/paper-000.md)
    ux = kp * ex + ki * ip[0] + kd * (rv[0] - x[3]) + ff * ra[0]   # eq. (9), D-reference v_hat
    uy = kp * ey + ki * ip[1] + kd * (rv[1] - x[4]) + ff * ra[1]
    uz = kp * ez + ki * ip[2] + kd * (rv[2] - x[5]) + ff * ra[2]
    bx, by, bz = pid_thrust_vector_t(ux, uy, uz, x[3], x[4], x[5], par[Q_K1D], par[Q_K2D], par[Q_K3D], vp[1],
                                     par[Q_UZ_MIN], par[Q_TILT] > 0.0, par[Q_TAN_TILT])
    return (ux, uy, uz, bx, by, bz,
            clamped_rate(ip[0], ex, clamp), clamped_rate(ip[1], ey, clamp), clamped_rate(ip[2], ez, clamp))


@njit
def pid_lane(i, t, x, dx, sg, par, s0, indptr, indices, weights, vp, wk):
    """:func:`pid_t` of agent ``i``: ``U`` (command.acceleration), ``A`` (command.thrust_vector), integrator rates."""
    xi = x[i]
    si = sg[i]
    o = pid_t(xi, xi[s0:s0 + 3], si[REF_POS:REF_POS + 3], si[REF_VEL:REF_VEL + 3], si[REF_ACC:REF_ACC + 3], par, vp)
    for k in range(3):
        si[CMD_ACC + k] = o[k]
        si[CMD_A + k] = o[3 + k]
        dx[i, s0 + k] = o[6 + k]


@njit_inline
def _tracking_out(ep, ev, ra, par, vp):
    """``A`` (18) from the errors; outputs ``U = A - g e3, A, e_p, e_v`` (12 floats)."""
    a = thrust_vector_t(ep, ev, ra, par[0], par[1], vp[1])
    return (a[0] - 0.0, a[1] - 0.0, a[2] - vp[1], a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8])


@njit_inline
def tracking_t(x, rp, rv, ra, par, vp):
    """``A = -kp (p - p_ref) - kv (v - v_ref) + a_ref + g e3`` (lane form); outputs as :func:`formation_t`."""
    return _tracking_out((x[0] - rp[0], x[1] - rp[1], x[2] - rp[2]), (x[3] - rv[0], x[4] - rv[1], x[5] - rv[2]),
                         ra, par, vp)


@njit_inline
def formation_t(x, rp, rv, ra, pair, par, vp):
    """Eq. (18) of a follower (lane form) from its weighted neighbour sums ``pair = (e_p, e_v)``
    (:func:`formation_pair_lane`); returns ``U (3), A (3), e_p (3), e_v (3)``."""
    return _tracking_out(pair[0:3], pair[3:6], ra, par, vp)


@njit_inline
def formation_leader_t(x, rp, rv, ra, pair, par, vp):
    """The tracked leader's law of ``distributed-formation`` (inputs as :func:`formation_t`): :func:`tracking_t`."""
    return tracking_t(x, rp, rv, ra, par, vp)


@njit_inline
def formation_pair_lane(xi, hpi, hvi, xj, hpj, hvj, par):
    """The neighbour term of eq. (18) from two lanes' positions and velocities (``xi``, ``xj``: state columns 0:6,
    or whole state rows) and formation references (:func:`formation_pair_t`)."""
    return formation_pair_t(xi[0:3], xi[3:6], hpi, hvi, xj[0:3], xj[3:6], hpj, hvj)


@njit
def formation_lane(i, t, x, dx, sg, par, s0, indptr, indices, weights, vp, wk):
    """Eq. (18) of agent ``i`` (follower: neighbour errors; leader: its own tracking error)."""
    si = sg[i]
    formation_thrust_vector(i, x, 0, 3, sg[:, PLAN_OFF:PLAN_OFF + 3], sg[:, PLAN_OFF_VEL:PLAN_OFF_VEL + 3],
                            si[REF_POS:REF_POS + 3], si[REF_VEL:REF_VEL + 3], si[REF_ACC:REF_ACC + 3], indptr,
                            indices, weights, par[0], par[1], vp[1], si, CMD_EP, CMD_EV, CMD_A)
    for k in range(3):
        si[CMD_ACC + k] = si[CMD_A + k] - (vp[1] if k == 2 else 0.0)


@njit
def se3_tracking_lane(i, t, x, dx, sg, par, s0, indptr, indices, weights, vp, wk):
    """:func:`tracking_t` of agent ``i`` (the leader branch of (18))."""
    si = sg[i]
    o = tracking_t(x[i], si[REF_POS:REF_POS + 3], si[REF_VEL:REF_VEL + 3], si[REF_ACC:REF_ACC + 3], par, vp)
    for k in range(3):
        si[CMD_ACC + k] = o[k]
        si[CMD_A + k] = o[3 + k]
        si[CMD_EP + k] = o[6 + k]
        si[CMD_EV + k] = o[9 + k]


_REF = ("reference.position", "reference.velocity", "reference.acceleration")
_OUT = ("command.acceleration", "command.thrust_vector", "command.position_error", "command.velocity_error")


def _kp_kv(cfg, ctx) -> np.ndarray:
    return np.array([cfg.kp, cfg.kv])


register(Component(
    stage="position", name="pid", config=PidPosition, row=pid_row, fn=pid_lane, leader_fn=pid_lane,
    reads=_REF, writes=("command.acceleration", "command.thrust_vector"),
    state=(StateBlock("position_integral", 3, "m s", "integral of p_ref - p"),),
    channels={"virtual_input": "command.acceleration"},
    equations="paper 000 eqs. (9)-(10)",
    lane=LaneLaw(fn=pid_t, inputs=("x", "state") + _REF + ("par", "vpar"),
                 outputs=("command.acceleration", "command.thrust_vector", "dstate"))))

register(Component(
    stage="position", name="distributed-formation", config=FormationPosition, row=_kp_kv, fn=formation_lane,
    leader_fn=se3_tracking_lane, reads=_REF + ("plan.offset", "plan.offset_velocity"), writes=_OUT,
    channels={"position_error_local": "command.position_error", "velocity_error_local": "command.velocity_error",
              "thrust_vector": "command.thrust_vector"},
    equations="paper 002 eq. (18)",
    lane=LaneLaw(fn=formation_t, leader_fn=formation_leader_t,
                 inputs=("x",) + _REF + ("pair", "par", "vpar"), outputs=_OUT,
                 pair=formation_pair_lane, pair_inputs=("pv", "plan.offset", "plan.offset_velocity"), pair_width=6,
                 pair_antisymmetric=True)))

register(Component(
    stage="position", name="se3-tracking", config=Se3Position, row=_kp_kv, fn=se3_tracking_lane,
    leader_fn=se3_tracking_lane, reads=_REF, writes=_OUT,
    channels={"position_error_local": "command.position_error", "velocity_error_local": "command.velocity_error",
              "thrust_vector": "command.thrust_vector"},
    equations="paper 002 eq. (18), leader branch (single-agent tracking, Lee et al. 2010)",
    lane=LaneLaw(fn=tracking_t, inputs=("x",) + _REF + ("par", "vpar"), outputs=_OUT)))
