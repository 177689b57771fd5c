"""Template: an actuate-stage component (an actuator model).  Copy this file to add your own.

This example lags the thrust by a first-order filter (a lumped motor time constant ``tau``, s)
and passes the torque through: ``f' = (f_cmd - f) / tau``.  State: the thrust acting (N).

An actuator reads ``command.thrust`` and ``command.torque`` and writes ``actuator.thrust`` and
``actuator.torque`` (what the vehicle integrates).  ``init`` sets its state at t = 0 (hover
thrust here) and ``prescribe`` for a prescribed agent (from the flat wrench its vehicle wrote).
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from quadswarm import Component, StateBlock, njit, register
from quadswarm.config import PositiveFloat, Strict
from quadswarm.signals import ACT_THRUST, ACT_TORQUE, CMD_THRUST, CMD_TORQUE

NAME = "thrust-lag"


class ThrustLag(Strict):
    """First-order thrust lag with time constant ``tau`` (s)."""

    model: Literal["thrust-lag"] = "thrust-lag"
    tau: PositiveFloat = 0.05


def row(cfg: ThrustLag, ctx) -> np.ndarray:
    return np.array([cfg.tau])


@njit
def thrust_lag_lane(i, t, x, dx, sg, par, s0, indptr, indices, weights, vp, wk):
    """``f' = (f_cmd - f) / tau``; the lagged thrust and the commanded torque act on the body."""
    si = sg[i]
    dx[i, s0] = (si[CMD_THRUST] - x[i, s0]) / par[0]
    si[ACT_THRUST] = x[i, s0]
    for k in range(3):
        si[ACT_TORQUE + k] = si[CMD_TORQUE + k]


@njit
def thrust_lag_prescribe(i, t, x, sg, par, s0, vp, wk):
    """A prescribed agent's thrust is its flat thrust."""
    x[i, s0] = sg[i, ACT_THRUST]


def init(cfg: ThrustLag, ctx, x0: np.ndarray) -> None:
    """Start at hover thrust ``m g``."""
    v = ctx.scenario.vehicle
    x0[:, ctx.offsets["actuate"]] = v.mass * v.g


COMPONENT = register(Component(
    stage="actuate", name=NAME, config=ThrustLag, row=row, fn=thrust_lag_lane,
    reads=("command.thrust", "command.torque"), writes=("actuator.thrust", "actuator.torque"),
    state=(StateBlock("thrust_acting", 1, "N", "lagged thrust"),), equations="first-order thrust lag (template)",
    init=init, prescribe=thrust_lag_prescribe), replace=True)
