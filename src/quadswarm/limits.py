"""Size limits of a run set: memory and work, checked before anything is allocated.

A scenario is a few lines of YAML, but ``topology.followers: 1e9`` or ``simulation.dt: 1e-12``
asks for more memory or time than any machine has.  :func:`estimate` computes, from the
validated scenario alone (no array is built), what its run set needs:

* **state**: ``runs x agents x (state columns + signal-bus columns) x 8 B``, three copies
  (initial state, the state advanced in place, the batch kernel's layout); the columns are the
  composition's (:class:`quadswarm.scenarios.build.Composition`);
* **records**: ``samples x runs x agents x channel columns x dtype size``, twice (the recording and the
  result/metrics arrays derived from it); with ``runs_in_memory`` (a sweep's chunk) only that
  many runs are recorded at once;
* **graph**: the dense ``(N+1) x (N+1)`` adjacency of :class:`quadswarm.graph.Topology`, 8 B per
  entry, three copies while it is built and validated;

and the **work**, ``runs x agents x steps`` agent-steps, and for a MINCO leader the **plan size**:
at least ``|goal - start| / min(progress, piece_length)`` pieces (corridor polytopes are at most
``leader.corridor.progress`` long and hold ``floor(length / leader.planner.piece_length) + 1``
pieces each).  :func:`check` compares these with the
limits (:func:`current_limits`):

* memory: ``MEMORY_FRACTION`` (one half) of the available memory (``psutil`` if installed, else
  ``os.sysconf('SC_AVPHYS_PAGES')``), or ``$QUADSWARM_MEMORY_LIMIT`` bytes (suffixes K, M, G);
* work: ``MAX_AGENT_STEPS`` = 1e11 agent-steps (about a day at the per-run kernel's speed);
* runs: ``MAX_RUNS`` = 1e6 runs per run set (the run set is built run by run in Python);
* plan: ``MAX_PLAN_PIECES`` = 500 MINCO pieces (each L-BFGS iteration costs time linear in the pieces:
  the 11-polytope forest plan has 22 pieces and takes ~4 s, 478 pieces took ~60 s at the default
  budget of 3000 iterations on a 2-core machine);

and raises :class:`~quadswarm.errors.ConfigError` naming the field that makes it large
(``topology.followers``, ``simulation.dt``, ``simulation.duration``, ``simulation.record_rate_hz``,
``batch[b].draws.count``, ``batch[b].axes[k].values``), unless
``allow_large`` (CLI ``--allow-large``).  Whatever ``allow_large`` says, a step count that cannot be
represented exactly (``> 2**53``) and arrays larger than the available memory are refused:
those cannot run at all.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, replace
from typing import Any

from .errors import ConfigError

__all__ = ["Estimate", "Limits", "available_memory", "current_limits", "override", "estimate", "check",
           "check_dense_graph", "count_runs"]

MEMORY_FRACTION = 0.5
MAX_AGENT_STEPS = 1e11
MAX_RUNS = 10**6
MAX_PLAN_PIECES = 500
_ALLOW_LARGE = "pass --allow-large (allow_large=True) to run it anyway"
#: the largest step count whose integer value a float represents exactly
MAX_STEPS_REPRESENTABLE = 2**53

_STATE_COPIES = 3
_RECORD_COPIES = 2
_GRAPH_COPIES = 3


@dataclass(frozen=True)
class Limits:
    """The limits :func:`check` applies (``None``: no memory limit known)."""

    memory_bytes: float | None
    agent_steps: float = MAX_AGENT_STEPS
    runs: float = MAX_RUNS


_OVERRIDE: Limits | None = None


def _parse_bytes(text: str) -> float:
    t = text.strip().upper().removesuffix("B")
    mult = {"K": 2**10, "M": 2**20, "G": 2**30, "T": 2**40}.get(t[-1:], 1)
    v = float(t[:-1] if t[-1:] in "KMGT" and t[-1:] else t) * mult
    if not math.isfinite(v) or v <= 0:
        raise ValueError(text)
    return v


def available_memory() -> float | None:
    """Memory available to this process now, bytes (``None`` if it cannot be determined)."""
    try:
        import psutil
        return float(psutil.virtual_memory().available)
    except Exception:  # noqa: BLE001 - psutil is optional
        pass
    try:
        return float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


def current_limits() -> Limits:
    """The limits in force: an :func:`override`, else ``$QUADSWARM_MEMORY_LIMIT`` / the defaults."""
    if _OVERRIDE is not None:
        return _OVERRIDE
    env = os.environ.get("QUADSWARM_MEMORY_LIMIT")
    if env:
        try:
            return Limits(memory_bytes=_parse_bytes(env))
        except ValueError:
            raise ConfigError("QUADSWARM_MEMORY_LIMIT", f"must be a positive size in bytes (e.g. 8G), got {env!r}") \
                from None
    avail = available_memory()
    return Limits(memory_bytes=None if avail is None else MEMORY_FRACTION * avail)


@contextmanager
def override(**kw: Any) -> Iterator[Limits]:
    """Within the block, use other limits: ``with override(memory_bytes=1e8, agent_steps=1e6): ...``."""
    global _OVERRIDE
    old = _OVERRIDE
    _OVERRIDE = replace(old or current_limits(), **kw)
    try:
        yield _OVERRIDE
    finally:
        _OVERRIDE = old


@dataclass(frozen=True)
class Estimate:
    """What a run set needs (floats: the counts of a huge scenario exceed any integer type)."""

    runs: float
    runs_in_memory: float
    agents: float
    steps: float
    samples: float
    channels: int
    dtype_bytes: int
    state_bytes: float
    record_bytes: float
    graph_bytes: float
    run_field: str                 # the field that sets the number of runs

    @property
    def total_bytes(self) -> float:
        """Bytes of state + records + graph."""
        return self.state_bytes + self.record_bytes + self.graph_bytes

    @property
    def agent_steps(self) -> float:
        """``runs x agents x steps``."""
        return self.runs * self.agents * self.steps


def count_runs(s: Any) -> tuple[float, str]:
    """Runs of a scenario's batch, counted without building them, and the field that sets the count.

    A block has ``prod(len(axis values)) x max(draws.count, 1)`` runs; the field named is the
    largest factor (the draw count or the longest axis) of the block with the most runs.
    """
    if not s.batch:
        return 1.0, "batch"
    total, worst, field = 0.0, -1.0, "batch"
    for b, block in enumerate(s.batch):
        factors = {f"batch[{b}].axes[{k}].values": float(len(ax.values)) for k, ax in enumerate(block.axes)}
        if block.draws is not None:
            factors[f"batch[{b}].draws.count"] = _float(block.draws.count)
        n = math.prod(factors.values()) if factors else 1.0
        if block.draws is not None and block.draws.count == 0:
            n = 0.0
        total += n
        if n > worst and factors:
            worst, field = n, max(factors, key=lambda k: factors[k])
    return total, field


def _gb(b: float) -> str:
    return f"{b / 1e9:.3g} GB" if b >= 1e8 else f"{b / 1e6:.3g} MB"


def estimate(s: Any, *, runs_in_memory: int | None = None) -> Estimate:
    """Memory and work of the run set of a validated scenario, nothing allocated.

    Parameters
    ----------
    s
        A validated scenario (:func:`quadswarm.scenarios.schema.scenario_model`).
    runs_in_memory
        Runs recorded at once (a sweep's chunk size); default: all runs.
    """
    from .scenarios.build import composition_of
    from .signals import N_BUS

    comp = composition_of(s)
    sim = s.simulation
    runs, run_field = count_runs(s)
    mem_runs = runs if runs_in_memory is None else min(runs, float(max(1, runs_in_memory)))
    agents = _float(s.topology.followers) + 1.0
    steps = float(sim.duration) / float(sim.dt)                     # inf for a denormal dt: refused below
    ticks = 1.0 / (float(sim.record_rate_hz) * float(sim.dt)) if sim.record_rate_hz * sim.dt > 0 else math.inf
    every = max(1.0, float(round(ticks))) if math.isfinite(ticks) else math.inf
    samples = math.floor(steps / every) + 1.0 if math.isfinite(steps) else math.inf
    widths = {c[0]: c[3] for c in comp.channels()}
    names = list(widths) if sim.record == "all" else [n for n in sim.record if n in widths]
    channels = sum(widths[n] for n in names)
    dtype_bytes = 4 if sim.record_dtype == "float32" else 8
    return Estimate(
        runs=runs, runs_in_memory=mem_runs, agents=agents, steps=steps, samples=samples, channels=channels,
        dtype_bytes=dtype_bytes,
        state_bytes=_STATE_COPIES * runs * agents * (comp.n_state + N_BUS) * 8.0,
        record_bytes=_RECORD_COPIES * samples * mem_runs * agents * channels * dtype_bytes,
        graph_bytes=_GRAPH_COPIES * agents * agents * 8.0,
        run_field=run_field)


def _float(n: int | float) -> float:
    """``float(n)``, or ``inf`` for an integer beyond the float range (a 400-digit follower count)."""
    try:
        return float(n)
    except OverflowError:
        return math.inf


def _steps_field(s: Any) -> str:
    """``simulation.dt`` when the step is what makes the count large, else ``simulation.duration``."""
    return "simulation.dt" if float(s.simulation.dt) < 1e-4 else "simulation.duration"


def _culprit(s: Any, e: Estimate, *, memory: bool) -> str:
    """The field to change: the largest part's factor furthest above a typical value."""
    ratios = {"topology.followers": e.agents / 1e2, e.run_field: e.runs / 1e3}
    if memory:
        parts = {"graph": e.graph_bytes, "state": e.state_bytes, "records": e.record_bytes}
        largest = max(parts, key=lambda k: parts[k])
        if largest == "graph":
            return "topology.followers"
        if largest == "records":
            rate_field = "simulation.record_rate_hz" if float(s.simulation.record_rate_hz) > 100.0 \
                else "simulation.duration"
            ratios[rate_field] = e.samples / 1e4
    else:
        ratios[_steps_field(s)] = e.steps / 1e5
    return max(ratios, key=lambda k: ratios[k])


def check(s: Any, *, allow_large: bool = False, runs_in_memory: int | None = None) -> Estimate:
    """Refuse a scenario whose run set exceeds the limits (module docstring); return its estimate.

    Raises
    ------
    ConfigError
        Naming the field that makes the run set large and the limit, unless ``allow_large``;
        always for step counts beyond ``2**53`` and for memory beyond what is available.
    """
    e = estimate(s, runs_in_memory=runs_in_memory)
    lim = current_limits()
    hint = f"; reduce it or {_ALLOW_LARGE}"
    if not e.steps <= MAX_STEPS_REPRESENTABLE:
        raise ConfigError("simulation.dt", f"duration / dt = {e.steps:.3g} steps cannot be counted exactly "
                          f"(limit 2^53)")
    avail = available_memory()
    if avail is not None and e.total_bytes > avail:
        raise ConfigError(_culprit(s, e, memory=True),
                          f"the run set needs ~{_gb(e.total_bytes)} (state {_gb(e.state_bytes)}, records "
                          f"{_gb(e.record_bytes)}, graph {_gb(e.graph_bytes)}), more than the available memory "
                          f"{_gb(avail)}")
    if allow_large:
        return e
    if e.runs > lim.runs:
        raise ConfigError(e.run_field, f"{e.runs:.4g} runs exceed the limit of {lim.runs:.4g} runs per run set "
                          f"(use a sweep in chunks){hint}")
    if lim.memory_bytes is not None and e.total_bytes > lim.memory_bytes:
        raise ConfigError(_culprit(s, e, memory=True),
                          f"the run set needs ~{_gb(e.total_bytes)} (state {_gb(e.state_bytes)}, records "
                          f"{_gb(e.record_bytes)} for {e.runs_in_memory:.4g} runs x {e.agents:.4g} agents x "
                          f"{e.samples:.4g} samples x {e.channels} channels, graph {_gb(e.graph_bytes)}), more than "
                          f"the limit {_gb(lim.memory_bytes)}{hint}")
    if e.agent_steps > lim.agent_steps:
        raise ConfigError(_culprit(s, e, memory=False),
                          f"{e.agent_steps:.3g} agent-steps ({e.runs:.4g} runs x {e.agents:.4g} agents x "
                          f"{e.steps:.4g} steps) exceed the work limit of {lim.agent_steps:.3g}{hint}")
    _check_plan_size(s)
    return e


def _check_plan_size(s: Any) -> None:
    """Refuse a MINCO plan of more than ``MAX_PLAN_PIECES`` pieces (module docstring)."""
    ld = getattr(s, "leader", None)
    if getattr(ld, "kind", None) != "minco":
        return
    dist = math.dist(ld.start, ld.goal)
    progress, piece = ld.corridor.progress, ld.planner.piece_length
    pieces = dist / min(progress, piece)
    if pieces > MAX_PLAN_PIECES:
        name = "leader.corridor.progress" if progress <= piece else "leader.planner.piece_length"
        raise ConfigError(name, f"the {dist:.4g} m from start to goal in steps of {min(progress, piece):.4g} m make "
                          f"at least {pieces:.4g} MINCO pieces, more than the planner limit of {MAX_PLAN_PIECES}; "
                          f"raise it or {_ALLOW_LARGE}")


def check_dense_graph(n_nodes: float, *, field: str = "topology.followers") -> None:
    """Refuse a dense ``n_nodes x n_nodes`` float64 matrix that cannot fit in the available memory.

    Used by :class:`quadswarm.graph.Topology` before it allocates its adjacency (a hard limit:
    :func:`check` applies the softer one at load time).
    """
    need = _GRAPH_COPIES * float(n_nodes) ** 2 * 8.0
    avail = available_memory()
    if avail is not None and need > avail:
        raise ConfigError(field, f"{float(n_nodes) - 1:.4g} followers need a dense {float(n_nodes):.4g}^2 adjacency "
                          f"of ~{_gb(need)}, more than the available memory {_gb(avail)}")
