"""Paper 000 closed loop, vectorised over runs: the batched ("lanes") kernel.

The same equations as :mod:`quadswarm.sim.hierarchical` -- coordination (7)/(8)/(34)/(34-B)/
linear, tracking (9)-(14), vehicle (3)-(4), RK4 -- laid out with runs innermost
(``x[state, agent, run]``) so that every per-agent stage is a loop over runs that LLVM turns
into SIMD code.  Elementary functions come from :mod:`quadswarm._vmath` (inlinable), since
libm calls would keep the loops scalar.  Blocks of runs are distributed over threads.

Used by :func:`quadswarm.sim.runner.simulate` for paper-000 batches with a continuous-time
controller and one protocol (the runner groups runs by protocol).  It agrees with the
per-run kernel to rounding (``tests/sim/test_lanes.py``).
"""

from __future__ import annotations

import numpy as np
from numba import prange

from .._jit import njit, njit_parallel
from ..control import pid as T
from ..coordination import protocols as P
from ..planning.polynomial import pp_eval
from ..vehicles import euler_drag as V
from .engine import DIVERGED_ATTITUDE, DIVERGED_NONFINITE, RUNNING
from .hierarchical import (
    D_ETA_D,
    D_REF_POS,
    D_REF_VEL,
    D_TAU,
    D_THRUST,
    D_U,
    D_VHAT_DOT,
    N_DIAG,
    X_ETA,
    X_IATT,
    X_IPOS,
    X_PHAT,
    X_POS,
    X_RATE,
    X_VEL,
    X_VHAT,
)

BLOCK = 64  # runs per block (one thread works on one block at a time)


@njit
def _rhs(t, x, dx, diag, acc, vdot, lead, breaks, coeffs, indptr, indices, weights, off, cp, tp, vp, proto):
    """Right-hand side of a block of runs with common parameters.

    ``x, dx (S, N+1, nb)``, ``diag (D, N+1, nb)``; ``off (N+1, 3)``, ``cp``, ``tp``, ``vp`` are
    the parameter rows shared by the block.  Every parameter is read into a local first, so
    the loops over runs read only the state and write only ``dx``/``diag`` (few alias checks:
    LLVM vectorises them).
    """
    nb = x.shape[2]
    n1 = x.shape[1]
    pp_eval(breaks, coeffs, t, 2, lead)
    mu = cp[P.C_MU]
    gv_mu, gv_nu, gp_mu, gp_nu = cp[P.C_GV_MU], cp[P.C_GV_NU], cp[P.C_GP_MU], cp[P.C_GP_NU]
    ck1, ck2, g1, g2, lff = cp[P.C_K1], cp[P.C_K2], cp[P.C_GAMMA1], cp[P.C_GAMMA2], cp[P.C_LEADER_FF]
    ts, vs = T.scalar_params(tp), V.scalar_params(vp)
    psi_d = tp[T.T_PSI_D]
    for c in range(x.shape[0]):
        for r in range(nb):
            dx[c, 0, r] = 0.0
    for k in range(3):
        lp, lv = lead[0, k], lead[1, k]
        for r in range(nb):
            diag[D_REF_POS + k, 0, r] = lp
            diag[D_REF_VEL + k, 0, r] = lv
    for i in range(1, n1):
        # ---------------------------------------------------------------- coordinate
        for k in range(3):
            p0k, v0k, a0k = lead[0, k], lead[1, k], lead[2, k]
            oi = off[i, k]
            for q in range(4):
                for r in range(nb):
                    acc[q, r] = 0.0
            for n in range(indptr[i], indptr[i + 1]):
                j = indices[n]
                w = weights[n]
                # the leader's "virtual state" is its trajectory: shift by p0 instead of reading row j
                oj = oi + p0k - off[j, k] if j == 0 else oi - off[j, k]
                cv = v0k if j == 0 else 0.0
                jj = 0 if j == 0 else j
                sel = 0.0 if j == 0 else 1.0
                if proto == P.FIXED_TIME:
                    for r in range(nb):
                        dp = x[X_PHAT + k, i, r] - sel * x[X_PHAT + k, jj, r] - oj
                        dv = x[X_VHAT + k, i, r] - sel * x[X_VHAT + k, jj, r] - cv
                        s1, s2 = P.sig_pair_select(dp, mu)
                        acc[0, r] += w * s1
                        acc[1, r] += w * s2
                        s1, s2 = P.sig_pair_select(dv, mu)
                        acc[2, r] += w * s1
                        acc[3, r] += w * s2
                elif proto == P.FINITE_TIME:
                    for r in range(nb):
                        dp = x[X_PHAT + k, i, r] - sel * x[X_PHAT + k, jj, r] - oj
                        dv = x[X_VHAT + k, i, r] - sel * x[X_VHAT + k, jj, r] - cv
                        acc[0, r] += w * P.sig_select(dp, g1)
                        acc[2, r] += w * P.sig_select(dv, g2)
                elif proto == P.FINITE_TIME_B:
                    for r in range(nb):
                        dp = x[X_PHAT + k, i, r] - sel * x[X_PHAT + k, jj, r] - oj
                        dv = x[X_VHAT + k, i, r] - sel * x[X_VHAT + k, jj, r] - cv
                        acc[0, r] += w * P.sig_select(dp, g1)
                        acc[2, r] += w * P.sig_select(dv, g1)
                else:
                    for r in range(nb):
                        acc[0, r] += w * (x[X_PHAT + k, i, r] - sel * x[X_PHAT + k, jj, r] - oj)
                        acc[2, r] += w * (x[X_VHAT + k, i, r] - sel * x[X_VHAT + k, jj, r] - cv)
            for r in range(nb):
                vh = x[X_VHAT + k, i, r]
                if proto == P.FIXED_TIME:
                    vd = -gv_mu * acc[2, r] - gv_nu * acc[3, r]
                    pd = vh - gp_mu * acc[0, r] - gp_nu * acc[1, r]
                elif proto == P.FINITE_TIME:
                    vd = -ck1 * acc[0, r] - ck2 * acc[2, r]
                    pd = vh
                elif proto == P.FINITE_TIME_B:
                    vd = -ck1 * acc[2, r]
                    pd = vh - ck2 * acc[0, r]
                else:
                    vd = -gv_mu * acc[2, r]
                    pd = vh - gp_mu * acc[0, r]
                vd += lff * a0k
                dx[X_PHAT + k, i, r] = pd
                dx[X_VHAT + k, i, r] = vd
                vdot[k, r] = vd
        # ---------------------------------------------------------------- track + derive
        r0x, r0y, r0z = lead[0, 0] + off[i, 0], lead[0, 1] + off[i, 1], lead[0, 2] + off[i, 2]
        l1x, l1y, l1z = lead[1, 0], lead[1, 1], lead[1, 2]
        for r in range(nb):
            px, py, pz = x[X_POS, i, r], x[X_POS + 1, i, r], x[X_POS + 2, i, r]
            vx, vy, vz = x[X_VEL, i, r], x[X_VEL + 1, i, r], x[X_VEL + 2, i, r]
            phi, th, psi = x[X_ETA, i, r], x[X_ETA + 1, i, r], x[X_ETA + 2, i, r]
            dphi, dth, dpsi = x[X_RATE, i, r], x[X_RATE + 1, i, r], x[X_RATE + 2, i, r]
            vdx, vdy, vdz = vdot[0, r], vdot[1, r], vdot[2, r]
            # eqs. (9)-(14), then (3)-(4)
            ux, uy, uz, u, phi_d, theta_d, t0_, t1_, t2_, dipx, dipy, dipz, dia0, dia1, dia2 = T.track_scalar(
                x[X_PHAT, i, r] - px, x[X_PHAT + 1, i, r] - py, x[X_PHAT + 2, i, r] - pz,
                x[X_VHAT, i, r] - vx, x[X_VHAT + 1, i, r] - vy, x[X_VHAT + 2, i, r] - vz,
                x[X_IPOS, i, r], x[X_IPOS + 1, i, r], x[X_IPOS + 2, i, r], vx, vy, vz, vdx, vdy, vdz,
                phi, th, psi, dphi, dth, dpsi, x[X_IATT, i, r], x[X_IATT + 1, i, r], x[X_IATT + 2, i, r], ts, vs)
            ax, ay, az, aphi, ath, apsi = V.derivative_scalar(vx, vy, vz, phi, th, psi, dphi, dth, dpsi, u,
                                                              t0_, t1_, t2_, vs)
            dx[X_POS, i, r] = vx
            dx[X_POS + 1, i, r] = vy
            dx[X_POS + 2, i, r] = vz
            dx[X_VEL, i, r] = ax
            dx[X_VEL + 1, i, r] = ay
            dx[X_VEL + 2, i, r] = az
            dx[X_ETA, i, r] = dphi
            dx[X_ETA + 1, i, r] = dth
            dx[X_ETA + 2, i, r] = dpsi
            dx[X_RATE, i, r] = aphi
            dx[X_RATE + 1, i, r] = ath
            dx[X_RATE + 2, i, r] = apsi
            dx[X_IPOS, i, r] = dipx
            dx[X_IPOS + 1, i, r] = dipy
            dx[X_IPOS + 2, i, r] = dipz
            dx[X_IATT, i, r] = dia0
            dx[X_IATT + 1, i, r] = dia1
            dx[X_IATT + 2, i, r] = dia2
            diag[D_VHAT_DOT, i, r] = vdx
            diag[D_VHAT_DOT + 1, i, r] = vdy
            diag[D_VHAT_DOT + 2, i, r] = vdz
            diag[D_U, i, r] = ux
            diag[D_U + 1, i, r] = uy
            diag[D_U + 2, i, r] = uz
            diag[D_THRUST, i, r] = u
            diag[D_ETA_D, i, r] = phi_d
            diag[D_ETA_D + 1, i, r] = theta_d
            diag[D_ETA_D + 2, i, r] = psi_d
            diag[D_TAU, i, r] = t0_
            diag[D_TAU + 1, i, r] = t1_
            diag[D_TAU + 2, i, r] = t2_
            diag[D_REF_POS, i, r] = r0x
            diag[D_REF_POS + 1, i, r] = r0y
            diag[D_REF_POS + 2, i, r] = r0z
            diag[D_REF_VEL, i, r] = l1x
            diag[D_REF_VEL + 1, i, r] = l1y
            diag[D_REF_VEL + 2, i, r] = l1z


@njit
def _record(rec, kk, r0, x, diag, chan_idx, n_state):
    for r in range(x.shape[2]):
        for i in range(x.shape[1]):
            for c in range(chan_idx.size):
                ci = chan_idx[c]
                rec[kk, r0 + r, i, c] = x[ci, i, r] if ci < n_state else diag[ci - n_state, i, r]


@njit_parallel
def integrate_lanes(breaks, coeffs, indptr, indices, weights, off, cp, tp, vp, limits, proto, X, t0, dt, s0, s1,
                    n_total, rec_every, chan_idx, rec, status, status_time, status_agent):
    """RK4 over all runs, blocks of :data:`BLOCK` runs per thread, runs innermost.

    ``X (S, N+1, R)`` is advanced in place; ``off (N+1, 3)``, ``cp (N_COORD,)``,
    ``tp (N_TRACK,)``, ``vp (N_VEHICLE,)``, ``limits`` (rad) and ``proto`` are shared by all
    runs of the call.  Other arguments as :func:`engine._integrate`.
    """
    n_state, n1, n_runs = X.shape
    n_blocks = (n_runs + BLOCK - 1) // BLOCK
    for b in prange(n_blocks):
        r0 = b * BLOCK
        nb = min(BLOCK, n_runs - r0)
        x = np.empty((n_state, n1, nb))
        for c in range(n_state):
            for i in range(n1):
                for r in range(nb):
                    x[c, i, r] = X[c, i, r0 + r]
        k1 = np.zeros((n_state, n1, nb))
        k2 = np.zeros((n_state, n1, nb))
        k3 = np.zeros((n_state, n1, nb))
        k4 = np.zeros((n_state, n1, nb))
        xs = np.zeros((n_state, n1, nb))
        diag = np.zeros((N_DIAG, n1, nb))
        acc = np.zeros((4, nb))
        vdot = np.zeros((3, nb))
        lead = np.zeros((3, 3))
        h2 = 0.5 * dt
        for s in range(s0, s1):
            t = t0 + s * dt
            _rhs(t, x, k1, diag, acc, vdot, lead, breaks, coeffs, indptr, indices, weights, off, cp, tp, vp, proto)
            if s % rec_every == 0:
                _record(rec, s // rec_every, r0, x, diag, chan_idx, n_state)
            for c in range(n_state):
                for i in range(n1):
                    for r in range(nb):
                        xs[c, i, r] = x[c, i, r] + h2 * k1[c, i, r]
            _rhs(t + h2, xs, k2, diag, acc, vdot, lead, breaks, coeffs, indptr, indices, weights, off, cp, tp, vp,
                 proto)
            for c in range(n_state):
                for i in range(n1):
                    for r in range(nb):
                        xs[c, i, r] = x[c, i, r] + h2 * k2[c, i, r]
            _rhs(t + h2, xs, k3, diag, acc, vdot, lead, breaks, coeffs, indptr, indices, weights, off, cp, tp, vp,
                 proto)
            for c in range(n_state):
                for i in range(n1):
                    for r in range(nb):
                        xs[c, i, r] = x[c, i, r] + dt * k3[c, i, r]
            _rhs(t + dt, xs, k4, diag, acc, vdot, lead, breaks, coeffs, indptr, indices, weights, off, cp, tp, vp,
                 proto)
            for c in range(n_state):
                for i in range(n1):
                    for r in range(nb):
                        x[c, i, r] += dt / 6.0 * (k1[c, i, r] + 2.0 * (k2[c, i, r] + k3[c, i, r]) + k4[c, i, r])
            # post step: the prescribed leader, divergence per run (a diverged run is set to NaN)
            pp_eval(breaks, coeffs, t + dt, 2, lead)
            for k in range(3):
                for r in range(nb):
                    if status[r0 + r] == RUNNING:
                        x[X_POS + k, 0, r] = lead[0, k]
                        x[X_VEL + k, 0, r] = lead[1, k]
                        x[X_PHAT + k, 0, r] = lead[0, k]
                        x[X_VHAT + k, 0, r] = lead[1, k]
            for r in range(nb):
                rr = r0 + r
                if status[rr] != RUNNING:
                    continue
                code = RUNNING
                agent = -1
                for i in range(1, n1):
                    if abs(x[X_ETA, i, r]) > limits or abs(x[X_ETA + 1, i, r]) > limits:
                        code = DIVERGED_ATTITUDE
                        agent = i
                        break
                for i in range(n1):
                    for c in range(n_state):
                        if not np.isfinite(x[c, i, r]):
                            code = DIVERGED_NONFINITE
                            agent = i
                if code != RUNNING:
                    status[rr] = code
                    status_time[rr] = t + dt
                    status_agent[rr] = agent
                    for c in range(n_state):
                        for i in range(n1):
                            x[c, i, r] = np.nan
        if s1 == n_total and n_total % rec_every == 0:
            t = t0 + n_total * dt
            _rhs(t, x, k1, diag, acc, vdot, lead, breaks, coeffs, indptr, indices, weights, off, cp, tp, vp, proto)
            _record(rec, n_total // rec_every, r0, x, diag, chan_idx, n_state)
        for c in range(n_state):
            for i in range(n1):
                for r in range(nb):
                    X[c, i, r0 + r] = x[c, i, r]


def run_lanes(runs, x: np.ndarray, rec: np.ndarray, chan_idx: np.ndarray, dt: float, n_total: int, rec_every: int,
              bounds: np.ndarray, status: np.ndarray, status_time: np.ndarray, status_agent: np.ndarray,
              bar=None) -> None:
    """Simulate a paper-000 run set with :func:`integrate_lanes`, one call sequence per protocol.

    ``x (R, N+1, S)`` and ``rec (n_rec, R, N+1, C)`` are filled in place like the per-run engine.
    """
    indptr, indices, weights = runs.topology.csr()
    # groups of runs with identical parameters (protocol, gains, vehicle, offsets, limit): inside a
    # group every parameter is a scalar of the loops over runs
    keys = [runs.coord[r].tobytes() + runs.track[r].tobytes() + runs.vehicle[r].tobytes()
            + runs.offsets[r].tobytes() + runs.limits[r].tobytes() for r in range(x.shape[0])]
    groups: dict[bytes, list[int]] = {}
    for r, key in enumerate(keys):
        groups.setdefault(key, []).append(r)
    for members in groups.values():
        idx = np.asarray(members)
        r0 = idx[0]
        X = np.ascontiguousarray(np.transpose(x[idx], (2, 1, 0)))
        rg = np.full((rec.shape[0], idx.size, rec.shape[2], rec.shape[3]), np.nan, dtype=rec.dtype)
        st, stt, sta = status[idx].copy(), status_time[idx].copy(), status_agent[idx].copy()
        for a, b in zip(bounds[:-1], bounds[1:], strict=True):
            integrate_lanes(runs.leader.breaks, runs.leader.coeffs, indptr, indices, weights,
                            np.ascontiguousarray(runs.offsets[r0]), runs.coord[r0].copy(), runs.track[r0].copy(),
                            runs.vehicle[r0].copy(), float(runs.limits[r0, 0]), int(runs.coord[r0, P.C_PROTOCOL]),
                            X, 0.0, dt, int(a), int(b), n_total, rec_every, chan_idx, rg, st, stt, sta)
            if bar is not None:
                bar.update(int(b - a) * idx.size / x.shape[0])
        x[idx] = np.transpose(X, (2, 1, 0))
        rec[:, idx] = rg
        status[idx], status_time[idx], status_agent[idx] = st, stt, sta
