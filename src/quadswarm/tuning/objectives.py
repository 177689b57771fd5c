"""Objectives and constraints of a tuning trial from the per-run metrics of its batch.

A trial simulates one batch; :func:`quadswarm.analysis.metrics.run_metrics` gives one dict per run
(its labels, ``status`` and metrics).  A measure (:class:`~quadswarm.tuning.space.Objective`,
:class:`~quadswarm.tuning.space.Constraint`) selects the runs whose labels match its ``where`` and
reduces one metric over them with its ``stat``.  Constraint values follow Optuna's convention:
``<= 0`` is feasible.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..scenarios.build import labels_match
from .space import Constraint, _Measure, finite_or

__all__ = ["select", "metric_values", "reduce", "measure", "objective_values", "constraint_values",
           "default_censor"]


def select(rows: Sequence[dict], where: dict[str, Any]) -> list[dict]:
    """The rows whose labels match ``where`` (label -> value or list of values), as a patch's ``where``
    selects runs (:func:`quadswarm.scenarios.build.labels_match`)."""
    return [m for m in rows if labels_match(where, m)]


def default_censor(metric: str, duration_s: float) -> float | None:
    """The value a time that never settled counts as: twice the horizon for a metric in seconds."""
    return 2.0 * duration_s if ("_s@" in metric or metric.endswith("_s")) else None


def metric_values(rows: Sequence[dict], metric: str, censor: float | None) -> np.ndarray:
    """One float per row; ``diverged`` is 1.0 for a run whose status is not ok (0)."""
    if metric == "diverged":
        return np.array([0.0 if int(m.get("status", 0)) == 0 else 1.0 for m in rows])
    if rows and not any(metric in m for m in rows):
        have = sorted({k for m in rows for k, v in m.items() if isinstance(v, int | float) and not isinstance(v, bool)}
                      | {k for m in rows for k, v in m.items() if isinstance(v, bool)} | {"diverged"})
        raise ConfigError("space: metric", f"{metric!r} is not a metric of these runs; they have: {', '.join(have)}")
    from ..analysis.certificates import CERTIFICATE_METRICS
    nan = float("nan")
    vals = []
    for m in rows:
        v = m.get(metric)
        if isinstance(v, bool):
            v = float(v)
        if int(m.get("status", 0)) != 0 and metric not in CERTIFICATE_METRICS:
            v = nan                      # a diverged run's metrics are not its behaviour (its gains' certificates are)
        vals.append(finite_or(v, censor) if censor is not None else (float(v) if v is not None else nan))
    return np.asarray(vals, float)


def reduce(values: np.ndarray, stat: str) -> float:
    """``stat`` of ``values`` (:data:`quadswarm.tuning.space.STATS` or ``qNN``); NaN when empty."""
    v = np.asarray(values, float)
    if v.size == 0:
        return float("nan")
    if stat in ("count", "fraction"):
        known = v[~np.isnan(v)]          # NaN (not measured) is neither true nor false
        if stat == "count":
            return float(np.count_nonzero(known))
        return float(np.count_nonzero(known)) / known.size if known.size else float("nan")
    if stat == "mean":
        return float(np.mean(v))
    if stat == "median":
        return float(np.median(v))
    if stat == "max":
        return float(np.max(v))
    if stat == "min":
        return float(np.min(v))
    if stat.startswith("q"):
        return float(np.quantile(v, float(stat[1:]) / 100.0))
    raise ValueError(f"unknown statistic {stat!r}")


def _groups(rows: Sequence[dict], over: str) -> dict[str, list[dict]]:
    g: dict[str, list[dict]] = {}
    for m in rows:
        if over not in m:
            raise ConfigError("space: over", f"{over!r} is not a label of these runs; they have: "
                              f"{', '.join(sorted(k for k, v in m.items() if isinstance(v, str)))}")
        g.setdefault(str(m[over]), []).append(m)
    return g


def _per_group(rows: Sequence[dict], meas: _Measure, where: dict, censor: float | None,
               stat: str) -> dict[str, float]:
    sel = select(rows, where)
    if not sel:
        raise ConfigError("space: where", f"{meas.label}: no run matches {where}")
    return {k: reduce(metric_values(v, meas.metric, censor), stat) for k, v in _groups(sel, str(meas.over)).items()}


def _censor(meas: _Measure, duration_s: float) -> float | None:
    return meas.censor if meas.censor is not None else default_censor(meas.metric, duration_s)


def measure(rows: Sequence[dict], meas: _Measure, duration_s: float, worst: str = "max") -> float:
    """The value of an objective's or a constraint's statistic (before its bound) over ``rows``; with
    ``over`` (not ``spread``), the ``worst`` (``"max"`` or ``"min"``) of the per-group statistics."""
    censor = _censor(meas, duration_s)
    sel = select(rows, meas.where)
    if not sel:
        raise ConfigError("space: where", f"{meas.label}: no run matches {meas.where}")
    if meas.stat == "spread":
        g = np.array(list(_per_group(rows, meas, meas.where, censor, meas.group_stat).values()))
        if np.any(np.isnan(g)):
            return float("nan")
        if np.max(g) == np.min(g):
            return 0.0
        return float(np.max(g) / np.min(g) - 1.0) if np.min(g) > 0 else float("inf")
    if meas.over is not None:
        g = list(_per_group(rows, meas, meas.where, censor, meas.stat).values())
        return float(np.max(g) if worst == "max" else np.min(g))
    return reduce(metric_values(sel, meas.metric, censor), meas.stat)


def objective_values(rows: Sequence[dict], objectives: Sequence[_Measure], duration_s: float) -> list[float]:
    """One value per objective (to minimise or maximise as each says), or per reported measure."""
    return [measure(rows, o, duration_s, "min" if getattr(o, "direction", "minimize") == "maximize" else "max")
            for o in objectives]


def constraint_values(rows: Sequence[dict], constraints: Sequence[Constraint], duration_s: float) -> list[float]:
    """One value per constraint, ``<= 0`` where it holds (Optuna's convention); ``inf`` where it cannot be
    measured (e.g. the motor saturation of runs that all diverged)."""
    out = []
    for c in constraints:
        if c.less_than is not None:
            censor = _censor(c, duration_s)
            if c.over is None:
                sa, sb = select(rows, c.where), select(rows, c.less_than)
                for w, sel in ((c.where, sa), (c.less_than, sb)):
                    if not sel:
                        raise ConfigError("space: where", f"{c.label}: no run matches {w}")
                a = reduce(metric_values(sa, c.metric, censor), c.stat)
                b = reduce(metric_values(sb, c.metric, censor), c.stat)
                out.append(float(a - b + c.margin))
                continue
            ga = _per_group(rows, c, c.where, censor, c.stat)
            gb = _per_group(rows, c, c.less_than, censor, c.stat)
            common = sorted(set(ga) & set(gb))
            if not common:
                raise ConfigError("space: constraints", f"{c.label}: the two sets of runs share no {c.over} group")
            out.append(float(max(ga[k] - gb[k] + c.margin for k in common)))
            continue
        v = measure(rows, c, duration_s, "max" if c.max is not None else "min")
        out.append(float(v - c.max) if c.max is not None else float(c.min - v))
    # a value that cannot be measured (a metric of diverged runs only) is a violated constraint
    return [math.inf if math.isnan(v) else v for v in out]
