"""Coordinating-layer consensus protocols of paper 000 (compiled, one agent at a time).

Virtual agents ``(p_hat_i, v_hat_i)`` track the leader ``(p_0, v_0)`` componentwise.
Every function here computes follower ``i``'s right-hand side from its neighbours only
(CSR lists, neighbour ``j = 0`` is the leader with ``p_hat_0 = p_0``, ``v_hat_0 = v_0``,
``r_0 = 0``).  Spec 000 Sec. 5 and 10.1.

Protocols (codes used in the parameter rows):

* ``FIXED_TIME`` -- eq. (8): cascade of first-order fixed-time laws with exponents
  ``mu = 1 - p/q`` and ``nu = 1 + p/q`` (p even, q odd, p < q);
  eq. (7) is the special case ``r_i = 0``.
* ``FINITE_TIME`` -- eq. (34), primary reading: double-integrator finite-time consensus
  ``v_hat_dot = -k1 sum a sig^g1(eps_i - eps_j) - k2 sum a sig^g2(v_i - v_j)``, ``p_hat_dot = v_hat``.
* ``FINITE_TIME_B`` -- eq. (34-B): the cascade of (8) with one ``k sig^gamma`` term per layer.
* ``LINEAR`` -- linear consensus baseline: the cascade of (8) with ``sig^1``.
"""

from __future__ import annotations

import math

import numpy as np

from .. import _vmath as vm
from .._jit import njit, njit_inline

FIXED_TIME = 0
FINITE_TIME = 1
FINITE_TIME_B = 2
LINEAR = 3

PROTOCOL_CODES = {"fixed-time": FIXED_TIME, "finite-time": FINITE_TIME,
                  "finite-time-b": FINITE_TIME_B, "linear": LINEAR}

# columns of a coordination parameter row (one row per run)
C_PROTOCOL = 0  # protocol code
C_GV_MU = 1     # velocity layer: gain on sig^mu        (M1: alpha1; M3: beta1; linear: k_v)
C_GV_NU = 2     # velocity layer: gain on sig^nu        (M1: beta1;  M3: alpha1)
C_GP_MU = 3     # position layer: gain on sig^mu        (M1: alpha2; M3: beta2; linear: k_p)
C_GP_NU = 4     # position layer: gain on sig^nu        (M1: beta2;  M3: alpha2)
C_MU = 5        # mu = 1 - p/q  (nu = 2 - mu)
C_K1 = 6        # (34): k1 on positions;  (34-B): k on the velocity layer
C_K2 = 7        # (34): k2 on velocities; (34-B): k on the position layer
C_GAMMA1 = 8    # (34): gamma1; (34-B): gamma
C_GAMMA2 = 9    # (34): gamma2 = 2 gamma1 / (1 + gamma1)
C_LEADER_FF = 10  # 1.0: every follower adds the leader acceleration a_0 to v_hat_dot
N_COORD = 11


@njit_inline
def sig(x: float, gamma: float) -> float:
    """``sig^gamma(x) = sign(x) |x|^gamma``: odd, and exactly 0 at 0 (docs/paper-000.md)."""
    return math.copysign(abs(x) ** gamma, x) if x != 0.0 else 0.0


@njit_inline
def sig_pair_select(x: float, mu: float) -> tuple[float, float]:
    """``(sig^mu(x), sig^(2-mu)(x))`` with one power, branch-free (the exponents of (7)-(8) are ``1 -/+ p/q``,
    which sum to 2): with ``w = |x|^(mu - 1)`` (:func:`quadswarm._vmath.pow_pos`, vectorisable),
    ``sig^mu(x) = x w`` and ``sig^(2-mu)(x) = x / w`` -- no sign selects, and ``x = 0`` gives exact
    zeros (``|x|`` is floored at 1e-300 inside the power, where ``w`` stays finite for ``0 <= mu <= 2``)."""
    w = vm.pow_pos(max(abs(x), 1e-300), mu - 1.0)
    return x * w, x / w


@njit_inline
def sig_select(x: float, gamma: float) -> float:
    """:func:`sig` branch-free, for vectorised loops: ``x |x|^(gamma - 1)`` (exact zero at 0, see
    :func:`sig_pair_select`)."""
    return x * vm.pow_pos(max(abs(x), 1e-300), gamma - 1.0)


@njit_inline
def consensus_terms(dp, dv, proto, cp):
    """The terms one neighbour adds to the protocol's sums, for one axis: ``(t_p, t_p2, t_v, t_v2)``.

    ``dp``, ``dv`` are the position and velocity disagreements with the neighbour (m, m/s); the sums
    are ``S_p = sum_j a_ij t_p`` etc. (:func:`consensus_rates`).  One branch-free formula for every
    protocol: ``t_p, t_p2 = sig^ep(dp), sig^(2-ep)(dp)`` and ``t_v, t_v2 = sig^ev(dv), sig^(2-ev)(dv)``
    (:func:`sig_pair_select`, one vectorisable power each) with the exponents fixed-time (8)
    ``ep = ev = mu``, finite-time (34) ``gamma1, gamma2``, (34-B) ``gamma, gamma``, linear ``1, 1`` (where the
    power is exactly 1: the terms are ``dp``, ``dv`` bit for bit); :func:`consensus_rates` reads the terms its
    protocol uses.
    """
    fixed, fin, finb = proto == FIXED_TIME, proto == FINITE_TIME, proto == FINITE_TIME_B
    ep = vm.select(fixed, cp[C_MU], vm.select(fin | finb, cp[C_GAMMA1], 1.0))
    ev = vm.select(fixed, cp[C_MU], vm.select(fin, cp[C_GAMMA2], vm.select(finb, cp[C_GAMMA1], 1.0)))
    a1, a2 = sig_pair_select(dp, ep)
    b1, b2 = sig_pair_select(dv, ev)
    return a1, a2, b1, b2


@njit_inline
def consensus_rates(vh, sp, sp2, sv, sv2, a0, off_acc, proto, cp):
    """``(p_hat_dot, v_hat_dot)`` of one axis from the sums of :func:`consensus_terms` (eqs. (8), (34), (34-B),
    linear), plus the leader's acceleration ``a0`` when ``C_LEADER_FF`` is set and the formation's
    acceleration ``off_acc`` (m/s^2, 0 for a constant formation).  Branch-free (selects on ``proto``)."""
    v_fixed = -cp[C_GV_MU] * sv - cp[C_GV_NU] * sv2
    p_fixed = vh - cp[C_GP_MU] * sp - cp[C_GP_NU] * sp2
    v_fin = -cp[C_K1] * sp - cp[C_K2] * sv
    v_finb = -cp[C_K1] * sv
    p_finb = vh - cp[C_K2] * sp
    v_lin = -cp[C_GV_MU] * sv
    p_lin = vh - cp[C_GP_MU] * sp
    fixed, fin, finb = proto == FIXED_TIME, proto == FINITE_TIME, proto == FINITE_TIME_B
    vdot = vm.select(fixed, v_fixed, vm.select(fin, v_fin, vm.select(finb, v_finb, v_lin)))
    pdot = vm.select(fixed, p_fixed, vm.select(fin, vh, vm.select(finb, p_finb, p_lin)))
    vdot = vm.select(cp[C_LEADER_FF] != 0.0, vdot + a0, vdot)
    return pdot, vdot + off_acc


@njit
def coordinate_agent(i, phat, vhat, offsets, p0, v0, a0, indptr, indices, weights, cp, out):
    """Right-hand side of follower ``i``'s virtual state for the selected protocol.

    Parameters
    ----------
    i : int
        Follower index (1..N).
    phat, vhat : (N+1, 3) float
        Virtual positions / velocities in m and m/s (row 0 unused: the leader is ``p0, v0``).
    offsets : (N+1, 3) or (N+1, 9) float
        Formation offsets ``r_i`` (m), ``r_0 = 0``; with 9 columns also ``r_i'`` (m/s) and ``r_i''``
        (m/s^2) of a moving formation (Cor. 1 of paper 002 applied to paper 000's layer,
        RECONSTRUCTED): the velocity layer then runs on ``v_hat_i - r_i'`` and adds ``r_i''``, so that
        ``p_hat_i - r_i -> p_0`` and ``v_hat_i -> v_0 + r_i'``; constant offsets give the paper's law.
    p0, v0, a0 : (3,) float
        Leader position (m), velocity (m/s), acceleration (m/s^2) at this time.
    indptr, indices, weights
        CSR neighbour lists of the graph (``weights[k] = a_ij``).
    cp : (N_COORD,) float
        Coordination parameter row.
    out : (6,) float
        Written: ``[p_hat_dot (3), v_hat_dot (3)]``: :func:`consensus_terms` summed over the
        neighbours, then :func:`consensus_rates`.
    """
    proto = int(cp[C_PROTOCOL])
    moving = offsets.shape[1] >= 9
    for k in range(3):
        acc_p = 0.0  # position-layer sums
        acc_p2 = 0.0
        acc_v = 0.0  # velocity-layer sums
        acc_v2 = 0.0
        for n in range(indptr[i], indptr[i + 1]):
            j = indices[n]
            w = weights[n]
            if j == 0:
                dp = phat[i, k] - offsets[i, k] - p0[k]
                dv = (vhat[i, k] - offsets[i, 3 + k]) - v0[k] if moving else vhat[i, k] - v0[k]
            else:
                dp = (phat[i, k] - offsets[i, k]) - (phat[j, k] - offsets[j, k])
                if moving:
                    dv = (vhat[i, k] - offsets[i, 3 + k]) - (vhat[j, k] - offsets[j, 3 + k])
                else:
                    dv = vhat[i, k] - vhat[j, k]
            t = consensus_terms(dp, dv, proto, cp)
            acc_p += w * t[0]
            acc_p2 += w * t[1]
            acc_v += w * t[2]
            acc_v2 += w * t[3]
        pdot, vdot = consensus_rates(vhat[i, k], acc_p, acc_p2, acc_v, acc_v2, a0[k],
                                     offsets[i, 6 + k] if moving else 0.0, proto, cp)
        out[k] = pdot
        out[3 + k] = vdot


def sig_np(x: np.ndarray, gamma: float) -> np.ndarray:
    """Vectorised ``sig^gamma`` for analysis code (numpy)."""
    x = np.asarray(x, dtype=float)
    return np.sign(x) * np.abs(x) ** gamma
