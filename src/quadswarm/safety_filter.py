"""The inter-agent safety layer: a control-barrier-function filter on the commanded acceleration.

With a ``safety`` section, every follower's commanded acceleration ``u_i = A_i - g e3`` (the position
law's desired mass-normalised thrust vector less gravity) is replaced, before the attitude law, by one
that keeps it at least ``distance_m`` from every other agent within ``sensing_range_m``
(docs/robustness.md).  Per pair, the barrier ``h = |p_ij|^2 - D^2`` (``p_ij = p_i - p_j``) has relative
degree 2 under the double-integrator model ``p'' = u``; the exponential (second-order) CBF condition

    h'' + (k1 + k2) h' + k1 k2 h >= 0,     h' = 2 p_ij . v_ij,   h'' = 2 |v_ij|^2 + 2 p_ij . (u_i - u_j)

is split between the two agents (each takes half, without knowing the other's command):

    p_ij . u_i >= -( 2 |v_ij|^2 + (k1 + k2) h' + k1 k2 h ) / 4,

except with the leader, which does not avoid anyone: then the follower takes it all (twice the bound;
the leader's own acceleration is taken as zero).

Each agent enforces this for its ``slots`` nearest neighbours in range (the leader included), by cyclic
projections of ``u`` onto the half-spaces (``sweeps`` passes; the exact minimum-norm QP for one
constraint, a feasible point of the intersection after enough passes for several), in closed form and
branch-free.  The vehicles track ``u`` through their attitude dynamics, not exactly: the guarantee of the
double integrator holds up to that lag (checked in ``tests/sim/test_safety_filter.py``, with the margin it
needs).  A prescribed leader is not filtered (it follows its plan).  Generated backend only; the filter
is compiled into the composition's kernel (``Composition.safety``).
"""

from __future__ import annotations

from typing import Annotated

import numpy as np
from pydantic import Field

from ._jit import njit_borrowed, njit_inline
from ._vmath import select
from .config import PositiveFloat, Strict

__all__ = ["SafetyConfig", "safety_row", "N_SAFETY", "SLOTS", "proximity", "cbf_filter_t"]

#: neighbours considered per agent (the nearest in range)
SLOTS = 4
#: cyclic projection passes over the slots
SWEEPS = 3
# safety row: distance D (m), sensing range (m), k1, k2 (1/s)
F_D, F_RANGE, F_K1, F_K2 = 0, 1, 2, 3
N_SAFETY = 4


class SafetyConfig(Strict):
    """The CBF safety filter (module docstring)."""

    distance_m: PositiveFloat
    sensing_range_m: PositiveFloat = 5.0
    k1: Annotated[float, Field(gt=0, le=100, allow_inf_nan=False)] = 2.0
    k2: Annotated[float, Field(gt=0, le=100, allow_inf_nan=False)] = 2.0


def safety_row(cfg: SafetyConfig | None) -> np.ndarray:
    """The safety row ``(N_SAFETY,)`` (zeros without a filter)."""
    row = np.zeros(N_SAFETY)
    if cfg is not None:
        row[:] = (cfg.distance_m, cfg.sensing_range_m, cfg.k1, cfg.k2)
    return row


@njit_borrowed
def proximity(XS, PX, nl, n1, row, SAF):
    """For every lane, its ``SLOTS`` nearest other agents of its run within the sensing range: rows of
    ``PX ((SLOTS * 7) * row)``, slot ``k``: ``p_ij`` (3), ``v_ij`` (3), and the agent's share of the pair's
    constraint: 1.0 (a follower, which takes the other half), 2.0 (the leader, which does not avoid), 0.0
    (no agent in the slot)."""
    r2 = SAF[F_RANGE] * SAF[F_RANGE]
    m = nl // n1                      # runs of the group: lane i m + k is agent i of its k-th run
    for q in range(nl):
        i = q // m
        base = q - i * m
        last_d = -1.0
        last_j = -1
        for k in range(SLOTS):
            best = -1
            bd = 0.0
            for j in range(n1):
                if j == i:
                    continue
                qj = base + j * m
                d = 0.0
                for a in range(3):
                    e = XS[a * row + q] - XS[a * row + qj]
                    d += e * e
                after = (d > last_d) or (d == last_d and j > last_j)     # after the previous slot's (d, j)
                if d <= r2 and after and (best < 0 or d < bd):
                    best = j
                    bd = d
            o = k * 7
            if best >= 0:
                qj = base + best * m
                for a in range(3):
                    PX[(o + a) * row + q] = XS[a * row + q] - XS[a * row + qj]
                    PX[(o + 3 + a) * row + q] = XS[(3 + a) * row + q] - XS[(3 + a) * row + qj]
                PX[(o + 6) * row + q] = 2.0 if best == 0 else 1.0    # the leader does not do its half
                last_d = bd
                last_j = best
            else:
                for a in range(7):
                    PX[(o + a) * row + q] = 0.0


@njit_inline
def _project(u0, u1, u2, p0, p1, p2, v0, v1, v2, share, saf):
    """``u`` projected onto one pair's half-space ``p . u >= c`` (module docstring), ``c`` scaled by the agent's
    ``share`` of the constraint (1: half, 2: all of it); unchanged when ``share`` is 0."""
    D = saf[F_D]
    k1, k2 = saf[F_K1], saf[F_K2]
    h = p0 * p0 + p1 * p1 + p2 * p2 - D * D
    hd = 2.0 * (p0 * v0 + p1 * v1 + p2 * v2)
    c = -(2.0 * (v0 * v0 + v1 * v1 + v2 * v2) + (k1 + k2) * hd + k1 * k2 * h) / 4.0 * share
    pp = max(p0 * p0 + p1 * p1 + p2 * p2, 1e-12)
    lam = max(c - (p0 * u0 + p1 * u1 + p2 * u2), 0.0) / pp * select(share > 0.0, 1.0, 0.0)
    return u0 + lam * p0, u1 + lam * p1, u2 + lam * p2


@njit_inline
def cbf_filter_t(A, px, g, saf):
    """The filtered thrust vector (lane form): ``A (3)`` the position law's, ``px`` the proximity rows of
    the lane (``SLOTS * 7``), ``g`` gravity (m/s^2); returns ``A'`` (3) and ``u' = A' - g e3`` (3)."""
    u0, u1, u2 = A[0], A[1], A[2] - g
    for _ in range(SWEEPS):
        for k in range(SLOTS):
            o = 7 * k
            u0, u1, u2 = _project(u0, u1, u2, px[o], px[o + 1], px[o + 2], px[o + 3], px[o + 4], px[o + 5],
                                  px[o + 6], saf)
    return u0, u1, u2 + g, u0, u1, u2
