"""Attitude-stage components: desired thrust vector ``A`` -> thrust (N) and body torque.

* ``euler-pid`` -- paper 000 eqs. (11)-(14): ``u = m |A|`` (11), desired roll and pitch from
  ``A`` and the yaw reference (12), the attitude PID with derivative on measurement (13) and the
  torque inversion of model (4) (14).  Needs the Euler-angle vehicle (its state and torques).
* ``se3`` -- paper 002 eqs. (13)-(17), the geometric controller of Lee, Leok & McClamroch (2010):
  ``R*`` from ``A`` and the yaw (x_C construction), ``c = A . z_B``, ``f = m c``,
  ``M = -kR e_R - kw e_omega + omega x J omega - J (hat(omega) R^T R* omega* - R^T R* omega_dot*)``
  with the flatness feed-forward ``omega*, omega_dot*`` of the reference's acceleration, jerk
  and snap (eqs. 10-11).  Needs a vehicle with a rotation matrix and a body wrench input.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from .._jit import njit, njit_inline
from ..components import Component, LaneLaw, StateBlock, register
from ..config import NonNegFloat, PositiveFloat, Strict
from ..signals import (
    ATT_ER,
    ATT_GUARD,
    CMD_A,
    CMD_ATT,
    CMD_C,
    CMD_THRUST,
    CMD_TORQUE,
    PLAN_YAW,
    PLAN_YAW_TRIG,
    REF_ACC,
    REF_JERK,
    REF_SNAP,
)
from .flatness import YAW_EXACT, YAW_MELLINGER
from .formation import se3_attitude_t
from .pid import euler_attitude_pid, thrust_and_angles

__all__ = ["EulerPidAttitude", "Se3Attitude"]


class EulerPidAttitude(Strict):
    """Attitude PID (13) gains (paper 000 Table 1 reading) and the integrator clamp (rad s, null: none)."""

    law: Literal["euler-pid"] = "euler-pid"
    kp: PositiveFloat = 500.0
    ki: NonNegFloat = 300.0
    kd: NonNegFloat = 30.0
    integrator_clamp: PositiveFloat | None = None


class Se3Attitude(Strict):
    """Geometric attitude law (17): ``kR`` (N m), ``kw`` (N m s) and the yaw-rate formula of the feed-forward."""

    law: Literal["se3"] = "se3"
    kR: PositiveFloat = 1.0
    kw: PositiveFloat = 0.7
    yaw_rate_mode: Literal["exact", "mellinger"] = "exact"


def _euler_row(cfg: EulerPidAttitude, ctx) -> np.ndarray:
    return np.array([cfg.kp, cfg.ki, cfg.kd, cfg.integrator_clamp if cfg.integrator_clamp is not None else np.inf])


def _se3_row(cfg: Se3Attitude, ctx) -> np.ndarray:
    return np.array([cfg.kR, cfg.kw, float(YAW_EXACT if cfg.yaw_rate_mode == "exact" else YAW_MELLINGER)])


@njit
def euler_pid_lane(i, t, x, dx, sg, par, s0, indptr, indices, weights, vp, wk):
    """Eqs. (11)-(14) of agent ``i``: thrust, desired Euler angles, torques, attitude integrator rates."""
    xi = x[i]
    si = sg[i]
    psi_d = si[PLAN_YAW]
    u, phi_d, theta_d = thrust_and_angles(si[CMD_A], si[CMD_A + 1], si[CMD_A + 2], vp[0], math.cos(psi_d),
                                          math.sin(psi_d))
    si[CMD_THRUST] = u
    si[CMD_ATT] = phi_d
    si[CMD_ATT + 1] = theta_d
    si[CMD_ATT + 2] = psi_d
    t0, t1, t2 = euler_attitude_pid(xi, s0, phi_d, theta_d, psi_d, par[0], par[1], par[2], par[3], vp, dx[i])
    si[CMD_TORQUE] = t0
    si[CMD_TORQUE + 1] = t1
    si[CMD_TORQUE + 2] = t2


@njit_inline
def se3_t(x, a, acc, jerk, snap, yaw, trig, vp, par):
    """Eqs. (13)-(17) of one agent (lane form): rigid body R at ``x[6:15]``, omega at ``x[15:18]``, J at
    ``vp[2:11]``; ``a`` the thrust vector (m/s^2), ``trig`` = (cos psi, sin psi).

    Returns ``thrust f = m c`` (N), ``M (3)`` (N m), ``c`` (m/s^2), ``e_R (3)``, ``e_omega (3)``, ``Psi`` and
    the guard flag (:func:`quadswarm.control.formation.se3_attitude_t`).
    """
    jm = (vp[2], vp[3], vp[4], vp[5], vp[6], vp[7], vp[8], vp[9], vp[10])
    s = se3_attitude_t(x[6:15], x[15:18], a, acc, jerk, snap, yaw, trig[0], trig[1], vp[1], jm, par[0], par[1],
                       int(par[2]))
    return vp[0] * s[1], s[9], s[10], s[11], s[1], s[2], s[3], s[4], s[5], s[6], s[7], s[8], s[0]


@njit
def se3_lane(i, t, x, dx, sg, par, s0, indptr, indices, weights, vp, wk):
    """:func:`se3_t` of agent ``i``."""
    si = sg[i]
    o = se3_t(x[i], si[CMD_A:CMD_A + 3], si[REF_ACC:REF_ACC + 3], si[REF_JERK:REF_JERK + 3], si[REF_SNAP:REF_SNAP + 3],
              si[PLAN_YAW:PLAN_YAW + 3], si[PLAN_YAW_TRIG:PLAN_YAW_TRIG + 2], vp, par)
    si[CMD_THRUST] = o[0]
    for k in range(3):
        si[CMD_TORQUE + k] = o[1 + k]
    si[CMD_C] = o[4]
    for k in range(7):
        si[ATT_ER + k] = o[5 + k]
    si[ATT_GUARD] = o[12]


register(Component(
    stage="attitude", name="euler-pid", config=EulerPidAttitude, row=_euler_row, fn=euler_pid_lane,
    reads=("command.thrust_vector", "plan.yaw"), writes=("command.thrust", "command.torque", "command.attitude"),
    state=(StateBlock("attitude_integral", 3, "rad s", "integral of eta_d - eta"),),
    channels={"thrust": "command.thrust", "torque": "command.torque", "attitude_desired": "command.attitude"},
    requires=("euler", "euler-torque"), equations="paper 000 eqs. (11)-(14)",
    channel_units={"torque": "N m (eq. 4 units)"}, axis_labels={"attitude_desired": ("phi_d", "theta_d", "psi_d")}))

register(Component(
    stage="attitude", name="se3", config=Se3Attitude, row=_se3_row, fn=se3_lane,
    reads=("command.thrust_vector", "reference.acceleration", "reference.jerk", "reference.snap", "plan.yaw",
           "plan.yaw_trig"),
    writes=("command.thrust", "command.torque", "command.thrust_accel", "attitude.error", "attitude.rate_error",
            "attitude.psi", "attitude.guard"),
    channels={"thrust": "command.thrust", "torque": "command.torque", "thrust_acceleration": "command.thrust_accel",
              "attitude_error": "attitude.error", "rate_error": "attitude.rate_error",
              "attitude_error_psi": "attitude.psi"},
    requires=("rotation", "wrench"), equations="paper 002 eqs. (13)-(17)",
    lane=LaneLaw(fn=se3_t, inputs=("x", "command.thrust_vector", "reference.acceleration", "reference.jerk",
                                   "reference.snap", "plan.yaw", "plan.yaw_trig", "vpar", "par"),
                 outputs=("command.thrust", "command.torque", "command.thrust_accel", "attitude.error",
                          "attitude.rate_error", "attitude.psi", "attitude.guard"))))
