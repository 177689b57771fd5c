"""Piecewise polynomials in R^3: coefficients + breakpoints, derivatives of any order.

Piece ``k`` covers ``[breaks[k], breaks[k+1])`` and is ``p(t) = sum_n c[k, :, n] tau^n`` with
local time ``tau = t - breaks[k]`` (ascending powers, as in GCOPTER's MINCO).  Before the
first break the first piece's start state is held; after the last break the final state
is held with zero derivatives, unless the last break is ``+inf`` (the last piece continues).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._jit import njit, njit_borrowed, njit_inline

__all__ = ["PiecewisePolynomial", "pp_eval", "pp_eval_many", "piecewise_constant_acceleration"]


@njit_inline
def pp_piece(breaks, npc, t):
    """``(k, tau, hold)``: the piece of ``t`` among ``npc`` pieces, the time into it (s), and whether ``t`` is
    past the end (the last piece's end value is held, its derivatives are 0)."""
    hold = False
    if t <= breaks[0]:
        k = 0
        tau = 0.0
    elif t >= breaks[npc]:
        k = npc - 1
        tau = breaks[npc] - breaks[k]
        hold = True
    else:
        k = 0
        while k < npc - 1 and t >= breaks[k + 1]:
            k += 1
        tau = t - breaks[k]
    return k, tau, hold


@njit_inline
def falling_start(deg, d):
    """``deg! / (deg - d)!``: the falling factorial of the highest power's ``d``-th derivative."""
    f0 = 1.0
    for m in range(deg - d + 1, deg + 1):
        f0 *= m
    return f0


@njit_borrowed
def pp_eval(breaks, coeffs, t, order, out):
    """Evaluate derivatives 0..order of a piecewise polynomial at time ``t`` (compiled).

    Parameters
    ----------
    breaks : (K+1,) float
        Increasing breakpoints (s); ``breaks[-1]`` may be ``inf``.
    coeffs : (K, 3, D+1) float
        Ascending-power coefficients per piece and axis.
    t : float
        Time (s).
    order : int
        Highest derivative to evaluate.
    out : (order+1, 3) float
        Written: ``out[d] = d-th derivative``.
    """
    npc = coeffs.shape[0]
    deg = coeffs.shape[2] - 1
    k, tau, hold = pp_piece(breaks, npc, t)
    for d in range(order + 1):
        if d > deg or (hold and d > 0):
            for a in range(3):
                out[d, a] = 0.0
            continue
        # Horner on the d-th derivative: sum_{n>=d} c_n n!/(n-d)! tau^(n-d), the falling
        # factorial updated downwards: f(n-1) = f(n) (n-d)/n
        f0 = falling_start(deg, d)
        for a in range(3):
            f = f0
            s = 0.0
            for n in range(deg, d - 1, -1):
                s = s * tau + f * coeffs[k, a, n]
                if n > d:
                    f = f * (n - d) / n
            out[d, a] = s


@njit
def pp_eval_many(breaks, coeffs, t, order, out):
    """:func:`pp_eval` at many times: ``t (M,)`` -> ``out (M, order+1, 3)`` (compiled loop)."""
    for n in range(t.shape[0]):
        pp_eval(breaks, coeffs, t[n], order, out[n])


@dataclass(frozen=True)
class PiecewisePolynomial:
    """Piecewise polynomial trajectory in R^3.

    Attributes
    ----------
    breaks : (K+1,) float
        Breakpoints, s.
    coeffs : (K, 3, D+1) float
        Ascending-power coefficients (m, m/s, ...).
    """

    breaks: np.ndarray
    coeffs: np.ndarray

    def __post_init__(self) -> None:
        b = np.ascontiguousarray(self.breaks, dtype=float)
        c = np.ascontiguousarray(self.coeffs, dtype=float)
        if c.ndim != 3 or c.shape[1] != 3 or b.shape != (c.shape[0] + 1,):
            raise ValueError("coeffs must be (K, 3, D+1) and breaks (K+1,)")
        if np.any(np.diff(b) <= 0):
            raise ValueError("breaks must be strictly increasing")
        object.__setattr__(self, "breaks", b)
        object.__setattr__(self, "coeffs", c)

    @property
    def duration(self) -> float:
        """``breaks[-1] - breaks[0]`` (inf for an open-ended trajectory)."""
        return float(self.breaks[-1] - self.breaks[0])

    def __call__(self, t: np.ndarray | float, order: int = 0) -> np.ndarray:
        """Derivatives 0..order at times ``t``: shape ``(order+1, *t.shape, 3)``."""
        tt = np.ascontiguousarray(np.atleast_1d(np.asarray(t, dtype=float)).ravel())
        out = np.empty((tt.size, order + 1, 3))
        pp_eval_many(self.breaks, self.coeffs, tt, int(order), out)
        out = np.moveaxis(out, 1, 0).reshape((order + 1, *np.shape(t), 3))
        return out


def piecewise_constant_acceleration(
    position: Sequence[float],
    velocity: Sequence[float],
    starts: Sequence[float],
    accelerations: Sequence[Sequence[float]],
) -> PiecewisePolynomial:
    """Leader of paper 000 eqs. (30)-(32): piecewise-constant acceleration, open-ended.

    Parameters
    ----------
    position, velocity : (3,)
        State at ``starts[0]`` (m, m/s).
    starts : (K,)
        Segment start times (s), increasing.
    accelerations : (K, 3)
        Constant acceleration of each segment (m/s^2); the last segment never ends.
    """
    p = np.asarray(position, float).copy()
    v = np.asarray(velocity, float).copy()
    s = [float(x) for x in starts]
    acc = np.asarray(accelerations, float)
    k = len(s)
    coeffs = np.zeros((k, 3, 3))
    for i in range(k):
        coeffs[i, :, 0] = p
        coeffs[i, :, 1] = v
        coeffs[i, :, 2] = acc[i] / 2.0
        if i + 1 < k:
            h = s[i + 1] - s[i]
            p = p + v * h + acc[i] * h * h / 2.0
            v = v + acc[i] * h
    return PiecewisePolynomial(np.array([*s, math.inf]), coeffs)
