"""Distributed formation controller of paper 002, eqs. (13)-(18) (spec 002 Sec. 6), one agent.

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
from .flatness import F_C, F_OMEGA, F_OMEGA_DOT, N_FLAT, flat_agent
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
def formation_control_agent(i, x, pos, vel, rot, omg, href, lead, psi, indptr, indices, weights, gains, g, jm,
                            yaw_mode, work, out):
    """Controller (17)-(18) of agent ``i``.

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
    work : (>= N_FLAT + 25,) float
        Scratch.
    out : (N_CTRL,) float
        Written: errors, A, thrust, torque (layout constants ``C_*``).
    """
    kp, kv = gains[G_KP], gains[G_KV]
    ff = work[0:N_FLAT]
    acc = work[N_FLAT:N_FLAT + 3]
    jerk = work[N_FLAT + 3:N_FLAT + 6]
    snap = work[N_FLAT + 6:N_FLAT + 9]
    rd = work[N_FLAT + 9:N_FLAT + 18]
    err = work[N_FLAT + 18:N_FLAT + 31]
    for k in range(3):
        acc[k] = lead[2, k] + href[i, 2, k]
        jerk[k] = lead[3, k] + href[i, 3, k]
        snap[k] = lead[4, k] + href[i, 4, k]
    # flatness feed-forward of the references: omega*, omega_dot* (eqs. 10-11)
    flat_agent(acc, jerk, snap, psi[0], psi[1], psi[2], g, jm, yaw_mode, ff)
    xi = x[i]
    for k in range(3):
        if i == 0:
            ep = xi[pos + k] - lead[0, k]
            ev = xi[vel + k] - lead[1, k]
        else:
            ep = 0.0
            ev = 0.0
            for n in range(indptr[i], indptr[i + 1]):
                j = indices[n]
                w = weights[n]
                ep += w * ((xi[pos + k] - href[i, 0, k]) - (x[j, pos + k] - href[j, 0, k]))
                ev += w * ((xi[vel + k] - href[i, 1, k]) - (x[j, vel + k] - href[j, 1, k]))
        out[C_EP + k] = ep
        out[C_EV + k] = ev
        cstar = acc[k] + (g if k == 2 else 0.0)
        out[C_A + k] = -kp * ep - kv * ev + cstar                   # eq. (18)
    cps, sps = math.cos(psi[0]), math.sin(psi[0])
    out[C_GUARD] = desired_attitude(out[C_A], out[C_A + 1], out[C_A + 2], cps, sps,
                                    acc[0], acc[1], acc[2] + g, g, rd)
    r = xi[rot:rot + 9]
    # c_i = A_i . z_B (third column of the actual R)
    out[C_THRUST] = out[C_A] * r[2] + out[C_A + 1] * r[5] + out[C_A + 2] * r[8]
    attitude_errors(r, rd, xi[omg:omg + 3], ff[F_OMEGA:F_OMEGA + 3], ff[F_OMEGA_DOT:F_OMEGA_DOT + 3], err)
    for k in range(3):
        out[C_ER + k] = err[k]
        out[C_EW + k] = err[3 + k]
    out[C_PSI] = err[6]
    out[C_M], out[C_M + 1], out[C_M + 2] = geometric_torque(err, xi[omg:omg + 3], jm, gains[G_KR], gains[G_KW])


def thrust_reference_norm(lead_acc: np.ndarray, h_acc: np.ndarray, g: float) -> np.ndarray:
    """``||h_i*'' + p0*'' + g e3||`` (m/s^2): Assumption 5's ``c_i*``, for the bound ``D_i``."""
    a = np.asarray(lead_acc, float) + np.asarray(h_acc, float)
    a[..., 2] += g
    return np.linalg.norm(a, axis=-1)


__all__ = ["formation_control_agent", "thrust_reference_norm", "F_C"]
