"""Which figures a result gets: chosen by the channels it holds, not by the paper it came from.

* a result with Euler-angle attitudes and virtual states (a consensus layer on the Euler-angle
  vehicle): the formation figures of :mod:`quadswarm.viz.formation` (Fig. 3 panels for one run; the
  adjacent-distance panels, convergence summary and Monte-Carlo box plots for a batch over initial
  ranges);
* a result with rotation matrices (the rigid body): the flight figures of
  :mod:`quadswarm.viz.flight` (errors, formation error, distances, rotors, attitude error, paths,
  obstacle clearance when there is a map).
"""

from __future__ import annotations

from pathlib import Path

import xarray as xr

__all__ = ["figures_for"]


def _is_range_batch(ds: xr.Dataset) -> bool:
    return bool(ds.sizes.get("run", 1) > 1 and "range" in ds.coords and any(str(r) for r in ds.range.values))


def figures_for(ds: xr.Dataset, out: Path, *, prefix: str = "", summary: dict | None = None) -> list[Path]:
    """Write the figures that fit ``ds`` into ``out`` and return their paths."""
    out = Path(out)
    if "rotation" in ds:
        from .flight import save_flight_figures
        return save_flight_figures(ds, out, prefix=prefix)
    if "attitude" in ds:
        from .formation import save_formation_figures
        metrics = summary.get("runs") if summary else None
        if _is_range_batch(ds):
            return save_formation_figures(None, ds, out, metrics=metrics)
        return save_formation_figures(ds, None, out)
    return []
