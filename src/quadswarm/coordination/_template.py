"""Template: a coordinate-stage component (a consensus protocol).  Copy this file to add your own.

This example is a *saturated* linear consensus on virtual states (the cascade of paper 000's (8)
with ``tanh`` in place of ``sig^mu``): bounded corrections, linear near consensus::

    v_hat_i' = -k_v sum_j a_ij tanh(v_hat_i - v_hat_j)
    p_hat_i' =  v_hat_i - k_p sum_j a_ij tanh((p_hat_i - r_i) - (p_hat_j - r_j))

with ``j = 0`` the leader (``p_hat_0 = p0*``, ``v_hat_0 = p0*'``, ``r_0 = 0``).  Steps:

1. a parameter block: a :class:`~quadswarm.config.Strict` model whose discriminator field
   ``protocol`` is a ``Literal`` of the component's name (``coordination: {protocol: <name>, ...}``);
2. a row builder ``row(cfg, ctx) -> (P,) float``: the numbers the compiled function reads;
3. the lane function, compiled with :func:`quadswarm.njit`, signature of
   :mod:`quadswarm.components`: read the state ``x``, the neighbours through the CSR lists only,
   the plan signals; write ``dx`` of the component's own state and the ``reference.*`` signals;
4. :func:`quadswarm.register` with the contract: what it reads and writes, its state (record
   channel names and units), the equation it implements; ``init``/``prescribe`` set the virtual
   states at t = 0 and for a prescribed leader (reuse the consensus layer's).

``tests/contracts/test_components.py`` checks every registered component against the contract.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from quadswarm import Component, njit, register
from quadswarm.config import PositiveFloat, Strict
from quadswarm.coordination.components import VIRTUAL_STATE, consensus_prescribe, init_virtual_state
from quadswarm.signals import PLAN_OFF, PLAN_POS, PLAN_VEL, REF_ACC, REF_JERK, REF_POS, REF_SNAP, REF_VEL

NAME = "saturated-linear"


class SaturatedLinear(Strict):
    """Saturated linear consensus: gains ``k_v`` (1/s, velocity layer) and ``k_p`` (1/s, position layer)."""

    protocol: Literal["saturated-linear"] = "saturated-linear"
    k_v: PositiveFloat = 3.6
    k_p: PositiveFloat = 4.2


def saturated_row(cfg: SaturatedLinear, ctx) -> np.ndarray:
    return np.array([cfg.k_v, cfg.k_p])


@njit
def saturated_lane(i, t, x, dx, sg, par, s0, indptr, indices, weights, vp, wk):
    """Saturated linear consensus of follower ``i`` (this module's docstring): ``dx`` of (p_hat, v_hat)."""
    for k in range(3):
        sp = 0.0
        sv = 0.0
        for n in range(indptr[i], indptr[i + 1]):
            j = indices[n]
            if j == 0:
                pj = sg[0, PLAN_POS + k]
                vj = sg[0, PLAN_VEL + k]
            else:
                pj = x[j, s0 + k] - sg[j, PLAN_OFF + k]
                vj = x[j, s0 + 3 + k]
            sp += weights[n] * np.tanh(x[i, s0 + k] - sg[i, PLAN_OFF + k] - pj)
            sv += weights[n] * np.tanh(x[i, s0 + 3 + k] - vj)
        vdot = -par[0] * sv
        dx[i, s0 + k] = x[i, s0 + 3 + k] - par[1] * sp
        dx[i, s0 + 3 + k] = vdot
        sg[i, REF_POS + k] = x[i, s0 + k]
        sg[i, REF_VEL + k] = x[i, s0 + 3 + k]
        sg[i, REF_ACC + k] = vdot
        sg[i, REF_JERK + k] = 0.0
        sg[i, REF_SNAP + k] = 0.0


COMPONENT = register(Component(
    stage="coordinate", name=NAME, config=SaturatedLinear, row=saturated_row, fn=saturated_lane,
    reads=("plan.position", "plan.velocity", "plan.offset"),
    writes=("reference.position", "reference.velocity", "reference.acceleration", "reference.jerk",
            "reference.snap"),
    state=VIRTUAL_STATE, channels={"virtual_acceleration": "reference.acceleration"},
    equations="saturated linear consensus (template; the cascade of paper 000 eq. (8) with tanh)",
    init=init_virtual_state, prescribe=consensus_prescribe), replace=True)
