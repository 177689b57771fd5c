"""Tuning: gains and protocol parameters optimised over Monte-Carlo batches (``quadswarm tune``).

* :mod:`~quadswarm.tuning.space`: the search space file (parameters, objectives, constraints, sampler);
* :mod:`~quadswarm.tuning.objectives`: objectives and constraints from a batch's per-run metrics;
* :mod:`~quadswarm.tuning.study`: the Optuna search, one batched simulation per trial, resumable;
* :mod:`~quadswarm.tuning.results`: trials table, best setting, Pareto plot, re-simulation, report;
* :mod:`~quadswarm.tuning.studies`: the built-in studies (``quadswarm reproduce tune``).
"""

from .space import Space, load_space, parse_space
from .study import run_tuning

__all__ = ["Space", "load_space", "parse_space", "run_tuning"]
