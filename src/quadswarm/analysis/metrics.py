"""Metrics of paper-000 results (spec 000 Sec. 10.4 and 13.1 item 10).

All functions take recorded arrays (numpy or xarray) with the layout of
:func:`quadswarm.sim.runner.simulate` and work on every run at once.
"""

from __future__ import annotations

import functools
import warnings
from collections.abc import Callable, Sequence
from typing import TypeVar

import numpy as np
import xarray as xr

F = TypeVar("F", bound=Callable)


def quiet_numpy(fn: F) -> F:
    """Run ``fn`` without numpy's floating-point warnings (overflow in norms, all-NaN slices).

    For metric functions that expect and handle NaN / inf (the recording of a diverged run is NaN
    after its divergence; a far-away run overflows a norm to inf): the results say so, a warning
    printed to the user would not.
    """
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return fn(*args, **kwargs)
    return wrapper  # type: ignore[return-value]


__all__ = [
    "quiet_numpy",
    "settling_time",
    "adjacent_distances",
    "adjacent_distance_error",
    "formation_error",
    "velocity_consensus_error",
    "tilt",
    "min_pairwise_distance",
    "run_metrics",
]


def settling_time(t: np.ndarray, err: np.ndarray, eps: float) -> np.ndarray:
    """Settling time ``T_c`` of an error signal on its sample grid (spec 10.4, 13.1 item 10).

    ``T_c = t[k+1]`` where ``k`` is the last sample with ``err > eps`` (0 if none), and
    ``inf`` if the last sample still exceeds ``eps`` (not converged within the horizon).
    NaN samples (a diverged run) count as exceeding.

    Parameters
    ----------
    t : (T,) float
        Sample times, s.
    err : (T, ...) float
        Error signal; leading axis is time.
    eps : float
        Tolerance (same unit as ``err``).

    Returns
    -------
    (...) float
        Settling time per trailing index, s.
    """
    t = np.asarray(t, float)
    e = np.asarray(err, float)
    bad = ~(e <= eps)  # NaN counts as bad
    n = e.shape[0]
    any_bad = bad.any(axis=0)
    last = n - 1 - np.argmax(bad[::-1], axis=0)
    out = np.where(any_bad, t[np.minimum(last + 1, n - 1)], t[0])
    out = np.where(any_bad & (last == n - 1), np.inf, out)
    return out


def adjacent_distances(position: xr.DataArray, pairs: Sequence[tuple[int, int]]) -> xr.DataArray:
    """``||p_i - p_j||`` for every monitored pair, dims ``(time, run, pair)``, m."""
    d = [np.linalg.norm(position.sel(agent=i).values - position.sel(agent=j).values, axis=-1) for i, j in pairs]
    return xr.DataArray(np.stack(d, -1), dims=("time", "run", "pair"),
                        coords={"time": position.time, "run": position.run,
                                "pair": [f"{i}-{j}" for i, j in pairs]})


def adjacent_distance_error(position: xr.DataArray, pairs: Sequence[tuple[int, int]], d_star: float) -> np.ndarray:
    """``e_d(t) = max_pairs | ||p_i - p_j|| - d* |`` of spec 10.4, shape ``(T, R)``, m."""
    return np.abs(adjacent_distances(position, pairs).values - d_star).max(axis=-1)


def formation_error(position: xr.DataArray, reference: xr.DataArray) -> np.ndarray:
    """``max_i ||p_i - (p_0 + r_i)||`` over followers, shape ``(T, R)``, m."""
    e = np.linalg.norm(position.values[:, :, 1:] - reference.values[:, :, 1:], axis=-1)
    return e.max(axis=-1)


def velocity_consensus_error(virtual_velocity: xr.DataArray) -> np.ndarray:
    """``max_i ||v_hat_i - v_0||_inf`` (spec 13.1 item 11), shape ``(T, R)``, m/s."""
    v = virtual_velocity.values
    return np.abs(v[:, :, 1:] - v[:, :, :1]).max(axis=(-1, -2))


def min_pairwise_distance(position: np.ndarray) -> np.ndarray:
    """Smallest distance between any two agents over the whole run, ``(T, R, N, 3) -> (R,)``, m.

    The methods have no inter-agent collision avoidance; this is reported, not enforced.
    """
    n = position.shape[2]
    best = np.full(position.shape[1], np.inf)
    for i in range(n):
        for j in range(i + 1, n):
            d = np.linalg.norm(position[:, :, i] - position[:, :, j], axis=-1)
            best = np.fmin(best, np.nanmin(d, axis=0))
    return best


def tilt(attitude: xr.DataArray) -> np.ndarray:
    """Tilt of the thrust axis from vertical, ``acos(cos(phi) cos(theta))``, ``(T, R, N+1)``, rad."""
    a = attitude.values
    return np.arccos(np.clip(np.cos(a[..., 0]) * np.cos(a[..., 1]), -1.0, 1.0))


@quiet_numpy
def run_metrics(ds: xr.Dataset, *, pairs: Sequence[tuple[int, int]], d_star: float | None,
                epsilons: Sequence[float] = (0.05, 0.02), velocity_epsilon: float = 0.05) -> list[dict]:
    """Per-run metrics of a paper-000 result, as a list of dicts (one per run).

    Keys: labels, ``status``; ``convergence_time_s`` (real layer) and
    ``virtual_convergence_time_s`` per epsilon; ``velocity_consensus_time_s``;
    ``final/max formation error``; ``max_tilt_deg``; ``min_z_m``;
    ``final_adjacent_distances_m``.
    """
    t = ds.time.values
    out: list[dict] = [dict(run=int(r), protocol=str(ds.protocol.values[r]), preset=str(ds.preset.values[r]),
                            range=str(ds.range.values[r]), draw=int(ds.draw.values[r]),
                            status=int(ds.status.values[r])) for r in range(ds.sizes["run"])]
    have = set(ds.data_vars)
    if pairs and d_star is not None and "position" in have:
        ed = adjacent_distance_error(ds.position, pairs, d_star)
        dist = adjacent_distances(ds.position, pairs).values
        for eps in epsilons:
            tc = settling_time(t, ed, eps)
            for r, m in enumerate(out):
                m[f"convergence_time_s@{eps:g}"] = float(tc[r])
        late = t >= 5.0
        for r, m in enumerate(out):
            m["final_adjacent_distances_m"] = [float(v) for v in dist[-1, r]]
            m["final_adjacent_distance_error_m"] = float(ed[-1, r])
            m["max_adjacent_distance_error_after_5s_m"] = float(np.nanmax(ed[late, r])) if late.any() else None
        if "virtual_position" in have:
            edv = adjacent_distance_error(ds.virtual_position, pairs, d_star)
            for eps in epsilons:
                tv = settling_time(t, edv, eps)
                for r, m in enumerate(out):
                    m[f"virtual_convergence_time_s@{eps:g}"] = float(tv[r])
    if "virtual_velocity" in have:
        tvc = settling_time(t, velocity_consensus_error(ds.virtual_velocity), velocity_epsilon)
        for r, m in enumerate(out):
            m["velocity_consensus_time_s"] = float(tvc[r])
    if "position" in have and "reference_position" in have:
        fe = formation_error(ds.position, ds.reference_position)
        for eps in epsilons:
            tf = settling_time(t, fe, eps)
            for r, m in enumerate(out):
                m[f"formation_time_s@{eps:g}"] = float(tf[r])
        for r, m in enumerate(out):
            m["final_formation_error_m"] = float(fe[-1, r])
            m["max_formation_error_after_5s_m"] = float(np.nanmax(fe[t >= 5.0, r])) if np.any(t >= 5) else None
    if "attitude" in have:
        tl = tilt(ds.attitude)[:, :, 1:]
        late = t >= 5.0
        for r, m in enumerate(out):
            m["max_tilt_deg"] = float(np.degrees(np.nanmax(tl[:, r])))
            m["max_tilt_after_5s_deg"] = float(np.degrees(np.nanmax(tl[late, r]))) if late.any() else None
    if "position" in have:
        z = ds.position.values[:, :, 1:, 2]
        mpd = min_pairwise_distance(ds.position.values[:, :, 1:])
        for r, m in enumerate(out):
            m["min_z_m"] = float(np.nanmin(z[:, r]))
            m["min_pairwise_distance_m"] = float(mpd[r])
    return out
