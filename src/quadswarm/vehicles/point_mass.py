"""The point mass (double integrator): a vehicle that flies the commanded acceleration exactly.

State (6 columns): position ``p`` (m) and velocity ``v`` (m/s)::

    p' = v,  v' = u        (u = command.acceleration, m/s^2: the position law's ``A - g e3``)

The agent model of the consensus literature (paper 000's Theorems 1-2 are proved for it: the virtual layer
is a network of double integrators), and a vehicle for studies of the coordinating layer alone: with a
tracking position law (``se3-tracking``: ``u = a_ref - kp e_p - kv e_v``) it follows its virtual state, and
the virtual states evolve exactly as without vehicles (the layers are hierarchical).  It has no attitude and
no actuators: compose it with ``attitude_law: {law: none}`` and ``actuation: {model: none}``
(:mod:`quadswarm.control.attitude_laws`, :mod:`quadswarm.vehicles.actuators`).  No wind (it has no drag), no
rotor faults.  ``arm_length`` is only its radius for the collision metrics (two arm lengths apart).
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from .._jit import njit, njit_inline
from .._vmath import select
from ..components import Component, LaneLaw, StateBlock, register
from ..config import PositiveFloat, Strict
from ..signals import CMD_ACC, PLAN_POS, PLAN_VEL
from ..sim.status import DIVERGED_BOUND, RUNNING
from .models import L_POSITION, no_post

__all__ = ["PointMassVehicle"]


class PointMassVehicle(Strict):
    """A point mass that flies the commanded acceleration (a double integrator)."""

    model: Literal["point-mass"] = "point-mass"
    mass: PositiveFloat = 1.0                                   # kg (the position laws' thrust scale only)
    g: PositiveFloat = 9.81                                     # m/s^2
    arm_length: PositiveFloat = 0.2                             # m, its radius for the collision metrics


def _row(cfg: PointMassVehicle, ctx) -> np.ndarray:
    """``[mass (kg), g (m/s^2)]``: the two columns every vehicle row starts with."""
    return np.array([cfg.mass, cfg.g])


@njit_inline
def point_mass_t(x, u):
    """``(p', v') = (v, u)`` (lane form; ``x`` the state row, ``u`` the commanded acceleration, m/s^2)."""
    return x[3], x[4], x[5], u[0], u[1], u[2]


@njit
def point_mass_lane(i, t, x, dx, sg, par, s0, indptr, indices, weights, vp, wk):
    """:func:`point_mass_t` of agent ``i``."""
    si = sg[i]
    d = point_mass_t(x[i], si[CMD_ACC:CMD_ACC + 3])
    for k in range(6):
        dx[i, k] = d[k]


@njit_inline
def point_mass_measure_t(x, e):
    """The measured state (lane form, :mod:`quadswarm.sensors`): position and velocity plus their errors."""
    return x[0] + e[0], x[1] + e[1], x[2] + e[2], x[3] + e[3], x[4] + e[4], x[5] + e[5]


@njit_inline
def point_mass_check_t(x, par, lim):
    """Run status (lane form): ``DIVERGED_BOUND`` when ``|p|`` exceeds ``lim[L_POSITION]``, else ``RUNNING``."""
    far = math.sqrt(x[0] ** 2 + x[1] ** 2 + x[2] ** 2) > lim[L_POSITION]
    return select(far, float(DIVERGED_BOUND), float(RUNNING))


@njit
def point_mass_check(i, x, par, lim):
    """:func:`point_mass_check_t` of agent ``i``, as an int status code."""
    return int(point_mass_check_t(x[i], par, lim))


@njit_inline
def point_mass_prescribe_t(pos, vel):
    """A prescribed agent's state (lane form): its plan's position and velocity."""
    return pos[0], pos[1], pos[2], vel[0], vel[1], vel[2]


@njit
def point_mass_prescribe(i, t, x, sg, par, s0, vp, wk):
    """A prescribed agent flies its plan: :func:`point_mass_prescribe_t`."""
    y = point_mass_prescribe_t(sg[i, PLAN_POS:PLAN_POS + 3], sg[i, PLAN_VEL:PLAN_VEL + 3])
    for k in range(6):
        x[i, k] = y[k]


register(Component(
    stage="vehicle", name="point-mass", config=PointMassVehicle, row=_row, fn=point_mass_lane,
    reads=("command.acceleration",),
    state=(StateBlock("position", 3, "m"), StateBlock("velocity", 3, "m/s")),
    equations="double integrator p'' = u (the agent model of paper 000's Theorems 1-2)",
    prescribe=point_mass_prescribe, post=no_post, check=point_mass_check,
    lane=LaneLaw(fn=point_mass_t, inputs=("x", "command.acceleration"), outputs=("dstate",),
                 check=point_mass_check_t, measure=point_mass_measure_t, prescribe=point_mass_prescribe_t,
                 prescribe_inputs=("plan.position", "plan.velocity"), prescribe_outputs=("state",))))
