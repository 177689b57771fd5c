"""The papers' experiments, reproduced through the pipeline into result files, figures and a report.

Sections: ``paper-000`` (:mod:`.paper000`), ``paper-002`` (:mod:`.paper002`), ``methods``
(:mod:`.methods`: the coordination methods of both papers on one vehicle), ``robustness``
(:mod:`.robustness`: the same methods on an imperfect network); on request only, ``tune``
(:mod:`.tuning`: the built-in tuning studies, minutes of searching).  This package depends
on :mod:`quadswarm.pipeline`; nothing in the pipeline, the CLI's ``run`` or the sweeps imports it.
"""

from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path

from .parts import Part, run_parts, run_side_by_side
from .report import write_report

__all__ = ["SECTIONS", "ON_REQUEST", "Part", "reproduce", "run_side_by_side"]

#: the default sections
SECTIONS = ("paper-000", "paper-002", "methods", "robustness")
#: sections run only when named
ON_REQUEST = ("tune",)


def _module(name: str):
    """The module of section ``name``: it defines ``parts(out, *, draws, progress, quiet) -> list[Part]`` and
    ``compose(out, results, seconds) -> str`` (results and seconds by part name)."""
    from importlib import import_module
    return import_module(f".{_MODULES[name]}", __name__)


_MODULES = {"paper-000": "paper000", "paper-002": "paper002", "methods": "methods", "robustness": "robustness",
            "tune": "tuning"}


def reproduce(out: Path, sections: list[str] | None = None, *, draws: int | None = None, progress: bool = True,
              quiet: bool = False, workers: int | None = None) -> Path:
    """Run the chosen sections (default all) into ``out`` and write ``out/report.md``; returns its path.

    Each section is a list of independent parts (:mod:`.parts`); ``workers`` (default: one per CPU, at most one
    per part) processes run the parts of all sections side by side, heaviest first, and each section's report
    text is composed here from its parts' results.  Each part writes its own files and seeds its own draws, so
    the results are the same bits with any number of workers.  With more than one worker the progress bars are
    off (the log lines stay): two processes' bars would overwrite each other."""
    from ..errors import ConfigError
    chosen = list(dict.fromkeys(sections or SECTIONS))          # a section named twice runs once
    for p in chosen:
        if p not in SECTIONS + ON_REQUEST:
            raise ConfigError("SECTION", f"unknown section {p!r}; choose from {list(SECTIONS + ON_REQUEST)}")
    if workers is not None and workers < 1:
        raise ConfigError("--workers", f"must be at least 1; got {workers}")
    plan = {name: _module(name).parts(out, draws=draws, progress=progress, quiet=quiet) for name in chosen}
    every = [part for name in chosen for part in plan[name]]
    n = min(len(every), workers if workers is not None else (os.cpu_count() or 1))
    if n > 1:
        every = [replace(p, kwargs={**p.kwargs, "progress": False}) if "progress" in p.kwargs else p for p in every]
    results, seconds = run_parts(every, n)
    if not quiet:
        print(f"[reproduce] {len(every)} parts on {n} worker(s): " + ", ".join(
            f"{sec}/{name} {t:.1f} s" for (sec, name), t in sorted(seconds.items(), key=lambda kv: -kv[1])), flush=True)
    texts = []
    for name in chosen:
        mine = [p.name for p in plan[name]]
        texts.append(_module(name).compose(out, {k: results[(name, k)] for k in mine},
                                           {k: seconds[(name, k)] for k in mine}))
    return write_report(out, texts)
