"""Metrics of paper-002 results (spec 002 Sec. 9.2 checks 16-21).

Functions take a result Dataset of :mod:`quadswarm.sim.flatness_formation` and return
per-run values; :func:`preset_metrics` gives the ``metrics.json`` block per gain preset.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from .metrics import min_pairwise_distance, quiet_numpy, settling_time

__all__ = ["formation_error_002", "motor_saturation_fraction", "preset_metrics"]


def formation_error_002(ds: xr.Dataset) -> np.ndarray:
    """``max_i ||p_i - p_0 - h_i*||`` over followers, shape ``(T, R)``, m (actual leader p_0)."""
    p = ds.position.values
    h = ds.formation_reference.values
    return np.linalg.norm(p[:, :, 1:] - p[:, :, :1] - h[:, :, 1:], axis=-1).max(axis=-1)


def motor_saturation_fraction(ds: xr.Dataset, rpm_min: float, rpm_max: float, t_from: float = 0.0) -> np.ndarray:
    """Fraction of rotor samples whose raw mixer command lies outside ``[rpm_min, rpm_max]`` (per run).

    Counted over all agents (an ideal leader has no commands and is excluded) and the samples
    with ``t >= t_from``.
    """
    w = ds.rotor_command_raw.values  # (T, R, N+1, 4)
    t = ds.time.values
    sel = t >= t_from
    w = w[sel]
    out = []
    for r in range(w.shape[1]):
        wr = w[:, r]
        agents = [i for i in range(wr.shape[1]) if np.any(wr[:, i] != 0.0)]
        x = wr[:, agents]
        x = x[np.isfinite(x)]
        out.append(float(np.mean((x < rpm_min) | (x > rpm_max))) if x.size else 0.0)
    return np.asarray(out)


@quiet_numpy
def preset_metrics(ds: xr.Dataset, *, rpm_min: float, rpm_max: float, eps: float = 0.05,
                   goal: np.ndarray | None = None) -> dict[str, dict]:
    """The ``metrics.json`` block: ``{"presets": {name: {...}}}`` content, one entry per run.

    Keys per preset: ``final_formation_error_m``, ``max_formation_error_m``,
    ``min_pairwise_distance_m``, ``formation_settle_time_s`` (s, after which the formation error
    stays below ``eps``; ``inf`` if it does not settle within the run, written ``"inf"`` in
    ``metrics.json``), ``motor_saturation_fraction`` (whole run) and
    ``motor_saturation_fraction_after_3s``, plus ``status``, ``mean_formation_error_30_35_m``,
    ``max_attitude_error_psi``, and ``leader_goal_error_m`` when ``goal`` is given.  A metric whose
    channels were not recorded (``simulation.record``) is left out; NaN and inf in diverged runs are
    expected and handled (no numpy warnings).
    """
    t = ds.time.values
    late = (t >= 30.0) & (t <= 35.0)
    have_fe = "position" in ds and "formation_reference" in ds
    fe = formation_error_002(ds) if have_fe else None
    ts = settling_time(t, fe, eps) if have_fe else None
    mpd = min_pairwise_distance(ds.position.values) if "position" in ds else None
    have_sat = "rotor_command_raw" in ds
    sat = motor_saturation_fraction(ds, rpm_min, rpm_max) if have_sat else None
    sat3 = motor_saturation_fraction(ds, rpm_min, rpm_max, t_from=3.0) if have_sat else None
    out: dict[str, dict] = {}
    for r in range(ds.sizes["run"]):
        name = str(ds.preset.values[r])
        m: dict = {"status": int(ds.status.values[r])}
        if fe is not None:
            m.update({
                "final_formation_error_m": float(fe[-1, r]),
                "max_formation_error_m": float(np.nanmax(fe[:, r])),
                "mean_formation_error_30_35_m": float(np.nanmean(fe[late, r])) if late.any() else None,
                "formation_settle_time_s": float(ts[r]),          # inf: not settled within the run
            })
        if mpd is not None:
            m["min_pairwise_distance_m"] = float(mpd[r])
        if sat is not None:
            m["motor_saturation_fraction"] = float(sat[r])
            m["motor_saturation_fraction_after_3s"] = float(sat3[r])
        if "attitude_error_psi" in ds:
            m["max_attitude_error_psi"] = float(np.nanmax(ds.attitude_error_psi.values[:, r]))
        if goal is not None and "position" in ds:
            m["leader_goal_error_m"] = float(np.linalg.norm(ds.position.values[-1, r, 0] - goal))
        out[name] = m
    return out


def clearance_series(ds: xr.Dataset, cylinders: np.ndarray, inflation: float, height: float = 3.0):
    """Obstacle clearance over time: leader to the inflated cylinders, followers to the raw ones.

    Returns ``(leader (T, R), followers (T, R))`` in m (min over followers).
    """
    from ..planning.forest import clearance_to_cylinders
    p = ds.position.values
    lead = clearance_to_cylinders(p[:, :, 0], cylinders, inflate=inflation, height=height)
    fol = clearance_to_cylinders(p[:, :, 1:], cylinders, height=height).min(axis=-1)
    return lead, fol


@quiet_numpy
def obstacle_metrics(ds: xr.Dataset, cylinders: np.ndarray, inflation: float, height: float = 3.0) -> dict:
    """Per preset: ``min_leader_clearance_inflated_m`` and ``min_follower_clearance_m`` (empty without positions)."""
    if "position" not in ds:
        return {str(ds.preset.values[r]): {} for r in range(ds.sizes["run"])}
    lead, fol = clearance_series(ds, cylinders, inflation, height)
    return {str(ds.preset.values[r]): {"min_leader_clearance_inflated_m": float(np.nanmin(lead[:, r])),
                                        "min_follower_clearance_m": float(np.nanmin(fol[:, r]))}
            for r in range(ds.sizes["run"])}
