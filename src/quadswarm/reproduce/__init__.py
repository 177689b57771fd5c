"""The papers' experiments, reproduced through the pipeline into result files, figures and a report.

Sections: ``paper-000`` (:mod:`.paper000`), ``paper-002`` (:mod:`.paper002`), ``methods``
(:mod:`.methods`: the coordination methods of both papers on one vehicle), ``robustness``
(:mod:`.robustness`: the same methods on an imperfect network); on request only, ``tune``
(:mod:`.tuning`: the built-in tuning studies, minutes of searching).  This package depends
on :mod:`quadswarm.pipeline`; nothing in the pipeline, the CLI's ``run`` or the sweeps imports it.
"""

from __future__ import annotations

import os
from pathlib import Path

from .report import write_report

__all__ = ["SECTIONS", "ON_REQUEST", "reproduce", "run_side_by_side"]

#: the default sections
SECTIONS = ("paper-000", "paper-002", "methods", "robustness")
#: sections run only when named
ON_REQUEST = ("tune",)


def _section(name: str, out: Path, draws: int | None, progress: bool, quiet: bool) -> str:
    """Run one section into ``out`` and return its part of the report (Markdown); picklable, for workers."""
    if name == "paper-000":
        from .paper000 import reproduce_paper000
        return reproduce_paper000(out, draws=draws, progress=progress, quiet=quiet)
    if name == "paper-002":
        from .paper002 import reproduce_paper002
        return reproduce_paper002(out, progress=progress, quiet=quiet)
    if name == "tune":
        from .tuning import reproduce_tuning
        return reproduce_tuning(out, progress=progress, quiet=quiet)
    if name == "methods":
        from .methods import reproduce_methods
        return reproduce_methods(out, progress=progress, quiet=quiet)
    from .robustness import reproduce_robustness
    return reproduce_robustness(out, progress=progress, quiet=quiet)


def reproduce(out: Path, sections: list[str] | None = None, *, draws: int | None = None, progress: bool = True,
              quiet: bool = False, workers: int | None = None) -> Path:
    """Run the chosen sections (default all) into ``out`` and write ``out/report.md``; returns its path.

    ``workers`` (default: one per CPU, at most one per section) processes run the sections side by side; each
    section writes its own files and seeds its own draws, so the results are the same bits with any number
    of workers.  With more than one worker the progress bars are off (the log lines stay): two processes'
    bars would overwrite each other."""
    from ..errors import ConfigError
    chosen = sections or list(SECTIONS)
    for p in chosen:
        if p not in SECTIONS + ON_REQUEST:
            raise ConfigError("SECTION", f"unknown section {p!r}; choose from {list(SECTIONS + ON_REQUEST)}")
    if workers is not None and workers < 1:
        raise ConfigError("--workers", f"must be at least 1; got {workers}")
    n = min(len(chosen), workers if workers is not None else (os.cpu_count() or 1))
    args = [(p, out, draws, progress if n <= 1 else False, quiet) for p in chosen]
    return write_report(out, run_side_by_side(_section, args, n))


def run_side_by_side(fn, args: list[tuple], workers: int) -> list:
    """``[fn(*a) for a in args]``, in that order, by ``workers`` processes (``fn`` and the arguments picklable;
    ``workers <= 1``: in this process).  Spawned, not forked: forking a process that holds numba's threads is
    unsafe.  The first exception raised by a call is raised here."""
    if workers <= 1 or len(args) <= 1:
        return [fn(*a) for a in args]
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = [pool.submit(fn, *a) for a in args]
        return [f.result() for f in futures]
