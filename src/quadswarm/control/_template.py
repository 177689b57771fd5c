"""Template: a position-stage component (a position law).  Copy this file to add your own.

This example is the single-agent tracking law with a bounded correction: the commanded
acceleration's feedback part is clipped to ``a_max`` (m/s^2) in norm, a common safeguard::

    u = -kp (p - p_ref) - kv (v - v_ref),   u <- u min(1, a_max / |u|)
    A = u + a_ref + g e3

A position law reads the agent's state (position at columns 0:3, velocity at 3:6, every
vehicle's contract) and the ``reference.*`` signals, and writes ``command.thrust_vector`` (the
desired mass-normalised thrust vector ``A``, m/s^2, what every attitude law consumes) and
``command.acceleration`` (``A - g e3``).  ``leader_fn`` is what a tracked leader runs (here the
same law).  Register it, then ``position_law: {law: saturated-tracking, ...}`` in a scenario.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from quadswarm import Component, njit, register
from quadswarm.config import PositiveFloat, Strict
from quadswarm.signals import CMD_A, CMD_ACC, CMD_EP, CMD_EV, REF_ACC, REF_POS, REF_VEL

NAME = "saturated-tracking"


class SaturatedTracking(Strict):
    """Gains ``kp`` (1/s^2), ``kv`` (1/s) and the feedback bound ``a_max`` (m/s^2)."""

    law: Literal["saturated-tracking"] = "saturated-tracking"
    kp: PositiveFloat = 2.0
    kv: PositiveFloat = 1.8
    a_max: PositiveFloat = 5.0


def saturated_row(cfg: SaturatedTracking, ctx) -> np.ndarray:
    return np.array([cfg.kp, cfg.kv, cfg.a_max])


@njit
def saturated_tracking_lane(i, t, x, dx, sg, par, s0, indptr, indices, weights, vp, wk):
    """The bounded tracking law of agent ``i`` (this module's docstring)."""
    si = sg[i]
    n2 = 0.0
    for k in range(3):
        ep = x[i, k] - si[REF_POS + k]
        ev = x[i, 3 + k] - si[REF_VEL + k]
        si[CMD_EP + k] = ep
        si[CMD_EV + k] = ev
        u = -par[0] * ep - par[1] * ev
        si[CMD_ACC + k] = u
        n2 += u * u
    scale = min(1.0, par[2] / math.sqrt(n2)) if n2 > 0.0 else 1.0
    for k in range(3):
        si[CMD_ACC + k] = si[CMD_ACC + k] * scale + si[REF_ACC + k]
        si[CMD_A + k] = si[CMD_ACC + k] + (vp[1] if k == 2 else 0.0)


COMPONENT = register(Component(
    stage="position", name=NAME, config=SaturatedTracking, row=saturated_row, fn=saturated_tracking_lane,
    leader_fn=saturated_tracking_lane, reads=("reference.position", "reference.velocity", "reference.acceleration"),
    writes=("command.acceleration", "command.thrust_vector", "command.position_error", "command.velocity_error"),
    channels={"thrust_vector": "command.thrust_vector"},
    equations="bounded single-agent tracking (template; paper 002 eq. (18), leader branch, saturated)"),
    replace=True)
