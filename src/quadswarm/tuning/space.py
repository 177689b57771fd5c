"""The search space file of ``quadswarm tune``: parameters, objectives, constraints, sampler.

A space file is YAML (read with the scenario loader's checks: UTF-8, nesting depth, no inf/NaN)::

    only: {preset: [repro], protocol: [fixed-time, finite-time]}   # keep these batch values
    draws: 4                              # Monte-Carlo draws per block that has draws
    set: {simulation.duration: 10}        # plain overrides of the scenario
    parameters:
      - field: coordination.alpha1        # a dotted scenario path
        low: 0.1                          # a float in [low, high] (log: true: log-uniform)
        high: 5.0
        where: {protocol: fixed-time}     # only these runs (labels); default every run
      - fields: [coordination.p, coordination.q]   # one choice sets several fields
        choices: [[2, 3], [4, 5], [4, 7]]
        where: {protocol: fixed-time}
    objectives:
      - {metric: convergence_time_s@0.05, stat: spread, over: range, where: {protocol: fixed-time}}
    constraints:
      - {metric: diverged, stat: count, max: 0}
      - {metric: convergence_time_s@0.05, stat: median, over: range,
         where: {protocol: fixed-time}, less_than: {protocol: finite-time}}
    sampler: {name: tpe, seed: 0}

A trial's setting is applied as scenario ``patches`` (:class:`quadswarm.scenarios.schema.Patch`),
after each run's batch values, so it reaches the runs ``where`` names even when a batch axis sets the
whole section (the protocol axis of paper 000's comparison does).
"""

from __future__ import annotations

import json
import math
from typing import Annotated, Any, Literal

from pydantic import Field, ValidationError, model_validator

from ..config import FiniteFloat, Strict
from ..errors import ConfigError

__all__ = ["Parameter", "Measure", "Objective", "Constraint", "SamplerConfig", "Space", "parse_space", "load_space",
           "STATS", "parse_objective"]

#: statistics of a metric over the selected runs (``q90`` etc. are quantiles)
STATS = ("mean", "median", "max", "min", "count", "fraction", "spread")
Where = dict[str, str | list[str]]


class Parameter(Strict):
    """One searched quantity: a float or integer range, or a choice among values.

    ``field`` names one dotted scenario path; ``fields`` names several that one choice sets together
    (each choice is then a list with one value per field, e.g. the exponents ``p, q`` of paper 000's
    protocol (8), p even and q odd with ``p < q``).  ``name`` labels the parameter in the trials
    table (default: the field, or the fields joined by ``/``).
    """

    name: str | None = None
    field: str | None = None
    fields: list[str] | None = None
    low: FiniteFloat | None = None
    high: FiniteFloat | None = None
    log: bool = False
    integer: bool = False
    step: Annotated[float, Field(gt=0)] | None = None
    choices: list[Any] | None = None
    where: Where = {}

    @model_validator(mode="after")
    def _kind(self) -> Parameter:
        if (self.field is None) == (self.fields is None):
            raise ValueError("give exactly one of field (one path) or fields (several paths set by one choice)")
        ranged = self.low is not None or self.high is not None
        if ranged == (self.choices is not None):
            raise ValueError("give either low and high (a range) or choices")
        if ranged:
            if self.low is None or self.high is None:
                raise ValueError("a range needs both low and high")
            if not self.low < self.high:
                raise ValueError(f"low must be < high, got low={self.low}, high={self.high}")
            if self.log and self.low <= 0:
                raise ValueError(f"log: true needs low > 0, got {self.low}")
            if self.fields is not None:
                raise ValueError("fields (several paths) need choices, one list of values per choice")
            if self.integer and (self.low != int(self.low) or self.high != int(self.high)):
                raise ValueError("integer: true needs integer low and high")
            if self.step is not None and self.log:
                raise ValueError("step: a grid cannot be log-uniform (give step or log: true, not both)")
            if self.step is not None and self.integer and self.step != int(self.step):
                raise ValueError(f"step: must be an integer with integer: true, got {self.step}")
        elif self.log or self.integer or self.step is not None:
            raise ValueError("log, integer and step are for a range (low, high), not for choices")
        else:
            if not self.choices:
                raise ValueError("choices: needs at least one value")
            if self.fields is not None:
                for c in self.choices:
                    if not isinstance(c, list) or len(c) != len(self.fields):
                        raise ValueError(f"choices: each must be a list of {len(self.fields)} values "
                                         f"(one per field), got {c!r}")
            if len({json.dumps(c, sort_keys=True) for c in self.choices}) != len(self.choices):
                raise ValueError("choices: must be distinct")
        return self

    @property
    def label(self) -> str:
        return self.name or (self.field if self.field is not None else "/".join(self.fields or []))

    def overlay(self, value: Any) -> dict[str, Any]:
        """The dotted-path values a sampled ``value`` sets (a choice label is mapped back to its values)."""
        if self.fields is not None:
            return dict(zip(self.fields, self.choices[self.choice_labels().index(value)], strict=True))
        if self.choices is not None:
            return {self.field: self.choices[self.choice_labels().index(value)]}
        return {self.field: value}

    def choice_labels(self) -> list[str]:
        """Optuna's categorical values: the choices as short JSON strings (lists are not allowed there)."""
        return [json.dumps(c, separators=(",", ":")) for c in self.choices or []]


class _Measure(Strict):
    """A statistic of one per-run metric over the runs ``where`` selects.

    ``stat``: ``mean``, ``median``, ``max`` (the worst case of a time), ``min``, ``qNN`` (the NN-th
    percentile, e.g. ``q90``), ``count`` / ``fraction`` (of runs whose metric is true or non-zero; a run
    whose metric is NaN is left out), ``spread`` (with ``over``: ``max_g v_g / min_g v_g - 1`` of the
    per-group ``group_stat``, e.g. the spread of the settling time across the initial ranges).  Any other
    ``stat`` with ``over`` is computed per group and the worst group counts: the largest for an objective
    to minimise, a ``max`` bound or a reported measure, the smallest for an objective to maximise or a
    ``min`` bound.  ``metric: diverged`` is 1 for a run whose status is not ok.  A time that never
    settled (``inf``) or a run that diverged counts as ``censor`` (default: twice the scenario's duration
    for a metric in seconds); a diverged run's other metrics are NaN (its certificates are kept: they are
    analysis of the gains, not of the flight).
    """

    name: str | None = None
    metric: Annotated[str, Field(min_length=1)]
    stat: str = "mean"
    over: str | None = None
    group_stat: str = "median"
    where: Where = {}
    censor: FiniteFloat | None = None

    @model_validator(mode="after")
    def _stat(self) -> _Measure:
        for what, s in (("stat", self.stat), ("group_stat", self.group_stat)):
            if s not in STATS and not _is_quantile(s):
                raise ValueError(f"{what}: must be one of {', '.join(STATS)} or qNN (a percentile), got {s!r}")
        if self.group_stat == "spread":
            raise ValueError("group_stat: cannot be spread")
        if self.stat == "spread" and self.over is None:
            raise ValueError("stat: spread needs over (the run label whose groups are compared, e.g. range)")
        return self

    @property
    def label(self) -> str:
        if self.name:
            return self.name
        w = ",".join(f"{k}={v if isinstance(v, str) else '|'.join(map(str, v))}" for k, v in self.where.items())
        s = f"{self.stat}({self.metric}" + (f" over {self.over}" if self.over else "") + ")"
        return s + (f"[{w}]" if w else "")


def _is_quantile(s: str) -> bool:
    return len(s) > 1 and s[0] == "q" and s[1:].replace(".", "", 1).isdigit() and 0 <= float(s[1:]) <= 100


class Measure(_Measure):
    """A statistic reported beside the objectives (``report:`` in the space file)."""


class Objective(_Measure):
    direction: Literal["minimize", "maximize"] = "minimize"


class Constraint(_Measure):
    """A measure kept below ``max``, above ``min``, or (with ``less_than``: labels of a second set of runs)
    below the same measure of the other runs in every ``over`` group (by at least ``margin``)."""

    max: FiniteFloat | None = None
    min: FiniteFloat | None = None
    less_than: Where | None = None
    margin: FiniteFloat = 0.0

    @model_validator(mode="after")
    def _bound(self) -> Constraint:
        if sum(x is not None for x in (self.max, self.min, self.less_than)) != 1:
            raise ValueError("give exactly one of max, min or less_than")
        if self.less_than is not None and self.stat == "spread":
            raise ValueError("less_than compares a statistic per group: use stat mean/median/max/min/qNN")
        return self

    @property
    def label(self) -> str:
        base = super().label
        if self.max is not None:
            return f"{base} <= {self.max:g}"
        if self.min is not None:
            return f"{base} >= {self.min:g}"
        other = ",".join(f"{k}={v}" for k, v in (self.less_than or {}).items())
        return f"{base} < same[{other}]" + (f" - {self.margin:g}" if self.margin else "")


class SamplerConfig(Strict):
    """Optuna sampler: ``tpe`` (default; constraints and several objectives), ``cmaes`` (one objective, no
    constraints), ``nsga2`` (several objectives), ``random``; ``startup_trials``: random trials before
    TPE's or CMA-ES's model is used (NSGA-II starts from its random first generation)."""

    name: Literal["tpe", "cmaes", "nsga2", "random"] = "tpe"
    seed: Annotated[int, Field(ge=0, lt=2**31)] = 0
    startup_trials: Annotated[int, Field(ge=0, le=100000)] = 10


class Space(Strict):
    """A search space file (module docstring)."""

    description: str = ""
    only: dict[str, list[str]] = {}
    draws: Annotated[int, Field(ge=0, le=1000000)] | None = None
    set: dict[str, Any] = {}
    parameters: Annotated[list[Parameter], Field(min_length=1, max_length=1000)]
    objectives: Annotated[list[Objective], Field(min_length=1, max_length=10)]
    constraints: list[Constraint] = []
    #: further statistics measured for every trial and re-simulation (tables only; not optimised)
    report: Annotated[list[Measure], Field(max_length=50)] = []
    sampler: SamplerConfig = SamplerConfig()
    trials: Annotated[int, Field(ge=1, le=1000000)] = 50
    #: re-simulation of the best setting: Monte-Carlo draws per block (more than the search's)
    verify_draws: Annotated[int, Field(ge=0, le=1000000)] | None = None
    #: overrides of the re-simulation only (e.g. a batch of more starts than the search used)
    verify_set: dict[str, Any] = {}
    #: settings re-simulated beside the best one: label -> patches (a list) or one every-run overlay;
    #: ``{}`` is the scenario as given
    baselines: dict[str, list[dict[str, Any]] | dict[str, Any]] = {}

    @model_validator(mode="after")
    def _consistent(self) -> Space:
        labels = [p.label for p in self.parameters]
        if len(set(labels)) != len(labels):
            raise ValueError(f"parameters: names must be unique, got {labels}")
        if self.sampler.name == "cmaes" and (len(self.objectives) > 1 or self.constraints):
            raise ValueError("sampler: cmaes takes one objective and no constraints (use tpe or nsga2)")
        if self.sampler.name == "nsga2" and len(self.objectives) < 2:
            raise ValueError("sampler: nsga2 is for several objectives (use tpe or cmaes for one)")
        return self


def parse_space(data: Any, source: str = "space") -> Space:
    """Validate a mapping (parsed YAML) into a :class:`Space`; errors name the field (exit code 2)."""
    from ..scenarios.loader import _from_validation_error
    if not isinstance(data, dict):
        raise ConfigError("space", f"{source} must contain a YAML mapping at the top level")
    try:
        return Space.model_validate(data)
    except ValidationError as e:
        err = _from_validation_error(e)
        raise ConfigError(f"space: {err.field}", err.message) from None
    except RecursionError:
        raise ConfigError("space", f"{source} is nested too deeply") from None


def load_space(path_or_name: str, changes: dict[str, Any] | None = None) -> Space:
    """Read a space file, or a built-in study's space (``quadswarm.tuning.studies``) by name.

    ``changes`` replace top-level keys before validation (the command line's ``--objective``,
    ``--trials``, ``--sampler``, ``--seed``)."""
    from pathlib import Path

    from ..scenarios.loader import _read_text, load_yaml
    from .studies import BUILTIN_SPACES, builtin_space_path
    p = Path(path_or_name)
    if not p.is_file():
        if path_or_name in BUILTIN_SPACES:
            p = builtin_space_path(path_or_name)
        else:
            raise ConfigError("--space", f"file not found: {path_or_name} (built-in spaces: "
                              f"{', '.join(BUILTIN_SPACES)})")
    data = load_yaml(_read_text(p), source=str(p))
    if changes and isinstance(data, dict):
        data = dict(data)
        for k, v in changes.items():
            if k == "sampler":
                data["sampler"] = {**(data.get("sampler") or {}), **v}
            else:
                data[k] = v
    return parse_space(data, source=str(p))


def parse_objective(text: str) -> dict[str, Any]:
    """An objective from the command line: ``[maximize:]STAT:METRIC[:over=LABEL][:group=STAT][:censor=X]
    [:LABEL=VALUE[|VALUE]]``, e.g. ``spread:convergence_time_s@0.05:over=range:protocol=fixed-time``."""
    parts = [x.strip() for x in text.split(":")]
    out: dict[str, Any] = {}
    if parts and parts[0] in ("minimize", "maximize"):
        out["direction"] = parts.pop(0)
    if len(parts) < 2 or not parts[0] or not parts[1]:
        raise ConfigError("--objective", f"expected [maximize:]STAT:METRIC[:over=LABEL][:LABEL=VALUE], got {text!r}")
    out["stat"], out["metric"] = parts[0], parts[1]
    where: dict[str, Any] = {}
    for tok in parts[2:]:
        if "=" not in tok:
            raise ConfigError("--objective", f"{tok!r} in {text!r}: expected KEY=VALUE")
        k, v = (x.strip() for x in tok.split("=", 1))
        if k == "over":
            out["over"] = v
        elif k == "group":
            out["group_stat"] = v
        elif k == "censor":
            try:
                out["censor"] = float(v)
            except ValueError:
                raise ConfigError("--objective", f"censor must be a number, got {v!r}") from None
        else:
            vals = v.split("|")
            where[k] = vals if len(vals) > 1 else vals[0]
    if where:
        out["where"] = where
    return out


def finite_or(v: Any, censor: float) -> float:
    """``v`` as a float, or ``censor`` when it is missing, NaN or infinite."""
    try:
        x = float(v)
    except (TypeError, ValueError):
        return censor
    return x if math.isfinite(x) else censor
