"""Scenario files: the stage schema, built-in YAML, and the batches simulations need."""

from __future__ import annotations

from .build import Batch, RunSet, build_run_set, expand_batch
from .loader import builtin_names, load_scenario, parse_scenario, scenario_to_yaml, with_overrides
from .schema import scenario_model

__all__ = ["builtin_names", "load_scenario", "parse_scenario", "scenario_to_yaml", "with_overrides",
           "build_run_set", "expand_batch", "scenario_model", "Batch", "RunSet"]
