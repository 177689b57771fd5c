"""Vehicle-stage components: the two quadrotor models, from the wrench acting on the body.

* ``euler-drag`` -- paper 000 eqs. (3)-(4) (:mod:`quadswarm.vehicles.euler_drag`): state p, v,
  Euler angles (Z-Y-X) and their rates; input the thrust ``u`` (N) and the torques of eq. (4).
  Divergence: ``|phi|`` or ``|theta|`` beyond ``simulation.attitude_limit_deg``, or ``|p|`` beyond
  ``simulation.position_bound_m``.
* ``rigid-body`` -- paper 002 eq. (3) (:mod:`quadswarm.vehicles.rigid_body`): state p, v, R
  (row-major, body to world), body rates; input the body wrench (N, N m).  ``R`` is re-projected
  onto SO(3) after every step; options: quadratic drag, a floor at z = 0.  A prescribed agent
  follows its plan through the flatness map (eqs. 8-11).  Divergence: the body z axis tilted
  beyond ``simulation.attitude_limit_deg`` from vertical (flipped), or ``|p|`` beyond the bound.

Every vehicle's state starts with position (m) at columns 0:3 and velocity (m/s) at 3:6, and its
parameter row with mass (kg) and g (m/s^2): the contract the position laws rely on.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import field_validator

from .._jit import njit, njit_inline
from .._vmath import select
from ..components import Component, LaneLaw, StateBlock, register
from ..config import FiniteFloat, NonNegFloat, PositiveFloat, Strict
from ..control.flatness import F_C, F_M, F_OMEGA, F_R, YAW_EXACT, YAW_MELLINGER, flat_agent_t
from ..rotations import orthonormalize9_t
from ..signals import (
    ACT_FORCE,
    ACT_THRUST,
    ACT_TORQUE,
    PLAN_ACC,
    PLAN_JERK,
    PLAN_POS,
    PLAN_SNAP,
    PLAN_VEL,
    PLAN_WIND,
    PLAN_YAW,
    PLAN_YAW_TRIG,
)
from ..sim.status import DIVERGED_ATTITUDE, DIVERGED_BOUND, RUNNING
from . import euler_drag as E
from . import rigid_body as B
from .motors import RotorParams
from .profiles import PROFILE_NAMES

__all__ = ["EulerDragVehicle", "RigidBodyVehicle", "euler_drag_params", "rigid_body_params", "inertia_matrix"]

# columns of the per-run limits row every check reads
L_ATTITUDE = 0   # rad
L_POSITION = 1   # m
N_LIMITS = 2


class EulerDragVehicle(Strict):
    """Euler-angle quadrotor with drag, paper 000 eqs. (3)-(4) (its Sec. 5 values)."""

    model: Literal["euler-drag"] = "euler-drag"
    mass: PositiveFloat = 2.0                                    # kg
    g: PositiveFloat = 9.8                                       # m/s^2
    inertia: tuple[PositiveFloat, PositiveFloat, PositiveFloat] = (1.25, 1.25, 2.5)  # kg m^2
    drag_translational: tuple[NonNegFloat, NonNegFloat, NonNegFloat] = (0.01, 0.01, 0.01)  # K1..K3, N s/m
    drag_rotational: tuple[NonNegFloat, NonNegFloat, NonNegFloat] = (0.012, 0.012, 0.012)  # K4..K6, N s/rad
    arm_length: PositiveFloat = 0.2                              # l, m
    yaw_torque_coefficient: PositiveFloat = 1.0                  # c


class RigidBodyVehicle(Strict):
    """Rigid body on SO(3), paper 002 eq. (3) (its Sec. 5 values; J from the so3 simulator)."""

    model: Literal["rigid-body"] = "rigid-body"
    mass: PositiveFloat = 0.98                                  # kg
    g: PositiveFloat = 9.81                                     # m/s^2
    inertia: list[FiniteFloat] | list[list[FiniteFloat]] = [2.64e-3, 2.64e-3, 4.96e-3]  # diag or 3x3, kg m^2
    arm_length: PositiveFloat = 0.2                             # d, m
    drag: bool = False
    # parasitic drag c_Dx, c_Dy, c_Dz along the body axes, N / (m/s)^2 (RotorPy's multirotor model): the force
    # R (-|u| diag(c_D) R^T u) on the air-relative velocity u = v - wind (docs/robustness.md)
    parasitic_drag: tuple[NonNegFloat, NonNegFloat, NonNegFloat] = (0.0, 0.0, 0.0)
    floor: bool = False
    profile: str | None = None        # the named parameter set the fields started from (vehicles/profiles.py)

    @field_validator("profile")
    @classmethod
    def _profile(cls, v):
        if v is not None and v not in PROFILE_NAMES:
            raise ValueError(f"unknown vehicle profile {v!r}; known: {', '.join(PROFILE_NAMES)}")
        return v

    @field_validator("inertia")
    @classmethod
    def _inertia(cls, v):
        j = np.asarray(v, float)
        if j.shape == (3,):
            j = np.diag(j)
        if j.shape != (3, 3):
            raise ValueError("must be 3 diagonal entries or a 3x3 matrix")
        if not np.allclose(j, j.T) or np.linalg.eigvalsh((j + j.T) / 2)[0] <= 0:
            raise ValueError("must be symmetric positive definite (all principal moments > 0)")
        return v


def inertia_matrix(v: RigidBodyVehicle) -> np.ndarray:
    """The 3x3 inertia (kg m^2) of a rigid-body block."""
    j = np.asarray(v.inertia, float)
    return np.diag(j) if j.shape == (3,) else j


def euler_drag_params(v: EulerDragVehicle) -> E.EulerDragParams:
    return E.EulerDragParams(mass=v.mass, g=v.g, inertia=tuple(v.inertia),
                             drag_translational=tuple(v.drag_translational),
                             drag_rotational=tuple(v.drag_rotational), arm_length=v.arm_length,
                             yaw_torque_coefficient=v.yaw_torque_coefficient)


def rigid_body_params(s) -> B.RigidBodyParams:
    """:class:`RigidBodyParams` of a scenario with a rigid-body vehicle (its actuation's rotor block)."""
    v = s.vehicle
    a = s.actuation
    motors = a.model == "rotors"
    rotor = RotorParams(kF=a.kF, kM=a.kM, arm_length=v.arm_length, time_constant=a.motor_time_constant,
                        rpm_min=a.rpm_min, rpm_max=a.rpm_max) if motors else RotorParams(arm_length=v.arm_length)
    att = s.attitude_law
    yaw = YAW_MELLINGER if getattr(att, "yaw_rate_mode", "exact") == "mellinger" else YAW_EXACT
    return B.RigidBodyParams(mass=v.mass, g=v.g, inertia=tuple(map(tuple, inertia_matrix(v))), drag=v.drag,
                             floor=v.floor, motors=motors, rotor=rotor, yaw_mode=yaw,
                             parasitic_drag=tuple(v.parasitic_drag))


# --------------------------------------------------------------------------- euler-drag
@njit
def euler_lane(i, t, x, dx, sg, par, s0, indptr, indices, weights, vp, wk):
    """Eqs. (3)-(4) under ``actuator.thrust`` (N) and ``actuator.torque`` (eq. (4) units): :func:`euler_lane_t`."""
    si = sg[i]
    d = euler_lane_t(x[i], si[ACT_THRUST], si[ACT_TORQUE:ACT_TORQUE + 3], si[PLAN_WIND:PLAN_WIND + 3], par)
    for k in range(12):
        dx[i, k] = d[k]


@njit_inline
def euler_lane_t(x, ft, tq, wind, ep):
    """Eqs. (3)-(4) of one vehicle in the wind ``plan.wind`` (lane form):
    :func:`quadswarm.vehicles.euler_drag.derivative_air_t`."""
    return E.derivative_air_t(x, ft, tq, wind, ep)


@njit_inline
def euler_measure_t(x, e):
    """The measured state (lane form, :mod:`quadswarm.sensors`): position, velocity and Euler angles plus the
    errors ``e`` (9), the angular rates true."""
    return (x[0] + e[0], x[1] + e[1], x[2] + e[2], x[3] + e[3], x[4] + e[4], x[5] + e[5],
            x[6] + e[6], x[7] + e[7], x[8] + e[8], x[9], x[10], x[11])


@njit_inline
def euler_check_t(x, ep, lim):
    """Run status (lane form): ``DIVERGED_ATTITUDE`` when ``|phi|`` or ``|theta|`` exceeds ``lim[L_ATTITUDE]``,
    ``DIVERGED_BOUND`` when ``|p|`` exceeds ``lim[L_POSITION]``, else ``RUNNING`` (as a float)."""
    a = lim[L_ATTITUDE]
    tilted = (abs(x[6]) > a) | (abs(x[7]) > a)
    far = math.sqrt(x[0] ** 2 + x[1] ** 2 + x[2] ** 2) > lim[L_POSITION]
    return select(tilted, float(DIVERGED_ATTITUDE), select(far, float(DIVERGED_BOUND), float(RUNNING)))


@njit_inline
def euler_prescribe_t(x, pos, vel):
    """A prescribed agent's state (lane form): position and velocity its plan, attitude and rates as they are."""
    return (pos[0], pos[1], pos[2], vel[0], vel[1], vel[2], x[6], x[7], x[8], x[9], x[10], x[11])


@njit
def euler_prescribe(i, t, x, sg, par, s0, vp, wk):
    """A prescribed agent's position and velocity are its plan (its attitude is left as it is):
    :func:`euler_prescribe_t`."""
    y = euler_prescribe_t(x[i], sg[i, PLAN_POS:PLAN_POS + 3], sg[i, PLAN_VEL:PLAN_VEL + 3])
    for k in range(12):
        x[i, k] = y[k]


@njit
def euler_check(i, x, par, lim):
    """:func:`euler_check_t` of agent ``i``, as an int status code."""
    return int(euler_check_t(x[i], par, lim))


@njit
def no_post(i, x, par):
    """No algebraic constraint."""
    return


# --------------------------------------------------------------------------- rigid-body
@njit
def rigid_lane(i, t, x, dx, sg, par, s0, indptr, indices, weights, vp, wk):
    """Eq. (3) under the body wrench ``actuator.thrust`` (N), ``actuator.torque`` (N m)."""
    si = sg[i]
    B.body_derivative(x[i], si[ACT_THRUST], si[ACT_TORQUE], si[ACT_TORQUE + 1], si[ACT_TORQUE + 2], par[B.B_ARM], par,
                      dx[i], (si[PLAN_WIND], si[PLAN_WIND + 1], si[PLAN_WIND + 2]),
                      (si[ACT_FORCE], si[ACT_FORCE + 1], si[ACT_FORCE + 2]))


@njit_inline
def rigid_lane_t(x, ft, tq, fb, wind, bp):
    """Eq. (3) of one vehicle under the body wrench, the rotors' drag ``actuator.force`` and in the wind
    ``plan.wind`` (lane form): the 18 derivatives of p, v, R, omega
    (:func:`quadswarm.vehicles.rigid_body.body_derivative_aero_t`)."""
    return B.body_derivative_aero_t(x, ft, tq[0], tq[1], tq[2], fb, wind, bp[B.B_ARM], bp)


@njit_inline
def rigid_post_t(x, bp):
    """After a step (lane form): ``R`` projected onto SO(3) (:func:`quadswarm.rotations.orthonormalize9_t`) and,
    with the floor option, ``z = v_z = 0`` where the vehicle is below z = 0 and descending; the new 18 columns."""
    r = orthonormalize9_t(x[6:15])    # R (literal slice: static on a tuple)
    below = (bp[B.B_FLOOR] != 0.0) & (x[2] < 0.0) & (x[5] < 0.0)
    return (x[0], x[1], select(below, 0.0, x[2]), x[3], x[4], select(below, 0.0, x[5]),
            r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8], x[15], x[16], x[17])


@njit_inline
def rigid_measure_t(x, e):
    """The measured state (lane form, :mod:`quadswarm.sensors`): position and velocity plus the errors
    ``e[0:6]``, the body frame rotated by the small angle ``d = e[6:9]`` to first order, ``R (I + [d]x)``
    (zero errors give R bit for bit), the angular velocity true."""
    d0, d1, d2 = e[6], e[7], e[8]
    r = x[6:15]
    return (x[0] + e[0], x[1] + e[1], x[2] + e[2], x[3] + e[3], x[4] + e[4], x[5] + e[5],
            r[0] + (r[1] * d2 - r[2] * d1), r[1] + (r[2] * d0 - r[0] * d2), r[2] + (r[0] * d1 - r[1] * d0),
            r[3] + (r[4] * d2 - r[5] * d1), r[4] + (r[5] * d0 - r[3] * d2), r[5] + (r[3] * d1 - r[4] * d0),
            r[6] + (r[7] * d2 - r[8] * d1), r[7] + (r[8] * d0 - r[6] * d2), r[8] + (r[6] * d1 - r[7] * d0),
            x[15], x[16], x[17])


@njit_inline
def rigid_check_t(x, bp, lim):
    """Run status (lane form): ``DIVERGED_ATTITUDE`` when the body z axis tilts beyond ``lim[L_ATTITUDE]``
    from vertical (``R_33 < cos(limit)``: the vehicle has flipped), ``DIVERGED_BOUND`` when ``|p|`` exceeds
    ``lim[L_POSITION]``, else ``RUNNING`` (as a float)."""
    flipped = x[14] < math.cos(lim[L_ATTITUDE])
    far = math.sqrt(x[0] ** 2 + x[1] ** 2 + x[2] ** 2) > lim[L_POSITION]
    return select(flipped, float(DIVERGED_ATTITUDE), select(far, float(DIVERGED_BOUND), float(RUNNING)))


@njit
def rigid_post(i, x, par):
    """Re-orthonormalise R; the floor option (:func:`rigid_post_t`)."""
    xi = x[i]
    y = rigid_post_t(xi, par)
    for k in range(18):
        xi[k] = y[k]


@njit
def rigid_check(i, x, par, lim):
    """:func:`rigid_check_t` of agent ``i``, as an int status code."""
    return int(rigid_check_t(x[i], par, lim))


@njit_inline
def rigid_prescribe_t(pos, vel, acc, jerk, snap, yaw, trig, par):
    """Flatness map (eqs. 8-11) of the plan (lane form): the state p, v, R, omega (18) of a prescribed agent, then
    its flat wrench ``m c`` (N) and ``M`` (3, N m) -- the signals ``actuator.thrust/torque`` that the actuator's
    prescribe law reads.  ``yaw`` is ``plan.yaw`` (psi and its two derivatives), ``trig`` its cosine and sine."""
    jm = (par[B.B_J], par[B.B_J + 1], par[B.B_J + 2], par[B.B_J + 3], par[B.B_J + 4], par[B.B_J + 5],
          par[B.B_J + 6], par[B.B_J + 7], par[B.B_J + 8])
    f = flat_agent_t(acc, jerk, snap, trig[0], trig[1], yaw[1], yaw[2], par[B.B_G], jm, int(par[B.B_YAW_MODE]))
    r, w, fm = 1 + F_R, 1 + F_OMEGA, 1 + F_M           # f[0] is the Assumption-4 flag
    return (pos[0], pos[1], pos[2], vel[0], vel[1], vel[2],
            f[r], f[r + 1], f[r + 2], f[r + 3], f[r + 4], f[r + 5], f[r + 6], f[r + 7], f[r + 8],
            f[w], f[w + 1], f[w + 2], par[B.B_MASS] * f[1 + F_C], f[fm], f[fm + 1], f[fm + 2])


@njit
def rigid_prescribe(i, t, x, sg, par, s0, vp, wk):
    """Flatness map (eqs. 8-11) of the plan: p, v, R, omega of agent ``i``, and its flat wrench
    ``(m c, M)`` into ``actuator.thrust/torque`` (for the actuator's prescribe hook): :func:`rigid_prescribe_t`."""
    si = sg[i]
    y = rigid_prescribe_t(si[PLAN_POS:PLAN_POS + 3], si[PLAN_VEL:PLAN_VEL + 3], si[PLAN_ACC:PLAN_ACC + 3],
                          si[PLAN_JERK:PLAN_JERK + 3], si[PLAN_SNAP:PLAN_SNAP + 3], si[PLAN_YAW:PLAN_YAW + 3],
                          si[PLAN_YAW_TRIG:PLAN_YAW_TRIG + 2], par)
    for k in range(18):
        x[i, k] = y[k]
    si[ACT_THRUST] = y[18]
    for k in range(3):
        si[ACT_TORQUE + k] = y[19 + k]


def _rigid_init(cfg, ctx, x0: np.ndarray) -> None:
    """Level attitude with the heading of the yaw reference."""
    yaw = ctx.scenario.formation.yaw
    c, s = math.cos(yaw), math.sin(yaw)
    x0[:, 6:15] = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]).ravel()


register(Component(
    stage="vehicle", name="euler-drag", config=EulerDragVehicle, row=lambda cfg, ctx: euler_drag_params(cfg).row(),
    fn=euler_lane, reads=("actuator.thrust", "actuator.torque", "plan.wind"),
    state=(StateBlock("position", 3, "m"), StateBlock("velocity", 3, "m/s"), StateBlock("attitude", 3, "rad"),
           StateBlock("attitude_rate", 3, "rad/s")),
    provides=("euler", "euler-torque"), equations="paper 000 eqs. (3)-(4)", prescribe=euler_prescribe,
    post=no_post, check=euler_check,
    lane=LaneLaw(fn=euler_lane_t, inputs=("x", "actuator.thrust", "actuator.torque", "plan.wind", "par"),
                 outputs=("dstate",), check=euler_check_t, measure=euler_measure_t, prescribe=euler_prescribe_t,
                 prescribe_inputs=("state", "plan.position", "plan.velocity"), prescribe_outputs=("state",)),
    axis_labels={"attitude": ("roll phi", "pitch theta", "yaw psi"),
                 "attitude_rate": ("phi_dot", "theta_dot", "psi_dot")}))

register(Component(
    stage="vehicle", name="rigid-body", config=RigidBodyVehicle,
    row=lambda cfg, ctx: rigid_body_params(ctx.scenario).row(), fn=rigid_lane,
    reads=("actuator.thrust", "actuator.torque", "actuator.force", "plan.wind"),
    state=(StateBlock("position", 3, "m"), StateBlock("velocity", 3, "m/s"),
           StateBlock("rotation", 9, "1 (body to world)"), StateBlock("angular_velocity", 3, "rad/s")),
    provides=("rotation", "wrench"), equations="paper 002 eq. (3)", init=_rigid_init, prescribe=rigid_prescribe,
    post=rigid_post, check=rigid_check,
    lane=LaneLaw(fn=rigid_lane_t, inputs=("x", "actuator.thrust", "actuator.torque", "actuator.force", "plan.wind",
                                          "par"),
                 outputs=("dstate",), post=rigid_post_t, check=rigid_check_t, measure=rigid_measure_t,
                 prescribe=rigid_prescribe_t,
                 prescribe_inputs=("plan.position", "plan.velocity", "plan.acceleration", "plan.jerk", "plan.snap",
                                   "plan.yaw", "plan.yaw_trig", "par"),
                 prescribe_outputs=("state", "actuator.thrust", "actuator.torque"))))
