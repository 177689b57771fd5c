"""The generic passes of a generated kernel (:mod:`quadswarm.sim.generated`), compiled once for every composition.

A group of ``m`` runs with identical parameters is ``m (N+1)`` lanes, lane ``q = i m + k`` being agent ``i``
of the group's ``k``-th run (agent-major: the lanes of one agent in all the group's runs are contiguous, so a
neighbour's columns for all runs are a contiguous block, :mod:`quadswarm.sim.generated`). Every per-lane
quantity is a *row* of a flat array, row ``c`` of lane ``q`` at ``[c * L + q]`` (``Z`` the state, ``K`` a
stage derivative, ``PL`` the plan signals, ...), with a row length ``L`` that is a compile-time constant of
the generated kernel (a multiple of 1024 lanes plus one cache line, at least the group's lanes): every row of
an array is then at a constant offset from the array's start, so LLVM checks aliasing once per pair of arrays,
not per pair of rows, and vectorises the fused stage loop (a runtime row length needs ~2000 checks for the
paper-002 loop, beyond LLVM's limits; raising the limits made its compilation take minutes). The functions
here take the row length as ``n``.

The arithmetic is the reference engine's (:mod:`quadswarm.sim.engine`, :mod:`quadswarm.sim.composed`) in
the same order: the plan rows (``p0*(t) + h_i*(t)``) give the same bits (the RK4 stage states and
combination are generated with the row length as a constant, :mod:`quadswarm.sim.generated`).
"""

from __future__ import annotations

import numpy as np

from .._jit import njit, njit_borrowed
from ..planning.polynomial import falling_start, pp_eval, pp_piece
from ..signals import (
    PLAN_LEAD_ACC,
    PLAN_LEAD_VEL,
    PLAN_OFF,
    PLAN_OFF_ACC,
    PLAN_OFF_VEL,
    PLAN_POS,
    PLAN_WIND,
    PLAN_YAW,
    PLAN_YAW_TRIG,
    SIGNALS,
)
from .status import RUNNING

__all__ = ["N_PLAN", "ROW_QUANTUM", "ROW_PAD", "row_length", "plan_static", "offsets_eval", "offsets_static",
           "plan_lanes", "pack",
           "unpack", "record_group", "groups", "edge_slots", "edge_pass_applies", "EDGE_MIN_RUNS"]

#: the plan signals are the first N_PLAN bus columns (plan.position .. plan.leader_accel)
N_PLAN = max(s.offset + s.width for n, s in SIGNALS.items() if n.startswith("plan."))
assert sum(s.width for n, s in SIGNALS.items() if n.startswith("plan.")) == N_PLAN   # contiguous from 0
#: granularity of the row length (lanes) of a generated kernel
ROW_QUANTUM = 1024


#: lanes added to the row length: one cache line, so that a row is an odd number of cache lines.  Rows of a
#: multiple of 4 KiB put every row of an array in the same cache sets and make loads wait on stores to other
#: rows ("4K aliasing"): with 1024-lane rows, copying 12 neighbour rows took 92 ns per lane, 6.5 with 1032
#: (measured 2026-12-20; the same effect as in the deleted hand-written sampled kernel, docs/architecture.md)
ROW_PAD = 8


def row_length(lanes: int) -> int:
    """The row length (lanes: a multiple of :data:`ROW_QUANTUM` plus :data:`ROW_PAD`) for groups of at most
    ``lanes`` lanes."""
    return -(-max(lanes, 1) // ROW_QUANTUM) * ROW_QUANTUM + ROW_PAD


@njit
def edge_slots(indptr, indices, weights, n1, EDG_A, EDG_B, ES_E, ES_S, ES_W, DEG):
    """The edges of the CSR graph for the gather's edge pass; returns their number.

    Agent ``i``'s CSR neighbour ``j`` at slot ``sl`` is edge ``ES_E[sl n1 + i]`` with sign ``ES_S`` (+1: the edge
    was made by ``i``, its term is ``pair(i, j)``; -1: by ``j``, whose list holds ``i``, its term ``pair(j, i)``)
    and weight ``ES_W`` (``weights``, the phase's); ``EDG_A``/``EDG_B`` the edge's first and second agent;
    ``DEG`` each agent's neighbour count.  A link listed one way only is an edge used by one side."""
    ne = 0
    for i in range(n1):
        DEG[i] = indptr[i + 1] - indptr[i]
        for sl in range(indptr[i + 1] - indptr[i]):
            j = indices[indptr[i] + sl]
            found = -1
            if j < i:
                for sj in range(indptr[j + 1] - indptr[j]):
                    if indices[indptr[j] + sj] == i and found < 0:
                        found = sj
            if found >= 0:
                ES_E[sl * n1 + i] = ES_E[found * n1 + j]
                ES_S[sl * n1 + i] = -1.0
            else:
                EDG_A[ne] = i
                EDG_B[ne] = j
                ES_E[sl * n1 + i] = ne
                ES_S[sl * n1 + i] = 1.0
                ne += 1
            ES_W[sl * n1 + i] = weights[indptr[i] + sl]
    return ne


#: the fewest runs in a group for the edge pass: an edge's lanes are a block of this many (one 512-bit vector)
EDGE_MIN_RUNS = 8


@njit
def edge_pass_applies(antisymmetric, net, m, n_slots, n_edges, n):
    """Whether the gather evaluates each edge once (:mod:`quadswarm.sim.generated`, the edge pass): the pair law
    is antisymmetric (``LaneLaw.pair_antisymmetric``), no network delivers the neighbours' columns (each side
    then sees the other's packet of its own time), the group has at least :data:`EDGE_MIN_RUNS` runs (``m``:
    the block an edge's lanes form) and the edges' ``n_edges m`` lanes fit one row of ``n``."""
    return antisymmetric and (not net) and m >= EDGE_MIN_RUNS and n_slots > 0 and n_edges * m <= n


@njit_borrowed
def plan_static(yaw, runs, m, n1, n, PL):
    """The plan rows that do not change in time (the yaw reference, its cosine and sine, the constant wind),
    once per group (:func:`quadswarm.sim.composed.yaw_rows`)."""
    for i in range(n1):
        for k in range(m):
            r = runs[k]
            q = i * m + k
            for a in range(3):
                PL[(PLAN_YAW + a) * n + q] = yaw[r, i, a]
            PL[PLAN_YAW_TRIG * n + q] = yaw[r, i, 3]
            PL[(PLAN_YAW_TRIG + 1) * n + q] = yaw[r, i, 4]
            for a in range(3):
                PL[(PLAN_WIND + a) * n + q] = yaw[r, i, 5 + a]


@njit_borrowed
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


@njit_borrowed
def offsets_static(HT):
    """Whether every agent's formation plan ``HT (K, 3, D+1, N+1)`` is constant in time: its pieces equal and every
    coefficient of order >= 1 zero.  :func:`offsets_eval` then gives the same ``H`` bit for bit at every ``t``
    (``tau >= 0``, so each zero term adds ``+0``: the derivative rows are ``+0``, as a held plan's, and the
    position rows the constant), and :func:`plan_lanes` need not evaluate it at every stage."""
    for k in range(HT.shape[0]):
        for a in range(3):
            for nn in range(HT.shape[2]):
                for i in range(HT.shape[3]):
                    c = HT[k, a, nn, i]
                    if (nn > 0 and c != 0.0) or c != HT[0, a, nn, i]:
                        return False
    return True


@njit_borrowed
def plan_lanes(t, lead_b, lead_c, h_b, HT, runs, m, n1, n, PL, lead, H, h_static):
    """The time-dependent plan signals of every lane at ``t`` into the rows of ``PL (N_PLAN * n)``:
    ``p0*(t) + h_i*(t)`` and derivatives, the offsets and the leader velocity (the yaw rows:
    :func:`plan_static`).  ``lead (5, 3)`` is scratch; ``H (15, N+1)`` the offsets' rows, evaluated here
    unless ``h_static`` (:func:`offsets_static`: then ``H`` holds them already; one run of paper 000's
    sampled loop spent 12 % of its kernel time re-evaluating its constant square)."""
    pp_eval(lead_b, lead_c, t, 4, lead)
    if not h_static:
        offsets_eval(h_b, HT, t, H)
    # one pass over the lanes with all rows in its body (rows of tiny per-run loops cost ~10 ns per loop)
    l00, l01, l02, l10, l11, l12 = lead[0, 0], lead[0, 1], lead[0, 2], lead[1, 0], lead[1, 1], lead[1, 2]
    l20, l21, l22, l30, l31, l32 = lead[2, 0], lead[2, 1], lead[2, 2], lead[3, 0], lead[3, 1], lead[3, 2]
    l40, l41, l42 = lead[4, 0], lead[4, 1], lead[4, 2]
    if m == 1:        # one run (a large formation): the same rows in a loop over agents, which LLVM vectorises
        _plan_rows_one_run(n1, n, PL, H, l00, l01, l02, l10, l11, l12, l20, l21, l22, l30, l31, l32, l40, l41, l42)
        return
    for i in range(n1):
        h00, h01, h02, h10, h11, h12 = H[0, i], H[1, i], H[2, i], H[3, i], H[4, i], H[5, i]
        h20, h21, h22 = H[6, i], H[7, i], H[8, i]
        h30, h31, h32, h40, h41, h42 = H[9, i], H[10, i], H[11, i], H[12, i], H[13, i], H[14, i]
        for k in range(m):
            q = i * m + k
            PL[PLAN_POS * n + q] = l00 + h00
            PL[(PLAN_POS + 1) * n + q] = l01 + h01
            PL[(PLAN_POS + 2) * n + q] = l02 + h02
            PL[(PLAN_POS + 3) * n + q] = l10 + h10
            PL[(PLAN_POS + 4) * n + q] = l11 + h11
            PL[(PLAN_POS + 5) * n + q] = l12 + h12
            PL[(PLAN_POS + 6) * n + q] = l20 + h20
            PL[(PLAN_POS + 7) * n + q] = l21 + h21
            PL[(PLAN_POS + 8) * n + q] = l22 + h22
            PL[(PLAN_POS + 9) * n + q] = l30 + h30
            PL[(PLAN_POS + 10) * n + q] = l31 + h31
            PL[(PLAN_POS + 11) * n + q] = l32 + h32
            PL[(PLAN_POS + 12) * n + q] = l40 + h40
            PL[(PLAN_POS + 13) * n + q] = l41 + h41
            PL[(PLAN_POS + 14) * n + q] = l42 + h42
            PL[PLAN_OFF * n + q] = h00
            PL[(PLAN_OFF + 1) * n + q] = h01
            PL[(PLAN_OFF + 2) * n + q] = h02
            PL[PLAN_OFF_VEL * n + q] = h10
            PL[(PLAN_OFF_VEL + 1) * n + q] = h11
            PL[(PLAN_OFF_VEL + 2) * n + q] = h12
            PL[PLAN_OFF_ACC * n + q] = h20
            PL[(PLAN_OFF_ACC + 1) * n + q] = h21
            PL[(PLAN_OFF_ACC + 2) * n + q] = h22
            PL[PLAN_LEAD_VEL * n + q] = l10
            PL[(PLAN_LEAD_VEL + 1) * n + q] = l11
            PL[(PLAN_LEAD_VEL + 2) * n + q] = l12
            PL[PLAN_LEAD_ACC * n + q] = l20
            PL[(PLAN_LEAD_ACC + 1) * n + q] = l21
            PL[(PLAN_LEAD_ACC + 2) * n + q] = l22


@njit_borrowed
def _plan_rows_one_run(n1, n, PL, H, l00, l01, l02, l10, l11, l12, l20, l21, l22, l30, l31, l32, l40, l41, l42):
    """:func:`plan_lanes`'s 30 rows for one run (lane ``q`` = agent ``q``), the same sums in a loop over agents that
    LLVM vectorises: ``PL (N_PLAN * n)`` the rows, ``H (15, N+1)`` the offsets ``h_i*`` and derivatives 0..4 (m,
    m/s, ...), ``l00 .. l42`` the leader's plan ``p0*`` and derivatives 0..4 at the same time (row-major (5, 3))."""
    for q in range(n1):
        h00, h01, h02 = H[0, q], H[1, q], H[2, q]
        h10, h11, h12 = H[3, q], H[4, q], H[5, q]
        h20, h21, h22 = H[6, q], H[7, q], H[8, q]
        PL[PLAN_POS * n + q] = l00 + h00
        PL[(PLAN_POS + 1) * n + q] = l01 + h01
        PL[(PLAN_POS + 2) * n + q] = l02 + h02
        PL[(PLAN_POS + 3) * n + q] = l10 + h10
        PL[(PLAN_POS + 4) * n + q] = l11 + h11
        PL[(PLAN_POS + 5) * n + q] = l12 + h12
        PL[(PLAN_POS + 6) * n + q] = l20 + h20
        PL[(PLAN_POS + 7) * n + q] = l21 + h21
        PL[(PLAN_POS + 8) * n + q] = l22 + h22
        PL[(PLAN_POS + 9) * n + q] = l30 + H[9, q]
        PL[(PLAN_POS + 10) * n + q] = l31 + H[10, q]
        PL[(PLAN_POS + 11) * n + q] = l32 + H[11, q]
        PL[(PLAN_POS + 12) * n + q] = l40 + H[12, q]
        PL[(PLAN_POS + 13) * n + q] = l41 + H[13, q]
        PL[(PLAN_POS + 14) * n + q] = l42 + H[14, q]
        PL[PLAN_OFF * n + q] = h00
        PL[(PLAN_OFF + 1) * n + q] = h01
        PL[(PLAN_OFF + 2) * n + q] = h02
        PL[PLAN_OFF_VEL * n + q] = h10
        PL[(PLAN_OFF_VEL + 1) * n + q] = h11
        PL[(PLAN_OFF_VEL + 2) * n + q] = h12
        PL[PLAN_OFF_ACC * n + q] = h20
        PL[(PLAN_OFF_ACC + 1) * n + q] = h21
        PL[(PLAN_OFF_ACC + 2) * n + q] = h22
        PL[PLAN_LEAD_VEL * n + q] = l10
        PL[(PLAN_LEAD_VEL + 1) * n + q] = l11
        PL[(PLAN_LEAD_VEL + 2) * n + q] = l12
        PL[PLAN_LEAD_ACC * n + q] = l20
        PL[(PLAN_LEAD_ACC + 1) * n + q] = l21
        PL[(PLAN_LEAD_ACC + 2) * n + q] = l22


@njit_borrowed
def pack(A, x, runs, m, n1, n, width):
    """Rows of ``A (width * n)`` from ``x (R, N+1, width)`` of the group's runs."""
    for i in range(n1):
        for k in range(m):
            r = runs[k]
            q = i * m + k
            for c in range(width):
                A[c * n + q] = x[r, i, c]


@njit_borrowed
def unpack(A, x, runs, m, n1, n, width):
    """The inverse of :func:`pack`."""
    for i in range(n1):
        for k in range(m):
            r = runs[k]
            q = i * m + k
            for c in range(width):
                x[r, i, c] = A[c * n + q]


@njit_borrowed
def record_group(rec, kk, Z, PL, DG, runs, m, n1, n, n_state, chan_idx, status):
    """Recorded sample ``kk`` of the group's running runs: state rows of ``Z``, plan rows of ``PL``, the other
    bus signals from ``DG`` (bus column ``b`` at row ``b``)."""
    for k in range(m):
        r = runs[k]
        if status[r] != RUNNING:
            continue
        for i in range(n1):
            q = i * m + k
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
