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
from the continuous-time closed loop (the generated kernel) by ``O(h)``
(``tests/sim/test_sampled.py`` measures the first-order convergence and the Table 2 settling
times against the continuous loop).

Layout (see ``docs/architecture.md``): every follower of every run is one *lane*.  Runs with
identical parameters form groups (one thread each, about :data:`GROUP_LANES` lanes, padded to a
multiple of :data:`W`); a group's state is one flat array ``Z``, row ``c`` of lane ``q`` at
``[c * n + q]``, and its parameters are scalars of the loops.  Every stage loop runs over the
lanes innermost and reads and writes one array at row offsets that differ by constant multiples
of the row length, the form LLVM proves free of dependences and vectorises (with the raised
memory-check limits of :mod:`quadswarm._jit`); per-lane parameter rows make it give up.  The
coordination works on edges: each undirected edge's sig terms once, then signed incidence sums,
in the block layout (:func:`coordinate_blocks`, groups of at least :data:`W` runs: unit-stride
loops over runs) or the run-major one (:func:`coordinate`, indirect gathers).  Every protocol is
one branch-free formula with coefficients from :func:`protocol_coefficients`.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import prange

from .. import _vmath as vm
from .._jit import njit, njit_inline, njit_parallel
from ..control import pid as T
from ..coordination import protocols as P
from ..planning.polynomial import pp_eval
from ..vehicles import euler_drag as V
from .engine import DIVERGED_ATTITUDE, DIVERGED_NONFINITE, RUNNING
from .paper000_kernels import D_ETA_D, D_REF_POS, D_REF_VEL, D_TAU, D_THRUST, D_U, D_VHAT_DOT, N_STATE, X_PHAT, X_POS

W = 4               # lane padding (one 256-bit vector of float64; 512-bit loops vectorise their remainder)
GROUP_LANES = 1024  # target lanes per group (one thread; ~1 MB of state and work arrays, within L2)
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


# rows of a group's state array Z (flat, row c of lane q at [c * n + q]); every stage loop reads and
# writes Z in place at constant row offsets, which is what LLVM vectorises
Z_XP = 0                  # vehicle state p, v, eta, eta_dot (12)
Z_XC = Z_XP + N_PHYS      # controller memory p_hat, v_hat, integrators (12)
Z_OUT = Z_XC + N_CTRL     # held outputs (13) + integrator rates (6)
Z_VD = Z_OUT + N_OUT      # v_hat_dot of the tick (3)
Z_CORR = Z_VD + 3         # p_hat_dot - v_hat of the tick (3)
Z_FLAG = Z_CORR + 3      # vehicle check of the last step: 0 fine, 1 non-finite, 2 attitude beyond the limit
Z_CSUM = Z_FLAG + 1      # sum of the controller memory after the last tick (non-finite when any entry is)
N_Z = Z_CSUM + 1
FINITE_MAX = 1.7976931348623157e308   # |x| <= FINITE_MAX: x is finite (a compare, vectorisable)
# rows of a group's edge array EW (flat, row c of edge e at [c * ne + e]): each undirected edge {a, b}
# (or leader link, b = leader) is evaluated once, sig being odd
E_LEAD = 0                # 1.0: b is the leader
E_OFF = 1                 # r_a - r_b (3)
E_A = 4                   # p_hat_a, v_hat_a (6), gathered at the tick
E_B = 10                  # p_hat_b, v_hat_b (6)
E_S = 16                  # row E_S + 3j + k, axis k: j = 0..3: sig^ep(dp), sig^(2-ep)(dp), sig^ev(dv), sig^(2-ev)(dv)
N_EW = E_S + 12
N_ECONST = E_A            # constant rows (leader flag, offsets), from the layout
# rows of the coordination sums CW (per lane): S^ep(dp), S^(2-ep)(dp), S^ev(dv), S^(2-ev)(dv), per axis
N_CW = 12


@njit_inline
def _edge_sig(EW, lead, ep, ev, ne):
    """The sig terms of ``x_a - x_b - (r_a - r_b)`` of every edge, in place on ``EW`` (vectorised)."""
    for k in range(3):
        p0k, v0k = lead[0, k], lead[1, k]
        for e in range(ne):
            lead_b = EW[E_LEAD * ne + e] > 0.0
            pb = p0k if lead_b else EW[(E_B + k) * ne + e]
            vb = v0k if lead_b else EW[(E_B + 3 + k) * ne + e]
            a1, a2 = P.sig_pair_select((EW[(E_A + k) * ne + e] - pb) - EW[(E_OFF + k) * ne + e], ep)
            b1, b2 = P.sig_pair_select(EW[(E_A + 3 + k) * ne + e] - vb, ev)
            # rows at a distance from the loaded rows that does not depend on k: LLVM then proves
            # the loop free of dependences (E_S + 4k + j would not vectorise)
            EW[(E_S + k) * ne + e] = a1
            EW[(E_S + 3 + k) * ne + e] = a2
            EW[(E_S + 6 + k) * ne + e] = b1
            EW[(E_S + 9 + k) * ne + e] = b2


@njit_inline
def _protocol_formula(Z, CW, lead, pg, n):
    """``v_hat_dot`` and ``c = p_hat_dot - v_hat`` (rows ``Z_VD``, ``Z_CORR``) from the incidence sums ``CW``."""
    lff = pg[P_LFF]
    a1c, a2c, a3c, b1c, b2c = pg[P_A1], pg[P_A2], pg[P_A3], pg[P_B1], pg[P_B2]
    for k in range(3):
        a0k = lead[2, k]
        for q in range(n):
            sp1, sp2, sv1, sv2 = CW[k * n + q], CW[(3 + k) * n + q], CW[(6 + k) * n + q], CW[(9 + k) * n + q]
            Z[(Z_CORR + k) * n + q] = -(b1c * sp1 + b2c * sp2)
            Z[(Z_VD + k) * n + q] = lff * a0k - (a1c * sv1 + a2c * sv2 + a3c * sp1)


@njit
def coordinate(Z, EW, ea, eb, inc, cf, CW, lead, pg, n, ne, n_inc):
    """Coordinating layer at a tick for a group's ``n`` lanes: eqs. (7)/(8), (34), (34-B), linear.

    Lane layout ``q = r * N + i`` (run-major; any graph, any number of runs).  Edge by edge
    (``ne`` edges, lanes ``ea``/``eb``): gather both ends' virtual states (indirect, scalar),
    evaluate the sig terms of ``x_a - x_b - (r_a - r_b)`` once (vectorised, in place on ``EW``);
    then each lane sums its incident edges with the coefficients ``cf`` (``a_ab`` for the ``a``
    end, ``-a_ba`` for the ``b`` end: sig is odd) and the protocol's formula writes
    ``v_hat_dot`` and ``c = p_hat_dot - v_hat`` into rows ``Z_VD``, ``Z_CORR`` of ``Z``.
    """
    for e in range(ne):                # indirect loads: scalar, one loop
        a, b = ea[e], eb[e]
        for c in range(6):
            EW[(E_A + c) * ne + e] = Z[(Z_XC + c) * n + a]
            EW[(E_B + c) * ne + e] = Z[(Z_XC + c) * n + b]
    _edge_sig(EW, lead, pg[P_EP], pg[P_EV], ne)
    for c in range(N_CW * n):
        CW[c] = 0.0
    for m in range(n_inc):            # indirect loads: scalar; one loop per slot keeps the loop count low
        for q in range(n):
            e = inc[m * n + q]
            w = cf[m * n + q]
            for c in range(N_CW):
                CW[c * n + q] += w * EW[(E_S + c) * ne + e]
    _protocol_formula(Z, CW, lead, pg, n)


@njit_inline
def _seg(A, row, length, start, m):
    """View of ``m`` entries of row ``row`` (row length ``length``) of the flat array ``A`` from ``start``."""
    o = row * length + start
    return A[o:o + m]


@njit
def coordinate_blocks(Z, EW, ea, eb, inc, cf, CW, lead, pg, n, ne, n_inc, nf, n_er, m):
    """:func:`coordinate` for the block layout ``q = i * m + r`` (agent-major, ``m`` runs of one graph).

    Every edge of the graph (``n_er``, agent indices ``ea``/``eb``, 0-based followers) is a block of
    ``m`` edges, one per run, at ``e * m + r``; follower ``i``'s incidence slot ``s`` is
    ``inc[s * nf + i]`` with coefficient ``cf[s * nf + i]`` (nonzero slots first).  The sig terms
    (read straight from both ends' rows of ``Z``) and the incidence sums are then unit-stride loops
    over the runs (vectorised, no indirect loads); the arithmetic is that of :func:`coordinate`, in
    the same order, so a run gives the same numbers in either layout.
    """
    # loops over views indexed from 0: LLVM then drops the per-access index arithmetic and
    # wraparound selects (measured: incidence sums 27.7 -> 8.5 ns per lane at 100 runs); the sig
    # terms are read straight from both ends' rows of Z (no gather)
    ep, ev = pg[P_EP], pg[P_EV]
    for e in range(n_er):
        a, b = ea[e] * m, eb[e] * m
        to_leader = EW[E_LEAD * ne + e * m] > 0.0
        for k in range(3):
            p0k, v0k = lead[0, k], lead[1, k]
            pa, va = _seg(Z, Z_XC + k, n, a, m), _seg(Z, Z_XC + 3 + k, n, a, m)
            pb, vb = _seg(Z, Z_XC + k, n, b, m), _seg(Z, Z_XC + 3 + k, n, b, m)
            off = _seg(EW, E_OFF + k, ne, e * m, m)
            s1, s2 = _seg(EW, E_S + k, ne, e * m, m), _seg(EW, E_S + 3 + k, ne, e * m, m)
            s3, s4 = _seg(EW, E_S + 6 + k, ne, e * m, m), _seg(EW, E_S + 9 + k, ne, e * m, m)
            for r in range(m):
                pbr = p0k if to_leader else pb[r]
                vbr = v0k if to_leader else vb[r]
                a1, a2 = P.sig_pair_select((pa[r] - pbr) - off[r], ep)
                b1, b2 = P.sig_pair_select(va[r] - vbr, ev)
                s1[r] = a1
                s2[r] = a2
                s3[r] = b1
                s4[r] = b2
    for i in range(nf):
        # follower i's incidence slots (nonzero first, see lane_layout), two at a time: each sum is
        # accumulated in registers and stored once (a slot-by-slot update would load and store it
        # once per slot); the order of the additions is that of coordinate(), slot by slot
        deg = 0
        for sl in range(n_inc):
            deg += 1 if cf[sl * nf + i] != 0.0 else 0
        for c in range(N_CW):
            acc = _seg(CW, c, n, i * m, m)
            if deg == 0:
                for r in range(m):
                    acc[r] = 0.0
                continue
            t0 = _seg(EW, E_S + c, ne, inc[i] * m, m)
            w0 = cf[i]
            if deg == 1:
                for r in range(m):
                    acc[r] = 0.0 + w0 * t0[r]
                continue
            t1 = _seg(EW, E_S + c, ne, inc[nf + i] * m, m)
            w1 = cf[nf + i]
            for r in range(m):
                acc[r] = (0.0 + w0 * t0[r]) + w1 * t1[r]
            for sl in range(2, deg):
                tk = _seg(EW, E_S + c, ne, inc[sl * nf + i] * m, m)
                wk = cf[sl * nf + i]
                for r in range(m):
                    acc[r] += wk * tk[r]
    _protocol_formula(Z, CW, lead, pg, n)


@njit_inline
def _position_lane(Z, q, n, ts, vs):
    """:func:`quadswarm.control.pid.position_scalar` on lane ``q`` of ``Z``."""
    c = Z_XC
    vx, vy, vz = Z[3 * n + q], Z[4 * n + q], Z[5 * n + q]
    return T.position_scalar(
        Z[c * n + q] - Z[q], Z[(c + 1) * n + q] - Z[n + q], Z[(c + 2) * n + q] - Z[2 * n + q],
        Z[(c + 3) * n + q] - vx, Z[(c + 4) * n + q] - vy, Z[(c + 5) * n + q] - vz,
        Z[(c + 6) * n + q], Z[(c + 7) * n + q], Z[(c + 8) * n + q], vx, vy, vz,
        Z[Z_VD * n + q], Z[(Z_VD + 1) * n + q], Z[(Z_VD + 2) * n + q], ts, vs)


@njit_inline
def _attitude_errors_lane(Z, q, n, ts):
    return T.attitude_errors(Z[(Z_OUT + D_ETA_D) * n + q], Z[(Z_OUT + D_ETA_D + 1) * n + q],
                             Z[6 * n + q], Z[7 * n + q], Z[8 * n + q], ts)


@njit
def track(Z, pg, n):
    """Tracking layer (9)-(14) at a tick for a group's lanes, in place on ``Z``: thrust, desired
    attitude, torques and integrator rates (the other recorded outputs: :func:`track_diagnostics`).

    The law is :func:`quadswarm.control.pid.track_scalar` in its pieces, one loop each: the costly
    piece (9)-(12) is evaluated once and the rest read its outputs back (measured: one fused loop
    with twelve stores was slower, 14.8 against 12.6 ns per lane).
    """
    ts, vs = _ts(pg), _vs(pg)
    o = Z_OUT
    clamp, aclamp = ts[7], ts[8]
    for q in range(n):                                   # (9)-(12)
        _, _, _, u, phi_d, theta_d = _position_lane(Z, q, n, ts, vs)
        Z[(o + D_THRUST) * n + q] = u
        Z[(o + D_ETA_D) * n + q] = phi_d
        Z[(o + D_ETA_D + 1) * n + q] = theta_d
    for q in range(n):                                   # (13)-(14)
        e0, e1, e2 = _attitude_errors_lane(Z, q, n, ts)
        t0, t1, t2 = T.attitude_scalar(e0, e1, e2, Z[9 * n + q], Z[10 * n + q], Z[11 * n + q],
                                       Z[(Z_XC + 9) * n + q], Z[(Z_XC + 10) * n + q], Z[(Z_XC + 11) * n + q], ts, vs)
        Z[(o + D_TAU) * n + q] = t0
        Z[(o + D_TAU + 1) * n + q] = t1
        Z[(o + D_TAU + 2) * n + q] = t2
    for k in range(3):                                   # integrator rates, conditional integration
        for q in range(n):
            Z[(o + N_HELD + k) * n + q] = T.clamped_rate(Z[(Z_XC + 6 + k) * n + q],
                                                         Z[(Z_XC + k) * n + q] - Z[k * n + q], clamp)
    for q in range(n):
        e0, e1, e2 = _attitude_errors_lane(Z, q, n, ts)
        Z[(o + N_HELD + 3) * n + q] = T.clamped_rate(Z[(Z_XC + 9) * n + q], e0, aclamp)
        Z[(o + N_HELD + 4) * n + q] = T.clamped_rate(Z[(Z_XC + 10) * n + q], e1, aclamp)
        Z[(o + N_HELD + 5) * n + q] = T.clamped_rate(Z[(Z_XC + 11) * n + q], e2, aclamp)


@njit
def track_diagnostics(Z, pg, n):
    """The other recorded outputs of a tick (``v_hat_dot, U, psi_d``), only on ticks that are recorded."""
    ts, vs = _ts(pg), _vs(pg)
    o = Z_OUT
    for q in range(n):
        ux, uy, uz, _, _, _ = _position_lane(Z, q, n, ts, vs)
        Z[(o + D_U) * n + q] = ux
        Z[(o + D_U + 1) * n + q] = uy
        Z[(o + D_U + 2) * n + q] = uz
    psi_d = ts[14]
    for q in range(n):
        Z[(o + D_VHAT_DOT) * n + q] = Z[Z_VD * n + q]
        Z[(o + D_VHAT_DOT + 1) * n + q] = Z[(Z_VD + 1) * n + q]
        Z[(o + D_VHAT_DOT + 2) * n + q] = Z[(Z_VD + 2) * n + q]
        Z[(o + D_ETA_D + 2) * n + q] = psi_d


@njit_inline
def update(Z, h, n):
    """Controller memory from one tick to the next, in place (exact hold of the virtual layer,
    rectangular integrators; see the module docstring); row ``Z_CSUM`` gets the sum of the new
    memory for the divergence check (it only changes here)."""
    hh = 0.5 * h * h
    x, o = Z_XC, Z_OUT + N_HELD
    for q in range(n):
        tot = 0.0
        for k in range(3):          # unrolled by LLVM (constant trip count): 12 in-place stores per lane
            vh = Z[(x + 3 + k) * n + q]
            vd = Z[(Z_VD + k) * n + q]
            ph = Z[(x + k) * n + q] + (h * (vh + Z[(Z_CORR + k) * n + q]) + hh * vd)
            vn = vh + h * vd
            ip = Z[(x + 6 + k) * n + q] + h * Z[(o + k) * n + q]
            ia = Z[(x + 9 + k) * n + q] + h * Z[(o + 3 + k) * n + q]
            Z[(x + k) * n + q] = ph
            Z[(x + 3 + k) * n + q] = vn
            Z[(x + 6 + k) * n + q] = ip
            Z[(x + 9 + k) * n + q] = ia
            tot += (ph + vn) + (ip + ia)
        Z[Z_CSUM * n + q] = tot


@njit_inline
def _stage_sc(s0, c0, s1, c1, s2, c2, d0, d1, d2):
    """Sines and cosines of the three Euler angles shifted by ``d`` (:func:`quadswarm._vmath.sincos_shift`)."""
    a0, b0 = vm.sincos_shift(s0, c0, d0)
    a1, b1 = vm.sincos_shift(s1, c1, d1)
    a2, b2 = vm.sincos_shift(s2, c2, d2)
    return a0, b0, a1, b1, a2, b2


@njit_inline  # inlined into the kernel: a call per step cost ~0.3 us in the 5-agent case (compile +13 s)
def derive_integrate(Z, pg, dt, n):
    """One RK4 step of the vehicles (3)-(4) of a group's lanes under the held ``u, tau``, in place.

    The stage angles ``eta + c dt w`` enter through their sines and cosines; stages 2-4 get them by
    angle addition from stage 1's (:func:`quadswarm._vmath.sincos_shift`, exact to rounding for
    shifts up to 0.2 rad, i.e. attitude rates up to 100 rad/s at dt = 2 ms), which halves the cost
    of the step's twelve sine-cosine pairs.  Row ``Z_FLAG`` gets the vehicle check of the new
    state; returns 1 when some lane's check (or its controller memory, row ``Z_CSUM``) failed,
    else 0 (:func:`_check`).
    """
    h2 = 0.5 * dt
    h6 = dt / 6.0
    vs = _vs(pg)
    lim = pg[P_LIM]
    bad = 0
    for q in range(n):
        u = Z[(Z_OUT + D_THRUST) * n + q]
        t0, t1, t2 = Z[(Z_OUT + D_TAU) * n + q], Z[(Z_OUT + D_TAU + 1) * n + q], Z[(Z_OUT + D_TAU + 2) * n + q]
        vx, vy, vz = Z[3 * n + q], Z[4 * n + q], Z[5 * n + q]
        e0, e1, e2 = Z[6 * n + q], Z[7 * n + q], Z[8 * n + q]
        r0, r1, r2 = Z[9 * n + q], Z[10 * n + q], Z[11 * n + q]
        s0, c0 = vm.sincos(e0)
        s1, c1 = vm.sincos(e1)
        s2, c2 = vm.sincos(e2)
        a1 = V.derivative_sc(vx, vy, vz, s0, c0, s1, c1, s2, c2, r0, r1, r2, u, t0, t1, t2, vs)
        v2 = (vx + h2 * a1[0], vy + h2 * a1[1], vz + h2 * a1[2])
        w2 = (r0 + h2 * a1[3], r1 + h2 * a1[4], r2 + h2 * a1[5])
        sc = _stage_sc(s0, c0, s1, c1, s2, c2, h2 * r0, h2 * r1, h2 * r2)
        a2 = V.derivative_sc(v2[0], v2[1], v2[2], sc[0], sc[1], sc[2], sc[3], sc[4], sc[5],
                             w2[0], w2[1], w2[2], u, t0, t1, t2, vs)
        v3 = (vx + h2 * a2[0], vy + h2 * a2[1], vz + h2 * a2[2])
        w3 = (r0 + h2 * a2[3], r1 + h2 * a2[4], r2 + h2 * a2[5])
        sc = _stage_sc(s0, c0, s1, c1, s2, c2, h2 * w2[0], h2 * w2[1], h2 * w2[2])
        a3 = V.derivative_sc(v3[0], v3[1], v3[2], sc[0], sc[1], sc[2], sc[3], sc[4], sc[5],
                             w3[0], w3[1], w3[2], u, t0, t1, t2, vs)
        v4 = (vx + dt * a3[0], vy + dt * a3[1], vz + dt * a3[2])
        w4 = (r0 + dt * a3[3], r1 + dt * a3[4], r2 + dt * a3[5])
        sc = _stage_sc(s0, c0, s1, c1, s2, c2, dt * w3[0], dt * w3[1], dt * w3[2])
        a4 = V.derivative_sc(v4[0], v4[1], v4[2], sc[0], sc[1], sc[2], sc[3], sc[4], sc[5],
                             w4[0], w4[1], w4[2], u, t0, t1, t2, vs)
        px = Z[q] + h6 * (vx + 2.0 * (v2[0] + v3[0]) + v4[0])
        py = Z[n + q] + h6 * (vy + 2.0 * (v2[1] + v3[1]) + v4[1])
        pz = Z[2 * n + q] + h6 * (vz + 2.0 * (v2[2] + v3[2]) + v4[2])
        vxn = vx + h6 * (a1[0] + 2.0 * (a2[0] + a3[0]) + a4[0])
        vyn = vy + h6 * (a1[1] + 2.0 * (a2[1] + a3[1]) + a4[1])
        vzn = vz + h6 * (a1[2] + 2.0 * (a2[2] + a3[2]) + a4[2])
        e0n = e0 + h6 * (r0 + 2.0 * (w2[0] + w3[0]) + w4[0])
        e1n = e1 + h6 * (r1 + 2.0 * (w2[1] + w3[1]) + w4[1])
        e2n = e2 + h6 * (r2 + 2.0 * (w2[2] + w3[2]) + w4[2])
        r0n = r0 + h6 * (a1[3] + 2.0 * (a2[3] + a3[3]) + a4[3])
        r1n = r1 + h6 * (a1[4] + 2.0 * (a2[4] + a3[4]) + a4[4])
        r2n = r2 + h6 * (a1[5] + 2.0 * (a2[5] + a3[5]) + a4[5])
        Z[q] = px
        Z[n + q] = py
        Z[2 * n + q] = pz
        Z[3 * n + q] = vxn
        Z[4 * n + q] = vyn
        Z[5 * n + q] = vzn
        Z[6 * n + q] = e0n
        Z[7 * n + q] = e1n
        Z[8 * n + q] = e2n
        Z[9 * n + q] = r0n
        Z[10 * n + q] = r1n
        Z[11 * n + q] = r2n
        tot = ((px + py) + (pz + vxn)) + ((vyn + vzn) + (e0n + e1n)) + ((e2n + r0n) + (r1n + r2n))
        att_ok = abs(e0n) <= lim and abs(e1n) <= lim
        flag = (0.0 if att_ok else 2.0) if abs(tot) <= FINITE_MAX else 1.0
        Z[Z_FLAG * n + q] = flag
        ok = (flag == 0.0) & (abs(Z[Z_CSUM * n + q]) <= FINITE_MAX)
        bad = max(bad, 0 if ok else 1)                # an integer reduction: vectorised with the loop
    return bad


@njit_inline
def _check(Z, run_of, agent_of, lane0_of_run, lane_step_of_run, flags, t, status, status_time, status_agent, n, nf):
    """Divergence of the runs of a group's lanes after a step in which :func:`derive_integrate` found
    one (a diverged run is set to NaN): a non-finite state, or ``|phi|``/``|theta|`` beyond the
    limit -- from the rows ``Z_FLAG`` (written by :func:`derive_integrate`) and ``Z_CSUM`` (by
    :func:`update`)."""
    for q in range(n):
        f = Z[Z_FLAG * n + q]
        nonfinite = f == 1.0 or not abs(Z[Z_CSUM * n + q]) <= FINITE_MAX
        flags[q] = DIVERGED_NONFINITE if nonfinite else (DIVERGED_ATTITUDE if f == 2.0 else RUNNING)
    for q in range(n):
        r = run_of[q]
        if flags[q] == RUNNING or r < 0 or status[r] != RUNNING:
            continue
        code = flags[q]
        agent = agent_of[q]
        l0, dl = lane0_of_run[r], lane_step_of_run[r]
        for k in range(nf):                 # the run's lanes; the non-finite check wins, as per run
            ln = l0 + k * dl
            if flags[ln] == DIVERGED_NONFINITE and code != DIVERGED_NONFINITE:
                code = DIVERGED_NONFINITE
                agent = agent_of[ln]
        status[r] = code
        status_time[r] = t
        status_agent[r] = agent
        for k in range(nf):
            for c in range(N_STATE):
                Z[c * n + l0 + k * dl] = np.nan


@njit
def _record(rec, kk, Z, lead, OFF, run_of, agent_of, run_ids, r0, r1, lead_rows, chan_idx, status, n):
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
            d = ci - N_STATE
            if ci < N_STATE:               # Z rows 0:24 are the per-run kernel's state columns
                v = Z[ci * n + lane]
            elif d < D_REF_POS:
                v = Z[(Z_OUT + d) * n + lane]
            elif d < D_REF_VEL:
                v = lead[0, d - D_REF_POS] + OFF[(d - D_REF_POS) * n + lane]
            else:
                v = lead[1, d - D_REF_VEL]
            rec[kk, r, i, c] = v


@njit_inline
def _tick(Z, EW, ea, eb, inc, cf, CW, lead, pg, n, ne, n_inc, nf, n_er, m, diagnostics):
    if m > 0:
        coordinate_blocks(Z, EW, ea, eb, inc, cf, CW, lead, pg, n, ne, n_inc, nf, n_er, m)
    else:
        coordinate(Z, EW, ea, eb, inc, cf, CW, lead, pg, n, ne, n_inc)
    track(Z, pg, n)
    if diagnostics:
        track_diagnostics(Z, pg, n)


@njit_parallel
def integrate_sampled(breaks, coeffs, EA, EB, ECONST, INC, CF, PAR, OFF, Z, group_runs, group_block, run_ids, run_of,
                      agent_of, lane0_of_run, lane_step_of_run, nf, n_er, lead_rows, t0, dt, ctrl_every, s0, s1,
                      n_total, rec_every, chan_idx, rec, status, status_time, status_agent, work):
    """Advance every lane from global step ``s0`` to ``s1``; one thread per group of runs.

    Arrays are group-major and flat per group: ``Z (G, N_Z n)`` (rows ``Z_*``; the state and held
    outputs persist across calls, so a split simulation equals one call); edges ``EA, EB (G, ne)``
    (lanes of both ends), ``ECONST (G, N_ECONST ne)``; lane incidence ``INC, CF (G, n_inc n)``;
    ``OFF (G, 3 n)``, ``PAR (G, N_PAR)``; ``group_block (G,)`` is the block size ``m`` of a group in
    the block layout (:func:`coordinate_blocks`), 0 for the run-major layout (:func:`coordinate`).
    A controller tick happens at every step ``s`` with
    ``s % ctrl_every == 0`` (period ``h = ctrl_every dt``).  Other arguments as
    :func:`quadswarm.sim.engine._integrate`; the layout comes from :func:`lane_layout`.  ``work`` holds
    the per-tick arrays (edge values ``(T, N_EW ne)``, sums ``(T, N_CW n)``, flags ``(T, n)``) of each
    of the ``T`` threads (:func:`work_arrays`).
    """
    h = ctrl_every * dt
    n = OFF.shape[1] // 3
    ne = EA.shape[1]
    n_inc = INC.shape[1] // n
    EW_T, CW_T, FLAGS_T = work
    for g in prange(Z.shape[0]):
        r0, r1 = group_runs[g], group_runs[g + 1]
        z, par, off, ro, ao = Z[g], PAR[g], OFF[g], run_of[g], agent_of[g]
        ea, eb, inc, cf, m = EA[g], EB[g], INC[g], CF[g], group_block[g]
        tid = numba.get_thread_id()
        ew, cw, flags = EW_T[tid], CW_T[tid], FLAGS_T[tid]
        for i in range(N_ECONST * ne):
            ew[i] = ECONST[g, i]
        lead = np.zeros((3, 3))
        for s in range(s0, s1):
            t = t0 + s * dt
            tick = s % ctrl_every == 0
            if tick or s % rec_every == 0:
                pp_eval(breaks, coeffs, t, 2, lead)
            if tick:
                # diagnostics only when a recorded step falls within this tick's hold
                next_rec = ((s + rec_every - 1) // rec_every) * rec_every
                _tick(z, ew, ea, eb, inc, cf, cw, lead, par, n, ne, n_inc, nf, n_er, m, next_rec < s + ctrl_every)
            if s % rec_every == 0:
                _record(rec, s // rec_every, z, lead, off, ro, ao, run_ids, r0, r1, lead_rows, chan_idx, status, n)
            if tick:
                update(z, h, n)
            if derive_integrate(z, par, dt, n):
                _check(z, ro, ao, lane0_of_run, lane_step_of_run, flags, t + dt, status, status_time, status_agent, n,
                       nf)
        if s1 == n_total and n_total % rec_every == 0:
            t = t0 + n_total * dt
            pp_eval(breaks, coeffs, t, 2, lead)
            if n_total % ctrl_every == 0:
                _tick(z, ew, ea, eb, inc, cf, cw, lead, par, n, ne, n_inc, nf, n_er, m, True)
            _record(rec, n_total // rec_every, z, lead, off, ro, ao, run_ids, r0, r1, lead_rows, chan_idx, status, n)


def identical_rows(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Classes of identical rows of ``rows (R, C)``: ``(first, inverse)`` as ``np.unique(rows, axis=0,
    return_index=True, return_inverse=True)`` gives them (class ``k``: first row ``first[k]``; row
    ``r`` in class ``inverse[r]``), about 20x faster for 20 000 rows.

    Rows are hashed exactly (their bit patterns times random odd 64-bit words, summed modulo 2^64:
    order-independent integer arithmetic) and the classes of the hashes are verified row by row; a
    hash collision falls back to :func:`numpy.unique`.
    """
    rows = np.ascontiguousarray(rows, dtype=np.float64)
    mult = np.random.default_rng(0).integers(1, 2**63, rows.shape[1], dtype=np.uint64) * np.uint64(2) + np.uint64(1)
    h = (rows.view(np.uint64) * mult).sum(axis=1, dtype=np.uint64)
    _, first, inverse = np.unique(h, return_index=True, return_inverse=True)
    if not np.array_equal(rows.view(np.uint64), rows.view(np.uint64)[first[inverse]]):
        _, first, inverse = np.unique(rows, axis=0, return_index=True, return_inverse=True)
    return first, inverse.ravel()


@njit
def _pack(x, src, agent_of, Z, n):
    """Vehicle and controller states ``x (R, N+1, S)`` into the lanes of ``Z (G, N_Z n)``."""
    for g in range(src.shape[0]):
        for q in range(n):
            r, i = src[g, q], agent_of[g, q]
            for c in range(N_STATE):
                Z[g, c * n + q] = x[r, i, c]


@njit
def _unpack(Z, run_of, agent_of, x, n):
    """The inverse of :func:`_pack` for the lanes of real runs."""
    for g in range(run_of.shape[0]):
        for q in range(n):
            r, i = run_of[g, q], agent_of[g, q]
            if r >= 0:
                for c in range(N_STATE):
                    x[r, i, c] = Z[g, c * n + q]


def row_length(n: int) -> int:
    """Row length (float64 elements) for ``n`` lanes: from 64 lanes on, rounded up to an odd number of
    64-byte cache lines, so that the rows of ``Z``/``EW`` do not sit at multiples of 4 KiB from each
    other (with 512 lanes they would: every load of a loop then waits on the stores to the other rows
    of the same 4 KiB offset, "4K aliasing"; measured: the update stage 3.9 -> 10.8 ns per lane)."""
    if n < 64:
        return n
    lines = -(-n // 8)
    return 8 * (lines + 1 - lines % 2)


def lane_layout(runs, group_lanes: int = GROUP_LANES) -> dict[str, np.ndarray]:
    """Lanes, groups, edges and parameters of a paper-000 run set.

    Every follower ``i >= 1`` of run ``r`` is a lane.  A group holds whole runs with identical
    parameter rows (protocol, gains, vehicle, limit; offsets and initial states may differ), at
    most about ``group_lanes`` lanes.  A group of at least :data:`W` runs uses the *block* layout,
    lane ``(i - 1) * M + j`` for its ``j``-th run, ``M`` the runs per group rounded up to a
    multiple of :data:`W` (padding runs copy the group's first run and are not recorded); a
    smaller group (a single large formation, say) the *run-major* layout ``j * N + i - 1``, padded
    to ``n`` lanes with inert lanes (no incident edge).  ``run_of = -1`` marks padding.

    Arrays are group-major and flat per group: edges ``EA, EB`` (run-major: lane indices of both
    ends, local to the group, ``EB = EA`` for a leader link; block layout: the graph's ``n_er``
    edges as follower indices 0..N-1), ``ECONST`` (leader flag, ``r_a - r_b``), incidence
    ``INC, CF`` (edge and coefficient per lane slot, run-major ``[s * n + q]``, block ``[s * N + i]``;
    padding: coefficient 0), ``OFF`` (``r_i``), ``group_block`` (``M`` or 0) and
    ``PAR (G, N_PAR)``, each group's parameters -- scalars of the lane loops, which is what lets
    LLVM vectorise them (per-lane parameter rows would need too many run-time alias checks).
    """
    indptr, indices, weights = runs.topology.csr()
    n_runs, n1 = runs.x0.shape[0], runs.x0.shape[1]
    nf = n1 - 1
    per_group = max(1, group_lanes // nf)
    # runs with identical parameter rows (np.unique on the concatenated rows; first-seen order kept)
    rows = np.concatenate([runs.coord, runs.track, runs.vehicle, runs.limits], axis=1)
    first, inverse = identical_rows(rows)
    chunks, chunk_key = [], []
    for key in np.argsort(first):
        members = np.flatnonzero(inverse == key)
        parts = np.array_split(members, int(math.ceil(members.size / per_group)))   # even sizes: little padding
        chunks += parts
        chunk_key += [key] * len(parts)
    n_groups = len(chunks)
    # the graph of one run as edges: {a, b} with a < b followers, or (a, leader); coefficients
    # a_ab for the a end and -a_ba for the b end (sig is odd), 0 where a direction is absent
    w = {}
    for i in range(1, n1):
        for m in range(indptr[i], indptr[i + 1]):
            w[(i, int(indices[m]))] = float(weights[m])
    pairs = sorted({(i, 0) if j == 0 else (min(i, j), max(i, j)) for (i, j) in w})
    e_a = np.array([a for a, _ in pairs])                     # agent indices (1..N)
    e_b = np.array([b for _, b in pairs])                     # 0: leader
    coef_a = np.array([w.get((a, b), 0.0) for a, b in pairs])
    coef_b = np.array([-w.get((b, a), 0.0) if b else 0.0 for a, b in pairs])
    n_er = len(pairs)
    incidence = [[] for _ in range(nf)]                      # per follower: (edge, coefficient)
    for e, (a, b) in enumerate(pairs):
        incidence[a - 1].append((e, coef_a[e]))
        if b:
            incidence[b - 1].append((e, coef_b[e]))
    n_inc = max(1, max(len(x) for x in incidence))
    inc_e = np.zeros((n_inc, nf), np.int64)
    inc_c = np.zeros((n_inc, nf))
    for i, lst in enumerate(incidence):
        for m, (e, c) in enumerate(lst):
            inc_e[m, i], inc_c[m, i] = e, c
    # the block layout's incidence: per follower its nonzero slots first (absent directions dropped)
    inc_e_nz, inc_c_nz = np.zeros_like(inc_e), np.zeros_like(inc_c)
    for i in range(nf):
        nz = np.flatnonzero(inc_c[:, i] != 0.0)
        inc_e_nz[:nz.size, i], inc_c_nz[:nz.size, i] = inc_e[nz, i], inc_c[nz, i]
    sizes = np.array([c.size for c in chunks])
    blocked = sizes >= W
    block = int(math.ceil(sizes.max() / W) * W) if blocked.any() else 0       # M
    small = int(sizes[~blocked].max()) if (~blocked).any() else 0
    n = row_length(max(nf * block, int(math.ceil(small * nf / W) * W)))
    ne = row_length(max(n_er * block, int(math.ceil(small * n_er / W) * W)))
    EA = np.zeros((n_groups, ne), np.int64)
    EB = np.zeros((n_groups, ne), np.int64)
    ECONST = np.zeros((n_groups, N_ECONST, ne))
    INC = np.zeros((n_groups, n_inc, n), np.int64)
    CF = np.zeros((n_groups, n_inc, n))
    run_of = np.full((n_groups, n), -1, np.int64)
    agent_of = np.ones((n_groups, n), np.int64)
    off_l = np.zeros((n_groups, 3, n))
    lane0 = np.zeros(n_runs, np.int64)
    lane_step = np.ones(n_runs, np.int64)
    group_block = np.where(blocked, block, 0).astype(np.int64)
    par_of_key = {}
    for key in set(chunk_key):                 # each parameter class once
        r_first = first[key]
        row = np.zeros(N_PAR)
        row[:P_TS] = protocol_coefficients(runs.coord[r_first])[:, 0]
        row[P_TS:P_VS] = T.scalar_params(np.ascontiguousarray(runs.track[r_first]))
        row[P_VS:P_LIM] = V.scalar_params(np.ascontiguousarray(runs.vehicle[r_first]))
        row[P_LIM] = runs.limits[r_first, 0]
        par_of_key[key] = row
    par = np.array([par_of_key[k] for k in chunk_key]).reshape(n_groups, N_PAR)
    bidx = np.flatnonzero(blocked)
    if bidx.size:                              # block layout, all such groups at once
        nb, L, E = bidx.size, nf * block, n_er * block
        padded = np.array([np.concatenate([chunks[g], np.full(block - chunks[g].size, chunks[g][0])])
                           for g in bidx])                                       # (B, M); padding copies the first
        real = np.arange(block)[None, :] < sizes[bidx][:, None]                  # (B, M)
        run_of[bidx, :L] = np.where(real[:, None, :], padded[:, None, :], -1).repeat(nf, 1).reshape(nb, L)
        agent_of[bidx, :L] = np.repeat(np.arange(1, n1), block)[None, :]          # lane (i - 1) M + j
        off = runs.offsets[padded]                                               # (B, M, N+1, 3)
        off_l[bidx, :, :L] = off[:, :, 1:].transpose(0, 3, 2, 1).reshape(nb, 3, L)
        EA[bidx, :n_er] = e_a - 1
        EB[bidx, :n_er] = np.where(e_b > 0, e_b - 1, e_a - 1)
        ECONST[bidx, E_LEAD, :E] = np.repeat((e_b == 0).astype(float), block)[None, :]
        ECONST[bidx, E_OFF:E_OFF + 3, :E] = (off[:, :, e_a] - off[:, :, e_b]).transpose(0, 3, 2, 1).reshape(nb, 3, E)
        INC.reshape(n_groups, -1)[bidx, :n_inc * nf] = inc_e_nz.ravel()[None, :]
        CF.reshape(n_groups, -1)[bidx, :n_inc * nf] = inc_c_nz.ravel()[None, :]
        lane0[padded[real]] = np.broadcast_to(np.arange(block), padded.shape)[real]
        lane_step[padded[real]] = block
    for g in np.flatnonzero(~blocked):         # run-major layout
        chunk = chunks[g]
        m = chunk.size
        lanes = (np.arange(m)[:, None] * nf + np.arange(nf)).ravel()      # run-major
        lane0[chunk] = np.arange(m) * nf
        run_of[g, lanes] = np.repeat(chunk, nf)
        agent_of[g, lanes] = np.tile(np.arange(1, n1), m)
        off = runs.offsets[chunk]                                        # (m, N+1, 3)
        off_l[g][:, lanes] = off[:, 1:].reshape(-1, 3).T
        edges = (np.arange(m)[:, None] * n_er + np.arange(n_er)).ravel()
        base = np.repeat(np.arange(m) * nf, n_er)
        EA[g, edges] = base + np.tile(e_a - 1, m)
        EB[g, edges] = np.where(np.tile(e_b, m) > 0, base + np.tile(e_b - 1, m), EA[g, edges])
        ECONST[g, E_LEAD, edges] = np.tile((e_b == 0).astype(float), m)
        ECONST[g][E_OFF:E_OFF + 3, edges] = (off[:, e_a] - off[:, e_b]).reshape(-1, 3).T
        INC[g][:, lanes] = (np.arange(m)[None, :, None] * n_er + inc_e[:, None, :]).reshape(n_inc, -1)
        CF[g][:, lanes] = np.tile(inc_c, (1, m))
    order = np.concatenate(chunks)
    group_runs = np.cumsum([0] + [c.size for c in chunks]).astype(np.int64)
    flat = (n_groups, -1)
    return {"EA": EA, "EB": EB, "ECONST": ECONST.reshape(flat), "INC": INC.reshape(flat), "CF": CF.reshape(flat),
            "PAR": par, "OFF": off_l.reshape(flat), "group_runs": group_runs, "group_block": group_block, "n": n,
            "nf": nf, "n_er": n_er, "n_inc": n_inc,
            "run_ids": np.asarray(order, np.int64), "run_of": run_of, "agent_of": agent_of,
            "lane0_of_run": lane0, "lane_step_of_run": lane_step}


def work_arrays(lay: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The per-tick work arrays of :func:`integrate_sampled`, one set per thread: fresh arrays per
    group would be page-faulted in on every call (~30 MB and ~10 ms for 20 000 runs); every entry
    a group reads is rewritten for that group."""
    n_thr, n, ne = numba.get_num_threads(), lay["n"], lay["EA"].shape[1]
    return np.zeros((n_thr, N_EW * ne)), np.zeros((n_thr, N_CW * n)), np.zeros((n_thr, n), np.int64)


def run_sampled(runs, x: np.ndarray, rec: np.ndarray, chan_idx: np.ndarray, dt: float, n_total: int,
                rec_every: int, ctrl_every: int, bounds: np.ndarray, status: np.ndarray, status_time: np.ndarray,
                status_agent: np.ndarray, bar=None) -> None:
    """Simulate a paper-000 run set with the sampled controller: all runs in one call sequence.

    ``x (R, N+1, S)`` and ``rec (n_rec, R, N+1, C)`` are filled in place like the per-run engine.
    """
    lay = lane_layout(runs)
    ro, ao = lay["run_of"], lay["agent_of"]
    src = np.where(ro >= 0, ro, lay["run_ids"][lay["group_runs"][:-1]][:, None])   # padding: the group's first run
    n_groups, n = ro.shape
    Z = np.zeros((n_groups, N_Z * n))                 # flat rows [c * n + q]; rows 0:24 = the state columns
    _pack(x, src, ao, Z, n)
    lead_rows = np.ascontiguousarray(x[:, 0, :N_STATE])
    work = work_arrays(lay)
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        integrate_sampled(runs.leader.breaks, runs.leader.coeffs, lay["EA"], lay["EB"], lay["ECONST"], lay["INC"],
                          lay["CF"], lay["PAR"], lay["OFF"], Z,
                          lay["group_runs"], lay["group_block"], lay["run_ids"], ro, ao, lay["lane0_of_run"],
                          lay["lane_step_of_run"], lay["nf"], lay["n_er"], lead_rows, 0.0, dt, ctrl_every, int(a),
                          int(b), n_total, rec_every, chan_idx, rec, status, status_time, status_agent, work)
        if bar is not None:
            bar.update(int(b - a))
    _unpack(Z, ro, ao, x, n)
    lead = np.zeros((3, 3))
    pp_eval(runs.leader.breaks, runs.leader.coeffs, n_total * dt, 2, lead)   # the leader row at the end
    for k0 in (X_POS, X_PHAT):
        x[:, 0, k0:k0 + 3] = lead[0]
        x[:, 0, k0 + 3:k0 + 6] = lead[1]
