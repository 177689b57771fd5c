"""Paper 000 closed loop with a sampled (digital) controller, vectorised over runs x agents.

A flight computer runs the hierarchical controller once per tick of period ``h``
(``simulation.control_rate_hz``; one physics step when unset) and holds its outputs:

* **coordinate** -- the consensus protocol (7)/(8)/(34)/(34-B)/linear evaluates
  ``v_hat_dot`` and the position-layer correction ``c = p_hat_dot - v_hat`` from the
  neighbours' virtual states at the tick;
* **track** -- the PID cascade (9)-(14) turns them into the thrust ``u`` and torques ``tau``,
  held until the next tick (zero-order hold);
* **update** -- the controller's memory advances by the exact hold discretisation of its
  own ODEs: ``v_hat += h v_hat_dot``, ``p_hat += h (v_hat + c) + h^2/2 v_hat_dot`` (exact for
  held ``c, v_hat_dot``), integrators by ``+= h * rate`` (rectangular rule);
* **derive + integrate** -- the vehicle (3)-(4) advances by classical RK4 at ``dt`` under the
  held inputs.

This is the discretisation a real implementation of the paper's controller has; it differs
from the continuous-time closed loop of :mod:`quadswarm.sim.hierarchical` by ``O(h)``
(``tests/sim/test_sampled.py`` measures the first-order convergence and the Table 2 settling
times against the continuous loop).

Layout (see ``docs/architecture.md``): every follower of every run is one *lane*.  Runs with
identical parameters form groups (one thread each, about :data:`GROUP_LANES` lanes, padded to a
multiple of :data:`W`); a group's arrays are flat, row ``c`` of lane ``q`` at ``[c * n + q]``,
and its parameters are scalars of the loops.  The vehicle RK4 step and the controller update
read and write one array in place, the form LLVM proves free of dependences and vectorises
(measured: 25 ns per lane-step for the RK4 step); a loop writing a second array, or loading
per-lane parameter rows, needs run-time alias checks LLVM gives up on and stays scalar.  The
coordination's neighbour gathers (padded ELL table ``nbr``, leader slots and padding point to
the lane itself) are such a case and are the kernel's bottleneck.  Every protocol is one
branch-free formula with coefficients from :func:`protocol_coefficients`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from .._jit import njit, njit_inline, njit_parallel
from ..control import pid as T
from ..coordination import protocols as P
from ..planning.polynomial import pp_eval
from ..vehicles import euler_drag as V
from .engine import DIVERGED_ATTITUDE, DIVERGED_NONFINITE, RUNNING
from .hierarchical import D_ETA_D, D_REF_POS, D_REF_VEL, D_TAU, D_THRUST, D_U, D_VHAT_DOT, N_STATE, X_PHAT, X_POS

W = 8               # lane padding (one 512-bit vector of float64)
GROUP_LANES = 512   # target lanes per group (one thread; fits in L2)
N_PHYS = 12         # vehicle state rows of XP: p, v, eta, eta_dot (the per-run kernel's columns 0:12)
N_CTRL = 12         # controller memory rows of XC: p_hat, v_hat, position / attitude integrators (columns 12:24)
N_HELD = 13         # held outputs: diagnostics columns 0..12 (v_hat_dot, U, u, eta_d, tau)
N_OUT = N_HELD + 6  # + integrator rates (position, attitude)
# a group's parameters (columns of PAR)
P_A1, P_A2, P_A3, P_B1, P_B2, P_EP, P_EV, P_LFF = range(8)   # protocol_coefficients
P_TS = 8                                                     # tracking values (pid.scalar_params)
P_VS = P_TS + T.N_SCALAR                                     # vehicle values (euler_drag.scalar_params)
P_LIM = P_VS + V.N_SCALAR                                    # attitude limit (rad)
N_PAR = P_LIM + 1
N_ELL = 5           # per slot: weight, leader flag, r_i - r_j (3)


def protocol_coefficients(coord: np.ndarray) -> np.ndarray:
    """Coordination rows ``(n, N_COORD)`` -> ``(8, n)``: one formula for every protocol.

    With ``S^e(x) = sum_j a_ij sig^e(x_i - x_j)`` over neighbours (leader included),
    ``v_hat_dot = -(A1 S^ev(dv) + A2 S^(2-ev)(dv) + A3 S^ep(dp)) + lff a_0`` and
    ``p_hat_dot = v_hat - (B1 S^ep(dp) + B2 S^(2-ep)(dp))``:

    * fixed-time (8): ``ep = ev = mu``, ``A = (alpha1, beta1, 0)``, ``B = (alpha2, beta2)`` (M1 names);
    * finite-time (34): ``ep = gamma1``, ``ev = gamma2``, ``A = (k2, 0, k1)``, ``B = 0``;
    * (34-B): ``ep = ev = gamma``, ``A = (k1, 0, 0)``, ``B = (k2, 0)``;
    * linear: ``ep = ev = 1``, ``A = (k_v, 0, 0)``, ``B = (k_p, 0)``.
    """
    coord = np.atleast_2d(coord)
    out = np.zeros((8, coord.shape[0]))
    for n, cp in enumerate(coord):
        proto = int(cp[P.C_PROTOCOL])
        if proto == P.FIXED_TIME:
            row = (cp[P.C_GV_MU], cp[P.C_GV_NU], 0.0, cp[P.C_GP_MU], cp[P.C_GP_NU], cp[P.C_MU], cp[P.C_MU])
        elif proto == P.FINITE_TIME:
            row = (cp[P.C_K2], 0.0, cp[P.C_K1], 0.0, 0.0, cp[P.C_GAMMA1], cp[P.C_GAMMA2])
        elif proto == P.FINITE_TIME_B:
            row = (cp[P.C_K1], 0.0, 0.0, cp[P.C_K2], 0.0, cp[P.C_GAMMA1], cp[P.C_GAMMA1])
        else:
            row = (cp[P.C_GV_MU], 0.0, 0.0, cp[P.C_GP_MU], 0.0, 1.0, 1.0)
        out[:7, n] = row
        out[P_LFF, n] = cp[P.C_LEADER_FF]
    return out


@njit_inline
def _ts(pg):
    o = P_TS
    return (pg[o], pg[o + 1], pg[o + 2], pg[o + 3], pg[o + 4], pg[o + 5], pg[o + 6], pg[o + 7], pg[o + 8],
            pg[o + 9], pg[o + 10], pg[o + 11], pg[o + 12], pg[o + 13], pg[o + 14])


@njit_inline
def _vs(pg):
    o = P_VS
    return (pg[o], pg[o + 1], pg[o + 2], pg[o + 3], pg[o + 4], pg[o + 5], pg[o + 6], pg[o + 7], pg[o + 8],
            pg[o + 9], pg[o + 10], pg[o + 11], pg[o + 12], pg[o + 13], pg[o + 14], pg[o + 15], pg[o + 16],
            pg[o + 17])


@njit
def coordinate(XC, lead, nbr, ell, pg, CV, n):
    """Coordinating layer at a tick for a group's ``n`` lanes: eqs. (7)/(8), (34), (34-B), linear.

    Arrays are flat, row ``c`` of lane ``q`` at ``[c * n + q]`` (see :func:`integrate_sampled`).

    Writes CV[0:3] = p_hat_dot - v_hat (m/s) and CV[3:6] = v_hat_dot (m/s^2).
    ``lead (3, 3)`` holds the leader's position, velocity and acceleration at the tick.
    """
    n_slot = nbr.size // n
    XB, EB, NB, OB = XC, ell, nbr, CV
    ep, ev, lff = pg[P_EP], pg[P_EV], pg[P_LFF]
    a1c, a2c, a3c, b1c, b2c = pg[P_A1], pg[P_A2], pg[P_A3], pg[P_B1], pg[P_B2]
    for k in range(3):
        p0k, v0k, a0k = lead[0, k], lead[1, k], lead[2, k]
        for q in range(n):
                pi = XB[k * n + q]
                vi = XB[(3 + k) * n + q]
                sp1 = 0.0
                sp2 = 0.0
                sv1 = 0.0
                sv2 = 0.0
                for m in range(n_slot):
                    j = NB[m * n + q]
                    w = EB[(N_ELL * m) * n + q]
                    lead_slot = EB[(N_ELL * m + 1) * n + q] > 0.0
                    pj = p0k if lead_slot else XC[k * n + j]
                    vj = v0k if lead_slot else XC[(3 + k) * n + j]
                    a1, a2 = P.sig_pair_select((pi - pj) - EB[(N_ELL * m + 2 + k) * n + q], ep)
                    b1, b2 = P.sig_pair_select(vi - vj, ev)
                    sp1 += w * a1
                    sp2 += w * a2
                    sv1 += w * b1
                    sv2 += w * b2
                OB[k * n + q] = -(b1c * sp1 + b2c * sp2)
                OB[(3 + k) * n + q] = lff * a0k - (a1c * sv1 + a2c * sv2 + a3c * sp1)


@njit
def track(XP, XC, CV, pg, OUT, n):
    """Tracking layer (9)-(14) at a tick for the lanes of a group.

    Writes ``OUT (19, L)``: the held outputs (``v_hat_dot, U, u, eta_d, tau`` in the diagnostics
    order) and the integrator rates (position, attitude).
    """
    PB, CB, VB, OB = XP, XC, CV, OUT
    ts, vs = _ts(pg), _vs(pg)
    psi_d = pg[P_TS + 14]
    for q in range(n):
            vdx, vdy, vdz = VB[3 * n + q], VB[4 * n + q], VB[5 * n + q]
            px, py, pz = PB[q], PB[n + q], PB[2 * n + q]
            vx, vy, vz = PB[3 * n + q], PB[4 * n + q], PB[5 * n + q]
            ux, uy, uz, u, phi_d, theta_d, t0, t1, t2, d0, d1, d2, d3, d4, d5 = T.track_scalar(
                CB[q] - px, CB[n + q] - py, CB[2 * n + q] - pz,
                CB[3 * n + q] - vx, CB[4 * n + q] - vy, CB[5 * n + q] - vz,
                CB[6 * n + q], CB[7 * n + q], CB[8 * n + q], vx, vy, vz, vdx, vdy, vdz,
                PB[6 * n + q], PB[7 * n + q], PB[8 * n + q], PB[9 * n + q], PB[10 * n + q], PB[11 * n + q],
                CB[9 * n + q], CB[10 * n + q], CB[11 * n + q], ts, vs)
            OB[D_VHAT_DOT * n + q] = vdx
            OB[(D_VHAT_DOT + 1) * n + q] = vdy
            OB[(D_VHAT_DOT + 2) * n + q] = vdz
            OB[D_U * n + q] = ux
            OB[(D_U + 1) * n + q] = uy
            OB[(D_U + 2) * n + q] = uz
            OB[D_THRUST * n + q] = u
            OB[D_ETA_D * n + q] = phi_d
            OB[(D_ETA_D + 1) * n + q] = theta_d
            OB[(D_ETA_D + 2) * n + q] = psi_d
            OB[D_TAU * n + q] = t0
            OB[(D_TAU + 1) * n + q] = t1
            OB[(D_TAU + 2) * n + q] = t2
            OB[N_HELD * n + q] = d0
            OB[(N_HELD + 1) * n + q] = d1
            OB[(N_HELD + 2) * n + q] = d2
            OB[(N_HELD + 3) * n + q] = d3
            OB[(N_HELD + 4) * n + q] = d4
            OB[(N_HELD + 5) * n + q] = d5


@njit
def update(XC, CV, OUT, h, n):
    """Controller memory from one tick to the next (exact hold of the virtual layer,
    rectangular integrators; see the module docstring), in place."""
    hh = 0.5 * h * h
    CB, VB, OB, NB = XC, CV, OUT, XC
    for k in range(3):
            for q in range(n):
                vh = CB[(3 + k) * n + q]
                vd = VB[(3 + k) * n + q]
                NB[k * n + q] = CB[k * n + q] + h * (vh + VB[k * n + q]) + hh * vd
                NB[(3 + k) * n + q] = vh + h * vd
                NB[(6 + k) * n + q] = CB[(6 + k) * n + q] + h * OB[(N_HELD + k) * n + q]
                NB[(9 + k) * n + q] = CB[(9 + k) * n + q] + h * OB[(N_HELD + 3 + k) * n + q]


@njit
def derive_integrate(XP, OUT, pg, dt, n):
    """One RK4 step of the vehicles (3)-(4) of a group's lanes under the held ``u, tau``, in place
    (a loop that reads and writes one array at ``[c * n + q]`` is one LLVM can prove free of
    dependences; a second output array would need run-time alias checks it gives up on)."""
    h2 = 0.5 * dt
    h6 = dt / 6.0
    XB, OB, NB = XP, OUT, XP
    vs = _vs(pg)
    for q in range(n):
            u, t0, t1, t2 = OB[D_THRUST * n + q], OB[D_TAU * n + q], OB[(D_TAU + 1) * n + q], OB[(D_TAU + 2) * n + q]
            vx, vy, vz = XB[3 * n + q], XB[4 * n + q], XB[5 * n + q]
            e0, e1, e2 = XB[6 * n + q], XB[7 * n + q], XB[8 * n + q]
            r0, r1, r2 = XB[9 * n + q], XB[10 * n + q], XB[11 * n + q]
            a1 = V.derivative_scalar(vx, vy, vz, e0, e1, e2, r0, r1, r2, u, t0, t1, t2, vs)
            v2 = (vx + h2 * a1[0], vy + h2 * a1[1], vz + h2 * a1[2])
            w2 = (r0 + h2 * a1[3], r1 + h2 * a1[4], r2 + h2 * a1[5])
            a2 = V.derivative_scalar(v2[0], v2[1], v2[2], e0 + h2 * r0, e1 + h2 * r1, e2 + h2 * r2,
                                     w2[0], w2[1], w2[2], u, t0, t1, t2, vs)
            v3 = (vx + h2 * a2[0], vy + h2 * a2[1], vz + h2 * a2[2])
            w3 = (r0 + h2 * a2[3], r1 + h2 * a2[4], r2 + h2 * a2[5])
            a3 = V.derivative_scalar(v3[0], v3[1], v3[2], e0 + h2 * w2[0], e1 + h2 * w2[1], e2 + h2 * w2[2],
                                     w3[0], w3[1], w3[2], u, t0, t1, t2, vs)
            v4 = (vx + dt * a3[0], vy + dt * a3[1], vz + dt * a3[2])
            w4 = (r0 + dt * a3[3], r1 + dt * a3[4], r2 + dt * a3[5])
            a4 = V.derivative_scalar(v4[0], v4[1], v4[2], e0 + dt * w3[0], e1 + dt * w3[1], e2 + dt * w3[2],
                                     w4[0], w4[1], w4[2], u, t0, t1, t2, vs)
            NB[0 * n + q] = XB[0 * n + q] + h6 * (vx + 2.0 * (v2[0] + v3[0]) + v4[0])
            NB[1 * n + q] = XB[1 * n + q] + h6 * (vy + 2.0 * (v2[1] + v3[1]) + v4[1])
            NB[2 * n + q] = XB[2 * n + q] + h6 * (vz + 2.0 * (v2[2] + v3[2]) + v4[2])
            NB[3 * n + q] = vx + h6 * (a1[0] + 2.0 * (a2[0] + a3[0]) + a4[0])
            NB[4 * n + q] = vy + h6 * (a1[1] + 2.0 * (a2[1] + a3[1]) + a4[1])
            NB[5 * n + q] = vz + h6 * (a1[2] + 2.0 * (a2[2] + a3[2]) + a4[2])
            NB[6 * n + q] = e0 + h6 * (r0 + 2.0 * (w2[0] + w3[0]) + w4[0])
            NB[7 * n + q] = e1 + h6 * (r1 + 2.0 * (w2[1] + w3[1]) + w4[1])
            NB[8 * n + q] = e2 + h6 * (r2 + 2.0 * (w2[2] + w3[2]) + w4[2])
            NB[9 * n + q] = r0 + h6 * (a1[3] + 2.0 * (a2[3] + a3[3]) + a4[3])
            NB[10 * n + q] = r1 + h6 * (a1[4] + 2.0 * (a2[4] + a3[4]) + a4[4])
            NB[11 * n + q] = r2 + h6 * (a1[5] + 2.0 * (a2[5] + a3[5]) + a4[5])


@njit
def _check(XP, XC, pg, run_of, agent_of, lane0_of_run, lane1_of_run, flags, t, status, status_time,
           status_agent, n):
    """Divergence of the runs of a group's lanes after a step (a diverged run is set to NaN):
    a non-finite state, or ``|phi|``/``|theta|`` beyond the limit."""
    any_bad = 0
    PB, CB, FB = XP, XC, flags
    lim = pg[P_LIM]
    for q in range(n):
            tot = 0.0
            for c in range(N_PHYS):
                tot += PB[c * n + q] + CB[c * n + q]
            bad_att = not (abs(PB[6 * n + q]) <= lim and abs(PB[7 * n + q]) <= lim)
            code = DIVERGED_NONFINITE if not np.isfinite(tot) else (DIVERGED_ATTITUDE if bad_att else RUNNING)
            FB[q] = code
            any_bad = max(any_bad, code)
    if any_bad == RUNNING:
        return
    for q in range(n):
        r = run_of[q]
        if flags[q] == RUNNING or r < 0 or status[r] != RUNNING:
            continue
        code = flags[q]
        agent = agent_of[q]
        for ln in range(lane0_of_run[r], lane1_of_run[r]):   # the non-finite check wins, as per run
            if flags[ln] == DIVERGED_NONFINITE and code != DIVERGED_NONFINITE:
                code = DIVERGED_NONFINITE
                agent = agent_of[ln]
        status[r] = code
        status_time[r] = t
        status_agent[r] = agent
        for ln in range(lane0_of_run[r], lane1_of_run[r]):
            for c in range(N_PHYS):
                XP[c * n + ln] = np.nan
                XC[c * n + ln] = np.nan


@njit
def _record(rec, kk, XP, XC, OUT, lead, OFF, run_of, agent_of, run_ids, r0, r1, lead_rows, chan_idx, status, n):
    """Recorded channels of runs ``run_ids[r0:r1]`` (leader rows from the plan) and of the group's lanes."""
    for m in range(r0, r1):
        r = run_ids[m]
        for c in range(chan_idx.size):
            ci = chan_idx[c]
            if ci < N_STATE:
                v = lead_rows[r, ci]
                for k in range(3):
                    if ci == X_POS + k or ci == X_PHAT + k:
                        v = lead[0, k]
                    elif ci == X_POS + 3 + k or ci == X_PHAT + 3 + k:
                        v = lead[1, k]
            else:
                d = ci - N_STATE
                v = 0.0
                for k in range(3):
                    if d == D_REF_POS + k:
                        v = lead[0, k]
                    elif d == D_REF_VEL + k:
                        v = lead[1, k]
            rec[kk, r, 0, c] = v if status[r] == RUNNING else np.nan
    for lane in range(n):
        r = run_of[lane]
        if r < 0:
            continue
        i = agent_of[lane]
        for c in range(chan_idx.size):
            ci = chan_idx[c]
            if ci < N_PHYS:
                v = XP[ci * n + lane]
            elif ci < N_STATE:
                v = XC[(ci - N_PHYS) * n + lane]
            else:
                d = ci - N_STATE
                if d < D_REF_POS:
                    v = OUT[d * n + lane]
                elif d < D_REF_VEL:
                    v = lead[0, d - D_REF_POS] + OFF[(d - D_REF_POS) * n + lane]
                else:
                    v = lead[1, d - D_REF_VEL]
            rec[kk, r, i, c] = v


@njit
def _tick(XP, XC, lead, nbr, ell, pg, CV, OUT, n):
    coordinate(XC, lead, nbr, ell, pg, CV, n)
    track(XP, XC, CV, pg, OUT, n)


@njit_parallel
def integrate_sampled(breaks, coeffs, nbr, ell, PAR, OFF, XP, XC, OUT, group_runs, run_ids, run_of, agent_of,
                      lane0_of_run, lane1_of_run, lead_rows, t0, dt, ctrl_every, s0, s1, n_total, rec_every,
                      chan_idx, rec, status, status_time, status_agent):
    """Advance every lane from global step ``s0`` to ``s1``; one thread per group of runs.

    Arrays are group-major, ``(G, rows, n)`` with ``n % W == 0`` lanes per group (so every
    ``XP[g]`` is C-contiguous and the lane loops vectorise): ``XP (G, 12, n)``, ``XC (G, 12, n)``
    and ``OUT (G, 19, n)`` persist across calls (a split simulation equals one call).  A
    controller tick happens at every step ``s`` with ``s % ctrl_every == 0`` (period
    ``h = ctrl_every dt``).  Other arguments as :func:`quadswarm.sim.engine._integrate`; the ELL
    table and per-lane values come from :func:`lane_layout`.
    """
    h = ctrl_every * dt
    n = OFF.shape[1] // 3
    for g in prange(XP.shape[0]):
        r0, r1 = group_runs[g], group_runs[g + 1]
        xp, xc, out, par, el, nb, off = XP[g], XC[g], OUT[g], PAR[g], ell[g], nbr[g], OFF[g]
        ro, ao = run_of[g], agent_of[g]
        cv = np.zeros(6 * n)
        flags = np.zeros(n, dtype=np.int64)
        lead = np.zeros((3, 3))
        for s in range(s0, s1):
            t = t0 + s * dt
            tick = s % ctrl_every == 0
            if tick or s % rec_every == 0:
                pp_eval(breaks, coeffs, t, 2, lead)
            if tick:
                _tick(xp, xc, lead, nb, el, par, cv, out, n)
            if s % rec_every == 0:
                _record(rec, s // rec_every, xp, xc, out, lead, off, ro, ao, run_ids, r0, r1, lead_rows, chan_idx,
                        status, n)
            if tick:
                update(xc, cv, out, h, n)
            derive_integrate(xp, out, par, dt, n)
            _check(xp, xc, par, ro, ao, lane0_of_run, lane1_of_run, flags, t + dt, status, status_time, status_agent,
                   n)
        if s1 == n_total and n_total % rec_every == 0:
            t = t0 + n_total * dt
            pp_eval(breaks, coeffs, t, 2, lead)
            if n_total % ctrl_every == 0:
                _tick(xp, xc, lead, nb, el, par, cv, out, n)
            _record(rec, n_total // rec_every, xp, xc, out, lead, off, ro, ao, run_ids, r0, r1, lead_rows, chan_idx,
                    status, n)


def lane_layout(runs, group_lanes: int = GROUP_LANES) -> dict[str, np.ndarray]:
    """Lanes, groups, the ELL neighbour table and the parameters of a paper-000 run set.

    Every follower ``i >= 1`` of run ``r`` is a lane.  A group holds whole runs with identical
    parameter rows (protocol, gains, vehicle, limit; offsets and initial states may differ), at
    most about ``group_lanes`` lanes, padded to ``n`` lanes (a multiple of :data:`W`) with inert
    lanes (weight 0, ``run_of = -1``).  Arrays are group-major ``(G, rows, n)``; ``nbr`` holds
    lane indices local to the group (leader slots and padding: the lane itself); ``PAR (G, N_PAR)``
    holds each group's parameters -- scalars of the lane loops, which is what lets LLVM
    vectorise them (per-lane parameter rows would need too many run-time alias checks).
    """
    indptr, indices, weights = runs.topology.csr()
    n_runs, n1 = runs.x0.shape[0], runs.x0.shape[1]
    nf = n1 - 1
    k_slots = max(1, int(np.diff(indptr)[1:].max()))
    per_group = max(1, group_lanes // nf)
    keys: dict[bytes, list[int]] = {}
    for r in range(n_runs):
        key = (runs.coord[r].tobytes() + runs.track[r].tobytes() + runs.vehicle[r].tobytes()
               + runs.limits[r].tobytes())
        keys.setdefault(key, []).append(r)
    chunks = [members[a:a + per_group] for members in keys.values() for a in range(0, len(members), per_group)]
    n_groups = len(chunks)
    n = int(math.ceil(max(len(c) for c in chunks) * nf / W) * W)
    # the follower graph of one run in ELL form (follower index - 1; own index for leader / padding)
    slot_j = np.repeat(np.arange(nf)[None], k_slots, 0)
    slot_e = np.zeros((N_ELL * k_slots, nf))
    slot_n = np.full((k_slots, nf), -1)
    for i in range(1, n1):
        for slot, m in enumerate(range(indptr[i], indptr[i + 1])):
            j = indices[m]
            slot_j[slot, i - 1] = i - 1 if j == 0 else j - 1
            slot_e[N_ELL * slot, i - 1] = weights[m]
            slot_e[N_ELL * slot + 1, i - 1] = 1.0 if j == 0 else 0.0
            slot_n[slot, i - 1] = j
    run_of = np.full((n_groups, n), -1, np.int64)
    agent_of = np.ones((n_groups, n), np.int64)
    nbr = np.repeat(np.arange(n, dtype=np.int64)[None, None], k_slots, 1).repeat(n_groups, 0)
    ell = np.zeros((n_groups, N_ELL * k_slots, n))
    off_l = np.zeros((n_groups, 3, n))
    lane0 = np.zeros(n_runs, np.int64)
    par = np.zeros((n_groups, N_PAR))
    for g, chunk in enumerate(chunks):
        r_first = chunk[0]
        par[g, :P_TS] = protocol_coefficients(runs.coord[r_first])[:, 0]
        par[g, P_TS:P_VS] = T.scalar_params(np.ascontiguousarray(runs.track[r_first]))
        par[g, P_VS:P_LIM] = V.scalar_params(np.ascontiguousarray(runs.vehicle[r_first]))
        par[g, P_LIM] = runs.limits[r_first, 0]
        for m, r in enumerate(chunk):
            lanes = m * nf + np.arange(nf)
            lane0[r] = lanes[0]
            run_of[g, lanes], agent_of[g, lanes] = r, np.arange(1, n1)
            nbr[g][:, lanes] = lanes[0] + slot_j
            ell[g][:, lanes] = slot_e
            off = runs.offsets[r]
            off_l[g][:, lanes] = off[1:].T
            for slot in range(k_slots):
                has = slot_n[slot] >= 0
                diff = off[1:] - off[np.maximum(slot_n[slot], 0)]
                ell[g, N_ELL * slot + 2:N_ELL * slot + 5, lanes] = np.where(has[:, None], diff, 0.0)
    order = [r for c in chunks for r in c]
    group_runs = np.cumsum([0] + [len(c) for c in chunks]).astype(np.int64)
    flat = (n_groups, -1)
    return {"nbr": nbr.reshape(flat), "ell": ell.reshape(flat), "PAR": par, "OFF": off_l.reshape(flat),
            "group_runs": group_runs, "n": n,
            "run_ids": np.asarray(order, np.int64), "run_of": run_of, "agent_of": agent_of,
            "lane0_of_run": lane0, "lane1_of_run": lane0 + nf}


def run_sampled(runs, x: np.ndarray, rec: np.ndarray, chan_idx: np.ndarray, dt: float, n_total: int,
                rec_every: int, ctrl_every: int, bounds: np.ndarray, status: np.ndarray, status_time: np.ndarray,
                status_agent: np.ndarray, bar=None) -> None:
    """Simulate a paper-000 run set with the sampled controller: all runs in one call sequence.

    ``x (R, N+1, S)`` and ``rec (n_rec, R, N+1, C)`` are filled in place like the per-run engine.
    """
    lay = lane_layout(runs)
    ro, ao = lay["run_of"], lay["agent_of"]
    src = np.where(ro >= 0, ro, lay["run_ids"][lay["group_runs"][:-1]][:, None])   # padding: the group's first run
    X = np.moveaxis(x[src, ao], 2, 1)                                              # (G, S, n)
    n_groups, n = X.shape[0], X.shape[2]
    XP = np.ascontiguousarray(X[:, :N_PHYS]).reshape(n_groups, -1)                 # flat rows: [c * n + q]
    XC = np.ascontiguousarray(X[:, N_PHYS:N_STATE]).reshape(n_groups, -1)
    OUT = np.zeros((n_groups, N_OUT * n))
    lead_rows = np.ascontiguousarray(x[:, 0, :N_STATE])
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        integrate_sampled(runs.leader.breaks, runs.leader.coeffs, lay["nbr"], lay["ell"], lay["PAR"], lay["OFF"],
                          XP, XC, OUT, lay["group_runs"], lay["run_ids"], lay["run_of"], lay["agent_of"],
                          lay["lane0_of_run"], lay["lane1_of_run"], lead_rows, 0.0, dt, ctrl_every, int(a), int(b),
                          n_total, rec_every, chan_idx, rec, status, status_time, status_agent)
        if bar is not None:
            bar.update(int(b - a))
    real = ro >= 0
    x[ro[real], ao[real], :N_PHYS] = np.moveaxis(XP.reshape(n_groups, N_PHYS, n), 1, 2)[real]
    x[ro[real], ao[real], N_PHYS:N_STATE] = np.moveaxis(XC.reshape(n_groups, N_CTRL, n), 1, 2)[real]
    lead = np.zeros((3, 3))
    pp_eval(runs.leader.breaks, runs.leader.coeffs, n_total * dt, 2, lead)   # the leader row at the end
    for k0 in (X_POS, X_PHAT):
        x[:, 0, k0:k0 + 3] = lead[0]
        x[:, 0, k0 + 3:k0 + 6] = lead[1]
