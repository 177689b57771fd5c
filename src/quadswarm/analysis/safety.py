"""Inter-agent safety: the closest approach of two vehicles, between the record samples too.

The record is decimated (100 Hz by default), so two vehicles can pass closer than any recorded
sample shows.  With positions and velocities recorded, the relative position on each record
interval is the cubic Hermite interpolant of its end values and slopes; its error is
``h^4/384 max |d''''|`` (``h`` the record period), far below a millimetre for these vehicles at
100 Hz.  :func:`closest_approach` minimises the interpolant's distance on every interval that can
hold the minimum (a cheap lower bound on each interval discards the others), on a sub-grid of
:data:`SUB` points per interval refined by golden-section search.
"""

from __future__ import annotations

import numpy as np

__all__ = ["closest_approach", "SUB", "PAIR_CHUNK_BYTES"]

SUB = 16
PAIR_CHUNK_BYTES = 16 * 2**20      # pairs are processed in chunks whose differences (T, R, C, 3) stay near this


def _hermite(d0, d1, v0, v1, h, s):
    """Cubic Hermite interpolant: end values ``d0, d1`` and slopes ``v0, v1`` ``(C, 3)``, interval lengths
    ``h (C, 1, 1)``, local times ``s (C or 1, S)`` in [0, 1] -> ``(C, S, 3)``."""
    s = s[..., None]
    s2, s3 = s * s, s * s * s
    return ((2 * s3 - 3 * s2 + 1) * d0[..., None, :] + (s3 - 2 * s2 + s) * h * v0[..., None, :]
            + (-2 * s3 + 3 * s2) * d1[..., None, :] + (s3 - s2) * h * v1[..., None, :])


def closest_approach(t: np.ndarray, position: np.ndarray, velocity: np.ndarray | None = None,
                     agents: np.ndarray | None = None, within: float | np.ndarray | None = None
                     ) -> dict[str, np.ndarray]:
    """Smallest distance between any two of ``agents`` over a run, between samples included.

    Parameters
    ----------
    t : (T,) s
        Record times.
    position, velocity : (T, R, N+1, 3)
        Recorded positions (m) and velocities (m/s).  Without velocities only the samples are used.
    agents : (M,) int
        Agents to consider (default all).
    within : float or (R,), m
        A contact distance (two vehicle radii): also count the pairs whose closest approach is below it.

    Returns
    -------
    dict with ``distance (R,)`` m, ``time (R,)`` s, ``pair (R, 2)`` int; NaN / -1 for a run with no
    finite sample; with ``within``, ``pairs_within (R,)`` int, the number of pairs that came closer.
    """
    t = np.asarray(t, float)
    p = np.asarray(position, float)
    v = None if velocity is None else np.asarray(velocity, float)
    idx = np.arange(p.shape[2]) if agents is None else np.asarray(agents, int)
    n_runs = p.shape[1]
    best = np.full(n_runs, np.inf)
    when = np.full(n_runs, np.nan)
    pair = np.full((n_runs, 2), -1, dtype=np.int64)
    first_i, first_j = np.triu_indices(len(idx), k=1)            # pairs (a < b) in loop order
    near = np.zeros(n_runs, dtype=np.int64)
    lim = None if within is None else np.broadcast_to(np.asarray(within, float), (n_runs,))
    # pairs in chunks: the (T, R, C, 3) differences of a chunk stay near PAIR_CHUNK_BYTES
    per_pair = max(1, p.shape[0] * n_runs * 3 * 8 * (2 if v is not None else 1))
    chunk = max(1, PAIR_CHUNK_BYTES // per_pair)
    with np.errstate(invalid="ignore"):
        for c0 in range(0, first_i.size, chunk):
            I, J = idx[first_i[c0:c0 + chunk]], idx[first_j[c0:c0 + chunk]]
            m, tm = _closest_of_pairs(t, p, v, I, J)                  # (R, C) each
            if lim is not None:
                near += (m < lim[:, None]).sum(axis=1)
            c = np.argmin(m, axis=1)                                   # the first pair at the chunk's minimum
            rows = np.arange(n_runs)
            better = m[rows, c] < best
            best = np.where(better, m[rows, c], best)
            when = np.where(better, tm[rows, c], when)
            pair[better] = np.stack([I[c], J[c]], axis=-1)[better]
    best = np.where(np.isfinite(best), best, np.nan)
    out = {"distance": best, "time": when, "pair": pair}
    if lim is not None:
        out["pairs_within"] = near
    return out


def _closest_of_pairs(t: np.ndarray, p: np.ndarray, v: np.ndarray | None, I: np.ndarray, J: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Closest approach of each pair ``(I[c], J[c])`` in each run: distances and times ``(R, C)``."""
    n_runs = p.shape[1]
    h = np.diff(t)
    d = p[:, :, I] - p[:, :, J]                                       # (T, R, C, 3)
    dist = np.linalg.norm(d, axis=-1)                                 # (T, R, C)
    dist = np.where(np.isfinite(dist), dist, np.inf)
    k = np.argmin(dist, axis=0)                                       # (R, C)
    m = np.take_along_axis(dist, k[None], axis=0)[0]
    tm = t[k]
    if v is None or len(t) < 2:
        return m, tm
    dv = v[:, :, I] - v[:, :, J]
    lo = np.minimum(dist[:-1], dist[1:])
    speed = np.maximum(np.linalg.norm(dv[:-1], axis=-1), np.linalg.norm(dv[1:], axis=-1))
    # on an interval the Hermite curve stays within |d| - h max|d'| (|d'| <= 1.5 max(|v0|, |v1|)
    # plus the endpoint secant, bounded by 1.5 speed + |d1 - d0| / h): a lower bound
    chord = np.linalg.norm(d[1:] - d[:-1], axis=-1)
    bound = lo - (h[:, None, None] * 1.5 * speed + chord)
    kk, rr, cc = np.nonzero(bound < m[None])
    if not kk.size:
        return m, tm
    s = np.linspace(0.0, 1.0, SUB + 1)
    hh = h[kk]
    args = (d[kk, rr, cc], d[kk + 1, rr, cc], dv[kk, rr, cc], dv[kk + 1, rr, cc], hh[:, None, None])
    dd = np.linalg.norm(_hermite(*args, s[None, :]), axis=-1)          # (K, SUB+1)
    js = np.argmin(np.where(np.isfinite(dd), dd, np.inf), axis=1)
    # golden-section refinement around the best sub-grid point
    lo_s = np.clip((js - 1) / SUB, 0.0, 1.0)
    hi_s = np.clip((js + 1) / SUB, 0.0, 1.0)
    g = (np.sqrt(5.0) - 1.0) / 2.0
    for _ in range(30):
        s1 = hi_s - g * (hi_s - lo_s)
        s2 = lo_s + g * (hi_s - lo_s)
        f1 = np.linalg.norm(_hermite(*args, s1[:, None])[:, 0], axis=-1)
        f2 = np.linalg.norm(_hermite(*args, s2[:, None])[:, 0], axis=-1)
        left = f1 < f2
        hi_s = np.where(left, s2, hi_s)
        lo_s = np.where(left, lo_s, s1)
    sm = 0.5 * (lo_s + hi_s)
    fm = np.linalg.norm(_hermite(*args, sm[:, None])[:, 0], axis=-1)
    fm = np.where(np.isfinite(fm), fm, np.inf)
    cell = rr * m.shape[1] + cc                                       # (run, pair) of each candidate
    cell_best = np.full(m.size, np.inf)
    np.minimum.at(cell_best, cell, fm)
    first = np.full(m.size, -1, dtype=np.int64)
    hit = np.nonzero(fm == cell_best[cell])[0]
    first[cell[hit[::-1]]] = hit[::-1]                                # the first candidate at the minimum
    upd = np.nonzero(cell_best < m.ravel())[0]
    cand = first[upd]
    m, tm = m.ravel().copy(), tm.ravel().copy()
    m[upd] = cell_best[upd]
    tm[upd] = t[kk[cand]] + sm[cand] * hh[cand]
    return m.reshape(n_runs, -1), tm.reshape(n_runs, -1)
