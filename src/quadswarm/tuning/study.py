"""``quadswarm tune``: an Optuna search over scenario fields, one batched simulation per trial.

Each trial sets the space's parameters as scenario ``patches`` and simulates the whole batch (every
Monte-Carlo draw and range of the scenario) in one call of the compiled kernel; its objectives and
constraints are statistics of the per-run metrics (:mod:`quadswarm.tuning.objectives`).

**Resuming.** The trials are stored in an Optuna journal (``OUT/study.journal``, an append-only log).
A run that is stopped, even by SIGKILL, continues from the stored trials when started again with the
same scenario and space: finished trials are kept and not re-run, and a trial that was interrupted
is evaluated again with the same parameters.  A directory holding another scenario's or space's
trials is refused.

**Determinism.** The sampler is created again before every trial, seeded with ``seed`` and the number
of finished trials, so the k-th trial depends only on the seed and the trials before it: the same
seed gives the same trials, interrupted or not (the simulations are bit-identical).
"""

from __future__ import annotations

import contextlib
import copy
import fcntl
import hashlib
import json
import math
import os
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .. import __version__
from ..errors import ConfigError
from .objectives import constraint_values, objective_values
from .space import Parameter, Space

__all__ = ["prepare", "check_space", "patches_of", "baseline_patches", "tuned", "evaluate", "halved_step_runs",
           "run_tuning", "TuneResult", "STUDY_NAME"]

STUDY_NAME = "quadswarm-tune"
JOURNAL = "study.journal"


def _optuna():
    try:
        import optuna
    except ImportError:
        raise ConfigError("tune", "optuna is not installed: pip install 'quadswarm[tune]'") from None
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    return optuna


def prepare(s, space: Space, allow_large: bool = False):
    """The scenario a search evaluates: ``s`` with the space's ``set``, ``only`` and ``draws``, checked
    against the size limits (:mod:`quadswarm.limits`) unless ``allow_large``."""
    from .. import limits
    from ..scenarios.batching import restrict, with_draws
    from ..scenarios.loader import with_overrides
    if space.set:
        s = with_overrides(s, dict(space.set), allow_large=True)   # only/draws below may make it small
    if space.only:
        s = restrict(s, **space.only)
    if space.draws is not None:
        s = with_draws(s, space.draws)
    limits.check(s, allow_large=allow_large)
    return s


def patches_of(space: Space, params: dict[str, Any]) -> list[dict[str, Any]]:
    """The scenario patches of a setting (parameter label -> sampled value), one per distinct ``where``."""
    by_where: dict[str, dict[str, Any]] = {}
    wheres: dict[str, dict] = {}
    for p in space.parameters:
        key = json.dumps(p.where, sort_keys=True)
        wheres[key] = p.where
        by_where.setdefault(key, {}).update(p.overlay(params[p.label]))
    return [({"where": copy.deepcopy(wheres[k])} if wheres[k] else {}) | {"set": v} for k, v in by_where.items()]


def baseline_patches(v) -> list[dict]:
    """A baseline's patches: a list as given, or one every-run patch of a mapping (``{}``: none)."""
    if isinstance(v, list):
        return v
    return [{"set": dict(v)}] if v else []


def tuned(s, patches: list[dict[str, Any]], allow_large: bool = False):
    """``s`` with ``patches`` appended to its own (validated: a setting no run accepts, or one beyond the size
    limits unless ``allow_large``, is a ConfigError)."""
    from ..scenarios.loader import with_overrides
    own = [p.model_dump(mode="json") for p in (s.patches or [])]
    return with_overrides(s, {"patches": own + patches}, allow_large=allow_large)


def halved_step_runs(s) -> list:
    """The runs of ``s`` with every run's integration step halved, the rest unchanged (a digital controller
    that ran at every step keeps its rate): the step check of a re-simulation."""
    from ..scenarios.build import RunSpec, expand_batch
    from ..scenarios.loader import parse_scenario
    out = []
    for spec in expand_batch(s, lambda d, src: parse_scenario(d, source=src, allow_large=True)):
        sim = spec.scenario.simulation
        upd: dict[str, Any] = {"dt": sim.dt / 2.0}
        if sim.control_rate_hz is None and sim.controller == "sampled":
            upd["control_rate_hz"] = 1.0 / sim.dt
        r = spec.scenario.model_copy(update={"simulation": sim.model_copy(update=upd)})
        out.append(RunSpec(r, spec.labels, spec.draw, spec.seed))
    return out


def evaluate(s, space: Space, runs: list | None = None) -> dict[str, Any]:
    """Simulate the batch of ``s`` (already tuned; or its ``runs``, e.g. :func:`halved_step_runs`) and
    measure the space's objectives, constraints and reported statistics."""
    from ..analysis.certificates import CERTIFICATE_METRICS, certificate_metrics
    from ..analysis.metrics import run_metrics
    from ..pipeline import metric_options
    from ..scenarios import build_run_set
    from ..sim.runner import simulate
    t0 = time.perf_counter()
    batch = build_run_set(s, runs=runs)
    ds = simulate(batch)
    rows = run_metrics(ds, **metric_options(s))
    seconds = time.perf_counter() - t0
    named = {m.metric for m in [*space.objectives, *space.constraints, *space.report]}
    if named & set(CERTIFICATE_METRICS):
        # paper 002's Theorems 1-2 for the run's gains (not timed: analysis, not simulation)
        for m, c in zip(rows, certificate_metrics(batch), strict=True):
            if c is not None:
                m.update(c)
    duration = float(s.simulation.duration)
    values = objective_values(rows, space.objectives, duration)
    reported = objective_values(rows, space.report, duration)
    cons = constraint_values(rows, space.constraints, duration)
    diverged = sum(int(m.get("status", 0)) != 0 for m in rows)
    return {"values": values, "constraints": cons, "report": reported, "feasible": all(c <= 0 for c in cons),
            "runs": len(rows),
            "diverged": diverged, "seconds": seconds, "runs_per_s": len(rows) / seconds if seconds > 0 else None}


def fingerprint(s, space: Space) -> str:
    """Hash of the evaluated scenario, the space and the package version: the space without its trial count,
    description and re-simulation settings (draws, overrides, baselines), which do not change a trial."""
    sp = space.model_dump(mode="json")
    for k in ("trials", "verify_draws", "verify_set", "baselines", "description"):
        sp.pop(k, None)
    text = json.dumps({"scenario": s.model_dump(mode="json"), "space": sp}, sort_keys=True) + __version__
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def _distribution(optuna, p: Parameter):
    d = optuna.distributions
    if p.choices is not None:
        return d.CategoricalDistribution(p.choice_labels())
    if p.integer:
        return d.IntDistribution(int(p.low), int(p.high), log=p.log, step=int(p.step or 1))
    return d.FloatDistribution(float(p.low), float(p.high), log=p.log, step=p.step)


def _sampler(optuna, space: Space, seed: int):
    """The space's sampler; constraints reach it through ``Trial.set_constraint`` (Optuna >= 5)."""
    cfg = space.sampler
    if cfg.name == "tpe":
        return optuna.samplers.TPESampler(seed=seed, n_startup_trials=cfg.startup_trials)
    if cfg.name == "cmaes":
        try:
            import cmaes  # noqa: F401 - Optuna's CMA-ES sampler imports it on first use
        except ImportError:
            raise ConfigError("sampler.name", "cmaes needs the cmaes package: pip install 'quadswarm[tune]'") from None
        return optuna.samplers.CmaEsSampler(seed=seed, n_startup_trials=cfg.startup_trials)
    if cfg.name == "nsga2":
        return optuna.samplers.NSGAIISampler(seed=seed)
    return optuna.samplers.RandomSampler(seed=seed)


def _trial_seed(seed: int, k: int) -> int:
    return int.from_bytes(hashlib.sha256(f"{seed}:{k}".encode()).digest()[:4], "little")


@contextlib.contextmanager
def _exclusive(out: Path) -> Iterator[None]:
    """One tuning process per directory (an OS lock: released when the process dies, even by SIGKILL)."""
    fd = os.open(out / ".tune.lock", os.O_CREAT | os.O_RDWR, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise ConfigError("--out", f"{out} is used by another running `quadswarm tune`") from None
        # a process killed while appending leaves Optuna's lock file and maybe half a line: mend both
        lock = out / (JOURNAL + ".lock")
        if lock.exists() or lock.is_symlink():
            lock.unlink()
        j = out / JOURNAL
        if j.exists():
            data = j.read_bytes()
            if data and not data.endswith(b"\n"):
                with open(j, "r+b") as f:
                    f.truncate(data.rfind(b"\n") + 1)
        yield
    finally:
        os.close(fd)


def _finished(optuna, study) -> list:
    """Completed trials and settings the scenario rejected, in order; not the interrupted ones."""
    TS = optuna.trial.TrialState
    return [t for t in study.get_trials(deepcopy=False) if "interrupted" not in t.user_attrs and
            (t.state == TS.COMPLETE or (t.state == TS.FAIL and "error" in t.user_attrs))]


def check_space(base, space: Space, allow_large: bool = False) -> None:
    """The space's labels, selections, baselines and re-simulation overrides against the runs of ``base``,
    before anything is simulated (the metric names are checked by the first trial)."""
    from ..scenarios.build import expand_batch, labels_summary
    from ..scenarios.loader import parse_scenario, with_overrides
    from .objectives import select
    labels = [dict(r.labels) for r in expand_batch(base, lambda d, src: parse_scenario(d, source=src,
                                                                                         allow_large=True))]
    have = labels_summary(labels)
    for kind, items in (("parameters", space.parameters), ("objectives", space.objectives),
                        ("constraints", space.constraints), ("report", space.report)):
        for i, it in enumerate(items):
            for what, w in (("where", it.where), ("less_than", getattr(it, "less_than", None))):
                if w and not select(labels, w):
                    raise ConfigError(f"space: {kind}[{i}].{what}", f"matches no run (the runs' labels: {have})")
            over = getattr(it, "over", None)
            if over is not None and over not in labels[0]:
                raise ConfigError(f"space: {kind}[{i}].over", f"{over!r} is not a label of the runs ({have})")
    for lab, v in space.baselines.items():
        try:
            tuned(base, baseline_patches(v), allow_large)
        except ConfigError as e:
            raise ConfigError(f"space: baselines.{lab}: {e.field}", e.message) from None
    if space.verify_set:
        try:
            with_overrides(base, dict(space.verify_set), allow_large=allow_large)
        except ConfigError as e:
            raise ConfigError(f"space: verify_set: {e.field}", e.message) from None


@dataclass
class TuneResult:
    """What :func:`run_tuning` did: the finished trials (Optuna's FrozenTrials, in order) and counts."""

    trials: list
    computed: int
    resumed: int
    interrupted: int
    directions: list[str]
    fingerprint: str
    scenario: Any = field(repr=False, default=None)
    allow_large: bool = False


def run_tuning(s, space: Space, out: str | Path, *, trials: int | None = None,
               on_trial: Callable[[int, int, dict], None] | None = None, allow_large: bool = False) -> TuneResult:
    """Run (or resume) a search of ``space`` over scenario ``s`` until ``trials`` trials are finished.

    Parameters
    ----------
    s
        A validated scenario (its batch: the Monte-Carlo draws and ranges one trial simulates).
    space
        The search (:class:`~quadswarm.tuning.space.Space`); its ``set``/``only``/``draws`` apply first.
    out
        Directory of the study journal (created).
    trials
        Finished trials wanted (default ``space.trials``); a resumed run computes only the missing ones.
    on_trial
        Called as ``on_trial(k, n, record)`` after trial ``k`` (0-based) of ``n`` is computed.
    allow_large
        Run scenarios beyond the size limits (:mod:`quadswarm.limits`); otherwise the searched scenario
        beyond them is an error and a trial's setting beyond them a rejected trial.
    """
    optuna = _optuna()
    n_wanted = int(trials if trials is not None else space.trials)
    if n_wanted < 1:
        raise ConfigError("--trials", f"must be >= 1, got {n_wanted}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    base = prepare(s, space, allow_large)
    check_space(base, space, allow_large)
    fp = fingerprint(base, space)
    dists = {p.label: _distribution(optuna, p) for p in space.parameters}
    directions = [o.direction for o in space.objectives]
    TS = optuna.trial.TrialState
    computed = interrupted = 0
    with _exclusive(out):
        from optuna.storages import JournalStorage
        from optuna.storages.journal import JournalFileBackend
        storage = JournalStorage(JournalFileBackend(str(out / JOURNAL)))
        study = optuna.create_study(study_name=STUDY_NAME, storage=storage, directions=directions,
                                    load_if_exists=True)
        have = study.user_attrs.get("fingerprint")
        if have is None and not study.get_trials(deepcopy=False):
            study.set_user_attr("fingerprint", fp)
            study.set_user_attr("quadswarm_version", __version__)
        elif have != fp:
            raise ConfigError("--out", f"{out} holds the trials of another scenario or space (fingerprint {have}, "
                              f"this search {fp}): choose another directory")
        # trials a killed process left running: failed, and their parameters evaluated again next
        for t in study.get_trials(deepcopy=False, states=(TS.RUNNING,)):
            storage.set_trial_user_attr(t._trial_id, "interrupted", True)
            storage.set_trial_state_values(t._trial_id, TS.FAIL)
            study.enqueue_trial(dict(t.params), user_attrs={"resumed_from": t.number})
            interrupted += 1
        resumed = len(_finished(optuna, study))
        while True:
            done = _finished(optuna, study)
            k = len(done)
            if k >= n_wanted:
                break
            study = optuna.load_study(study_name=STUDY_NAME, storage=storage,
                                      sampler=_sampler(optuna, space, _trial_seed(space.sampler.seed, k)))
            trial = study.ask(dists)
            params = {p.label: trial.params[p.label] for p in space.parameters}
            try:
                s_trial = tuned(base, patches_of(space, params), allow_large)
            except ConfigError as e:      # a setting the scenario rejects (e.g. a gain out of its range)
                trial.set_user_attr("error", f"{e.field}: {e.message}")
                study.tell(trial, state=TS.FAIL)
                rec = {"error": f"{e.field}: {e.message}"}
            else:
                try:
                    rec = evaluate(s_trial, space)
                except ConfigError:       # a mistake in the space (a metric no run has ...): not a finished trial
                    storage.set_trial_user_attr(trial._trial_id, "interrupted", True)
                    study.tell(trial, state=TS.FAIL)
                    raise
                # (an interruption leaves the trial running: the next start evaluates its parameters again)
                for key in ("constraints", "report", "feasible", "runs", "diverged", "seconds", "runs_per_s"):
                    trial.set_user_attr(key, rec[key])
                for i, c in enumerate(rec["constraints"]):
                    trial.set_constraint(f"c{i:03d}", c)
                vals = rec["values"]
                if all(math.isfinite(v) for v in vals):
                    study.tell(trial, vals)
                else:
                    rec["error"] = "an objective is not finite (every selected run diverged?)"
                    trial.set_user_attr("error", rec["error"])
                    trial.set_user_attr("values", [float(v) for v in vals])
                    study.tell(trial, state=TS.FAIL)
            computed += 1
            if on_trial is not None:
                on_trial(k, n_wanted, {"params": params, **rec})
        final = _finished(optuna, study)
    return TuneResult(trials=final, computed=computed, resumed=resumed, interrupted=interrupted,
                      directions=directions, fingerprint=fp, scenario=base, allow_large=allow_large)
