"""The generic passes of a generated kernel (:mod:`quadswarm.sim.generated`), compiled once for every composition.

A group of ``m`` runs with identical parameters is ``m (N+1)`` lanes, lane ``q = k (N+1) + i`` being
agent ``i`` of the group's ``k``-th run.  Every per-lane quantity is a *row* of a flat array, row ``c`` of
lane ``q`` at ``[c * L + q]`` (``Z`` the state, ``K`` a stage derivative, ``PL`` the plan signals, ...),
with a row length ``L`` that is a compile-time constant of the generated kernel (a multiple of 1024 lanes,
at least the group's lanes): every row of an array is then at a constant offset from the array's start,
so LLVM checks aliasing once per pair of arrays, not per pair of rows, and vectorises the fused stage
loop (a runtime row length needs ~2000 checks for the paper-002 loop, beyond LLVM's limits; raising the
limits made its compilation take minutes).  The functions here take the row length as ``n``.

The arithmetic is the reference engine's (:mod:`quadswarm.sim.engine`, :mod:`quadswarm.sim.composed`) in
the same order: the stage states ``x + a k``, the RK4 combination and the plan rows
(``p0*(t) + h_i*(t)``) give the same bits.
"""

from __future__ import annotations

import numpy as np

from .._jit import njit
from ..planning.polynomial import falling_start, pp_eval, pp_piece
from ..signals import (
    PLAN_LEAD_ACC,
    PLAN_LEAD_VEL,
    PLAN_OFF,
    PLAN_OFF_ACC,
    PLAN_OFF_VEL,
    PLAN_POS,
    PLAN_YAW,
    PLAN_YAW_TRIG,
    SIGNALS,
)
from .status import RUNNING

__all__ = ["N_PLAN", "ROW_QUANTUM", "row_length", "plan_static", "offsets_eval", "plan_lanes", "stage_state",
           "rk4_combine", "pack", "unpack", "record_group", "groups"]

#: the plan signals are the first N_PLAN bus columns (plan.position .. plan.leader_accel)
N_PLAN = max(s.offset + s.width for n, s in SIGNALS.items() if n.startswith("plan."))
assert sum(s.width for n, s in SIGNALS.items() if n.startswith("plan.")) == N_PLAN   # contiguous from 0
#: granularity of the row length (lanes) of a generated kernel
ROW_QUANTUM = 1024


def row_length(lanes: int) -> int:
    """The row length (lanes, a multiple of :data:`ROW_QUANTUM`) for groups of at most ``lanes`` lanes."""
    return -(-max(lanes, 1) // ROW_QUANTUM) * ROW_QUANTUM


@njit
def plan_static(yaw, runs, m, n1, n, PL):
    """The plan rows that do not change in time (the yaw reference and its cosine and sine), once per group."""
    for k in range(m):
        r = runs[k]
        for i in range(n1):
            q = k * n1 + i
            for a in range(3):
                PL[(PLAN_YAW + a) * n + q] = yaw[r, i, a]
            PL[PLAN_YAW_TRIG * n + q] = yaw[r, i, 3]
            PL[(PLAN_YAW_TRIG + 1) * n + q] = yaw[r, i, 4]


@njit
def offsets_eval(h_b, HT, t, H):
    """Derivatives 0..4 of every agent's formation plan at ``t``: ``H[3 d + a, i]`` (:func:`pp_eval`'s
    arithmetic, the pieces shared by the agents, vectorised over them); ``HT (K, 3, D+1, N+1)``."""
    npc = HT.shape[0]
    deg = HT.shape[2] - 1
    n1 = HT.shape[3]
    k, tau, hold = pp_piece(h_b, npc, t)
    for d in range(5):
        if d > deg or (hold and d > 0):
            for a in range(3):
                row = H[3 * d + a]
                for i in range(n1):
                    row[i] = 0.0
            continue
        f0 = falling_start(deg, d)
        for a in range(3):
            row = H[3 * d + a]
            for i in range(n1):
                row[i] = 0.0
            f = f0
            for nn in range(deg, d - 1, -1):
                c = HT[k, a, nn]
                for i in range(n1):
                    row[i] = row[i] * tau + f * c[i]
                if nn > d:
                    f = f * (nn - d) / nn


@njit
def plan_lanes(t, lead_b, lead_c, h_b, HT, runs, m, n1, n, PL, lead, H):
    """The time-dependent plan signals of every lane at ``t`` into the rows of ``PL (N_PLAN * n)``:
    ``p0*(t) + h_i*(t)`` and derivatives, the offsets and the leader velocity (the yaw rows:
    :func:`plan_static`).  ``lead (5, 3)`` and ``H (15, N+1)`` are scratch."""
    pp_eval(lead_b, lead_c, t, 4, lead)
    offsets_eval(h_b, HT, t, H)
    for k in range(m):
        q0 = k * n1
        for d in range(5):
            for a in range(3):
                ld = lead[d, a]
                hr = H[3 * d + a]
                o = (PLAN_POS + 3 * d + a) * n + q0
                for i in range(n1):
                    PL[o + i] = ld + hr[i]
        for a in range(3):
            o0, o1, o2 = (PLAN_OFF + a) * n + q0, (PLAN_OFF_VEL + a) * n + q0, (PLAN_OFF_ACC + a) * n + q0
            o3 = (PLAN_LEAD_VEL + a) * n + q0
            o4 = (PLAN_LEAD_ACC + a) * n + q0
            h0, h1, h2 = H[a], H[3 + a], H[6 + a]
            lv = lead[1, a]
            la = lead[2, a]
            for i in range(n1):
                PL[o0 + i] = h0[i]
                PL[o1 + i] = h1[i]
                PL[o2 + i] = h2[i]
                PL[o3 + i] = lv
                PL[o4 + i] = la


@njit
def stage_state(XS, Z, K, a, rows, nl, n):
    """``XS = Z + a K`` (an RK4 stage state) on the first ``nl`` lanes of ``rows`` rows of length ``n``."""
    for c in range(rows):
        o = c * n
        for q in range(o, o + nl):
            XS[q] = Z[q] + a * K[q]


@njit
def rk4_combine(Z, K1, K2, K3, K4, dt, rows, nl, n):
    """``Z += dt/6 (K1 + 2 (K2 + K3) + K4)`` (the classical RK4 update, the reference engine's expression)
    on the first ``nl`` lanes of ``rows`` rows of length ``n``."""
    for c in range(rows):
        o = c * n
        for q in range(o, o + nl):
            Z[q] += dt / 6.0 * (K1[q] + 2.0 * (K2[q] + K3[q]) + K4[q])


@njit
def pack(A, x, runs, m, n1, n, width):
    """Rows of ``A (width * n)`` from ``x (R, N+1, width)`` of the group's runs."""
    for k in range(m):
        r = runs[k]
        for i in range(n1):
            q = k * n1 + i
            for c in range(width):
                A[c * n + q] = x[r, i, c]


@njit
def unpack(A, x, runs, m, n1, n, width):
    """The inverse of :func:`pack`."""
    for k in range(m):
        r = runs[k]
        for i in range(n1):
            q = k * n1 + i
            for c in range(width):
                x[r, i, c] = A[c * n + q]


@njit
def record_group(rec, kk, Z, PL, DG, runs, m, n1, n, n_state, chan_idx, status):
    """Recorded sample ``kk`` of the group's running runs: state rows of ``Z``, plan rows of ``PL``, the other
    bus signals from ``DG`` (bus column ``b`` at row ``b``)."""
    for k in range(m):
        r = runs[k]
        if status[r] != RUNNING:
            continue
        for i in range(n1):
            q = k * n1 + i
            for c in range(chan_idx.size):
                ci = chan_idx[c]
                if ci < n_state:
                    v = Z[ci * n + q]
                else:
                    b = ci - n_state
                    v = PL[b * n + q] if b < N_PLAN else DG[b * n + q]
                rec[kk, r, i, c] = v


def groups(params: dict[str, np.ndarray], limits: np.ndarray, n_agents: int,
           max_lanes: int) -> tuple[np.ndarray, np.ndarray]:
    """Runs with identical parameter rows (every stage's and the limits) in groups of at most ``max_lanes``
    lanes (at least one run): ``(ptr (G+1,), runs)``, group ``g`` being ``runs[ptr[g]:ptr[g+1]]``, in run order."""
    rows = np.concatenate([np.asarray(params[k], float).reshape(limits.shape[0], -1) for k in sorted(params)]
                          + [np.asarray(limits, float)], axis=1)
    per = max(1, max_lanes // max(n_agents, 1))
    by_key: dict[bytes, list[int]] = {}
    for r in range(rows.shape[0]):
        by_key.setdefault(rows[r].tobytes(), []).append(r)
    ptr, out = [0], []
    for members in by_key.values():
        for a in range(0, len(members), per):
            out.extend(members[a:a + per])
            ptr.append(len(out))
    return np.asarray(ptr, np.int64), np.asarray(out, np.int64)
