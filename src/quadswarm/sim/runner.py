"""Run a batched simulation and label its recording.

Python decides, the kernel computes: this module sets up arrays, calls the model's
compiled integrator in chunks (so a progress bar can advance), and wraps the decimated
recording in an :class:`xarray.Dataset` with dimensions ``(time, run, agent, ...)``.

A run set (``scenarios.builder.RunSet`` for paper 000, ``scenarios.builder002.RunSet002``
for paper 002) provides ``scenario``, ``x0 (R, N+1, S)``, ``spec`` (a :class:`ModelSpec`),
``model_tuple()``, ``labels()`` (per-run coordinates) and ``extra_vars()``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import xarray as xr

from .. import __version__
from . import engine
from .compile_notice import compile_notice

__all__ = ["ModelSpec", "simulate", "channel_layout", "check_recording", "POSITION_BOUND_M"]

#: extra dimension names of a channel by its width
_DIMS = {3: ("axis",), 4: ("rotor",), 9: ("row", "col")}


@dataclass(frozen=True)
class ModelSpec:
    """What the runner needs to know about a compiled model."""

    name: str
    integrate: Callable
    n_state: int
    n_diag: int
    n_held: int
    n_work: Callable[[int], int]           # scratch size from the number of agents
    state_channels: dict[str, tuple[int, int]]
    diag_channels: dict[str, tuple[int, int]]
    units: dict[str, str] = field(default_factory=dict)
    axis_labels: dict[str, list[str]] = field(default_factory=dict)
    lanes: Callable | None = None          # optional run-vectorised batch kernel (see hierarchical_lanes)
    sampled: Callable | None = None        # optional sampled-controller kernel (see hierarchical_sampled)


def channel_layout(spec: ModelSpec, names: list[str] | str) -> list[tuple[str, int, int]]:
    """``(name, first column, width)`` of every recorded channel, in recording order."""
    all_names = list(spec.state_channels) + list(spec.diag_channels)
    chosen = all_names if names == "all" else [n for n in all_names if n in names]
    out = []
    for n in chosen:
        if n in spec.state_channels:
            c, w = spec.state_channels[n]
        else:
            c, w = spec.diag_channels[n]
            c += spec.n_state
        out.append((n, c, w))
    return out


def _steps(duration: float, dt: float, rate_hz: float) -> tuple[int, int]:
    n = int(round(duration / dt))
    every = max(1, int(round(1.0 / (rate_hz * dt))))
    if every > n:
        from ..errors import ConfigError
        raise ConfigError("simulation.record_rate_hz", f"the recording period {every * dt:g} s exceeds the "
                          f"duration {duration:g} s")
    # make the horizon a multiple of the recording period so the final state is recorded
    n = int(math.ceil(n / every) * every)
    return n, every


def simulate(runs: Any, *, progress: bool = False, chunks: int = 50, lanes_min_runs: int = 8) -> xr.Dataset:
    """Simulate every run of ``runs`` in one compiled batch.

    Parameters
    ----------
    runs
        A run set (see module docstring).
    progress
        Show a progress bar (tqdm) over the time horizon, and say ``compiling (first run only)...``
        on stderr while numba compiles (:mod:`quadswarm.sim.compile_notice`).
    chunks
        Number of kernel calls the horizon is split into (only affects the progress bar).
    lanes_min_runs
        Batches of at least this many runs use the model's run-vectorised kernel when it has
        one (paper 000 with a continuous-time controller); the result is the same to rounding.

    Returns
    -------
    xarray.Dataset
        Recorded channels with dims ``(time, run, agent, ...)``, per-run labels and
        ``status``, ``status_time``, ``status_agent``; attributes ``scenario`` (resolved,
        JSON) and ``quadswarm_version``.
    """
    s = runs.scenario
    spec: ModelSpec = runs.spec
    sim = s.simulation
    dt = sim.dt
    n_total, rec_every = _steps(sim.duration, dt, sim.record_rate_hz)
    ctrl_every = 1 if sim.control_rate_hz is None else max(1, int(round(1.0 / (sim.control_rate_hz * dt))))
    if ctrl_every > n_total:
        from ..errors import ConfigError
        raise ConfigError("simulation.control_rate_hz", f"the controller period {ctrl_every * dt:g} s exceeds the "
                          f"duration {sim.duration:g} s")
    layout = channel_layout(spec, sim.record)
    chan_idx = np.concatenate([np.arange(c, c + w) for _, c, w in layout]).astype(np.int64)
    dtype = np.float32 if sim.record_dtype == "float32" else np.float64
    n_runs, n_agents = runs.x0.shape[0], runs.x0.shape[1]
    n_rec = n_total // rec_every + 1
    rec = np.full((n_rec, n_runs, n_agents, chan_idx.size), np.nan, dtype=dtype)
    model = runs.model_tuple()
    x = runs.x0.copy()
    status = np.zeros(n_runs, dtype=np.int64)
    status_time = np.full(n_runs, np.nan)
    status_agent = np.full(n_runs, -1, dtype=np.int64)
    bounds = np.linspace(0, n_total, min(chunks, n_total) + 1).round().astype(int)
    bar = None
    if progress:
        from tqdm import tqdm
        # the batch kernel advances the bar by fractions of steps (groups of runs in turn): show whole steps
        bar = tqdm(total=n_total, unit="step", desc=f"{s.name} ({n_runs} runs)", leave=False,
                   bar_format="{l_bar}{bar}| {n:.0f}/{total_fmt} [{elapsed}<{remaining}, {rate_fmt}]")
    n_work = spec.n_work(n_agents)
    with compile_notice(progress, bar):
        if getattr(sim, "controller", "continuous") == "sampled":
            if spec.sampled is None:
                from ..errors import ConfigError
                raise ConfigError("simulation.controller", f"'sampled' is not available for the {spec.name} model")
            spec.sampled(runs, x, rec, chan_idx, dt, n_total, rec_every, ctrl_every, bounds, status, status_time,
                         status_agent, bar)
        elif spec.lanes is not None and ctrl_every == 1 and n_runs >= lanes_min_runs:
            # batched paper-000 runs: the kernel vectorised over runs
            spec.lanes(runs, x, rec, chan_idx, dt, n_total, rec_every, bounds, status, status_time, status_agent,
                       bar)
        else:
            held = np.zeros((n_runs, n_agents, max(spec.n_held, 1)))  # zero-order hold, persists across chunks
            for s0, s1 in zip(bounds[:-1], bounds[1:], strict=True):
                spec.integrate(model, x, held, spec.n_diag, n_work, 0.0, dt, int(s0), int(s1), n_total, rec_every,
                               ctrl_every, chan_idx, rec, status, status_time, status_agent)
                if bar is not None:
                    bar.update(int(s1 - s0))
    if bar is not None:
        bar.close()
    check_recording(rec, layout, rec_every * dt, status, status_time, status_agent)
    return _to_dataset(runs, spec, rec, layout, n_rec, rec_every * dt, status, status_time, status_agent)


#: |position| (m) beyond which a run the kernel reported ok is marked diverged (``check_recording``)
POSITION_BOUND_M = 1e6


def check_recording(rec: np.ndarray, layout: list[tuple[str, int, int]], rec_dt: float, status: np.ndarray,
                    status_time: np.ndarray, status_agent: np.ndarray, *,
                    position_bound: float = POSITION_BOUND_M, block: int = 256) -> np.ndarray:
    """Mark runs the kernel reported ok whose recording is not a valid flight (in place).

    The kernels check the *state* for finiteness (and model bounds) at every step; this final
    check covers what they do not see: a non-finite value in any recorded channel (diagnostics
    included, or a float32 overflow) -> ``engine.DIVERGED_RECORD_NONFINITE``, and a position of
    norm above ``position_bound`` -> ``engine.DIVERGED_POSITION``, with the time and agent of the
    first such sample (non-finite first when both occur in the same sample).

    Parameters
    ----------
    rec : (T, R, A, C) float
        The recording (``NaN`` where a diverged run stopped; only ok runs are examined).
    layout
        ``(name, column, width)`` of the channels in ``rec``'s last axis (:func:`channel_layout`).
    rec_dt
        Sampling period of ``rec``, s.
    status, status_time, status_agent : (R,)
        Run status codes, time (s) and agent, updated in place.
    position_bound
        Largest admissible ``|p_i|``, m.
    block
        Samples examined at once (bounds the temporary boolean arrays).

    Returns
    -------
    (R,) bool
        The runs marked now.
    """
    ok = status == engine.RUNNING
    found = np.zeros(status.shape, bool)
    if rec.size == 0 or not ok.any():
        return found
    pos, col = None, 0
    for name, _, w in layout:
        if name == "position":
            pos = slice(col, col + w)
        col += w
    with np.errstate(over="ignore", invalid="ignore"):
        for k0 in range(0, rec.shape[0], block):
            blk = rec[k0:k0 + block]
            nonfinite = ~np.isfinite(blk).all(axis=-1)                      # (B, R, A)
            far = (np.linalg.norm(blk[..., pos], axis=-1) > position_bound) if pos is not None \
                else np.zeros_like(nonfinite)
            hit = (nonfinite | far) & (ok & ~found)[None, :, None]
            for r in np.flatnonzero(hit.any(axis=(0, 2))):
                k = int(np.argmax(hit[:, r].any(axis=-1)))
                a = int(np.argmax(hit[k, r]))
                status[r] = engine.DIVERGED_RECORD_NONFINITE if nonfinite[k, r, a] else engine.DIVERGED_POSITION
                status_time[r] = (k0 + k) * rec_dt
                status_agent[r] = a
                found[r] = True
    return found


def _to_dataset(runs, spec: ModelSpec, rec: np.ndarray, layout, n_rec: int, rec_dt: float,
                status, status_time, status_agent) -> xr.Dataset:
    s = runs.scenario
    n_runs, n_agents = runs.x0.shape[0], runs.x0.shape[1]
    data: dict[str, Any] = {}
    col = 0
    for name, _, w in layout:
        block = rec[..., col:col + w]
        col += w
        if w == 1:
            data[name] = (("time", "run", "agent"), block[..., 0])
        else:
            dims = _DIMS[w]
            shape = block.shape[:3] + ((3, 3) if w == 9 else (w,))
            data[name] = (("time", "run", "agent", *dims), block.reshape(shape))
    data["status"] = (("run",), status.copy())
    data["status_time"] = (("run",), status_time.copy())
    data["status_agent"] = (("run",), status_agent.copy())
    data.update(runs.extra_vars())
    coords: dict[str, Any] = {
        "time": np.arange(n_rec) * rec_dt,
        "run": np.arange(n_runs),
        "agent": np.arange(n_agents),
        "axis": ["x", "y", "z"],
    }
    if any(w == 4 for _, _, w in layout):
        coords["rotor"] = np.arange(4)
    if any(w == 9 for _, _, w in layout):
        coords["row"] = np.arange(3)
        coords["col"] = np.arange(3)
    for k, v in runs.labels().items():
        coords[k] = ("run", v)
    ds = xr.Dataset(data, coords=coords)
    ds.attrs.update({
        "title": f"quadswarm result: {s.name}",
        "scenario": json.dumps(s.model_dump(mode="json")),
        "scenario_name": s.name,
        "paper": s.paper,
        "model": spec.name,
        "quadswarm_version": __version__,
        "dt_s": s.simulation.dt,
        "record_dt_s": rec_dt,
        "status_codes": json.dumps(engine.STATUS_NAMES),
    })
    if hasattr(runs, "extra_attrs"):
        ds.attrs.update(runs.extra_attrs())
    for k, u in spec.units.items():
        if k in ds:
            ds[k].attrs["units"] = u
    for k, lab in spec.axis_labels.items():
        if k in ds:
            ds[k].attrs["components"] = ", ".join(lab)
    return ds
