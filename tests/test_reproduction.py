"""Paper 000 reproduction: spec 000 Sec. 11 acceptance criteria 1-4 on the `repro` preset.

The reference numbers are the spec's (computed by two independent implementations, spec
Sec. 11 and 13), not outputs of this code.  Tolerance on deterministic values: +-0.05 s
(spec 13.1 item 1); Monte-Carlo means over 20 draws: +-0.1 s (sd of the draws is 0.1-0.5 s
and the spec's implementations used dt = 1-2 ms).
"""

import csv
import io

import numpy as np
import pytest

from quadswarm.analysis.metrics import run_metrics
from quadswarm.analysis.table2 import (
    RANGES,
    criteria_comparison,
    criterion_feasibility,
    monte_carlo_stats,
    table2_csv,
    table2_rows,
)
from quadswarm.scenarios import build_run_set as build_runs
from quadswarm.scenarios.batching import restrict, with_draws
from quadswarm.scenarios.loader import load_scenario, with_overrides
from quadswarm.sim.runner import simulate

# the reference implementations' values at a converged step (0.25 ms; the repro preset runs at 0.5 ms,
# where the step-size study shows every cell within 0.01 s of its value at 0.25 ms)
SPEC_DET = {"fixed-time": [0.89, 1.67, 2.67, 3.66], "finite-time": [2.96, 6.17, 9.49, 12.03]}
SPEC_MC20 = {"fixed-time": [0.89, 1.70, 2.71, 3.66], "finite-time": [3.62, 6.23, 9.46, 12.16]}


@pytest.fixture(scope="module")
def comparison():
    s = restrict(with_draws(load_scenario("paper-000-comparison"), 20), preset=["repro"],
                 protocol=["fixed-time", "finite-time"])
    s = with_overrides(s, {"simulation.record": ["position"]})
    ds = simulate(build_runs(s))
    m = run_metrics(ds, pairs=s.formation.adjacent_pairs, d_star=s.formation.adjacent_distance)
    return ds, m


@pytest.mark.slow
def test_deterministic_table2_matches_the_spec_reference(comparison):
    _, m = comparison
    rows = table2_rows(m)
    for proto, ref in SPEC_DET.items():
        got = [next(r["convergence_time_s"] for r in rows if r["protocol"] == proto and r["range"] == rg)
               for rg in RANGES]
        np.testing.assert_allclose(got, ref, atol=0.05 + 1e-9, err_msg=proto)


@pytest.mark.slow
def test_monte_carlo_means_match_the_independent_reimplementation(comparison):
    _, m = comparison
    mc = monte_carlo_stats(m)
    for proto, ref in SPEC_MC20.items():
        got = [next(x["mean_s"] for x in mc if x["protocol"] == proto and x["range"] == rg) for rg in RANGES]
        np.testing.assert_allclose(got, ref, atol=0.1, err_msg=proto)
        assert all(x["not_converged"] == 0 for x in mc if x["protocol"] == proto)


@pytest.mark.slow
def test_acceptance_criteria_1_to_3_hold_for_repro(comparison):
    ds, m = comparison
    assert np.all(ds.status.values == 0)
    rows = table2_rows(m)
    crit = criteria_comparison(rows, monte_carlo_stats(m), m, preset="repro")
    failed = [c for c in crit if not c["passed"]]
    assert not failed, failed
    parsed = list(csv.DictReader(io.StringIO(table2_csv(rows))))
    assert list(parsed[0]) == ["range", "protocol", "preset", "convergence_time_s", "paper_s"]
    cell = next(r for r in parsed if r["range"] == "(10,20)" and r["protocol"] == "finite-time")
    assert cell["paper_s"] == "inf" and abs(float(cell["convergence_time_s"]) - 12.03) <= 0.05


@pytest.mark.slow
def test_criterion_4_feasibility_repro():
    s = load_scenario("paper-000-feasibility")
    ds = simulate(build_runs(s))
    m = run_metrics(ds, pairs=s.formation.adjacent_pairs, d_star=1.0)[0]
    c = criterion_feasibility(m)
    assert c["passed"], c
    # spec Sec. 9/5.4: after the t = 3 s and t = 12 s switches the adjacent distances keep a
    # residual of 0.005-0.008 m (no leader-acceleration feed-forward), below 0.01 m
    assert m["max_adjacent_distance_error_after_5s_m"] < 0.01
    # "slightly affects the pitch and roll": a few degrees, against 70-80 deg during the approach
    assert m["max_tilt_after_5s_deg"] < 3.0 and m["max_tilt_deg"] > 30.0


def test_criteria_functions_detect_failures():
    """The criteria can fail: a table in which fixed-time grows like finite-time is refused."""
    rows = []
    for proto, vals in (("fixed-time", [1.0, 3.0, 6.0, 9.0]), ("finite-time", [3.0, 6.0, 9.0, 12.0])):
        for rg, v in zip(RANGES, vals, strict=True):
            rows.append({"range": rg, "protocol": proto, "preset": "repro", "convergence_time_s": v})
    crit = {c["criterion"][:1]: c["passed"] for c in criteria_comparison(rows, [])}
    assert crit == {"1": False, "2": True, "3": True}
    rows[7]["convergence_time_s"] = 0.5  # finite-time (10,20) faster than fixed-time
    crit = {c["criterion"][:1]: c["passed"] for c in criteria_comparison(rows, [])}
    assert crit["2"] is False and crit["3"] is False
    bad = criterion_feasibility({"status": 0, "velocity_consensus_time_s": 2.5, "formation_time_s@0.05": 1.0})
    assert not bad["passed"]
