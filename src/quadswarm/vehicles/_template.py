"""Template: a vehicle-stage component (a vehicle model).  Copy this file to add your own.

This example is paper 002's rigid body (eq. 3) with an added *linear* aerodynamic drag
``-D v`` (N, ``D`` in N s/m per axis, world frame), as identified for small quadrotors::

    p' = v,  m v' = -m g e3 + f R e3 - D v,  R' = R hat(omega),  J omega' = M - omega x J omega

The contract every vehicle keeps: its state starts with position (m, columns 0:3) and velocity
(m/s, 3:6); its parameter row starts with mass (kg) and g (m/s^2); ``provides`` names what the
laws may rely on (``"rotation"``: R row-major at 6:15 and body rates at 15:18; ``"wrench"``: the
input is ``actuator.thrust`` (N), ``actuator.torque`` (N m) and ``actuator.force`` (N, body axes: the
rotors' drag besides the thrust, zero unless ``actuation.rotor_drag`` is set); the wind is
``plan.wind``).  ``post`` keeps algebraic constraints after a step and ``check`` returns a run status
code.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from quadswarm import Component, StateBlock, njit, register
from quadswarm.config import NonNegFloat
from quadswarm.signals import ACT_FORCE, ACT_THRUST, ACT_TORQUE, PLAN_WIND
from quadswarm.vehicles import rigid_body as B
from quadswarm.vehicles.models import RigidBodyVehicle, rigid_body_params, rigid_check, rigid_post, rigid_prescribe

NAME = "rigid-body-linear-drag"
V_DRAG = B.N_BODY            # the drag coefficients follow the rigid body's own row


class RigidBodyLinearDrag(RigidBodyVehicle):
    """The rigid body plus a linear drag ``D = (Dx, Dy, Dz)`` (N s/m)."""

    model: Literal["rigid-body-linear-drag"] = "rigid-body-linear-drag"
    linear_drag: tuple[NonNegFloat, NonNegFloat, NonNegFloat] = (0.05, 0.05, 0.1)


def row(cfg: RigidBodyLinearDrag, ctx) -> np.ndarray:
    return np.concatenate([rigid_body_params(ctx.scenario).row(), np.asarray(cfg.linear_drag, float)])


@njit
def linear_drag_lane(i, t, x, dx, sg, par, s0, indptr, indices, weights, vp, wk):
    """Eq. (3) under the body wrench and the rotors' drag force, in the wind, plus the linear drag ``-D v / m``."""
    si = sg[i]
    B.body_derivative(x[i], si[ACT_THRUST], si[ACT_TORQUE], si[ACT_TORQUE + 1], si[ACT_TORQUE + 2], par[B.B_ARM], par,
                      dx[i], (si[PLAN_WIND], si[PLAN_WIND + 1], si[PLAN_WIND + 2]),
                      (si[ACT_FORCE], si[ACT_FORCE + 1], si[ACT_FORCE + 2]))
    m = par[B.B_MASS]
    for k in range(3):
        dx[i, 3 + k] -= par[V_DRAG + k] / m * x[i, 3 + k]


COMPONENT = register(Component(
    stage="vehicle", name=NAME, config=RigidBodyLinearDrag, row=row, fn=linear_drag_lane,
    reads=("actuator.thrust", "actuator.torque", "actuator.force", "plan.wind"),
    state=(StateBlock("position", 3, "m"), StateBlock("velocity", 3, "m/s"),
           StateBlock("rotation", 9, "1 (body to world)"), StateBlock("angular_velocity", 3, "rad/s")),
    provides=("rotation", "wrench"), equations="paper 002 eq. (3) with linear drag (template)",
    init=lambda cfg, ctx, x0: x0.__setitem__((slice(None), slice(6, 15)), np.eye(3).ravel()),
    prescribe=rigid_prescribe, post=rigid_post, check=rigid_check), replace=True)
