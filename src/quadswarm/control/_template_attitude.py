"""Template: an attitude-stage component (an attitude law).  Copy this file to add your own.

This example is the geometric attitude law without the flatness feed-forward (``omega* = 0``,
``omega_dot* = 0``), i.e. eq. (17) of paper 002 with its last term dropped::

    R* from A and the yaw (x_C construction),  c = A . z_B,  f = m c
    M = -kR e_R - kw omega + omega x J omega

An attitude law reads ``command.thrust_vector`` (``A``, m/s^2) and the agent's attitude state, and
writes ``command.thrust`` (N) and ``command.torque`` (N m) for the actuate stage.  This one needs
a vehicle whose state holds R (row-major at columns 6:15) and body rates (15:18) and whose
input is a body wrench: ``requires=("rotation", "wrench")``.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from quadswarm import Component, njit, register
from quadswarm.config import PositiveFloat, Strict
from quadswarm.control.geometric import attitude_errors, desired_attitude, geometric_torque
from quadswarm.signals import ATT_ER, ATT_EW, ATT_PSI, CMD_A, CMD_C, CMD_THRUST, CMD_TORQUE, PLAN_YAW, REF_ACC

NAME = "se3-no-feedforward"


class Se3NoFeedforward(Strict):
    """Gains ``kR`` (N m) and ``kw`` (N m s)."""

    law: Literal["se3-no-feedforward"] = "se3-no-feedforward"
    kR: PositiveFloat = 1.0
    kw: PositiveFloat = 0.07


def row(cfg: Se3NoFeedforward, ctx) -> np.ndarray:
    return np.array([cfg.kR, cfg.kw])


@njit
def se3_nff_lane(i, t, x, dx, sg, par, s0, indptr, indices, weights, vp, wk):
    """Eq. (17) without feed-forward for agent ``i`` (this module's docstring)."""
    si = sg[i]
    xi = x[i]
    rd = wk[0:9]
    err = wk[9:22]
    zero = wk[22:25]
    zero[:] = 0.0
    g = vp[1]
    psi = si[PLAN_YAW]
    desired_attitude(si[CMD_A], si[CMD_A + 1], si[CMD_A + 2], math.cos(psi), math.sin(psi), si[REF_ACC],
                     si[REF_ACC + 1], si[REF_ACC + 2] + g, g, rd)
    r = xi[6:15]
    si[CMD_C] = si[CMD_A] * r[2] + si[CMD_A + 1] * r[5] + si[CMD_A + 2] * r[8]
    attitude_errors(r, rd, xi[15:18], zero, zero, err)
    for k in range(3):
        si[ATT_ER + k] = err[k]
        si[ATT_EW + k] = err[3 + k]
    si[ATT_PSI] = err[6]
    si[CMD_TORQUE], si[CMD_TORQUE + 1], si[CMD_TORQUE + 2] = geometric_torque(err, xi[15:18], vp[2:11], par[0],
                                                                              par[1])
    si[CMD_THRUST] = vp[0] * si[CMD_C]


COMPONENT = register(Component(
    stage="attitude", name=NAME, config=Se3NoFeedforward, row=row, fn=se3_nff_lane,
    reads=("command.thrust_vector", "reference.acceleration", "plan.yaw"),
    writes=("command.thrust", "command.torque", "command.thrust_accel", "attitude.error", "attitude.rate_error",
            "attitude.psi"),
    channels={"thrust": "command.thrust", "torque": "command.torque", "attitude_error_psi": "attitude.psi"},
    requires=("rotation", "wrench"), equations="paper 002 eq. (17) without feed-forward (template)"), replace=True)
