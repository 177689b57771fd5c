"""Metrics of results: one settling rule, one formation error, for every composition.

Definitions: docs/paper-000.md ("Metrics") and docs/paper-002.md ("Metrics").

All functions take recorded arrays (numpy or xarray) with the layout of
:func:`quadswarm.sim.runner.simulate` and work on every run at once.
"""

from __future__ import annotations

import functools
import warnings
from collections.abc import Callable, Sequence
from typing import Literal, TypeVar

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
    "tilt_from_rotation",
    "run_metrics",
]


def _last_samples(ds: xr.Dataset) -> np.ndarray:
    """Index of each run's last sample on the time axis: its ``horizon`` (s) when recorded, else the last."""
    t = ds.time.values
    if "horizon" not in ds:
        return np.full(ds.sizes["run"], t.size - 1)
    h = ds.horizon.values
    k = np.searchsorted(t, h + 1e-9 * np.maximum(1.0, np.abs(h)), side="right") - 1
    return np.clip(np.where(np.isfinite(h), k, t.size - 1), 0, t.size - 1)


def settling_time(t: np.ndarray, err: np.ndarray, eps: float) -> np.ndarray:
    """Settling time ``T_c`` of an error signal on its sample grid (docs/paper-000.md item 10).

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
    """``e_d(t) = max_pairs | ||p_i - p_j|| - d* |`` of docs/paper-000.md, shape ``(T, R)``, m."""
    return np.abs(adjacent_distances(position, pairs).values - d_star).max(axis=-1)


def formation_error(position: xr.DataArray, reference: xr.DataArray, dropped_at=None) -> np.ndarray:
    """``max_i ||(p_i - p_0) - (ref_i - ref_0)||`` over followers, shape ``(T, R)``, m.

    ``ref_i - ref_0 = h_i*`` (``r_i`` of paper 000) is the formation offset of the plan and ``p_0`` the
    leader's actual position (for a prescribed leader ``p_0 = ref_0`` and this is
    ``max_i ||p_i - (p_0* + h_i*)||``): the one formation error of both papers.
    """
    p = position.values
    ref = reference.values
    e = np.linalg.norm((p[:, :, 1:] - p[:, :, :1]) - (ref[:, :, 1:] - ref[:, :, :1]), axis=-1)
    if dropped_at is not None:        # an agent that dropped out (quadswarm.faults) counts until its drop only
        t = position.time.values
        gone = t[:, None, None] >= np.asarray(dropped_at)[None, :, 1:]
        e = np.where(gone, 0.0, e)
    return e.max(axis=-1)


def velocity_consensus_error(virtual_velocity: xr.DataArray) -> np.ndarray:
    """``max_i ||v_hat_i - v_0||_inf`` (docs/paper-000.md), shape ``(T, R)``, m/s."""
    v = virtual_velocity.values
    return np.abs(v[:, :, 1:] - v[:, :, :1]).max(axis=(-1, -2))


def min_pairwise_distance(position: np.ndarray) -> np.ndarray:
    """Smallest distance between any two of the given agents over the whole run, ``(T, R, N, 3) -> (R,)``, m.

    On the record grid only.  The methods have no inter-agent collision avoidance; this is
    reported, not enforced.
    """
    n = position.shape[2]
    best = np.full(position.shape[1], np.inf)
    with np.errstate(invalid="ignore"):
        for i in range(n):
            for j in range(i + 1, n):
                d = np.linalg.norm(position[:, :, i] - position[:, :, j], axis=-1)
                best = np.fmin(best, np.nanmin(np.where(np.isfinite(d), d, np.inf), axis=0))
    return best


def tilt(attitude: xr.DataArray) -> np.ndarray:
    """Tilt of the thrust axis from vertical (:func:`quadswarm.rotations.tilt_from_euler_zyx`), ``(T, R, N+1)``, rad."""
    from ..rotations import tilt_from_euler_zyx
    return tilt_from_euler_zyx(attitude.values)


def tilt_from_rotation(rotation: xr.DataArray) -> np.ndarray:
    """Tilt of the body z axis from vertical (:func:`quadswarm.rotations.tilt_from_matrix`), ``(T, R, N+1)``, rad."""
    from ..rotations import tilt_from_matrix
    return tilt_from_matrix(rotation.values)


@quiet_numpy
def run_metrics(ds: xr.Dataset, *, pairs: Sequence[tuple[int, int]] = (), d_star: float | None = None,
                epsilons: Sequence[float] = (0.05, 0.02), velocity_epsilon: float = 0.05,
                include_leader: bool = False, goal: np.ndarray | None = None,
                obstacles: tuple[np.ndarray, float, float] | None = None,
                arm_length: float | None = None,
                vehicle_radius: float | np.ndarray | Literal["arm_length"] | None = None) -> list[dict]:
    """Per-run metrics of a result, a list of dicts (one per run, in run order).

    Each metric is computed when its channels were recorded:

    * labels (every per-run string/int coordinate), ``status``;
    * ``pairs``/``d_star`` (adjacent distances, paper 000's Table 2): ``convergence_time_s@eps``
      (settling of ``max_pairs | ||p_i - p_j|| - d* |``), its virtual-layer twin, the final
      distances and error, the largest error after 5 s;
    * ``velocity_consensus_time_s`` (virtual velocities within ``velocity_epsilon`` of the leader's);
    * the formation error (:func:`formation_error`): ``formation_time_s@eps``, final, max, max after
      5 s and the mean over 30-35 s;
    * ``max_tilt_deg`` (Euler attitude or rotation), ``min_z_m``, ``min_pairwise_distance_m`` (among
      the vehicles: the followers, and the leader when ``include_leader``; on the record samples), and
      ``closest_approach_m`` with its time and pair, between the samples too
      (:func:`quadswarm.analysis.safety.closest_approach`, when velocities are recorded), and
      ``closer_than_two_arm_lengths`` when ``arm_length`` (m) is given (each run's ``vehicle.arm_length``
      where the result has it); with ``vehicle_radius`` (m, one or one per run; ``"arm_length"``: the arm
      lengths as before)
      ``collision_radius_m`` and ``colliding_pairs``, the number of vehicle pairs whose centres came closer
      than two radii (between the samples too: the spheres touched);
    * rotors: ``motor_saturation_fraction`` (whole run and after 3 s) against the run's rpm limits;
    * ``max_attitude_error_psi``; ``leader_goal_error_m`` when ``goal`` is given; obstacle clearance
      when ``obstacles = (cylinders (K, 3), inflation, height)`` is given.

    Settling times are ``inf`` when the error still exceeds the tolerance at the end.  A run whose
    ``horizon`` (s) ends before the batch's last sample (a batch of several durations: its records are
    NaN after it) is measured on its own horizon: settling and final values up to its last sample.
    """
    t = ds.time.values
    n_runs = ds.sizes["run"]
    last = _last_samples(ds)
    short = np.flatnonzero(last < t.size - 1)

    def settle(err, eps: float) -> np.ndarray:
        e = np.asarray(err, float)
        tc = settling_time(t, e, eps)
        for r in short:
            tc[r] = settling_time(t[:last[r] + 1], e[:last[r] + 1, r], eps)
        return tc
    label_names = [k for k, c in ds.coords.items() if c.dims == ("run",) and k not in ("run",)]
    out: list[dict] = []
    for r in range(n_runs):
        m: dict = {"run": int(ds.run.values[r])}
        for k in label_names:
            v = ds[k].values[r]
            m[k] = v.item() if hasattr(v, "item") else v
        m["status"] = int(ds.status.values[r])
        if "connectivity" in ds.attrs:          # phases of the graph (quadswarm.faults): time without a spanning tree
            import json
            m["disconnected_s"] = float(sum(p["end_s"] - p["start_s"] for p in json.loads(ds.attrs["connectivity"])
                                            if p["unreachable"]))
        out.append(m)
    have = set(ds.data_vars)
    late = t >= 5.0
    with np.errstate(invalid="ignore", over="ignore"):
        if pairs and d_star is not None and "position" in have:
            ed = adjacent_distance_error(ds.position, pairs, d_star)
            dist = adjacent_distances(ds.position, pairs).values
            for eps in epsilons:
                tc = settle(ed, eps)
                for r, m in enumerate(out):
                    m[f"convergence_time_s@{eps:g}"] = float(tc[r])
            for r, m in enumerate(out):
                m["final_adjacent_distances_m"] = [float(v) for v in dist[last[r], r]]
                m["final_adjacent_distance_error_m"] = float(ed[last[r], r])
                m["max_adjacent_distance_error_after_5s_m"] = float(np.nanmax(ed[late, r])) if late.any() else None
            if "virtual_position" in have:
                edv = adjacent_distance_error(ds.virtual_position, pairs, d_star)
                for eps in epsilons:
                    tv = settle(edv, eps)
                    for r, m in enumerate(out):
                        m[f"virtual_convergence_time_s@{eps:g}"] = float(tv[r])
        if "virtual_velocity" in have:
            tvc = settle(velocity_consensus_error(ds.virtual_velocity), velocity_epsilon)
            for r, m in enumerate(out):
                m["velocity_consensus_time_s"] = float(tvc[r])
        if "position" in have and "reference_position" in have:
            fe = formation_error(ds.position, ds.reference_position,
                                 ds["dropped_at"].values if "dropped_at" in ds else None)
            for eps in epsilons:
                tf = settle(fe, eps)
                for r, m in enumerate(out):
                    m[f"formation_time_s@{eps:g}"] = float(tf[r])
            win = (t >= 30.0) & (t <= 35.0)
            for r, m in enumerate(out):
                m["final_formation_error_m"] = float(fe[last[r], r])
                m["max_formation_error_m"] = float(np.nanmax(fe[:, r]))
                m["max_formation_error_after_5s_m"] = float(np.nanmax(fe[late, r])) if late.any() else None
                m["mean_formation_error_30_35_m"] = float(np.nanmean(fe[win, r])) if win.any() else None
        tl = None
        if "attitude" in have:
            tl = tilt(ds.attitude)
        elif "rotation" in have:
            tl = tilt_from_rotation(ds.rotation)
        if tl is not None:
            tl = tl[:, :, 1:]
            for r, m in enumerate(out):
                m["max_tilt_deg"] = float(np.degrees(np.nanmax(tl[:, r])))
                m["max_tilt_after_5s_deg"] = float(np.degrees(np.nanmax(tl[late, r]))) if late.any() else None
        if "position" in have:
            first = 0 if include_leader else 1
            z = ds.position.values[:, :, 1:, 2]
            mpd = min_pairwise_distance(ds.position.values[:, :, first:])
            for r, m in enumerate(out):
                m["min_z_m"] = float(np.nanmin(z[:, r]))
                m["min_pairwise_distance_m"] = float(mpd[r])
            from .safety import closest_approach
            agents = np.arange(first, ds.sizes["agent"])
            vel = ds.velocity.values if "velocity" in have else None
            arms = None if arm_length is None else np.broadcast_to(      # each run's own arm length
                ds["vehicle.arm_length"].values if "vehicle.arm_length" in ds else np.asarray(arm_length, float),
                (n_runs,))
            if isinstance(vehicle_radius, str):
                vehicle_radius = arms
            radius = None if vehicle_radius is None else np.broadcast_to(np.asarray(vehicle_radius, float), (n_runs,))
            ca = closest_approach(t, ds.position.values, vel, agents, None if radius is None else 2.0 * radius)
            for r, m in enumerate(out):
                m["closest_approach_m"] = float(ca["distance"][r])
                m["closest_approach_time_s"] = float(ca["time"][r])
                m["closest_approach_pair"] = [int(a) for a in ca["pair"][r]]
                m["closest_approach_between_samples"] = vel is not None
                if arms is not None:
                    m["closer_than_two_arm_lengths"] = bool(ca["distance"][r] < 2.0 * arms[r])
                if radius is not None:
                    m["collision_radius_m"] = float(radius[r])
                    m["colliding_pairs"] = int(ca["pairs_within"][r])
        if "rotor_command_raw" in have and "actuation.rpm_min" in ds:
            from .actuators import motor_saturation_fraction
            lo, hi = ds["actuation.rpm_min"].values, ds["actuation.rpm_max"].values
            ok = np.isfinite(lo) & np.isfinite(hi)
            sat = motor_saturation_fraction(ds, np.where(ok, lo, 0.0), np.where(ok, hi, np.inf))
            sat3 = motor_saturation_fraction(ds, np.where(ok, lo, 0.0), np.where(ok, hi, np.inf), t_from=3.0)
            for r, m in enumerate(out):
                if ok[r]:
                    m["motor_saturation_fraction"] = float(sat[r])
                    m["motor_saturation_fraction_after_3s"] = float(sat3[r])
        if "attitude_error_psi" in have:
            for r, m in enumerate(out):
                m["max_attitude_error_psi"] = float(np.nanmax(ds.attitude_error_psi.values[:, r]))
        if goal is not None and "position" in have:
            for r, m in enumerate(out):
                m["leader_goal_error_m"] = float(np.linalg.norm(ds.position.values[-1, r, 0] - np.asarray(goal)))
        if obstacles is not None and "position" in have and len(obstacles[0]):
            from .clearance import obstacle_metrics
            for m, om in zip(out, obstacle_metrics(ds, *obstacles), strict=True):
                m.update(om)
    return out
