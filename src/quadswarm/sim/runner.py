"""Run a batched paper-000 simulation and label its recording.

Python decides, the kernel computes: this module sets up arrays, calls the compiled
engine in chunks (so a progress bar can advance), and wraps the decimated recording in
an :class:`xarray.Dataset` with dimensions ``(time, run, agent, axis)``.
"""

from __future__ import annotations

import json
import math

import numpy as np
import xarray as xr

from .. import __version__
from ..scenarios.builder import RunSet
from . import engine
from . import hierarchical as H

__all__ = ["simulate", "channel_layout"]


def channel_layout(names: list[str] | str) -> list[tuple[str, int, int]]:
    """``(name, first column, width)`` of every recorded channel, in recording order."""
    all_names = list(H.STATE_CHANNELS) + list(H.DIAG_CHANNELS)
    chosen = all_names if names == "all" else [n for n in all_names if n in names]
    out = []
    for n in chosen:
        if n in H.STATE_CHANNELS:
            c, w = H.STATE_CHANNELS[n]
        else:
            c, w = H.DIAG_CHANNELS[n]
            c += H.N_STATE
        out.append((n, c, w))
    return out


def _steps(duration: float, dt: float, rate_hz: float) -> tuple[int, int]:
    n = int(round(duration / dt))
    every = max(1, int(round(1.0 / (rate_hz * dt))))
    # make the horizon a multiple of the recording period so the final state is recorded
    n = int(math.ceil(n / every) * every)
    return n, every


def simulate(runs: RunSet, *, progress: bool = False, chunks: int = 50) -> xr.Dataset:
    """Simulate every run of ``runs`` in one compiled batch.

    Parameters
    ----------
    runs
        The run set from :func:`quadswarm.scenarios.builder.build_runs`.
    progress
        Show a progress bar (tqdm) over the time horizon.
    chunks
        Number of kernel calls the horizon is split into (only affects the progress bar).

    Returns
    -------
    xarray.Dataset
        Recorded channels with dims ``(time, run, agent, axis)`` (scalars without ``axis``),
        per-run labels ``protocol, preset, range, draw`` and ``status``, ``status_time``,
        ``status_agent``; attributes ``scenario`` (resolved, JSON) and ``quadswarm_version``.
    """
    s = runs.scenario
    sim = s.simulation
    dt = sim.dt
    n_total, rec_every = _steps(sim.duration, dt, sim.record_rate_hz)
    ctrl_every = 1 if sim.control_rate_hz is None else max(1, int(round(1.0 / (sim.control_rate_hz * dt))))
    layout = channel_layout(sim.record)
    chan_idx = np.concatenate([np.arange(c, c + w) for _, c, w in layout]).astype(np.int64)
    dtype = np.float32 if sim.record_dtype == "float32" else np.float64
    n_rec = n_total // rec_every + 1
    rec = np.full((n_rec, runs.n_runs, runs.n_agents, chan_idx.size), np.nan, dtype=dtype)
    indptr, indices, weights = runs.topology.csr()
    model = (runs.leader.breaks, runs.leader.coeffs, indptr, indices, weights, runs.offsets,
             runs.coord, runs.track, runs.vehicle, runs.limits)
    x = runs.x0.copy()
    status = np.zeros(runs.n_runs, dtype=np.int64)
    status_time = np.full(runs.n_runs, np.nan)
    status_agent = np.full(runs.n_runs, -1, dtype=np.int64)
    bounds = np.linspace(0, n_total, min(chunks, n_total) + 1).round().astype(int)
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=n_total, unit="step", desc=f"{s.name} ({runs.n_runs} runs)", leave=False)
    for s0, s1 in zip(bounds[:-1], bounds[1:], strict=True):
        H.integrate(model, x, H.N_DIAG, H.N_HELD, H.N_WORK, 0.0, dt,
                         int(s0), int(s1), n_total, rec_every, ctrl_every, chan_idx, rec,
                         status, status_time, status_agent)
        if bar is not None:
            bar.update(int(s1 - s0))
    if bar is not None:
        bar.close()
    return _to_dataset(runs, rec, layout, n_rec, rec_every * dt, status, status_time, status_agent)


def _to_dataset(runs: RunSet, rec: np.ndarray, layout, n_rec: int, rec_dt: float,
                status, status_time, status_agent) -> xr.Dataset:
    s = runs.scenario
    data = {}
    col = 0
    for name, _, w in layout:
        block = rec[..., col:col + w]
        col += w
        if w == 1:
            data[name] = (("time", "run", "agent"), block[..., 0])
        else:
            data[name] = (("time", "run", "agent", "axis"), block)
    data["status"] = (("run",), status.copy())
    data["status_time"] = (("run",), status_time.copy())
    data["status_agent"] = (("run",), status_agent.copy())
    data["formation_offset"] = (("run", "agent", "axis"), runs.offsets.copy())
    coords = {
        "time": np.arange(n_rec) * rec_dt,
        "run": np.arange(runs.n_runs),
        "agent": np.arange(runs.n_agents),
        "axis": ["x", "y", "z"],
        "protocol": ("run", runs.protocol.astype(str)),
        "preset": ("run", runs.preset.astype(str)),
        "range": ("run", runs.range.astype(str)),
        "draw": ("run", runs.draw),
    }
    ds = xr.Dataset(data, coords=coords)
    ds.attrs.update({
        "title": f"quadswarm result: {s.name}",
        "scenario": json.dumps(s.model_dump(mode="json")),
        "scenario_name": s.name,
        "paper": s.paper,
        "quadswarm_version": __version__,
        "dt_s": s.simulation.dt,
        "record_dt_s": rec_dt,
        "conventions": "world ENU z-up; agent 0 = virtual leader; attitude axis x,y,z = roll, pitch, yaw (rad)",
        "status_codes": json.dumps(engine.STATUS_NAMES),
    })
    units = {"position": "m", "velocity": "m/s", "attitude": "rad", "attitude_rate": "rad/s",
             "virtual_position": "m", "virtual_velocity": "m/s", "position_integral": "m s",
             "attitude_integral": "rad s", "virtual_acceleration": "m/s^2", "virtual_input": "m/s^2",
             "thrust": "N", "attitude_desired": "rad", "torque": "N m (eq. 4 units)",
             "reference_position": "m", "leader_velocity": "m/s", "formation_offset": "m", "status_time": "s"}
    for k, u in units.items():
        if k in ds:
            ds[k].attrs["units"] = u
    return ds
