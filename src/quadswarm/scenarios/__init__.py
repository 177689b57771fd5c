"""Scenario files: validated models, built-in YAML, and the run sets simulations need."""

from __future__ import annotations

from .loader import builtin_names, load_scenario, parse_scenario, scenario_to_yaml, with_overrides

__all__ = ["builtin_names", "load_scenario", "parse_scenario", "scenario_to_yaml", "with_overrides",
           "build_run_set"]


def build_run_set(s):
    """The batched run set of a scenario of either paper (``builder.build_runs`` / ``builder002.build_runs_002``)."""
    if s.paper == "002":
        from .builder002 import build_runs_002
        return build_runs_002(s)
    from .builder import build_runs
    return build_runs(s)
