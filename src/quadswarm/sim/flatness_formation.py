"""Paper 002 closed loop: plan (p0*, h*) -> distributed control (17)-(18) -> mixer -> rotors -> eq. (3).

Per-agent state: the 22 columns of :mod:`quadswarm.vehicles.rigid_body` (p, v, R, omega, rotor rpm).
Agent 0 is the leader: it runs the single-agent tracking law (``leader_mode = tracked``) or
follows its plan exactly (``ideal``: its state is set from the flatness map every step).

Diagnostics (``D = 34`` columns): e_p (3), e_v (3), e_R (3), e_omega (3), Psi, A (3), c,
M (3), raw rotor commands (4, rpm, before clamping), reference position ``p0* + h_i*`` (3),
reference velocity (3), thrust force f (N), formation reference ``h_i*`` (3).
"""

from __future__ import annotations

import math

from .._jit import njit
from ..control.flatness import F_C, F_M, F_OMEGA, F_R, N_FLAT, flat_agent
from ..control.formation import C_M, C_PSI, C_THRUST, N_CTRL, formation_control_agent
from ..planning.polynomial import pp_eval
from ..vehicles.motors import command_speed, mixer_squared
from ..vehicles.rigid_body import (
    B_FLOOR,
    B_J,
    B_MASS,
    N_STATE,
    S_OMEGA,
    S_POS,
    S_ROT,
    S_ROTOR,
    S_VEL,
    apply_floor,
    derivative,
    orthonormalize_inplace,
)
from .engine import DIVERGED_BOUND, RUNNING, make_integrator

N_DIAG = 34
D_EP, D_EV, D_ER, D_EW, D_PSI, D_A, D_C, D_M, D_WRAW, D_REF_POS, D_REF_VEL, D_F, D_H = (
    0, 3, 6, 9, 12, 13, 16, 17, 20, 24, 27, 30, 31)
N_HELD = 12  # f, M (3), clamped commands (4), raw commands (4)

# columns of the option row
O_LEADER_IDEAL = 0   # 1.0: the leader follows its plan exactly
O_YAW_MODE = 1       # YAW_EXACT / YAW_MELLINGER
O_POS_BOUND = 2      # |p| beyond this (m): diverged
N_OPT = 3

STATE_CHANNELS = {"position": (S_POS, 3), "velocity": (S_VEL, 3), "rotation": (S_ROT, 9),
                  "angular_velocity": (S_OMEGA, 3), "rotor_speed": (S_ROTOR, 4)}
DIAG_CHANNELS = {"position_error_local": (D_EP, 3), "velocity_error_local": (D_EV, 3),
                 "attitude_error": (D_ER, 3), "rate_error": (D_EW, 3), "attitude_error_psi": (D_PSI, 1),
                 "thrust_vector": (D_A, 3), "thrust_acceleration": (D_C, 1), "torque": (D_M, 3),
                 "rotor_command_raw": (D_WRAW, 4), "reference_position": (D_REF_POS, 3),
                 "reference_velocity": (D_REF_VEL, 3), "thrust": (D_F, 1), "formation_reference": (D_H, 3)}


def n_work(n_agents: int) -> int:
    """Scratch size: leader plan (15) + formation plans (15 per agent) + controller + flat map."""
    return 15 + 15 * n_agents + N_CTRL + (N_FLAT + 31) + N_FLAT + 8


@njit
def _references(t, work, n_agents, model):
    lead_b, lead_c, h_b, h_c = model[0], model[1], model[2], model[3]
    lead = work[0:15].reshape((5, 3))
    pp_eval(lead_b, lead_c, t, 4, lead)
    href = work[15:15 + 15 * n_agents].reshape((n_agents, 5, 3))
    for i in range(n_agents):
        pp_eval(h_b, h_c[i], t, 4, href[i])
    return lead, href


@njit
def rhs(t, x, dx, diag, held, mode, work, r, model):
    """Closed-loop right-hand side of run ``r`` (see :mod:`quadswarm.sim.engine`).

    ``model = (lead_breaks, lead_coeffs, h_breaks, h_coeffs (N+1, K, 3, D+1), psi_ref (N+1, 3),
    indptr, indices, weights, gains (R, 4), body (R, N_BODY), rotor (R, N_ROTOR), opts (R, N_OPT))``
    """
    psi_ref, indptr, indices, weights = model[4], model[5], model[6], model[7]
    gains, body, rotor, opts = model[8][r], model[9][r], model[10][r], model[11][r]
    n_agents = x.shape[0]
    lead, href = _references(t, work, n_agents, model)
    base = 15 + 15 * n_agents
    co = work[base:base + N_CTRL]
    cw = work[base + N_CTRL:base + N_CTRL + N_FLAT + 31]
    g = body[1]
    m = body[B_MASS]
    jm = body[B_J:B_J + 9]
    yaw_mode = int(opts[O_YAW_MODE])
    if opts[O_LEADER_IDEAL] != 0.0:
        set_ideal_leader(t, x, work, model, body, rotor, yaw_mode)  # the stage's leader = its plan at t
    for i in range(n_agents):
        di = diag[i]
        for k in range(3):
            di[D_REF_POS + k] = lead[0, k] + href[i, 0, k]
            di[D_REF_VEL + k] = lead[1, k] + href[i, 1, k]
            di[D_H + k] = href[i, 0, k]
        if i == 0 and opts[O_LEADER_IDEAL] != 0.0:
            for c in range(dx.shape[1]):
                dx[0, c] = 0.0
            for c in range(D_REF_POS):
                di[c] = 0.0
            continue
        formation_control_agent(i, x, S_POS, S_VEL, S_ROT, S_OMEGA, href, lead, psi_ref[i], indptr, indices,
                                weights, gains, g, jm, yaw_mode, cw, co)
        f = m * co[C_THRUST]
        mx, my, mz = co[C_M], co[C_M + 1], co[C_M + 2]
        q0, q1, q2, q3 = mixer_squared(f, mx, my, mz, rotor)
        w0, r0 = command_speed(q0, rotor)
        w1, r1 = command_speed(q1, rotor)
        w2, r2 = command_speed(q2, rotor)
        w3, r3 = command_speed(q3, rotor)
        if mode == 1:
            held[i, 0], held[i, 1], held[i, 2], held[i, 3] = f, mx, my, mz
            held[i, 4], held[i, 5], held[i, 6], held[i, 7] = w0, w1, w2, w3
            held[i, 8], held[i, 9], held[i, 10], held[i, 11] = r0, r1, r2, r3
        elif mode == 2:
            f, mx, my, mz = held[i, 0], held[i, 1], held[i, 2], held[i, 3]
            w0, w1, w2, w3 = held[i, 4], held[i, 5], held[i, 6], held[i, 7]
            r0, r1, r2, r3 = held[i, 8], held[i, 9], held[i, 10], held[i, 11]
        derivative(x[i], f, mx, my, mz, w0, w1, w2, w3, body, rotor, dx[i])
        for c in range(D_A + 3):
            di[c] = co[c]
        di[D_C] = co[C_THRUST]
        di[D_PSI] = co[C_PSI]
        di[D_M], di[D_M + 1], di[D_M + 2] = mx, my, mz
        di[D_WRAW], di[D_WRAW + 1], di[D_WRAW + 2], di[D_WRAW + 3] = r0, r1, r2, r3
        di[D_F] = f


@njit
def set_ideal_leader(t, x, work, model, body, rotor, yaw_mode):
    """Write the leader's flat state (p, v, R, omega) and its mixer speeds into row 0."""
    n_agents = x.shape[0]
    lead, _ = _references(t, work, n_agents, model)
    base = 15 + 15 * n_agents + N_CTRL + N_FLAT + 31
    ff = work[base:base + N_FLAT]
    psi = model[4][0]
    flat_agent(lead[2], lead[3], lead[4], psi[0], psi[1], psi[2], body[1], body[B_J:B_J + 9], yaw_mode, ff)
    for k in range(3):
        x[0, S_POS + k] = lead[0, k]
        x[0, S_VEL + k] = lead[1, k]
        x[0, S_OMEGA + k] = ff[F_OMEGA + k]
    for k in range(9):
        x[0, S_ROT + k] = ff[F_R + k]
    q = mixer_squared(body[B_MASS] * ff[F_C], ff[F_M], ff[F_M + 1], ff[F_M + 2], rotor)
    for k in range(4):
        x[0, S_ROTOR + k] = command_speed(q[k], rotor)[0]


@njit
def post_step(t, x, work, r, model):
    """Re-orthonormalise every R, apply the floor option, place an ideal leader, check bounds."""
    body, rotor, opts = model[9][r], model[10][r], model[11][r]
    for i in range(x.shape[0]):
        orthonormalize_inplace(x[i])
        if body[B_FLOOR] != 0.0:
            apply_floor(x[i])
    if opts[O_LEADER_IDEAL] != 0.0:
        set_ideal_leader(t, x, work, model, body, rotor, int(opts[O_YAW_MODE]))
    bound = opts[O_POS_BOUND]
    for i in range(x.shape[0]):
        if math.sqrt(x[i, 0] ** 2 + x[i, 1] ** 2 + x[i, 2] ** 2) > bound:
            return DIVERGED_BOUND, i
    return RUNNING, -1


#: compiled RK4 integrator of this model
integrate = make_integrator(rhs, post_step, "flatness_formation")


def _spec():
    from .runner import ModelSpec
    return ModelSpec(
        name="flatness formation (paper 002)", integrate=integrate, n_state=N_STATE, n_diag=N_DIAG,
        n_held=N_HELD, n_work=n_work, state_channels=STATE_CHANNELS, diag_channels=DIAG_CHANNELS,
        units={"position": "m", "velocity": "m/s", "rotation": "1 (body to world)", "angular_velocity": "rad/s",
               "rotor_speed": "rpm", "position_error_local": "m", "velocity_error_local": "m/s",
               "attitude_error": "1", "rate_error": "rad/s", "attitude_error_psi": "1",
               "thrust_vector": "m/s^2", "thrust_acceleration": "m/s^2", "torque": "N m",
               "rotor_command_raw": "rpm", "reference_position": "m", "reference_velocity": "m/s",
               "thrust": "N", "formation_reference": "m", "status_time": "s"},
    )


SPEC = _spec()
