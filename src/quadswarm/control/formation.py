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

from .._jit import njit
from .flatness import F_C, F_OMEGA, F_OMEGA_DOT, N_FLAT, flat_agent_trig
from .geometric import attitude_errors, desired_attitude, geometric_torque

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


@njit
def formation_thrust_vector(i, x, pos, vel, hp, hv, ref_p, ref_v, acc, indptr, indices, weights, kp, kv, g, out,
                            oep, oev, oa):
    """Eq. (18): the errors ``e_p, e_v`` and the thrust vector ``A`` of agent ``i``.

    Follower ``i >= 1``: ``e_p = sum_j a_ij [(p_i - h_i*) - (p_j - h_j*)]`` (neighbours only, the
    leader j = 0 with ``h_0* = 0`` and its actual state), ``e_v`` likewise with velocities.
    Leader ``i = 0`` (the single-agent tracking law): ``e_p = p_0 - ref_p``, ``e_v = v_0 - ref_v``.
    Then ``A = -kp e_p - kv e_v + acc + g e3``.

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
    for k in range(3):
        if i == 0:
            ep = xi[pos + k] - ref_p[k]
            ev = xi[vel + k] - ref_v[k]
        else:
            ep = 0.0
            ev = 0.0
            for n in range(indptr[i], indptr[i + 1]):
                j = indices[n]
                w = weights[n]
                ep += w * ((xi[pos + k] - hp[i, k]) - (x[j, pos + k] - hp[j, k]))
                ev += w * ((xi[vel + k] - hv[i, k]) - (x[j, vel + k] - hv[j, k]))
        out[oep + k] = ep
        out[oev + k] = ev
        cstar = acc[k] + (g if k == 2 else 0.0)
        out[oa + k] = -kp * ep - kv * ev + cstar                   # eq. (18)


@njit
def se3_attitude(r, w, acc, jerk, snap, psi, cps, sps, g, jm, k_r, k_w, yaw_mode, work, out, oa, oer, oc, om, og):
    """Eqs. (13)-(17) for one agent: ``R*`` from ``A = out[C_A:C_A+3]``, ``c``, errors and torque.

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
    work : (>= N_FLAT + 22,) float
        Scratch.
    out : float array
        Reads ``A`` at ``oa``; writes ``e_R`` at ``oer``, ``e_omega`` at ``oer + 3``, ``Psi`` at
        ``oer + 6``, ``c`` at ``oc``, ``M`` at ``om`` (N m) and the guard flag at ``og`` (the controller
        vector's ``C_*`` or signal-bus columns).
    """
    ff = work[0:N_FLAT]
    rd = work[N_FLAT + 9:N_FLAT + 18]
    err = work[N_FLAT + 18:N_FLAT + 31]
    # flatness feed-forward of the references: omega*, omega_dot* (eqs. 10-11)
    flat_agent_trig(acc, jerk, snap, cps, sps, psi[1], psi[2], g, jm, yaw_mode, ff)
    out[og] = desired_attitude(out[oa], out[oa + 1], out[oa + 2], cps, sps, acc[0], acc[1], acc[2] + g, g, rd)
    # c_i = A_i . z_B (third column of the actual R)
    out[oc] = out[oa] * r[2] + out[oa + 1] * r[5] + out[oa + 2] * r[8]
    attitude_errors(r, rd, w, ff[F_OMEGA:F_OMEGA + 3], ff[F_OMEGA_DOT:F_OMEGA_DOT + 3], err)
    for k in range(3):
        out[oer + k] = err[k]
        out[oer + 3 + k] = err[3 + k]
    out[oer + 6] = err[6]
    out[om], out[om + 1], out[om + 2] = geometric_torque(err, w, jm, k_r, k_w)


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
