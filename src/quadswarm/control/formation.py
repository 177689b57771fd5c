"""Distributed formation controller of paper 002, eqs. (13)-(18) (docs/paper-002.md), one agent.

Follower i uses only its neighbours' states (CSR lists; neighbour 0 is the leader, with
``h_0* = 0`` and its *actual* position and velocity):

    e_pi = sum_j a_ij [(p_i - h_i*) - (p_j - h_j*)]
    e_vi = sum_j a_ij [(v_i - h_i*') - (v_j - h_j*')]
    A_i  = -kp e_pi - kv e_vi + c_i*,     c_i* = h_i*'' + p0*'' + g e3          (18)
    c_i  = A_i . z_B,i                    (the actual body axis)

and the attitude law (17) towards ``R_i*`` built from ``A_i`` and ``psi_i*``, with the
flatness feed-forward ``omega_i*, omega_dot_i*`` of the references (eqs. 10-11).
The leader (agent 0) runs the single-agent tracking law
``A_0 = -kp (p_0 - p0*) - kv (v_0 - p0*') + c_0*`` (``leader_mode = tracked``).
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import njit, njit_inline
from .flatness import F_C, N_FLAT, flat_agent_t
from .geometric import attitude_errors_t, desired_attitude_t, geometric_torque

# columns of a gain row
G_KP = 0
G_KV = 1
G_KR = 2
G_KW = 3
N_GAINS = 4

# layout of the controller output vector
C_EP = 0        # e_p (3)
C_EV = 3        # e_v (3)
C_ER = 6        # e_R (3)
C_EW = 9        # e_omega (3)
C_PSI = 12      # Psi
C_A = 13        # A (3)
C_THRUST = 16   # c (mass-normalised thrust, m/s^2)
C_M = 17        # M (3), N m
C_GUARD = 20    # Assumption-4 guard flag (0 none)
N_CTRL = 21


@njit_inline
def formation_pair_t(pi, vi, hpi, hvi, pj, vj, hpj, hvj):
    """Neighbour term of eq. (18): ``((p_i - h_i*) - (p_j - h_j*), (v_i - h_i*') - (v_j - h_j*'))`` (6 floats)."""
    return ((pi[0] - hpi[0]) - (pj[0] - hpj[0]), (pi[1] - hpi[1]) - (pj[1] - hpj[1]),
            (pi[2] - hpi[2]) - (pj[2] - hpj[2]),
            (vi[0] - hvi[0]) - (vj[0] - hvj[0]), (vi[1] - hvi[1]) - (vj[1] - hvj[1]),
            (vi[2] - hvi[2]) - (vj[2] - hvj[2]))


@njit_inline
def thrust_vector_t(ep, ev, acc, kp, kv, g):
    """``A = -kp e_p - kv e_v + acc + g e3`` (eq. 18) from the errors; returns ``A (3), e_p (3), e_v (3)``."""
    return (-kp * ep[0] - kv * ev[0] + acc[0], -kp * ep[1] - kv * ev[1] + acc[1],
            -kp * ep[2] - kv * ev[2] + (acc[2] + g), ep[0], ep[1], ep[2], ev[0], ev[1], ev[2])


@njit
def formation_thrust_vector(i, x, pos, vel, hp, hv, ref_p, ref_v, acc, indptr, indices, weights, kp, kv, g, out,
                            oep, oev, oa):
    """Eq. (18): the errors ``e_p, e_v`` and the thrust vector ``A`` of agent ``i``.

    Follower ``i >= 1``: ``e_p = sum_j a_ij [(p_i - h_i*) - (p_j - h_j*)]`` (neighbours only, the
    leader j = 0 with ``h_0* = 0`` and its actual state; :func:`formation_pair_t`), ``e_v`` likewise
    with velocities.  Leader ``i = 0`` (the single-agent tracking law): ``e_p = p_0 - ref_p``,
    ``e_v = v_0 - ref_v``.  Then ``A = -kp e_p - kv e_v + acc + g e3`` (:func:`thrust_vector_t`).

    Parameters
    ----------
    i : int
        Agent.
    x : (N+1, S) float
        States (only agent i's and its neighbours' rows are read); p at ``pos:pos+3``, v at ``vel:vel+3``.
    hp, hv : (N+1, 3) float
        Formation references ``h_j*`` (m) and ``h_j*'`` (m/s) of every agent.
    ref_p, ref_v : (3,) float
        The leader's reference (used for ``i = 0`` only), m and m/s.
    acc : (3,) float
        Reference acceleration ``p0*'' + h_i*''`` (m/s^2).
    indptr, indices, weights
        CSR neighbour lists.
    kp, kv, g : float
        Gains (1/s^2, 1/s) and gravity (m/s^2).
    out : (>= oa + 3,) float
        Written: ``e_p`` at ``oep``, ``e_v`` at ``oev``, ``A`` at ``oa`` (3 each).
    oep, oev, oa : int
        Output offsets (``C_EP, C_EV, C_A`` of the controller vector, or signal-bus columns).
    """
    xi = x[i]
    if i == 0:
        e = (xi[pos] - ref_p[0], xi[pos + 1] - ref_p[1], xi[pos + 2] - ref_p[2],
             xi[vel] - ref_v[0], xi[vel + 1] - ref_v[1], xi[vel + 2] - ref_v[2])
    else:
        e = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        for n in range(indptr[i], indptr[i + 1]):
            j = indices[n]
            w = weights[n]
            xj = x[j]
            d = formation_pair_t(xi[pos:pos + 3], xi[vel:vel + 3], hp[i], hv[i], xj[pos:pos + 3], xj[vel:vel + 3],
                                 hp[j], hv[j])
            e = (e[0] + w * d[0], e[1] + w * d[1], e[2] + w * d[2], e[3] + w * d[3], e[4] + w * d[4],
                 e[5] + w * d[5])
    a = thrust_vector_t(e[0:3], e[3:6], acc, kp, kv, g)
    for k in range(3):
        out[oep + k] = a[3 + k]
        out[oev + k] = a[6 + k]
        out[oa + k] = a[k]


@njit_inline
def se3_attitude_t(r, w, a, acc, jerk, snap, psi, cps, sps, g, jm, k_r, k_w, yaw_mode):
    """Eqs. (13)-(17) for one agent as a function of scalars (the lane form of :func:`se3_attitude`).

    Arguments as :func:`se3_attitude` (indexables: array rows or tuples of lane values), with the
    thrust vector ``a (3)`` (m/s^2).  Returns ``(guard, c, e_R (3), e_omega (3), Psi, M (3))``:
    the Assumption-4 guard flag, ``c = A . z_B`` (m/s^2), the errors and the torque (N m).
    """
    # flatness feed-forward of the references: omega*, omega_dot* (eqs. 10-11)
    ff = flat_agent_t(acc, jerk, snap, cps, sps, psi[1], psi[2], g, jm, yaw_mode)
    d = desired_attitude_t(a[0], a[1], a[2], cps, sps, acc[0], acc[1], acc[2] + g, g)
    # c_i = A_i . z_B (third column of the actual R)
    c = a[0] * r[2] + a[1] * r[5] + a[2] * r[8]
    # (literal slices: a tuple is sliced at compile time; ff[10:13] is omega*, ff[13:16] omega_dot*, after ok)
    err = attitude_errors_t(r, d[1:10], w, ff[10:13], ff[13:16])
    m0, m1, m2 = geometric_torque(err, w, jm, k_r, k_w)
    return d[0], c, err[0], err[1], err[2], err[3], err[4], err[5], err[6], m0, m1, m2


@njit
def se3_attitude(r, w, acc, jerk, snap, psi, cps, sps, g, jm, k_r, k_w, yaw_mode, work, out, oa, oer, oc, om, og):
    """Eqs. (13)-(17) for one agent: ``R*`` from ``A = out[oa:oa+3]``, ``c``, errors and torque
    (:func:`se3_attitude_t`).

    Parameters
    ----------
    r : (9,) float
        Actual rotation, row-major.
    w : (3,) float
        Body rates, rad/s.
    acc, jerk, snap : (3,) float
        Reference derivatives for the flatness feed-forward ``omega*, omega_dot*`` (eqs. 10-11)
        and the Assumption-4 fallback direction ``acc + g e3``.
    psi : (3,) float
        Yaw reference and derivatives.
    cps, sps : float
        ``cos psi[0]``, ``sin psi[0]``.
    g, jm, k_r, k_w, yaw_mode
        Gravity (m/s^2), inertia (9, row-major, kg m^2), gains (N m, N m s), yaw-rate formula.
    work
        Unused (kept for the callers' signature).
    out : float array
        Reads ``A`` at ``oa``; writes ``e_R`` at ``oer``, ``e_omega`` at ``oer + 3``, ``Psi`` at
        ``oer + 6``, ``c`` at ``oc``, ``M`` at ``om`` (N m) and the guard flag at ``og`` (the controller
        vector's ``C_*`` or signal-bus columns).
    """
    s = se3_attitude_t(r, w, out[oa:oa + 3], acc, jerk, snap, psi, cps, sps, g, jm, k_r, k_w, yaw_mode)
    out[og] = s[0]
    out[oc] = s[1]
    for k in range(7):
        out[oer + k] = s[2 + k]
    out[om], out[om + 1], out[om + 2] = s[9], s[10], s[11]


@njit
def formation_control_agent(i, x, pos, vel, rot, omg, href, lead, psi, indptr, indices, weights, gains, g, jm,
                            yaw_mode, work, out):
    """Controller (17)-(18) of agent ``i``: :func:`formation_thrust_vector` then :func:`se3_attitude`.

    Parameters
    ----------
    i : int
        Agent index (0 = leader, tracking law; >= 1 follower, distributed law).
    x : (N+1, S) float
        States of all agents (only agent i's and its neighbours' rows are read).
    pos, vel, rot, omg : int
        Column offsets of p, v, R (row-major 9) and omega in ``x``.
    href : (N+1, 5, 3) float
        Formation references ``h_j*`` and derivatives 0..4 (row 0 = 0).
    lead : (5, 3) float
        Leader plan ``p0*`` and derivatives 0..4.
    psi : (3,) float
        Yaw reference of agent i and its derivatives.
    indptr, indices, weights
        CSR neighbour lists.
    gains : (N_GAINS,) float
        ``kp, kv, kR, kw``.
    g : float
        Gravity.
    jm : (9,) float
        Inertia of agent i, row-major.
    yaw_mode : int
        Yaw-rate formula of the feed-forward (see :mod:`quadswarm.control.flatness`).
    work : (>= N_FLAT + 31,) float
        Scratch.
    out : (N_CTRL,) float
        Written: errors, A, thrust, torque (layout constants ``C_*``).
    """
    acc = work[N_FLAT:N_FLAT + 3]
    jerk = work[N_FLAT + 3:N_FLAT + 6]
    snap = work[N_FLAT + 6:N_FLAT + 9]
    for k in range(3):
        acc[k] = lead[2, k] + href[i, 2, k]
        jerk[k] = lead[3, k] + href[i, 3, k]
        snap[k] = lead[4, k] + href[i, 4, k]
    formation_thrust_vector(i, x, pos, vel, href[:, 0, :], href[:, 1, :], lead[0], lead[1], acc, indptr, indices,
                            weights, gains[G_KP], gains[G_KV], g, out, C_EP, C_EV, C_A)
    xi = x[i]
    se3_attitude(xi[rot:rot + 9], xi[omg:omg + 3], acc, jerk, snap, psi, math.cos(psi[0]), math.sin(psi[0]), g, jm,
                 gains[G_KR], gains[G_KW], yaw_mode, work, out, C_A, C_ER, C_THRUST, C_M, C_GUARD)


def thrust_reference_norm(lead_acc: np.ndarray, h_acc: np.ndarray, g: float) -> np.ndarray:
    """``||h_i*'' + p0*'' + g e3||`` (m/s^2): Assumption 5's ``c_i*``, for the bound ``D_i``."""
    a = np.asarray(lead_acc, float) + np.asarray(h_acc, float)
    a[..., 2] += g
    return np.linalg.norm(a, axis=-1)


__all__ = ["formation_control_agent", "formation_thrust_vector", "se3_attitude", "thrust_reference_norm", "F_C"]
