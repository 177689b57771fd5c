"""The one way to run a scenario: load -> build -> simulate -> analyse -> save -> present.

Every entry point (``quadswarm run``, ``quadswarm sweep``, the reproductions, user scripts) goes
through these functions::

    import quadswarm as qs
    s = qs.load("paper-000-feasibility", {"simulation.duration": 5})
    ds = qs.simulate(qs.build(s))             # xarray.Dataset, dims (time, run, agent, axis)
    summary = qs.analyse(ds, s)               # per-run metrics (+ comparison tables)
    qs.save("out/run", ds, summary)           # result.nc + metrics.json, atomically
    qs.present(ds, "out/run")                 # figures chosen by what the result holds

or ``qs.run(s, "out/run")`` for all of it.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from . import __version__

__all__ = ["load", "build", "simulate", "analyse", "save", "present", "run", "metric_options"]


def load(source: Any, overrides: dict[str, Any] | None = None):
    """A validated scenario from a built-in name, a YAML path or a mapping, with dotted-path overrides."""
    from .scenarios.loader import load_scenario, parse_scenario, with_overrides
    s = parse_scenario(source) if isinstance(source, dict) else (
        source if hasattr(source, "model_dump") else load_scenario(source))
    return with_overrides(s, overrides) if overrides else s


def build(s, *, select: np.ndarray | None = None):
    """The :class:`~quadswarm.scenarios.build.Batch` of a scenario (optionally a subset of its runs)."""
    from .scenarios.build import build_run_set
    return build_run_set(s, select=select)


def simulate(batch, *, progress: bool = False, kernel: str | None = None, strict: bool = False) -> xr.Dataset:
    """Simulate a batch (:func:`quadswarm.sim.runner.simulate`; ``strict``: a diverged run raises
    :class:`~quadswarm.errors.DivergenceError`)."""
    from .sim.runner import simulate as _simulate
    return _simulate(batch, progress=progress, kernel=kernel, strict=strict)


def metric_options(s) -> dict[str, Any]:
    """The keyword arguments of :func:`quadswarm.analysis.metrics.run_metrics` a scenario implies."""
    f = s.formation
    goal = getattr(s.leader, "goal", None)
    return {"pairs": [tuple(p) for p in f.adjacent_pairs], "d_star": f.adjacent_distance,
            "epsilons": tuple(s.metrics.epsilons), "velocity_epsilon": s.metrics.velocity_epsilon,
            "include_leader": s.leader.mode == "tracked", "arm_length": s.vehicle.arm_length,
            "vehicle_radius": s.metrics.vehicle_radius_m or "arm_length",
            "goal": np.asarray(goal, float) if goal is not None else None}


def _obstacles(ds: xr.Dataset, s):
    if "obstacles" not in ds.attrs:
        return None
    cyl = np.asarray(json.loads(ds.attrs["obstacles"]), float).reshape(-1, 3)
    if not len(cyl):
        return None
    height = s.obstacles.height if s.obstacles is not None else 3.0
    return cyl, float(ds.attrs.get("corridor_inflation_m", 0.0)), height


def analyse(ds: xr.Dataset, s, *, batch=None) -> dict[str, Any]:
    """The ``metrics.json`` summary of a result: ``{"scenario", "quadswarm_version", "runs": [...], ...}``.

    ``runs`` holds one dict per run (:func:`quadswarm.analysis.metrics.run_metrics`); a batch whose
    runs carry ``protocol``/``preset``/``range`` labels and adjacent pairs also gets ``table2``
    (the deterministic runs) and ``monte_carlo`` (statistics over the draws); a planned leader adds
    ``plan`` (duration, planning and compile time, convergence); runs of paper 002's certified
    composition add ``certificates`` (Theorems 1-2 per run; ``batch`` avoids rebuilding the runs).
    """
    from .analysis.metrics import run_metrics
    runs = run_metrics(ds, **metric_options(s), obstacles=_obstacles(ds, s))
    summary: dict[str, Any] = {"scenario": s.name, "quadswarm_version": __version__, "runs": runs}
    if "plan" in ds.attrs:
        summary["plan"] = json.loads(ds.attrs["plan"])
    if s.formation.adjacent_pairs and any(m.get("range") for m in runs):
        from .analysis.table2 import monte_carlo_stats, primary_key, table2_rows
        key = primary_key(s.metrics.epsilons)
        summary["table2"] = table2_rows(runs, key)
        summary["monte_carlo"] = monte_carlo_stats(runs, key)
    from .analysis.certificates import certifiable, certify
    from .errors import ConfigError
    if certifiable(s) or (batch is not None and any(certifiable(g.runs[0].scenario) for g in batch.groups)):
        try:
            cert = certify(s, batch)
            summary["certificates"] = {name: {"theorem1_ok": bool(c["theorem1"]["ok"]),
                                              "theorem2_ok": bool(c["theorem2"]["ok"]),
                                              "theorem2_failed": [f["condition"] for f in c["theorem2"]["failed"]]}
                                       for name, c in cert["runs"].items()}
        except ConfigError as e:  # e.g. a directed follower graph: the theorems do not apply
            summary["certificates"] = {"not_applicable": str(e)}
    return summary


def save(out: str | Path, ds: xr.Dataset, summary: dict[str, Any]) -> tuple[Path, Path]:
    """Write ``out/result.nc`` and ``out/metrics.json`` (each atomically)."""
    from .io.results import write_json, write_result
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    return write_result(ds, out / "result.nc"), write_json(summary, out / "metrics.json")


def present(ds: xr.Dataset, out: str | Path, *, prefix: str = "", summary: dict | None = None) -> list[Path]:
    """The figures that fit the result (:func:`quadswarm.viz.figure_sets.figures_for`) into ``out``."""
    from .viz.figure_sets import figures_for
    return figures_for(ds, Path(out), prefix=prefix, summary=summary)


def run(s, out: str | Path, *, progress: bool = False, figures: bool = True,
        strict: bool = False) -> tuple[xr.Dataset, dict[str, Any]]:
    """Simulate ``s`` and write ``out/result.nc``, ``out/metrics.json`` (and the figures).

    Metrics are computed before any file is written, so a failure leaves no file behind; with
    ``strict`` a diverged run raises :class:`~quadswarm.errors.DivergenceError` and nothing is written.
    """
    batch = build(s)
    ds = simulate(batch, progress=progress, strict=strict)
    summary = analyse(ds, s, batch=batch)
    save(out, ds, summary)
    if figures:
        present(ds, out, summary=summary)
    return ds, summary
