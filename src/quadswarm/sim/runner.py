"""Run a batch and label its recording.

Python decides, the kernel computes: this module picks a kernel for every group of a batch
(:class:`~quadswarm.scenarios.build.Batch`), sets up arrays, calls the compiled kernel in chunks
(so a progress bar can advance) and wraps the decimated recordings in one
:class:`xarray.Dataset` with dimensions ``(time, run, agent, ...)``, the runs in batch order.

Kernel choice (:func:`kernel_of`, ``simulation.backend``):

* ``auto`` -- a composition whose components all have lane laws runs on the generated kernel
  (:mod:`quadswarm.sim.generated`), with the continuous or the sampled controller
  (:mod:`quadswarm.sim.sampled`); every other composition on the composed reference engine
  (:mod:`quadswarm.sim.composed`);
* ``reference`` -- the composed engine for every composition (the oracle of agreement tests).
"""

from __future__ import annotations

import json
import math
from typing import Any

import numba
import numpy as np
import xarray as xr

from .. import __version__
from ..errors import ConfigError
from .compile_notice import compile_notice
from .status import DIVERGED_POSITION, DIVERGED_RECORD_NONFINITE, RUNNING, STATUS_NAMES

__all__ = ["simulate", "kernel_of", "run_groups", "check_recording", "classify_runs", "POSITION_BOUND_M"]

#: extra dimension names of a channel by its width
_DIMS = {3: ("axis",), 4: ("rotor",), 9: ("row", "col")}
#: per-run parameters stored in the result, by section
_PARAM_SECTIONS = ("coordination", "position_law", "attitude_law", "actuation", "vehicle")


def record_every(dt: float, rate_hz: float) -> int:
    """Steps per recorded sample, ``max(1, round(1 / (rate_hz dt)))``: the period is a whole number of steps."""
    return max(1, int(round(1.0 / (rate_hz * dt))))


def steps(duration: float, dt: float, rate_hz: float) -> tuple[int, int]:
    """``(n_total, rec_every)``: steps of the horizon (a multiple of the recording period) and the period."""
    n = int(round(duration / dt))
    every = record_every(dt, rate_hz)
    if every > n:
        raise ConfigError("simulation.record_rate_hz", f"the recording period {every * dt:g} s exceeds the "
                          f"duration {duration:g} s")
    n = int(math.ceil(n / every) * every)
    return n, every


def kernel_of(rs) -> str:
    """``"generated" | "composed"`` for a run set (module docstring)."""
    from . import generated
    sim = rs.simulation
    if sim.backend == "auto" and generated.eligible(rs.composition):
        return "generated"
    return "composed"


def edge_pass_groups(rs) -> list[bool]:
    """For each lane group the generated kernel forms of the run set ``rs``: whether its neighbour pass evaluates each
    edge once (:func:`quadswarm.sim.lane_support.edge_pass_applies`, with the kernel's inputs); ``[]`` on the
    reference backend."""
    if kernel_of(rs) != "generated":
        return []
    from .generated import has_edge_pairs
    from .lane_support import edge_pass_applies, edge_slots
    net_on = bool(rs.network_row[0] > 0.5)
    n1 = rs.n_agents
    gptr, _, row = _lane_groups(rs)
    indptr, indices, weights = _csr(rs, rs.phases)
    n_slots = int(np.diff(indptr).max()) if indptr.size > 1 else 0
    s = max(n_slots, 1)
    tables = (np.zeros(max(indptr[-1], 1), np.int64), np.zeros(max(indptr[-1], 1), np.int64),
              np.zeros(s * n1, np.int64), np.zeros(s * n1), np.zeros(s * n1), np.zeros(n1, np.int64))
    n_edges = edge_slots(indptr, indices, np.ascontiguousarray(weights, float), n1, *tables)
    return [bool(edge_pass_applies(has_edge_pairs(rs.composition), net_on, int(m), n_slots, n_edges, row))
            for m in np.diff(gptr)]


def _lane_groups(rs) -> tuple[np.ndarray, np.ndarray, int]:
    """The generated kernel's lane groups of ``rs`` (``gptr``, ``gruns``: :func:`quadswarm.sim.lane_support.groups`)
    and its row length."""
    from ..network import MAX_LANES_NETWORK
    from .generated import MAX_LANES
    from .lane_support import groups, row_length
    net_on = rs.network_row[0] > 0.5
    gptr, gruns = groups(rs.params, rs.limits, rs.n_agents, MAX_LANES_NETWORK if net_on else MAX_LANES)
    return gptr, gruns, row_length(int(np.diff(gptr).max()) * rs.n_agents)


def _channels(rs) -> list[tuple[str, int, int, str, tuple]]:
    """Recorded channels ``(name, column in [state | diagnostics], width, unit, labels)``."""
    comp_ch = rs.composition.channels()
    want = rs.simulation.record
    names = [c[0] for c in comp_ch]
    if want != "all":
        unknown = [n for n in want if n not in names]
        if unknown:
            raise ConfigError("simulation.record", f"{', '.join(map(repr, unknown))} is not recorded by this "
                              f"composition; available: {', '.join(names)}")
        if not want:
            raise ConfigError("simulation.record", "needs at least one channel (or 'all')")
    n_state = rs.composition.n_state
    out = [(n, (c if kind == "state" else n_state + c), w, u, lab) for n, kind, c, w, u, lab in comp_ch
           if want == "all" or n in want]
    clash = [c[0] for c in out if c[0] in rs.labels()]
    if clash:       # a run's labels are coordinates of the result: a channel of the same name cannot sit beside it
        raise ConfigError("simulation.record", f"the channel {clash[0]!r} has the name of a batch axis (its label "
                          "is a coordinate of the result): leave it out of the list or rename the axis (batch "
                          "axes' 'name')")
    return out


KERNELS = ("generated", "composed")


def _simulate_group(rs, *, progress: bool, chunks: int, kernel: str | None = None) -> xr.Dataset:
    sim = rs.simulation
    dt = sim.dt
    n_total, rec_every = steps(sim.duration, dt, sim.record_rate_hz)
    ctrl_every = 1 if sim.control_rate_hz is None else max(1, int(round(1.0 / (sim.control_rate_hz * dt))))
    if ctrl_every > n_total:
        raise ConfigError("simulation.control_rate_hz", f"the controller period {ctrl_every * dt:g} s exceeds the "
                          f"duration {sim.duration:g} s")
    auto = kernel_of(rs)
    sampled = sim.controller == "sampled"
    if kernel is None:
        kernel = auto
    elif kernel not in KERNELS:
        raise ValueError(f"kernel must be one of {KERNELS}, got {kernel!r}")
    elif kernel == "generated":
        from .generated import eligible as generated_eligible
        if not generated_eligible(rs.composition):
            raise ValueError("kernel 'generated' needs a composition whose components all have lane laws")
    layout = _channels(rs)
    chan_idx = (np.concatenate([np.arange(c, c + w) for _, c, w, _, _ in layout]).astype(np.int64) if layout
                else np.zeros(0, np.int64))
    dtype = np.float32 if sim.record_dtype == "float32" else np.float64
    n_runs, n_agents = rs.n_runs, rs.n_agents
    n_rec = n_total // rec_every + 1
    rec = np.full((n_rec, n_runs, n_agents, chan_idx.size), np.nan, dtype=dtype)
    x = rs.x0.copy()
    status = np.zeros(n_runs, dtype=np.int64)
    status_time = np.full(n_runs, np.nan)
    status_agent = np.full(n_runs, -1, dtype=np.int64)
    bounds = np.linspace(0, n_total, min(chunks, n_total) + 1).round().astype(int)
    bar = None
    name = rs.scenario.name
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=n_total, unit="step", desc=f"{name} ({n_runs} runs)", leave=False,
                   bar_format="{l_bar}{bar}| {n:.0f}/{total_fmt} [{elapsed}<{remaining}, {rate_fmt}]")
    netm = None
    from ..safety_filter import safety_row
    phases = rs.phases
    generated_only = (
        (rs.composition.safety, "safety", "the safety filter runs"),
        (rs.sensor_row[-1] > 0.5, "sensors", "sensor noise runs"),
        (rs.turbulence_row[-1] > 0.5, "wind.turbulence", "turbulence runs"),
        (phases.n > 1, "faults", "topology switches, drop-outs and rotor faults run"),
        (phases.rotor_faults, "faults.rotors", "rotor faults run"),
        (rs.network_row[0] > 0.5, "network", "an imperfect network runs"))
    for on, where, what in generated_only:
        if on and kernel != "generated":
            raise ConfigError(where, f"{what} on the generated backend only (simulation.backend: auto, a composition "
                              "whose components all have lane laws)")
    with compile_notice(progress, bar):
        if kernel == "generated":
            from ..signals import N_BUS
            from .composed import work_size
            from .generated import compiled_kernel, held_width
            widths = {st: rs.params[st].shape[1] for st in ("coordinate", "position", "attitude", "actuate",
                                                             "vehicle")}
            gptr, gruns, row = _lane_groups(rs)
            integrate = compiled_kernel(rs.composition, widths, rs.limits.shape[1], row, sampled)
            ht = np.ascontiguousarray(np.transpose(rs.h_coeffs, (1, 2, 3, 0)))   # (K, 3, D+1, N+1)
            netm = _network_model(rs, phases)
            gust = np.zeros((n_runs, n_agents, 6))     # the Dryden filters' states, kept across chunks
            base = _composed_model(rs, phases)
            gptr_at = len(base)            # the model's group pointers (run_groups splits them)
            model = (base + (gptr, gruns, ht) + netm
                     + (rs.turbulence_row, rs.turbulence_seeds, gust, phases.steps, phases.weights,
                        phases.dropped, rs.sensor_row, rs.sensor_seeds, np.zeros((n_runs, n_agents, 9)),
                        safety_row(rs.runs[0].scenario.safety), phases.rotor))
            n_diag, n_held, n_work = N_BUS, held_width(rs.composition, sampled), work_size(n_agents)
        else:
            from ..signals import N_BUS
            from .composed import compiled_model, held_width, work_size
            integrate = compiled_model(rs.composition, sampled)
            model = _composed_model(rs, phases)
            n_diag, n_held, n_work = N_BUS, held_width(rs.composition, sampled), work_size(n_agents)
        held = np.zeros((n_runs, n_agents, max(n_held, 1)))  # zero-order hold, persists across chunks
        for s0, s1 in zip(bounds[:-1], bounds[1:], strict=True):
            args = (x, held, n_diag, n_work, 0.0, dt, int(s0), int(s1), n_total, rec_every, ctrl_every,
                    chan_idx, rec, status, status_time, status_agent)
            if kernel == "generated":
                run_groups(integrate, model, gptr_at, args, numba.get_num_threads())
            else:
                integrate(model, *args)
            if bar is not None:
                bar.update(int(s1 - s0))
    if bar is not None:
        bar.close()
    check_recording(rec, layout, rec_every * dt, status, status_time, status_agent)
    classify_runs(rec, layout, rec_every * dt, rs, status, status_time, status_agent)
    ds = _to_dataset(rs, rec, layout, n_rec, rec_every * dt, status, status_time, status_agent, kernel)
    if phases.n > 1 or phases.rotor_faults:
        from ..faults import drop_times
        ds["dropped_at"] = (("run", "agent"), np.stack([drop_times(sp.scenario) for sp in rs.runs]))
        ds["dropped_at"].attrs["units"] = "s"
        ds.attrs["connectivity"] = phases.connectivity_json()
    if netm is not None and netm[0][0] > 0.5:
        # packets sent to each agent on its links, and the ones its law used (not: lost or overtaken; quadswarm.network)
        ds["packets_sent"] = (("run", "agent"), netm[2][:, :, -2].copy())
        ds["packets_used"] = (("run", "agent"), netm[2][:, :, -1].copy())
    return ds


def run_groups(integrate, model: tuple, gptr_at: int, args: tuple, threads: int) -> None:
    """Run the generated kernel ``integrate(model, *args)`` over its groups in at most ``threads`` contiguous
    blocks of groups, one Python thread each (the kernel releases the GIL; :func:`quadswarm._jit.njit_nogil`).

    ``model[gptr_at]`` is the group pointer array ``gptr (G+1,)`` into the runs ``gruns``; a block of groups
    ``[a, b)`` is the same model with ``gptr[a:b+1]``.  Groups touch disjoint runs (their rows of the state,
    records and statuses), so the result is the same bits whatever the number of threads."""
    gptr = model[gptr_at]
    n_blocks = min(max(int(threads), 1), gptr.size - 1)
    if n_blocks <= 1:
        integrate(model, *args)
        return
    cuts = np.linspace(0, gptr.size - 1, n_blocks + 1).round().astype(np.int64)
    blocks = [model[:gptr_at] + (gptr[a:b + 1],) + model[gptr_at + 1:]
              for a, b in zip(cuts[:-1], cuts[1:], strict=True)]
    if hasattr(integrate, "compile_for"):
        integrate.compile_for(blocks[0], *args)        # compile (or load) once, before the threads call it
    from concurrent.futures import ThreadPoolExecutor
    with ThreadPoolExecutor(max_workers=n_blocks) as pool:
        for f in [pool.submit(integrate, b, *args) for b in blocks]:
            f.result()


def _csr(rs, phases=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The union of the phases' links (quadswarm.faults) with phase 0's weights: for one phase the topology's CSR,
    which is not built a second time (a dense (N+1)^2 scan: ~0.15 s at 10 000 agents)."""
    if phases is not None:
        return phases.indptr, phases.indices, np.ascontiguousarray(phases.weights[0])
    return rs.topology.csr()


def _composed_model(rs, phases=None) -> tuple:
    indptr, indices, weights = _csr(rs, phases)
    off = rs.composition.offsets
    lay = np.array([off["coordinate"], off["position"], off["attitude"], off["actuate"]], dtype=np.int64)
    p = rs.params
    c = np.ascontiguousarray
    from .composed import yaw_rows
    wind = rs.wind[:, None, :] if rs.wind.shape[0] == rs.n_runs else None
    return (rs.leader.breaks, rs.leader.coeffs, c(rs.h_breaks), c(rs.h_coeffs), yaw_rows(rs.yaw, wind), indptr, indices,
            weights, c(p["coordinate"]), c(p["position"]), c(p["attitude"]), c(p["actuate"]), c(p["vehicle"]), lay,
            c(rs.limits))


def _network_model(rs, ph) -> tuple:
    """The generated kernel's network inputs: ``(row, per-run seeds, per-lane state (R, N+1, W), pair columns)``;
    ``ph`` the group's phases (``rs.phases``)."""
    from .. import network as N
    from .generated import _pair_columns
    cols = _pair_columns(rs.composition)
    arr = np.array([0 if a == "XS" else 1 for a, _ in cols], dtype=np.int64)
    rows = np.array([r for _, r in cols], dtype=np.int64)
    indptr = ph.indptr               # the union of the phases' links (one phase: the topology's CSR)
    n_slots = int(np.diff(indptr).max()) if indptr.size > 1 else 0
    row = rs.network_row
    if row[0] > 0.5 and not cols:
        raise ConfigError("network", "this composition has no law that reads its neighbours (a consensus protocol "
                          "or the distributed formation law): a network has nothing to carry")
    N.check_memory(row, rs.n_runs, rs.n_agents, n_slots, max(arr.size, 1))
    width = N.state_width(row, n_slots, max(arr.size, 1))
    return row, rs.network_seeds, np.zeros((rs.n_runs, rs.n_agents, width)), arr, rows


def _param_vars(rs) -> dict:
    out: dict[str, Any] = {}
    for sec in _PARAM_SECTIONS:
        blocks = [getattr(sp.scenario, sec) for sp in rs.runs]
        for name, value in blocks[0].model_dump().items():
            if isinstance(value, bool) or not isinstance(value, int | float):
                continue
            vals = [getattr(b, name, np.nan) for b in blocks]
            try:
                out[f"{sec}.{name}"] = (("run",), np.asarray(vals, float))
            except (TypeError, ValueError):
                continue
    return out


def _to_dataset(rs, rec: np.ndarray, layout, n_rec: int, rec_dt: float, status, status_time, status_agent,
                kernel: str) -> xr.Dataset:
    n_runs, n_agents = rs.n_runs, rs.n_agents
    data: dict[str, Any] = {}
    col = 0
    units, comps = {}, {}
    for name, _, w, unit, labels in layout:
        block = rec[..., col:col + w]
        col += w
        if w == 1:
            data[name] = (("time", "run", "agent"), block[..., 0])
        else:
            dims = _DIMS[w]
            shape = block.shape[:3] + ((3, 3) if w == 9 else (w,))
            data[name] = (("time", "run", "agent", *dims), block.reshape(shape))
        units[name] = unit
        if labels:
            comps[name] = ", ".join(labels)
    data["status"] = (("run",), status.copy())
    data["status_time"] = (("run",), status_time.copy())
    data["status_agent"] = (("run",), status_agent.copy())
    # the last recorded time of this group: runs of a batch with shorter horizons are NaN after it
    data["horizon"] = (("run",), np.full(n_runs, (n_rec - 1) * rec_dt))
    data["formation_offset"] = (("run", "agent", "axis"),
                                np.broadcast_to(rs.h_coeffs[:, 0, :, 0], (n_runs, n_agents, 3)).copy())
    data.update(_param_vars(rs))
    coords: dict[str, Any] = {"time": np.arange(n_rec) * rec_dt, "run": rs.run_index.copy(),
                              "agent": np.arange(n_agents), "axis": ["x", "y", "z"]}
    if any(w == 4 for _, _, w, _, _ in layout):
        coords["rotor"] = np.arange(4)
    if any(w == 9 for _, _, w, _, _ in layout):
        coords["row"] = np.arange(3)
        coords["col"] = np.arange(3)
    for k, v in rs.labels().items():
        coords[k] = ("run", v)
    names = rs.composition.names
    coords["composition"] = ("run", np.array([" ".join(f"{st}={names[st]}" for st in
                                                       ("coordinate", "position", "attitude", "actuate", "vehicle"))
                                              for _ in range(n_runs)]))
    coords["kernel"] = ("run", np.array([kernel] * n_runs))
    ds = xr.Dataset(data, coords=coords)
    for k, u in units.items():
        ds[k].attrs["units"] = u
    for k, lab in comps.items():
        ds[k].attrs["components"] = lab
    ds["status_time"].attrs["units"] = "s"
    ds["horizon"].attrs["units"] = "s"
    ds["formation_offset"].attrs["units"] = "m"
    return ds


def _plan_vars_attrs(batch) -> tuple[dict, dict]:
    """The leader and formation plans (piecewise polynomials) and the obstacle map of the first group."""
    rs = next((g for g in batch.groups if g.plan.result is not None), batch.groups[0])
    lp = rs.plan
    vars_ = {"plan_breaks": (("plan_piece_edge",), rs.leader.breaks.copy()),
             "plan_coeffs": (("plan_piece", "axis", "plan_power"), rs.leader.coeffs.copy()),
             "formation_breaks": (("formation_piece_edge",), rs.h_breaks.copy()),
             "formation_coeffs": (("agent", "formation_piece", "axis", "formation_power"), rs.h_coeffs.copy())}
    attrs: dict[str, Any] = {"obstacles": json.dumps(np.asarray(lp.cylinders).tolist())}
    if lp.corridor is not None:
        attrs["corridor_path"] = json.dumps(lp.corridor.path.tolist())
        attrs["corridor_polytopes"] = json.dumps([h.tolist() for h in lp.corridor.polytopes])
        attrs["corridor_inflation_m"] = float(rs.runs[0].scenario.leader.corridor.inflation)
    if lp.result is not None:
        p = lp.result
        attrs["plan"] = json.dumps({"duration_s": p.total_duration, "pieces": int(len(p.durations)),
                                    "converged": p.converged, "iterations": p.iterations,
                                    "evaluations": p.evaluations, "message": p.message, "cost": p.cost,
                                    "planning_time_s": p.planning_time_s, "compile_time_s": lp.compile_time_s,
                                    "cost_terms": p.cost_terms})
    return vars_, attrs


def _concat(parts: list[xr.Dataset]) -> xr.Dataset:
    """Datasets of several groups along ``run``, in batch order (a channel absent from a group is NaN there)."""
    if len(parts) == 1:
        return parts[0]
    filled = _with_every_channel(parts)
    fast = _concat_same_layout(filled)
    if fast is not None:
        return fast
    return xr.concat(filled, dim="run", join="outer").sortby("run")


def _with_every_channel(parts: list[xr.Dataset]) -> list[xr.Dataset]:
    """The groups' datasets, each with every variable of any of them (NaN where a group has none) and the
    coordinates those need."""
    ref: dict[str, xr.DataArray] = {}
    for ds in parts:
        for k in ds.data_vars:
            ref.setdefault(k, ds[k])
    filled = []
    for ds in parts:
        missing = [k for k in ref if k not in ds.data_vars]
        if not missing:
            filled.append(ds)
            continue
        ds = ds.copy()
        for k in missing:
            r = ref[k]
            for d in r.dims:
                if d not in ds.dims and d in r.coords:
                    ds = ds.assign_coords({d: r[d].values})
            shape = tuple(ds.sizes[d] if d in ds.sizes else r.sizes[d] for d in r.dims)
            ds[k] = (r.dims, np.full(shape, np.nan))
            ds[k].attrs.update(r.attrs)
        filled.append(ds)
    return filled


def _concat_same_layout(parts: list[xr.Dataset]) -> xr.Dataset | None:
    """:func:`_concat` of groups with the same channels (a missing one filled with NaN), times and run-free
    coordinates, or ``None``.

    The same dataset as ``xr.concat(parts, "run").sortby("run")`` (tested against it; a variable of several
    dtypes takes their numpy promotion, as there), written with one copy of each variable into its batch-order
    place: xarray's concatenation and the sort copy every recorded channel twice and were 5.6 s of paper 000's
    Table-2 batch (670 MB of float32 channels, 2026-12-22)."""
    first = parts[0]
    names = list(first.data_vars)
    for ds in parts:
        if set(ds.data_vars) != set(names) or set(ds.coords) != set(first.coords):
            return None
        for k in names:
            a, b = ds[k], first[k]
            if "run" not in a.dims or a.dims != b.dims:
                return None
            if any(ds.sizes[d] != first.sizes[d] for d in a.dims if d != "run"):
                return None
        for k, c in ds.coords.items():
            if c.dims != first[k].dims:
                return None
            if "run" not in c.dims and not np.array_equal(c.values, first[k].values):
                return None
    run = np.concatenate([ds["run"].values for ds in parts])
    order = np.argsort(run, kind="stable")
    dest = np.empty_like(order)
    dest[order] = np.arange(order.size)
    cuts = np.cumsum([0] + [ds.sizes["run"] for ds in parts])
    n = int(cuts[-1])

    # each group's runs as blocks of consecutive batch positions (a batch's groups are usually a few blocks each:
    # slices copy whole blocks, where an index array copies one run's agents at a time)
    blocks = []
    for j in range(len(parts)):
        d = dest[cuts[j]:cuts[j + 1]]
        br = np.flatnonzero(np.diff(d) != 1) + 1
        lo = np.concatenate([[0], br])
        hi = np.concatenate([br, [d.size]])
        blocks.append([(int(a), int(b), int(d[a])) for a, b in zip(lo, hi, strict=True)])

    def placed(get, dims, dtype, shape_of) -> np.ndarray:
        ax = dims.index("run")
        shape = list(shape_of)
        shape[ax] = n
        out = np.empty(shape, dtype=dtype)
        pre = (slice(None),) * ax
        for j, ds in enumerate(parts):
            v = get(ds)
            for a, b, at in blocks[j]:
                out[pre + (slice(at, at + b - a),)] = v[pre + (slice(a, b),)]
        return out

    data = {}
    for k in names:
        v = first[k]
        dtype = np.result_type(*[ds[k].dtype for ds in parts])
        data[k] = xr.Variable(v.dims, placed(lambda ds, k=k: ds[k].values, v.dims, dtype, v.shape), dict(v.attrs))
    coords = {}
    for k, c in first.coords.items():
        if "run" in c.dims:
            dtype = np.result_type(*[ds[k].values for ds in parts])
            coords[k] = xr.Variable(c.dims, placed(lambda ds, k=k: ds[k].values, c.dims, dtype, c.shape),
                                    dict(c.attrs))
        else:
            coords[k] = c.variable
    return xr.Dataset(data, coords=coords, attrs=dict(first.attrs))


def simulate(runs, *, progress: bool = False, chunks: int = 50, kernel: str | None = None,
             strict: bool = False) -> xr.Dataset:
    """Simulate every run of a batch (or of one run set) and return the labelled recording.

    Parameters
    ----------
    runs
        A :class:`~quadswarm.scenarios.build.Batch` (``quadswarm.scenarios.build_run_set``) or one
        :class:`~quadswarm.scenarios.build.RunSet`.
    progress
        Show a progress bar (tqdm) over the time horizon.
    chunks
        Number of kernel calls the horizon is split into (only affects the progress bar).
    kernel
        Force a kernel (``"generated"``, ``"composed"``) instead of :func:`kernel_of`'s
        choice, for agreement tests and benchmarks.
    strict
        Raise :class:`~quadswarm.errors.DivergenceError` (naming the first failed run, its agent and
        time) instead of returning a result in which some run diverged.

    Returns
    -------
    xarray.Dataset
        Recorded channels with dims ``(time, run, agent, ...)``, per-run labels (``protocol,
        preset, range, draw``, batch axes, ``composition``, ``kernel``), per-run parameters
        (``position_law.kp``, ...), ``status``, ``status_time``, ``status_agent``; the plans
        (``plan_*``, ``formation_*``); attributes ``scenario`` (the scenario as given, JSON),
        ``quadswarm_version``, ``status_codes`` and, for a planned leader, the plan summary,
        obstacle map and corridor.
    """
    from ..scenarios.build import Batch
    batch = runs if isinstance(runs, Batch) else Batch(scenario=runs.scenario, groups=(runs,), runs=runs.runs)
    s = batch.scenario
    parts = [_simulate_group(g, progress=progress, chunks=chunks, kernel=kernel) for g in batch.groups]
    ds = _concat(parts)   # groups with different horizons: the shorter ones are NaN at the end
    if strict and (ds.status.values != 0).any():
        from ..errors import DivergenceError
        from .status import status_name
        k = int(np.flatnonzero(ds.status.values != 0)[0])
        n_bad = int((ds.status.values != 0).sum())
        run, agent, when = int(ds.run.values[k]), int(ds.status_agent.values[k]), float(ds.status_time.values[k])
        raise DivergenceError(f"{n_bad} of {ds.sizes['run']} runs diverged; first: run {run}, "
                              f"{status_name(int(ds.status.values[k]))} at t = {when:.3f} s, agent {agent}",
                              run=run, agent=agent, time=when)
    vars_, attrs = _plan_vars_attrs(batch)
    ds = ds.assign(vars_)   # one merge (a merge per variable cost ~1 ms each, a fifth of a short run's set-up)
    g0 = batch.groups[0]
    ds.attrs.update({
        "title": f"quadswarm result: {s.name}",
        "scenario": json.dumps(s.model_dump(mode="json")),
        "scenario_name": s.name,
        "quadswarm_version": __version__,
        "dt_s": g0.simulation.dt,
        "record_dt_s": float(ds.time.values[1] - ds.time.values[0]) if ds.sizes["time"] > 1 else g0.simulation.dt,
        "status_codes": json.dumps(STATUS_NAMES),
        **attrs,
    })
    return ds


#: |position| (m) beyond which a run the kernel reported ok is marked diverged (``check_recording``)
POSITION_BOUND_M = 1e6


def check_recording(rec: np.ndarray, layout: list[tuple], rec_dt: float, status: np.ndarray,
                    status_time: np.ndarray, status_agent: np.ndarray, *,
                    position_bound: float = POSITION_BOUND_M, block: int = 256) -> np.ndarray:
    """Mark runs the kernel reported ok whose recording is not a valid flight (in place).

    The kernels check the *state* for finiteness (and model bounds) at every step; this final
    check covers what they do not see: a non-finite value in any recorded channel (diagnostics
    included, or a float32 overflow) -> ``DIVERGED_RECORD_NONFINITE``, and a position of
    norm above ``position_bound`` -> ``DIVERGED_POSITION``, with the time and agent of the
    first such sample (non-finite first when both occur in the same sample).

    Parameters
    ----------
    rec : (T, R, A, C) float
        The recording (``NaN`` where a diverged run stopped; only ok runs are examined).
    layout
        ``(name, column, width, ...)`` of the channels in ``rec``'s last axis.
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
    ok = status == RUNNING
    found = np.zeros(status.shape, bool)
    if rec.size == 0 or not ok.any():
        return found
    pos, col = None, 0
    for name, _, w, *_ in layout:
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
                status[r] = DIVERGED_RECORD_NONFINITE if nonfinite[k, r, a] else DIVERGED_POSITION
                status_time[r] = (k0 + k) * rec_dt
                status_agent[r] = a
                found[r] = True
    return found


def _channel_slices(layout) -> dict[str, slice]:
    out, col = {}, 0
    for name, _, w, *_ in layout:
        out[name] = slice(col, col + w)
        col += w
    return out


def _first_lasting(mask: np.ndarray, n_min: int) -> tuple[int, int] | None:
    """First ``(sample, agent)`` at which ``mask (T, A)`` has been true for ``n_min`` consecutive samples."""
    if not mask.any():
        return None
    k = np.arange(mask.shape[0])[:, None]
    last_false = np.maximum.accumulate(np.where(mask, -1, k), axis=0)     # (T, A) latest sample with mask false
    hit = (k - last_false) >= max(n_min, 1)                               # run length up to and including k
    rows = np.flatnonzero(hit.any(axis=1))
    if not rows.size:
        return None
    return int(rows[0]), int(np.argmax(hit[rows[0]]))


def classify_runs(rec: np.ndarray, layout: list[tuple], rec_dt: float, rs, status: np.ndarray,
                  status_time: np.ndarray, status_agent: np.ndarray) -> np.ndarray:
    """Failures the kernels do not stop a run for, found in the recording of the runs still ``ok`` (in place).

    With the limits of ``simulation.divergence`` (docs/architecture.md, "Run status"):

    * ``DIVERGED_ATTITUDE_LOST`` -- the attitude error ``Psi`` (``attitude_error_psi``) above 1
      (more than 90 deg from the commanded attitude) for ``attitude_loss_s`` or longer;
    * ``DIVERGED_SATURATION`` -- every rotor command of a vehicle (``rotor_command_raw``) outside
      ``[rpm_min, rpm_max]`` for ``saturation_s`` or longer;
    * ``DIVERGED_FORMATION`` -- the formation error ``||(p_i - p_0) - h_i*||`` above ``formation_error_m``
      (``position``, ``reference_position``).

    The time is when the condition became lasting (s), the agent the first one that met it.
    Returns the ``(R,)`` runs marked now.
    """
    from .status import DIVERGED_ATTITUDE_LOST, DIVERGED_FORMATION, DIVERGED_SATURATION
    div = rs.simulation.divergence
    ch = _channel_slices(layout)
    found = np.zeros(status.shape, bool)
    ok = status == RUNNING
    if rec.size == 0 or not ok.any():
        return found
    t_samples = lambda s: max(1, int(math.ceil(s / rec_dt - 1e-9)) + 1)  # noqa: E731 - samples spanning s
    with np.errstate(invalid="ignore", over="ignore"):
        for r in np.flatnonzero(ok):
            events = []
            if "attitude_error_psi" in ch and div.attitude_loss_s is not None:
                psi = rec[:, r, :, ch["attitude_error_psi"]][..., 0]
                hit = _first_lasting(psi > 1.0, t_samples(div.attitude_loss_s))
                if hit is not None:
                    events.append((hit[0], hit[1], DIVERGED_ATTITUDE_LOST))
            if "rotor_command_raw" in ch and div.saturation_s is not None:
                lo = rs.params["actuate"][r][4]
                hi = rs.params["actuate"][r][5]
                w = rec[:, r, :, ch["rotor_command_raw"]]
                active = (w != 0.0).any(axis=0).any(axis=-1)                   # agents with commands
                sat = ((w < lo) | (w > hi)).all(axis=-1) & active[None, :]
                hit = _first_lasting(sat, t_samples(div.saturation_s))
                if hit is not None:
                    events.append((hit[0], hit[1], DIVERGED_SATURATION))
            if "position" in ch and "reference_position" in ch and div.formation_error_m is not None:
                p = rec[:, r, :, ch["position"]].astype(float)
                ref = rec[:, r, :, ch["reference_position"]].astype(float)
                e = np.linalg.norm((p[:, 1:] - p[:, :1]) - (ref[:, 1:] - ref[:, :1]), axis=-1)
                hit = _first_lasting(e > div.formation_error_m, 1)
                if hit is not None:
                    events.append((hit[0], hit[1] + 1, DIVERGED_FORMATION))
            if events:
                k, a, code = min(events)
                status[r], status_time[r], status_agent[r] = code, k * rec_dt, a
                found[r] = True
    return found
