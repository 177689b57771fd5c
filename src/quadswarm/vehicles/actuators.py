"""Actuate-stage components: commanded thrust and torque -> the wrench acting on the body.

* ``ideal`` -- the command is applied as it is (``actuator.thrust/torque = command.*``, no other force).
* ``rotors`` -- the rotor chain of paper 002 (:mod:`quadswarm.vehicles.motors`): "+" mixer, squared
  speeds clipped at 0, speeds clamped to ``[rpm_min, rpm_max]``, first-order motor lag
  ``w_dot = (w_cmd - w) / tau`` (state: the four rotor speeds, rpm), and the wrench from the
  actual speeds.  Needs a vehicle whose input is a body wrench in N, N m (the rigid body).
  Optional rotor aerodynamics (``rotor_drag``: H-force, induced inflow, translational lift, flapping, as
  RotorPy's multirotor; :mod:`quadswarm.vehicles.motors`) and rotor faults (``faults.rotors``).
* ``none`` -- no actuators (:mod:`quadswarm.empty_stage`), for a vehicle that takes no wrench: the point mass
  (:mod:`quadswarm.vehicles.point_mass`).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import model_validator

from .._jit import njit, njit_inline
from .._vmath import select
from ..components import Component, LaneLaw, StateBlock, register
from ..config import NonNegFloat, PositiveFloat, Strict
from ..empty_stage import empty_lane, empty_t
from ..signals import ACT_FORCE, ACT_ROTOR_RAW, ACT_THRUST, ACT_TORQUE, CMD_THRUST, CMD_TORQUE, PLAN_WIND
from .motors import (
    DRIVEN,
    HOLD,
    M_TAU,
    NO_FAULT,
    RotorParams,
    command_speed,
    hover_rpm,
    mixer_squared,
    rotor_aero,
    rotor_wrench_faulty,
)

__all__ = ["IdealActuation", "NoActuation", "RotorActuation", "RotorDrag", "rotor_params"]


class RotorDrag(Strict):
    """Rotor aerodynamics of RotorPy's multirotor model, coefficients per rpm (RotorPy's per rad/s x 2 pi / 60).

    ``k_d`` rotor drag (H-force) and ``k_z`` induced inflow, N / (rpm m/s); ``k_h`` translational lift,
    N / (m/s)^2; ``k_flap`` flapping moment, N m / (rpm m/s) (:mod:`quadswarm.vehicles.motors`)."""

    k_d: NonNegFloat = 0.0
    k_z: NonNegFloat = 0.0
    k_h: NonNegFloat = 0.0
    k_flap: NonNegFloat = 0.0


class IdealActuation(Strict):
    """The commanded thrust and torque act on the body directly."""

    model: Literal["ideal"] = "ideal"


class NoActuation(Strict):
    """No actuators (a vehicle that takes no wrench, e.g. the point mass: ``quadswarm.vehicles.point_mass``)."""

    model: Literal["none"] = "none"


class RotorActuation(Strict):
    """Rotor chain (paper 002 Sec. 5 values): constants, motor lag and speed limits."""

    model: Literal["rotors"] = "rotors"
    kF: PositiveFloat = 8.98e-9                 # N / rpm^2
    kM: PositiveFloat = 2.5e-9                  # N m / rpm^2
    motor_time_constant: PositiveFloat = 0.033  # s
    rpm_min: NonNegFloat = 1200.0
    rpm_max: PositiveFloat = 35000.0
    rotor_drag: RotorDrag = RotorDrag()         # off (all 0) by default

    @model_validator(mode="after")
    def _rpm(self) -> RotorActuation:
        if self.rpm_min >= self.rpm_max:
            raise ValueError("rpm_min must be < rpm_max")
        return self


def rotor_params(a: RotorActuation, arm_length: float) -> RotorParams:
    """The :class:`RotorParams` of a rotor block on a vehicle with arm length ``arm_length`` (m)."""
    d = a.rotor_drag
    return RotorParams(kF=a.kF, kM=a.kM, arm_length=arm_length, time_constant=a.motor_time_constant,
                       rpm_min=a.rpm_min, rpm_max=a.rpm_max, k_d=d.k_d, k_z=d.k_z, k_h=d.k_h, k_flap=d.k_flap)


@njit_inline
def ideal_t(thrust, tq):
    """``actuator.thrust/torque = command.thrust/torque``, no other force (``actuator.force = 0``; lane form)."""
    return thrust, tq[0], tq[1], tq[2], 0.0, 0.0, 0.0


@njit
def ideal_lane(i, t, x, dx, sg, par, s0, indptr, indices, weights, vp, wk):
    """:func:`ideal_t` of agent ``i``."""
    si = sg[i]
    a = ideal_t(si[CMD_THRUST], si[CMD_TORQUE:CMD_TORQUE + 3])
    si[ACT_THRUST] = a[0]
    for k in range(3):
        si[ACT_TORQUE + k] = a[1 + k]
        si[ACT_FORCE + k] = a[4 + k]


@njit_inline
def rotors_t(w, x, thrust, tq, wind, fault, par):
    """Mixer -> clamped speed commands -> motor lag; the wrench from the actual rotor speeds (lane form).

    ``w (4)`` rotor speeds (rpm), ``x`` the lane's state (the rigid body's first: v at 3:6, R at 6:15,
    omega at 15:18), ``thrust`` (N), ``tq (3)`` (N m), ``wind (3)`` (m/s), ``fault (12)`` the rotor faults
    (:data:`quadswarm.vehicles.motors.NO_FAULT`: none), ``par`` the rotor row.  Returns the 4 speed
    derivatives (rpm/s), the thrust (N) along z_B, torque (3, N m) and rotor drag force (3, N, body axes)
    of the actual speeds and the 4 unclamped speed commands (rpm).  A rotor in mode ``HOLD`` keeps its
    speed, one ``DRIVEN`` goes to ``fault[8 + k]`` rpm through the lag; the thrust and torque of rotor
    ``k`` are scaled by ``fault[k]``.  No fault and zero aerodynamic coefficients give the bits of the
    plain chain.
    """
    q0, q1, q2, q3 = mixer_squared(thrust, tq[0], tq[1], tq[2], par)
    w0, r0 = command_speed(q0, par)
    w1, r1 = command_speed(q1, par)
    w2, r2 = command_speed(q2, par)
    w3, r3 = command_speed(q3, par)
    itau = 1.0 / par[M_TAU]       # parameter only: hoisted out of a lane loop
    g0 = select(fault[4] == DRIVEN, fault[8], w0)
    g1 = select(fault[5] == DRIVEN, fault[9], w1)
    g2 = select(fault[6] == DRIVEN, fault[10], w2)
    g3 = select(fault[7] == DRIVEN, fault[11], w3)
    ft, tx, ty, tz = rotor_wrench_faulty(w[0], w[1], w[2], w[3], fault, par)
    # the air velocity in body axes, u_B = R^T (v - wind)
    ux, uy, uz = x[3] - wind[0], x[4] - wind[1], x[5] - wind[2]
    ub = (x[6] * ux + x[9] * uy + x[12] * uz, x[7] * ux + x[10] * uy + x[13] * uz,
          x[8] * ux + x[11] * uy + x[14] * uz)
    ae = rotor_aero(w[0], w[1], w[2], w[3], ub, (x[15], x[16], x[17]), par)
    return (select(fault[4] == HOLD, 0.0, (g0 - w[0]) * itau), select(fault[5] == HOLD, 0.0, (g1 - w[1]) * itau),
            select(fault[6] == HOLD, 0.0, (g2 - w[2]) * itau), select(fault[7] == HOLD, 0.0, (g3 - w[3]) * itau),
            ft + ae[0], tx + ae[1], ty + ae[2], tz + ae[3], ae[4], ae[5], ae[6], r0, r1, r2, r3)


@njit
def rotors_lane(i, t, x, dx, sg, par, s0, indptr, indices, weights, vp, wk):
    """:func:`rotors_t` of agent ``i`` (its rotor speeds at state columns ``s0:s0+4``; no rotor faults)."""
    si = sg[i]
    dxi = dx[i]
    a = rotors_t(x[i, s0:s0 + 4], x[i], si[CMD_THRUST], si[CMD_TORQUE:CMD_TORQUE + 3], si[PLAN_WIND:PLAN_WIND + 3],
                 NO_FAULT, par)
    for k in range(4):
        dxi[s0 + k] = a[k]
        si[ACT_ROTOR_RAW + k] = a[11 + k]
    si[ACT_THRUST] = a[4]
    for k in range(3):
        si[ACT_TORQUE + k] = a[5 + k]
        si[ACT_FORCE + k] = a[8 + k]


@njit_inline
def rotors_prescribe_t(thrust, torque, par):
    """A prescribed agent's rotor speeds (lane form): the commanded speeds of the mixer for its flat wrench."""
    q = mixer_squared(thrust, torque[0], torque[1], torque[2], par)
    return (command_speed(q[0], par)[0], command_speed(q[1], par)[0], command_speed(q[2], par)[0],
            command_speed(q[3], par)[0])


@njit
def rotors_prescribe(i, t, x, sg, par, s0, vp, wk):
    """A prescribed agent's rotors turn at the mixer speeds of its flat wrench (``actuator.thrust/torque``):
    :func:`rotors_prescribe_t`."""
    si = sg[i]
    y = rotors_prescribe_t(si[ACT_THRUST], si[ACT_TORQUE:ACT_TORQUE + 3], par)
    for k in range(4):
        x[i, s0 + k] = y[k]


def _rotor_row(cfg: RotorActuation, ctx) -> np.ndarray:
    return rotor_params(cfg, ctx.scenario.vehicle.arm_length).row()


def _rotor_init(cfg: RotorActuation, ctx, x0: np.ndarray) -> None:
    """Rotors start at hover speed ``sqrt(m g / (4 kF))``."""
    s0 = ctx.offsets["actuate"]
    v = ctx.scenario.vehicle
    x0[:, s0:s0 + 4] = hover_rpm(v.mass, v.g, rotor_params(cfg, v.arm_length))


register(Component(
    stage="actuate", name="ideal", config=IdealActuation, row=lambda cfg, ctx: np.zeros(1), fn=ideal_lane,
    reads=("command.thrust", "command.torque"), writes=("actuator.thrust", "actuator.torque", "actuator.force"),
    equations="ideal actuation",
    lane=LaneLaw(fn=ideal_t, inputs=("command.thrust", "command.torque"),
                 outputs=("actuator.thrust", "actuator.torque", "actuator.force"))))

register(Component(
    stage="actuate", name="none", config=NoActuation, row=lambda cfg, ctx: np.zeros(1), fn=empty_lane,
    equations="no actuators (point mass)", lane=LaneLaw(fn=empty_t, inputs=(), outputs=())))

register(Component(
    stage="actuate", name="rotors", config=RotorActuation, row=_rotor_row, fn=rotors_lane,
    reads=("command.thrust", "command.torque", "plan.wind"),
    writes=("actuator.thrust", "actuator.torque", "actuator.force", "actuator.rotor_raw"),
    state=(StateBlock("rotor_speed", 4, "rpm", "rotor speeds"),), channels={"rotor_command_raw": "actuator.rotor_raw"},
    requires=("wrench", "rotation"), equations="paper 002 Sec. 5 rotor chain (mixer, motor lag, rpm limits)",
    init=_rotor_init, prescribe=rotors_prescribe,
    lane=LaneLaw(fn=rotors_t, inputs=("state", "x", "command.thrust", "command.torque", "plan.wind", "fault", "par"),
                 outputs=("dstate", "actuator.thrust", "actuator.torque", "actuator.force", "actuator.rotor_raw"),
                 prescribe=rotors_prescribe_t, prescribe_inputs=("actuator.thrust", "actuator.torque", "par"),
                 prescribe_outputs=("state",))))
