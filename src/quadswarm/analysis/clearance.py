"""Obstacle clearance of a run: the leader to the inflated cylinders, the followers to the raw ones."""

from __future__ import annotations

import numpy as np
import xarray as xr

__all__ = ["clearance_series", "obstacle_metrics"]


def clearance_series(ds: xr.Dataset, cylinders: np.ndarray, inflation: float, height: float = 3.0):
    """Obstacle clearance over time: ``(leader (T, R), followers (T, R))`` in m (min over followers).

    The leader's clearance is to the cylinders inflated by ``inflation`` (m, the corridor's radius),
    the followers' to the cylinders themselves; ``height`` (m) is the cylinders' height.
    """
    from ..planning.forest import clearance_to_cylinders
    p = ds.position.values
    lead = clearance_to_cylinders(p[:, :, 0], cylinders, inflate=inflation, height=height)
    fol = clearance_to_cylinders(p[:, :, 1:], cylinders, height=height).min(axis=-1)
    return lead, fol


def obstacle_metrics(ds: xr.Dataset, cylinders: np.ndarray, inflation: float, height: float = 3.0) -> list[dict]:
    """Per run: ``min_leader_clearance_inflated_m`` and ``min_follower_clearance_m`` (m)."""
    lead, fol = clearance_series(ds, cylinders, inflation, height)
    with np.errstate(invalid="ignore"):
        return [{"min_leader_clearance_inflated_m": float(np.nanmin(lead[:, r])),
                 "min_follower_clearance_m": float(np.nanmin(fol[:, r]))} for r in range(ds.sizes["run"])]
