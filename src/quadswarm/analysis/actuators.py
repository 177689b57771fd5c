"""Actuator metrics: how often the rotor commands leave their limits."""

from __future__ import annotations

import numpy as np
import xarray as xr

__all__ = ["motor_saturation_fraction"]


def motor_saturation_fraction(ds: xr.Dataset, rpm_min, rpm_max, t_from: float = 0.0) -> np.ndarray:
    """Fraction of rotor samples whose raw mixer command lies outside ``[rpm_min, rpm_max]``, per run ``(R,)``.

    Counted over the agents that have commands (a prescribed leader has none and is excluded) and
    the samples with ``t >= t_from`` (s).  ``rpm_min``, ``rpm_max``: scalars or ``(R,)`` arrays (rpm).
    """
    w = ds.rotor_command_raw.values  # (T, R, N+1, 4)
    t = ds.time.values
    w = w[t >= t_from]
    lo = np.broadcast_to(np.asarray(rpm_min, float), (w.shape[1],))
    hi = np.broadcast_to(np.asarray(rpm_max, float), (w.shape[1],))
    out = []
    for r in range(w.shape[1]):
        wr = w[:, r]
        agents = [i for i in range(wr.shape[1]) if np.any(wr[:, i] != 0.0)]
        x = wr[:, agents]
        x = x[np.isfinite(x)]
        out.append(float(np.mean((x < lo[r]) | (x > hi[r]))) if x.size else 0.0)
    return np.asarray(out)
