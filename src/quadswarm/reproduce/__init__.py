"""The papers' experiments, reproduced through the pipeline into result files, figures and a report.

Sections: ``paper-000`` (:mod:`.paper000`), ``paper-002`` (:mod:`.paper002`), ``methods``
(:mod:`.methods`: the coordination methods of both papers on one vehicle), ``robustness``
(:mod:`.robustness`: the same methods on an imperfect network).  This package depends
on :mod:`quadswarm.pipeline`; nothing in the pipeline, the CLI's ``run`` or the sweeps imports it.
"""

from __future__ import annotations

from pathlib import Path

from .report import write_report

__all__ = ["SECTIONS", "reproduce"]

SECTIONS = ("paper-000", "paper-002", "methods", "robustness")


def reproduce(out: Path, sections: list[str] | None = None, *, draws: int | None = None, progress: bool = True,
              quiet: bool = False) -> Path:
    """Run the chosen sections (default all) into ``out`` and write ``out/report.md``; returns its path."""
    from ..errors import ConfigError
    chosen = sections or list(SECTIONS)
    for p in chosen:
        if p not in SECTIONS:
            raise ConfigError("SECTION", f"unknown section {p!r}; choose from {list(SECTIONS)}")
    parts = []
    for p in chosen:
        if p == "paper-000":
            from .paper000 import reproduce_paper000
            parts.append(reproduce_paper000(out, draws=draws, progress=progress, quiet=quiet))
        elif p == "paper-002":
            from .paper002 import reproduce_paper002
            parts.append(reproduce_paper002(out, progress=progress, quiet=quiet))
        elif p == "methods":
            from .methods import reproduce_methods
            parts.append(reproduce_methods(out, progress=progress, quiet=quiet))
        else:
            from .robustness import reproduce_robustness
            parts.append(reproduce_robustness(out, progress=progress, quiet=quiet))
    return write_report(out, parts)
