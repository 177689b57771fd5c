"""Formation-configuration planning: paper 002 problem (7) and Corollary 1 (docs/paper-002.md).

For follower i, problem (7) is

    min  int_{t_0}^{t_K} h^(m)(t)^T Q h^(m)(t) dt
    s.t. h^[m-1](t_0) = q_0,  h^[m-1](t_K) = q_K  (q_0, q_K in R^{m x 3}),
         h(t_k) = q_k in R^3,  k = 1..K-1,   Q > 0 (SPD).

By Corollary 1 (from [22, Thm. 2]) the unique minimiser is a piecewise polynomial of degree
``2m - 1`` on each ``[t_k, t_{k+1}]`` that meets the boundary and interpolation conditions and is
``2m - 2`` times continuously differentiable at the reference points.  Its coefficients solve
the square, banded, non-singular system of Corollary 1, which is the MINCO system
with ``s = m`` and the fixed durations ``tau_k = t_k - t_{k-1}``; it is solved with
:func:`scipy.linalg.solve_banded` (bandwidth ``2m``).

``Q`` does not enter the solution: the Euler-Lagrange equation of (7) on each interval is
``(-1)^m 2 Q h^(2m) = 0``, i.e. ``h^(2m) = 0`` because Q is invertible, and the natural
junction conditions (continuity up to order 2m-2) do not involve Q either; Q only scales the
optimal cost.  The followers' problems therefore decouple and each axis is solved alike.

Units: positions in m, times in s; ``q_0[k]`` and ``q_K[k]`` are the k-th derivatives
(m/s^k).
"""

from __future__ import annotations

import numpy as np

from .minco import solve_coefficients
from .polynomial import PiecewisePolynomial

__all__ = ["plan_formation", "transition"]


def plan_formation(q0: np.ndarray, qK: np.ndarray, refs: np.ndarray, t_nodes: np.ndarray,
                   m: int = 3, hold_before: bool = True) -> PiecewisePolynomial:
    """Optimal formation vector ``h*(t)`` of problem (7) by Corollary 1 (docs/paper-002.md).

    Parameters
    ----------
    q0, qK : array_like, shape (m, 3)
        ``[h, h', ..., h^(m-1)]`` at ``t_nodes[0]`` and at ``t_nodes[-1]`` (m, m/s, ...).
    refs : array_like, shape (K-1, 3)
        Reference points ``h(t_k)``, k = 1..K-1 (m); an empty ``(0, 3)`` array when K = 1.
    t_nodes : array_like, shape (K+1,)
        Strictly increasing node times ``t_0 < t_1 < ... < t_K`` (s).
    m : int, default 3
        Derivative order of the cost (pieces of degree ``2m - 1``).  ``m >= 1`` is accepted;
        Assumption 2 (C^4 formation vectors) needs ``m >= 3`` (docs/paper-002.md), hence the default.
    hold_before : bool, default True
        Hold ``q0[0]`` with zero derivatives before ``t_0`` (docs/paper-002.md, "outside the planning
        window hold the boundary value").  :class:`PiecewisePolynomial` returns the *first
        piece's* start state before its first break, whose derivatives of order ``m..2m-1``
        (jerk and snap for m = 3) are in general non-zero; a constant lead-in piece on
        ``[t_0 - 1 s, t_0]`` makes the hold exact.  With ``False`` the result has exactly
        the breaks ``t_nodes`` (and the raw start-state extrapolation before ``t_0``).

    Returns
    -------
    PiecewisePolynomial
        Coefficients ``(K, 3, 2m)`` in local time with breaks ``t_nodes``, preceded (if
        ``hold_before``) by the constant piece ``[q0[0], 0, ..., 0]`` on ``[t_0 - 1, t_0]``,
        i.e. ``(K+1, 3, 2m)`` and breaks ``[t_0 - 1, *t_nodes]``.  After ``t_K`` the end
        position is held with zero derivatives.  The hold is C^(2m-2) at ``t_0``/``t_K``
        only if the boundary derivatives 1..m-1 are zero, as the spec recommends.

    Raises
    ------
    ValueError
        If ``m < 1`` or the shapes or node times are inconsistent.
    """
    if int(m) != m or m < 1:
        raise ValueError(f"m must be an integer >= 1 (m >= 3 for C^4), got m={m!r}")
    m = int(m)
    q0 = np.array(q0, dtype=float)
    qK = np.array(qK, dtype=float)
    if q0.shape != (m, 3) or qK.shape != (m, 3):
        raise ValueError(f"q0 and qK must have shape (m, 3) = ({m}, 3), got {q0.shape} and {qK.shape}")
    t = np.array(t_nodes, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"t_nodes must be 1-D with K+1 >= 2 entries, got shape {t.shape}")
    tau = np.diff(t)
    if not np.all(np.isfinite(t)) or np.any(tau <= 0):
        raise ValueError("t_nodes must be finite and strictly increasing")
    K = tau.size
    refs = np.array(refs, dtype=float)
    if refs.size == 0:
        refs = refs.reshape(0, 3)
    if refs.shape != (K - 1, 3):
        raise ValueError(f"refs must have shape (K-1, 3) = ({K - 1}, 3), got {refs.shape}")
    if not (np.all(np.isfinite(q0)) and np.all(np.isfinite(qK)) and np.all(np.isfinite(refs))):
        raise ValueError("q0, qK and refs must be finite")
    c = np.transpose(solve_coefficients(m, q0, qK, refs, tau), (0, 2, 1))  # (K, 3, 2m), docs/paper-002.md
    if hold_before:
        lead = np.zeros((1, 3, 2 * m))
        lead[0, :, 0] = q0[0]
        c = np.concatenate([lead, c])
        t = np.concatenate([[t[0] - 1.0], t])
    return PiecewisePolynomial(t, np.ascontiguousarray(c))


def transition(h_a: np.ndarray, h_b: np.ndarray, t0: float, t1: float,
               hold_before: bool = True) -> PiecewisePolynomial:
    """Rest-to-rest formation transition (K = 1, m = 3; docs/paper-002.md, optional demo).

    Equals the closed form ``h(t) = h_a + (h_b - h_a)(10 s^3 - 15 s^4 + 6 s^5)``,
    ``s = (t - t0)/(t1 - t0)``, computed through :func:`plan_formation`.

    Parameters
    ----------
    h_a, h_b : array_like, shape (3,)
        Formation vector at ``t0`` and at ``t1`` (m), both at rest.
    t0, t1 : float
        Window, s, ``t0 < t1``.
    hold_before : bool, default True
        See :func:`plan_formation` (the quintic is then ``coeffs[1]``, after a constant
        lead-in piece holding ``h_a``).
    """
    ha = np.asarray(h_a, dtype=float).reshape(3)
    hb = np.asarray(h_b, dtype=float).reshape(3)
    z = np.zeros((2, 3))
    return plan_formation(np.vstack([ha, z]), np.vstack([hb, z]), np.zeros((0, 3)), [t0, t1], m=3,
                          hold_before=hold_before)
