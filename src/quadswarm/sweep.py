"""Monte-Carlo and parameter sweeps: chunked, resumable, on local processes or a Dask cluster.

A sweep splits the runs of a scenario's run set into chunks of ``chunk_runs`` runs.  Each
chunk is one batched compiled simulation; its per-run metrics are written atomically to
``OUT/chunks/chunk_XXXXX.json`` together with a fingerprint of the scenario (standard JSON, the
encoding of ``metrics.json``: ``"inf"`` = not converged, ``null`` = NaN; :mod:`quadswarm.io.jsonfmt`).  A sweep that is
interrupted (Ctrl-C, a killed worker, a lost node) resumes where it stopped: chunks whose
file exists with the same fingerprint are not run again.  When every chunk is done the
per-run metrics are merged into ``OUT/metrics.json`` (and, for a paper-000 comparison,
``table2.csv`` and ``monte_carlo.csv``).

Executors: ``local`` (this process), ``processes`` (:class:`concurrent.futures.ProcessPoolExecutor`),
``dask`` (``dask.distributed``; install ``quadswarm[dask]``; pass a scheduler address to use
a cluster, otherwise a local cluster is started).  Only metrics travel back from the
workers, never time series, so a sweep over thousands of runs stays small.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__
from .errors import ConfigError
from .io.jsonfmt import decode, encode, read_json
from .io.results import atomic_write, write_json
from .scenarios import build_run_set

__all__ = ["build_run_set", "run_chunk", "run_sweep", "fingerprint", "n_runs_of"]


def fingerprint(s) -> str:
    """Hash of the resolved scenario and the package version: a chunk file is reused only if it matches."""
    text = json.dumps(s.model_dump(mode="json"), sort_keys=True) + __version__
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def n_runs_of(s) -> int:
    """Number of runs of a scenario's batch (without building them)."""
    from .scenarios.build import expand_batch
    from .scenarios.loader import parse_scenario
    return len(expand_batch(s, lambda d, src: parse_scenario(d, source=src)))


def run_chunk(scenario_json: str, idx: list[int]) -> list[dict]:
    """Simulate the runs ``idx`` of a scenario and return their metrics (picklable: for workers)."""
    from .analysis.metrics import run_metrics
    from .pipeline import metric_options
    from .scenarios.loader import parse_scenario
    from .sim.runner import simulate
    # the sweep checked the scenario's size (with its chunk size) before sending it here
    s = parse_scenario(json.loads(scenario_json), allow_large=True)
    batch = build_run_set(s, select=np.asarray(idx, dtype=int))
    ds = simulate(batch)
    rows = run_metrics(ds, **metric_options(s))
    for k, m in zip(idx, rows, strict=True):
        m["run"] = int(k)
    return rows


def _chunk_path(out: Path, k: int) -> Path:
    return out / "chunks" / f"chunk_{k:05d}.json"


def _load_chunk(path: Path, fp: str) -> list[dict] | None:
    try:
        data = read_json(path)
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict):
        return None
    if data.get("fingerprint") != fp:
        return None
    return data["runs"]


def run_sweep(s, out: str | Path, *, chunk_runs: int = 200, executor: str = "local", workers: int = 1,
              scheduler: str | None = None, progress: bool = False,
              on_chunk: Callable[[int, int], None] | None = None) -> dict[str, Any]:
    """Run (or resume) a sweep over every run of a scenario's run set.

    Parameters
    ----------
    s
        A validated scenario (a paper-000 ``comparison`` with Monte-Carlo draws is the typical case).
    out
        Output directory (chunk files, merged ``metrics.json``).
    chunk_runs
        Runs per chunk (one batched simulation each).
    executor
        ``"local"``, ``"processes"`` or ``"dask"``.
    workers
        Processes for ``"processes"`` (and workers of a local Dask cluster).
    scheduler
        Dask scheduler address (``tcp://host:8786``); ``None`` starts a local cluster.
    on_chunk
        Called as ``on_chunk(chunk_index, n_runs)`` after a chunk is computed (not for reused ones).

    Returns
    -------
    dict with ``runs`` (merged per-run metrics), ``chunks``, ``computed`` (chunk indices run
    now) and ``reused``.
    """
    if chunk_runs < 1:
        raise ConfigError("--chunk-runs", "must be >= 1")
    if executor not in ("local", "processes", "dask"):
        raise ConfigError("--executor", f"must be one of local, processes, dask; got {executor!r}")
    out = Path(out)
    (out / "chunks").mkdir(parents=True, exist_ok=True)
    n = n_runs_of(s)
    chunks = [list(range(a, min(a + chunk_runs, n))) for a in range(0, n, chunk_runs)]
    fp = fingerprint(s) + f"-c{chunk_runs}"  # a different chunking never reuses these files
    sj = json.dumps(s.model_dump(mode="json"))
    done: dict[int, list[dict]] = {}
    for k in range(len(chunks)):
        got = _load_chunk(_chunk_path(out, k), fp)
        if got is not None:
            done[k] = got
    todo = [k for k in range(len(chunks)) if k not in done]
    reused = sorted(done)

    def finish(k: int, rows: list[dict]) -> None:
        write_json({"fingerprint": fp, "chunk": k, "runs": rows}, _chunk_path(out, k))
        # keep what the file holds (NaN -> None): computed and reused chunks merge identically
        done[k] = decode(encode(rows))
        if on_chunk is not None:
            on_chunk(k, len(rows))

    bar = None
    if progress and todo:
        from tqdm import tqdm
        bar = tqdm(total=len(todo), unit="chunk", desc=f"sweep {s.name}", leave=False)
    try:
        if executor == "local" or not todo:
            for k in todo:
                finish(k, run_chunk(sj, chunks[k]))
                if bar is not None:
                    bar.update(1)
        elif executor == "processes":
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor, as_completed

            from ._workers import one_blas_thread
            # spawn, not fork: the compiled kernels use an OpenMP/TBB thread pool, unsafe across fork()
            ctx = multiprocessing.get_context("spawn")
            with one_blas_thread(), ProcessPoolExecutor(max_workers=max(1, workers), mp_context=ctx) as pool:
                futs = {pool.submit(run_chunk, sj, chunks[k]): k for k in todo}
                for f in as_completed(futs):
                    finish(futs[f], f.result())
                    if bar is not None:
                        bar.update(1)
        else:
            try:
                from dask.distributed import Client, LocalCluster, as_completed
            except ImportError:
                raise ConfigError("--executor", "dask is not installed: pip install 'quadswarm[dask]'") from None
            cluster = None if scheduler else LocalCluster(n_workers=max(1, workers), threads_per_worker=1,
                                                          processes=True, dashboard_address=None)
            client = Client(scheduler or cluster)
            try:
                futs = {client.submit(run_chunk, sj, chunks[k], pure=False): k for k in todo}
                rev = {f.key: k for f, k in futs.items()}
                for f in as_completed(list(futs)):
                    finish(rev[f.key], f.result())
                    if bar is not None:
                        bar.update(1)
            finally:
                client.close()
                if cluster is not None:
                    cluster.close()
    finally:
        if bar is not None:
            bar.close()
    runs = [m for k in sorted(done) for m in done[k]]
    summary: dict[str, Any] = {"scenario": s.name, "quadswarm_version": __version__, "fingerprint": fp,
                               "chunks": len(chunks), "runs": runs}
    if s.formation.adjacent_pairs and any(m.get("range") for m in runs):
        from .analysis.table2 import monte_carlo_csv, monte_carlo_stats, primary_key, table2_csv, table2_rows
        key = primary_key(s.metrics.epsilons)
        rows = table2_rows(runs, key)
        summary["table2"] = rows
        summary["monte_carlo"] = monte_carlo_stats(runs, key)
        atomic_write(out / "table2.csv", lambda p: p.write_text(table2_csv(rows)))
        atomic_write(out / "monte_carlo.csv", lambda p: p.write_text(monte_carlo_csv(summary["monte_carlo"])))
    write_json(summary, out / "metrics.json")
    return {"runs": runs, "chunks": len(chunks), "computed": todo, "reused": reused,
            "metrics_path": out / "metrics.json"}

