"""Objectives and constraints of a tuning trial, on per-run metric rows whose answers are known by hand."""

import math

import numpy as np
import pytest

from quadswarm.errors import ConfigError
from quadswarm.tuning.objectives import constraint_values, measure, metric_values, reduce
from quadswarm.tuning.space import Constraint, Objective, parse_objective, parse_space

T = "convergence_time_s@0.05"


def rows():
    """Two protocols x two ranges x two draws; settling times chosen so every statistic is exact."""
    out = []
    times = {("fixed-time", "(0,2)"): [2.0, 3.0], ("fixed-time", "(10,20)"): [4.0, 5.0],
             ("finite-time", "(0,2)"): [2.5, 3.5], ("finite-time", "(10,20)"): [9.0, math.inf]}
    for (proto, rng), ts in times.items():
        for d, t in enumerate(ts):
            out.append({"protocol": proto, "range": rng, "draw": d, "status": 0, T: t,
                        "min_pairwise_distance_m": 1.0 + d, "closer_than_two_arm_lengths": d == 1})
    return out


def test_statistics_of_the_selected_runs():
    r = rows()
    ft = {"protocol": "fixed-time"}
    assert measure(r, Objective(metric=T, stat="mean", where=ft), 15.0) == 3.5
    assert measure(r, Objective(metric=T, stat="median", where=ft), 15.0) == 3.5
    assert measure(r, Objective(metric=T, stat="max", where=ft), 15.0) == 5.0
    assert measure(r, Objective(metric=T, stat="min"), 15.0) == 2.0
    # the 75th percentile of (2, 3, 4, 5) with linear interpolation: 3 + 0.25 * (4 - 3) ... numpy's
    assert measure(r, Objective(metric=T, stat="q75", where=ft), 15.0) == pytest.approx(np.quantile([2, 3, 4, 5], 0.75))
    assert measure(r, Objective(metric="closer_than_two_arm_lengths", stat="count"), 15.0) == 4
    assert measure(r, Objective(metric="closer_than_two_arm_lengths", stat="fraction"), 15.0) == 0.5


def test_spread_over_ranges_is_the_ratio_of_the_group_medians_minus_one():
    # fixed-time: median 2.5 in (0,2), 4.5 in (10,20) -> 4.5 / 2.5 - 1 = 0.8
    o = Objective(metric=T, stat="spread", over="range", where={"protocol": "fixed-time"})
    assert measure(rows(), o, 15.0) == pytest.approx(0.8, rel=1e-15)
    o = Objective(metric=T, stat="spread", over="range", group_stat="max", where={"protocol": "fixed-time"})
    assert measure(rows(), o, 15.0) == pytest.approx(5.0 / 3.0 - 1.0, rel=1e-15)


def test_a_time_that_never_settled_counts_as_twice_the_horizon():
    v = metric_values(rows(), T, censor=30.0)
    assert v[-1] == 30.0 and np.isfinite(v).all()
    o = Objective(metric=T, stat="max", where={"protocol": "finite-time"})
    assert measure(rows(), o, 15.0) == 30.0
    assert measure(rows(), o.model_copy(update={"censor": 99.0}), 15.0) == 99.0


def test_a_diverged_run_counts_as_diverged_and_its_metrics_as_censored():
    r = rows()
    r[0]["status"] = 3
    assert measure(r, Objective(metric="diverged", stat="count"), 15.0) == 1
    assert metric_values(r, T, censor=30.0)[0] == 30.0
    # a metric without a censor: a diverged run's value is NaN, so is the mean
    assert math.isnan(reduce(metric_values(r, "min_pairwise_distance_m", censor=None), "mean"))


def test_constraint_signs_follow_optunas_convention():
    r = rows()
    ft = {"protocol": "fixed-time"}
    c = constraint_values(r, [Constraint(metric=T, stat="max", where=ft, max=6.0),
                              Constraint(metric=T, stat="max", where=ft, max=4.0),
                              Constraint(metric="min_pairwise_distance_m", stat="min", min=1.5)], 15.0)
    assert c == [-1.0, 1.0, 0.5]


def test_a_constraint_that_cannot_be_measured_is_violated():
    r = rows()
    for m in r:
        m["status"] = 2       # every run diverged: no saturation fraction to measure
    c = constraint_values(r, [Constraint(metric="min_pairwise_distance_m", stat="min", min=0.5)], 15.0)
    assert c == [math.inf]


def test_faster_in_every_group_compares_the_group_statistics():
    r = rows()
    c = Constraint(metric=T, stat="median", over="range", where={"protocol": "fixed-time"},
                   less_than={"protocol": "finite-time"})
    # per range: fixed 2.5 vs finite 3.0, fixed 4.5 vs finite (9 + 30) / 2 = 19.5: worst gap -0.5
    assert constraint_values(r, [c], 15.0) == [pytest.approx(-0.5)]
    r[0][T] = 10.0  # fixed-time (0,2) median becomes 6.5 > 3.0: infeasible by 3.5
    assert constraint_values(r, [c], 15.0) == [pytest.approx(3.5)]
    c2 = c.model_copy(update={"margin": 4.0})
    assert constraint_values(r, [c2], 15.0) == [pytest.approx(7.5)]


def test_an_unknown_metric_or_label_is_a_config_error_naming_it():
    with pytest.raises(ConfigError, match="'settle' is not a metric.*convergence_time_s@0.05"):
        measure(rows(), Objective(metric="settle"), 15.0)
    with pytest.raises(ConfigError, match="no run matches"):
        measure(rows(), Objective(metric=T, where={"protocol": "linear"}), 15.0)
    with pytest.raises(ConfigError, match="'shape' is not a label"):
        measure(rows(), Objective(metric=T, stat="spread", over="shape"), 15.0)


def test_command_line_objectives():
    assert parse_objective("q90:" + T) == {"stat": "q90", "metric": T}
    assert parse_objective("maximize:min:min_pairwise_distance_m:protocol=fixed-time|linear") == {
        "direction": "maximize", "stat": "min", "metric": "min_pairwise_distance_m",
        "where": {"protocol": ["fixed-time", "linear"]}}
    assert parse_objective(f"spread:{T}:over=range:group=max:censor=40") == {
        "stat": "spread", "metric": T, "over": "range", "group_stat": "max", "censor": 40.0}
    for bad in ("median", "q90:x:protocol", "max:x:censor=a"):
        with pytest.raises(ConfigError, match="--objective"):
            parse_objective(bad)


P = {"field": "coordination.alpha1", "low": 0.5, "high": 5.0}
O = [{"metric": T}]


@pytest.mark.parametrize("data, field, words", [
    ({"parameters": [{**P, "low": 5.0}], "objectives": O}, "parameters[0]", "low must be < high"),
    ({"parameters": [{**P, "choices": [1, 2]}], "objectives": O}, "parameters[0]", "either low and high"),
    ({"parameters": [{"fields": ["a", "b"], "choices": [[1]]}], "objectives": O}, "parameters[0]", "list of 2"),
    ({"parameters": [{**P, "log": True, "low": 0.0}], "objectives": O}, "parameters[0]", "low > 0"),
    ({"parameters": [P, P], "objectives": O}, "space", "unique"),
    ({"parameters": [P], "objectives": [{"metric": T, "stat": "worst"}]}, "objectives[0]", "qNN"),
    ({"parameters": [P], "objectives": [{"metric": T, "stat": "spread"}]}, "objectives[0]", "needs over"),
    ({"parameters": [P], "objectives": O, "constraints": [{"metric": T, "max": 1, "min": 0}]}, "constraints[0]",
     "exactly one of max"),
    ({"parameters": [P], "objectives": O, "constraints": [{"metric": T, "max": 1}], "sampler": {"name": "cmaes"}},
     "space", "cmaes takes one objective and no constraints"),
    ({"parameters": [], "objectives": O}, "parameters", "at least 1"),
    ({"parameters": [P], "objectives": O, "trials": 0}, "trials", "greater than or equal to 1"),
    ({"parameters": [P], "objectives": O, "speed": 3}, "speed", ""),
])
def test_a_bad_space_names_the_field(data, field, words):
    with pytest.raises(ConfigError) as e:
        parse_space(data)
    assert field in e.value.field and words in e.value.message


def test_choices_map_back_to_their_values():
    sp = parse_space({"parameters": [{"fields": ["coordination.p", "coordination.q"], "choices": [[2, 3], [4, 5]]},
                                     {"field": "coordination.mapping", "choices": ["M1", "M3"]}], "objectives": O})
    pq, m = sp.parameters
    assert pq.choice_labels() == ["[2,3]", "[4,5]"]
    assert pq.overlay("[4,5]") == {"coordination.p": 4, "coordination.q": 5}
    assert m.overlay('"M3"') == {"coordination.mapping": "M3"}


def test_certificate_metrics_agree_with_the_certificate_report():
    from quadswarm.analysis.certificates import certificate_metrics, certify
    from quadswarm.scenarios import build_run_set
    from quadswarm.scenarios.loader import load_scenario
    s = load_scenario("paper-002-open")
    batch = build_run_set(s)
    per_run = certificate_metrics(batch)
    cert = certify(s, batch)["runs"]
    assert [c["theorem2_ok"] for c in per_run] == [cert[p]["theorem2"]["ok"] for p in ("paper", "hummingbird")]
    assert [c["theorem2_failed_conditions"] for c in per_run] == \
        [len(cert[p]["theorem2"]["failed"]) for p in ("paper", "hummingbird")]
    # the printed gains fail Theorem 2 (docs/paper-002.md): the metric says so
    assert per_run[0]["theorem2_ok"] is False and per_run[0]["theorem2_failed_conditions"] >= 1
    # a composition the theorems are not about has no certificate
    assert set(certificate_metrics(build_run_set(load_scenario("paper-000-feasibility")))) == {None}


def test_a_statistic_over_groups_is_the_worst_group_in_the_direction_that_matters():
    r = rows()
    ft = {"protocol": "fixed-time"}
    # per range, max of the fixed-time times: (0,2) -> 3, (10,20) -> 5
    o = Objective(metric=T, stat="max", over="range", where=ft)
    assert measure(r, o, 15.0, "max") == 5.0
    assert constraint_values(r, [Constraint(metric=T, stat="max", over="range", where=ft, max=4.0)], 15.0) == [1.0]
    # a lower bound looks at the worst (smallest) group: min distance 1.0 in both groups of draw 0
    c = Constraint(metric="min_pairwise_distance_m", stat="max", over="range", where=ft, min=1.5)
    assert constraint_values(r, [c], 15.0) == [-0.5]      # every range's max is 2.0
    c = Constraint(metric="min_pairwise_distance_m", stat="min", over="range", where=ft, min=1.5)
    assert constraint_values(r, [c], 15.0) == [0.5]       # every range's min is 1.0: violated by 0.5
    # a diverged-run count per range: one diverged run in one range is enough to violate
    r[0]["status"] = 1
    assert constraint_values(r, [Constraint(metric="diverged", stat="count", over="range", max=0)], 15.0) == [1.0]


def test_count_and_fraction_leave_out_runs_whose_metric_is_unknown_but_keep_certificates():
    r = rows()
    for m in r:
        m["theorem2_ok"] = True
    r[1]["status"] = 2                         # diverged: its flight metrics are unknown, its certificate is not
    assert measure(r, Objective(metric="closer_than_two_arm_lengths", stat="fraction"), 15.0) == 3 / 7
    assert measure(r, Objective(metric="theorem2_ok", stat="fraction"), 15.0) == 1.0


def test_a_spread_of_equal_groups_is_zero_and_of_a_zero_group_infinite():
    r = [{"range": g, "status": 0, "x": v} for g, v in (("a", 0.0), ("b", 0.0))]
    assert measure(r, Objective(metric="x", stat="spread", over="range"), 15.0) == 0.0
    r[1]["x"] = 1.0
    assert measure(r, Objective(metric="x", stat="spread", over="range"), 15.0) == math.inf


def test_a_comparison_with_no_runs_on_one_side_is_a_config_error():
    c = Constraint(metric=T, stat="median", where={"protocol": "fixed-time"}, less_than={"protocol": "linear"})
    with pytest.raises(ConfigError, match="no run matches"):
        constraint_values(rows(), [c], 15.0)


@pytest.mark.parametrize("extra, words", [
    ({"integer": True, "low": 1, "high": 9, "step": 0.5}, "must be an integer"),
    ({"log": True, "step": 0.1}, "cannot be log-uniform"),
])
def test_a_grid_that_optuna_would_refuse_is_named(extra, words):
    with pytest.raises(ConfigError, match=words):
        parse_space({"parameters": [{**P, **extra}], "objectives": O})
