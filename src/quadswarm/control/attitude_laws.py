"""Attitude-stage components: desired thrust vector ``A`` -> thrust (N) and body torque.

* ``euler-pid`` -- paper 000 eqs. (11)-(14): ``u = m |A|`` (11), desired roll and pitch from
  ``A`` and the yaw reference (12), the attitude PID with derivative on measurement (13) and the
  torque inversion of model (4) (14).  Needs the Euler-angle vehicle (its state and torques).
* ``se3`` -- paper 002 eqs. (13)-(17), the geometric controller of Lee, Leok & McClamroch (2010):
  ``R*`` from ``A`` and the yaw (x_C construction), ``c = A . z_B``, ``f = m c``,
  ``M = -kR e_R - kw e_omega + omega x J omega - J (hat(omega) R^T R* omega* - R^T R* omega_dot*)``
  with the flatness feed-forward ``omega*, omega_dot*`` of the reference's acceleration, jerk
  and snap (eqs. 10-11).  Needs a vehicle with a rotation matrix and a body wrench input.
* ``none`` -- no attitude stage (:mod:`quadswarm.empty_stage`), for a vehicle without attitude: the point mass
  (:mod:`quadswarm.vehicles.point_mass`) flies the position law's acceleration.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from .._jit import njit, njit_inline
from ..components import Component, LaneLaw, StateBlock, register
from ..config import NonNegFloat, PositiveFloat, Strict
from ..empty_stage import empty_lane, empty_t
from ..rotations import wrap_select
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
from ..vehicles.euler_drag import V_MASS
from .flatness import YAW_EXACT, YAW_MELLINGER
from .formation import se3_attitude_t
from .pid import clamped_rate, thrust_angles_t, torques

__all__ = ["EulerPidAttitude", "NoAttitude", "Se3Attitude"]


class EulerPidAttitude(Strict):
    """Attitude PID (13) gains (paper 000 Table 1 reading) and the integrator clamp (rad s, null: none)."""

    law: Literal["euler-pid"] = "euler-pid"
    kp: PositiveFloat = 500.0
    ki: NonNegFloat = 300.0
    kd: NonNegFloat = 30.0
    integrator_clamp: PositiveFloat | None = None


class NoAttitude(Strict):
    """No attitude stage (a vehicle without attitude, e.g. the point mass: ``quadswarm.vehicles.point_mass``)."""

    law: Literal["none"] = "none"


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


@njit_inline
def euler_pid_t(x, ia, a, yaw, trig, vp, par):
    """Eqs. (11)-(14) of one agent (lane form): thrust, desired Euler angles, attitude PID and torques.

    ``x`` the lane's state row (Euler angles at 6:9 rad, rates at 9:12 rad/s), ``ia`` the attitude
    integrator (rad s), ``a`` the thrust vector ``U_bar`` (m/s^2), ``yaw`` the plan's yaw (rad, at 0),
    ``trig`` its ``(cos, sin)``, ``vp`` the Euler-angle vehicle row, ``par = (k'_p, k'_i, k'_d, clamp)``.
    ``u = m |U_bar|`` (11), ``phi_d, theta_d`` (12) (:func:`quadswarm.control.pid.thrust_angles_t`), the PID
    (13) with derivative on measurement on ``eta_d - eta`` (yaw error wrapped to (-pi, pi]) and the torque
    inversion (14) (:func:`quadswarm.control.pid.torques`).  Returns ``u`` (N), ``tau (3)``,
    ``eta_d (3)`` (rad) and the integrator rates (3; conditional integration when clamped).
    """
    psi_d = yaw[0]
    u, phi_d, theta_d = thrust_angles_t(a[0], a[1], a[2], vp[V_MASS], trig[0], trig[1])
    e0 = phi_d - x[6]
    e1 = theta_d - x[7]
    e2 = wrap_select(psi_d - x[8])
    kpa, kia, kda, aclamp = par[0], par[1], par[2], par[3]
    t0, t1, t2 = torques(kpa * e0 + kia * ia[0] - kda * x[9],       # eq. (13), derivative on measurement
                         kpa * e1 + kia * ia[1] - kda * x[10],
                         kpa * e2 + kia * ia[2] - kda * x[11], x[9], x[10], x[11], vp)
    return (u, t0, t1, t2, phi_d, theta_d, psi_d,
            clamped_rate(ia[0], e0, aclamp), clamped_rate(ia[1], e1, aclamp), clamped_rate(ia[2], e2, aclamp))


@njit
def euler_pid_lane(i, t, x, dx, sg, par, s0, indptr, indices, weights, vp, wk):
    """:func:`euler_pid_t` of agent ``i``: thrust, torques, desired Euler angles, attitude integrator rates."""
    xi = x[i]
    si = sg[i]
    o = euler_pid_t(xi, xi[s0:s0 + 3], si[CMD_A:CMD_A + 3], si[PLAN_YAW:PLAN_YAW + 3],
                    si[PLAN_YAW_TRIG:PLAN_YAW_TRIG + 2], vp, par)
    si[CMD_THRUST] = o[0]
    for k in range(3):
        si[CMD_TORQUE + k] = o[1 + k]
        si[CMD_ATT + k] = o[4 + k]
        dx[i, s0 + k] = o[7 + k]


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
    reads=("command.thrust_vector", "plan.yaw", "plan.yaw_trig"),
    writes=("command.thrust", "command.torque", "command.attitude"),
    state=(StateBlock("attitude_integral", 3, "rad s", "integral of eta_d - eta"),),
    channels={"thrust": "command.thrust", "torque": "command.torque", "attitude_desired": "command.attitude"},
    requires=("euler", "euler-torque"), equations="paper 000 eqs. (11)-(14)",
    channel_units={"torque": "N m (eq. 4 units)"}, axis_labels={"attitude_desired": ("phi_d", "theta_d", "psi_d")},
    lane=LaneLaw(fn=euler_pid_t, inputs=("x", "state", "command.thrust_vector", "plan.yaw", "plan.yaw_trig", "vpar",
                                         "par"),
                 outputs=("command.thrust", "command.torque", "command.attitude", "dstate"))))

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

register(Component(
    stage="attitude", name="none", config=NoAttitude, row=lambda cfg, ctx: np.zeros(1), fn=empty_lane,
    equations="no attitude stage (point mass)", lane=LaneLaw(fn=empty_t, inputs=(), outputs=())))
