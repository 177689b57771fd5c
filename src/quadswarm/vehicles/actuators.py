"""Actuate-stage components: commanded thrust and torque -> the wrench acting on the body.

* ``ideal`` -- the command is applied as it is (``actuator.* = command.*``).
* ``rotors`` -- the rotor chain of paper 002 (:mod:`quadswarm.vehicles.motors`): "+" mixer, squared
  speeds clipped at 0, speeds clamped to ``[rpm_min, rpm_max]``, first-order motor lag
  ``w_dot = (w_cmd - w) / tau`` (state: the four rotor speeds, rpm), and the wrench from the
  actual speeds.  Needs a vehicle whose input is a body wrench in N, N m (the rigid body).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import model_validator

from .._jit import njit, njit_inline
from ..components import Component, LaneLaw, StateBlock, register
from ..config import NonNegFloat, PositiveFloat, Strict
from ..signals import ACT_ROTOR_RAW, ACT_THRUST, ACT_TORQUE, CMD_THRUST, CMD_TORQUE
from .motors import M_TAU, RotorParams, command_speed, hover_rpm, mixer_squared, rotor_wrench

__all__ = ["IdealActuation", "RotorActuation", "rotor_params"]


class IdealActuation(Strict):
    """The commanded thrust and torque act on the body directly."""

    model: Literal["ideal"] = "ideal"


class RotorActuation(Strict):
    """Rotor chain (paper 002 Sec. 5 values): constants, motor lag and speed limits."""

    model: Literal["rotors"] = "rotors"
    kF: PositiveFloat = 8.98e-9                 # N / rpm^2
    kM: PositiveFloat = 2.5e-9                  # N m / rpm^2
    motor_time_constant: PositiveFloat = 0.033  # s
    rpm_min: NonNegFloat = 1200.0
    rpm_max: PositiveFloat = 35000.0

    @model_validator(mode="after")
    def _rpm(self) -> RotorActuation:
        if self.rpm_min >= self.rpm_max:
            raise ValueError("rpm_min must be < rpm_max")
        return self


def rotor_params(a: RotorActuation, arm_length: float) -> RotorParams:
    """The :class:`RotorParams` of a rotor block on a vehicle with arm length ``arm_length`` (m)."""
    return RotorParams(kF=a.kF, kM=a.kM, arm_length=arm_length, time_constant=a.motor_time_constant,
                       rpm_min=a.rpm_min, rpm_max=a.rpm_max)


@njit_inline
def ideal_t(thrust, tq):
    """``actuator.thrust/torque = command.thrust/torque`` (lane form)."""
    return thrust, tq[0], tq[1], tq[2]


@njit
def ideal_lane(i, t, x, dx, sg, par, s0, indptr, indices, weights, vp, wk):
    """:func:`ideal_t` of agent ``i``."""
    si = sg[i]
    a = ideal_t(si[CMD_THRUST], si[CMD_TORQUE:CMD_TORQUE + 3])
    si[ACT_THRUST] = a[0]
    for k in range(3):
        si[ACT_TORQUE + k] = a[1 + k]


@njit_inline
def rotors_t(w, thrust, tq, par):
    """Mixer -> clamped speed commands -> motor lag; the wrench from the actual rotor speeds (lane form).

    ``w (4)`` rotor speeds (rpm), ``thrust`` (N), ``tq (3)`` (N m), ``par`` the rotor row.  Returns the
    4 speed derivatives (rpm/s), the thrust (N) and torque (3, N m) of the actual speeds and the 4
    unclamped speed commands (rpm).
    """
    q0, q1, q2, q3 = mixer_squared(thrust, tq[0], tq[1], tq[2], par)
    w0, r0 = command_speed(q0, par)
    w1, r1 = command_speed(q1, par)
    w2, r2 = command_speed(q2, par)
    w3, r3 = command_speed(q3, par)
    tau = par[M_TAU]
    ft, tx, ty, tz = rotor_wrench(w[0], w[1], w[2], w[3], par)
    return ((w0 - w[0]) / tau, (w1 - w[1]) / tau, (w2 - w[2]) / tau, (w3 - w[3]) / tau, ft, tx, ty, tz,
            r0, r1, r2, r3)


@njit
def rotors_lane(i, t, x, dx, sg, par, s0, indptr, indices, weights, vp, wk):
    """:func:`rotors_t` of agent ``i`` (its rotor speeds at state columns ``s0:s0+4``)."""
    si = sg[i]
    dxi = dx[i]
    a = rotors_t(x[i, s0:s0 + 4], si[CMD_THRUST], si[CMD_TORQUE:CMD_TORQUE + 3], par)
    for k in range(4):
        dxi[s0 + k] = a[k]
        si[ACT_ROTOR_RAW + k] = a[8 + k]
    si[ACT_THRUST] = a[4]
    for k in range(3):
        si[ACT_TORQUE + k] = a[5 + k]


@njit
def rotors_prescribe(i, t, x, sg, par, s0, vp, wk):
    """A prescribed agent's rotors turn at the mixer speeds of its flat wrench (``actuator.thrust/torque``)."""
    si = sg[i]
    q = mixer_squared(si[ACT_THRUST], si[ACT_TORQUE], si[ACT_TORQUE + 1], si[ACT_TORQUE + 2], par)
    for k in range(4):
        x[i, s0 + k] = command_speed(q[k], par)[0]


def _rotor_row(cfg: RotorActuation, ctx) -> np.ndarray:
    return rotor_params(cfg, ctx.scenario.vehicle.arm_length).row()


def _rotor_init(cfg: RotorActuation, ctx, x0: np.ndarray) -> None:
    """Rotors start at hover speed ``sqrt(m g / (4 kF))``."""
    s0 = ctx.offsets["actuate"]
    v = ctx.scenario.vehicle
    x0[:, s0:s0 + 4] = hover_rpm(v.mass, v.g, rotor_params(cfg, v.arm_length))


register(Component(
    stage="actuate", name="ideal", config=IdealActuation, row=lambda cfg, ctx: np.zeros(1), fn=ideal_lane,
    reads=("command.thrust", "command.torque"), writes=("actuator.thrust", "actuator.torque"),
    equations="ideal actuation",
    lane=LaneLaw(fn=ideal_t, inputs=("command.thrust", "command.torque"),
                 outputs=("actuator.thrust", "actuator.torque"))))

register(Component(
    stage="actuate", name="rotors", config=RotorActuation, row=_rotor_row, fn=rotors_lane,
    reads=("command.thrust", "command.torque"), writes=("actuator.thrust", "actuator.torque", "actuator.rotor_raw"),
    state=(StateBlock("rotor_speed", 4, "rpm", "rotor speeds"),), channels={"rotor_command_raw": "actuator.rotor_raw"},
    requires=("wrench",), equations="paper 002 Sec. 5 rotor chain (mixer, motor lag, rpm limits)",
    init=_rotor_init, prescribe=rotors_prescribe,
    lane=LaneLaw(fn=rotors_t, inputs=("state", "command.thrust", "command.torque", "par"),
                 outputs=("dstate", "actuator.thrust", "actuator.torque", "actuator.rotor_raw"))))
