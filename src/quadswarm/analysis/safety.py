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

__all__ = ["closest_approach", "SUB"]

SUB = 16


def _hermite(d0, d1, v0, v1, h, s):
    """Cubic Hermite interpolant: end values ``d0, d1`` and slopes ``v0, v1`` ``(C, 3)``, interval lengths
    ``h (C, 1, 1)``, local times ``s (C or 1, S)`` in [0, 1] -> ``(C, S, 3)``."""
    s = s[..., None]
    s2, s3 = s * s, s * s * s
    return ((2 * s3 - 3 * s2 + 1) * d0[..., None, :] + (s3 - 2 * s2 + s) * h * v0[..., None, :]
            + (-2 * s3 + 3 * s2) * d1[..., None, :] + (s3 - s2) * h * v1[..., None, :])


def closest_approach(t: np.ndarray, position: np.ndarray, velocity: np.ndarray | None = None,
                     agents: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Smallest distance between any two of ``agents`` over a run, between samples included.

    Parameters
    ----------
    t : (T,) s
        Record times.
    position, velocity : (T, R, N+1, 3)
        Recorded positions (m) and velocities (m/s).  Without velocities only the samples are used.
    agents : (M,) int
        Agents to consider (default all).

    Returns
    -------
    dict with ``distance (R,)`` m, ``time (R,)`` s, ``pair (R, 2)`` int; NaN / -1 for a run with no
    finite sample.
    """
    t = np.asarray(t, float)
    p = np.asarray(position, float)
    v = None if velocity is None else np.asarray(velocity, float)
    idx = np.arange(p.shape[2]) if agents is None else np.asarray(agents, int)
    n_runs = p.shape[1]
    best = np.full(n_runs, np.inf)
    when = np.full(n_runs, np.nan)
    pair = np.full((n_runs, 2), -1, dtype=np.int64)
    h = np.diff(t)
    with np.errstate(invalid="ignore"):
        for a in range(len(idx)):
            for b in range(a + 1, len(idx)):
                i, j = idx[a], idx[b]
                d = p[:, :, i] - p[:, :, j]                               # (T, R, 3)
                dist = np.linalg.norm(d, axis=-1)                         # (T, R)
                dist = np.where(np.isfinite(dist), dist, np.inf)
                k = np.argmin(dist, axis=0)
                m = dist[k, np.arange(n_runs)]
                tm = t[k]
                if v is not None and len(t) > 1:
                    dv = v[:, :, i] - v[:, :, j]
                    lo = np.minimum(dist[:-1], dist[1:])
                    speed = np.maximum(np.linalg.norm(dv[:-1], axis=-1), np.linalg.norm(dv[1:], axis=-1))
                    # on an interval the Hermite curve stays within |d| - h max|d'| (|d'| <= 1.5 max(|v0|, |v1|)
                    # plus the endpoint secant, bounded by 1.5 speed + |d1 - d0| / h): a lower bound
                    chord = np.linalg.norm(d[1:] - d[:-1], axis=-1)
                    bound = lo - (h[:, None] * 1.5 * speed + chord)
                    cand = np.nonzero(bound < m[None, :])
                    if cand[0].size:
                        kk, rr = cand
                        s = np.linspace(0.0, 1.0, SUB + 1)
                        hh = h[kk]
                        curve = _hermite(d[kk, rr], d[kk + 1, rr], dv[kk, rr], dv[kk + 1, rr], hh[:, None, None],
                                         s[None, :])
                        dd = np.linalg.norm(curve, axis=-1)                   # (C, SUB+1)
                        js = np.argmin(np.where(np.isfinite(dd), dd, np.inf), axis=1)
                        # golden-section refinement around the best sub-grid point
                        lo_s = np.clip((js - 1) / SUB, 0.0, 1.0)
                        hi_s = np.clip((js + 1) / SUB, 0.0, 1.0)
                        g = (np.sqrt(5.0) - 1.0) / 2.0
                        args = (d[kk, rr], d[kk + 1, rr], dv[kk, rr], dv[kk + 1, rr], hh[:, None, None])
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
                        run_best = np.full(n_runs, np.inf)
                        np.minimum.at(run_best, rr, fm)
                        first = np.full(n_runs, -1, dtype=np.int64)
                        hit = np.nonzero(fm == run_best[rr])[0]
                        first[rr[hit[::-1]]] = hit[::-1]                      # the first candidate at the minimum
                        upd = run_best < m
                        c = first[upd]
                        m[upd] = run_best[upd]
                        tm[upd] = t[kk[c]] + sm[c] * hh[c]
                better = m < best
                best = np.where(better, m, best)
                when = np.where(better, tm, when)
                pair[better] = (i, j)
    best = np.where(np.isfinite(best), best, np.nan)
    return {"distance": best, "time": when, "pair": pair}
