"""The reproduction's unit of scheduling: a section is a list of independent *parts* and a *compose* step.

A :class:`Part` is one piece of a section's work that needs nothing from another part (a batch and the files it
writes, a study): ``fn(**kwargs)`` runs in a worker process and returns picklable data.  A section's compose
function turns its parts' results into its report text in the calling process.  :func:`run_parts` hands the
parts of all chosen sections to the workers heaviest first (``weight``: the part's measured seconds, warm cache,
one worker), so the workers finish at about the same time whichever section a part belongs to; with whole
sections as the unit, one worker ran paper 000's section alone while the other idled (docs/architecture.md,
"The reproduction's schedule").  Every part writes its own files and seeds its own draws, so the results are the
same bits with any number of workers and in any order.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

__all__ = ["Part", "compose_whole", "run_parts", "run_here", "run_side_by_side"]


@dataclass(frozen=True)
class Part:
    """One independent piece of a section: ``fn(**kwargs)`` (``fn`` module-level: it is pickled to a worker).

    ``weight`` is the part's expected cost (s, warm cache, measured): only the order the parts are handed out in
    depends on it, never a result."""

    section: str
    name: str
    fn: Callable[..., Any]
    kwargs: dict[str, Any] = field(default_factory=dict)
    weight: float = 1.0


def _timed(fn: Callable[..., Any], kwargs: dict[str, Any]) -> tuple[Any, float]:
    t0 = time.perf_counter()
    out = fn(**kwargs)
    return out, time.perf_counter() - t0


def run_parts(parts: list[Part], workers: int) -> tuple[dict[tuple[str, str], Any], dict[tuple[str, str], float]]:
    """Run ``parts`` by ``workers`` processes, heaviest first; returns their results and seconds by
    ``(section, name)``.  The first exception a part raises is raised here."""
    keys = [(p.section, p.name) for p in parts]
    if len(set(keys)) != len(keys):
        raise ValueError(f"two parts share a (section, name): {keys}")
    order = sorted(range(len(parts)), key=lambda k: -parts[k].weight)
    done = run_side_by_side(_timed, [(parts[k].fn, parts[k].kwargs) for k in order], workers)
    results = {keys[k]: r for k, (r, _) in zip(order, done, strict=True)}
    seconds = {keys[k]: s for k, (_, s) in zip(order, done, strict=True)}
    return results, seconds


def run_here(parts: list[Part], compose: Callable[[dict[str, Any], dict[str, float]], str]) -> str:
    """One section in this process: its parts one after another, then ``compose(results, seconds)`` (by part
    name)."""
    results, seconds = run_parts(parts, 1)
    return compose({k[1]: v for k, v in results.items()}, {k[1]: v for k, v in seconds.items()})


def compose_whole(out, results: dict[str, Any], seconds: dict[str, float]) -> str:
    """The compose step of a section that is one part, ``"all"``, returning its text."""
    return results["all"]


def run_side_by_side(fn, args: list[tuple], workers: int) -> list:
    """``[fn(*a) for a in args]``, in that order, by ``workers`` processes (``fn`` and the arguments picklable;
    ``workers <= 1``: in this process).  A free worker takes the next call in the list.  Spawned, not forked:
    forking a process that holds numba's threads is unsafe.  The first exception raised by a call is raised
    here."""
    if workers <= 1 or len(args) <= 1:
        return [fn(*a) for a in args]
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    from .._workers import one_blas_thread
    with one_blas_thread(), ProcessPoolExecutor(max_workers=workers,
                                                mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = [pool.submit(fn, *a) for a in args]
        return [f.result() for f in futures]
