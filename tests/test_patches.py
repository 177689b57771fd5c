"""Scenario patches: an overlay applied after a run's batch values, to the runs whose labels match."""

import numpy as np
import pytest

from quadswarm.errors import ConfigError
from quadswarm.scenarios import build_run_set
from quadswarm.scenarios.build import expand_batch
from quadswarm.scenarios.loader import load_scenario, parse_scenario, with_overrides


def runs(s):
    return expand_batch(s, lambda d, src: parse_scenario(d, source=src))


def comparison():
    return load_scenario("paper-000-comparison")


def test_a_patch_reaches_the_runs_a_batch_axis_sets_the_whole_section_of():
    s = comparison()
    # a plain override is replaced by the protocol axis (it sets the whole coordination section) ...
    plain = with_overrides(s, {"coordination.alpha1": 2.5})
    assert {r.scenario.coordination.alpha1 for r in runs(plain) if r.labels["protocol"] == "fixed-time"} == {3.0}
    # ... a patch is applied after it, to the labelled runs only
    p = with_overrides(s, {"patches": [{"where": {"protocol": "fixed-time"}, "set": {"coordination.alpha1": 2.5}},
                                       {"where": {"range": ["(0,2)", "(3,5)"]}, "set": {"position_law.kp": 36.0}}]})
    before, after = runs(s), runs(p)
    assert len(after) == len(before)
    for a, b in zip(after, before, strict=True):
        assert a.labels == b.labels and a.draw == b.draw and a.seed == b.seed
        want_alpha = 2.5 if a.labels["protocol"] == "fixed-time" else getattr(b.scenario.coordination, "alpha1", None)
        assert getattr(a.scenario.coordination, "alpha1", None) == want_alpha
        want_kp = 36.0 if a.labels["range"] in ("(0,2)", "(3,5)") else b.scenario.position_law.kp
        assert a.scenario.position_law.kp == want_kp
        # nothing else changed
        da, db = a.scenario.model_dump(), b.scenario.model_dump()
        da["coordination"].pop("alpha1", None), db["coordination"].pop("alpha1", None)
        da["position_law"].pop("kp"), db["position_law"].pop("kp")
        assert da == db


def test_a_patch_that_changes_the_protocol_or_range_relabels_the_run():
    s = with_overrides(comparison(), {"patches": [
        {"where": {"protocol": "linear", "preset": "repro"}, "set": {"initial.range": [1, 4]}}]})
    for r in runs(s):
        if r.labels["protocol"] == "linear" and r.labels["preset"] == "repro":
            assert r.labels["range"] == "(1,4)" and list(r.scenario.initial.range) == [1, 4]
        else:
            assert r.labels["range"] != "(1,4)"


def test_a_patch_on_a_scenario_without_batch_equals_the_override():
    s = load_scenario("paper-002-open")
    one = with_overrides(s, {"batch": None})
    a = build_run_set(with_overrides(one, {"patches": [{"set": {"position_law.kp": 3.0}}]}))
    b = build_run_set(with_overrides(one, {"position_law.kp": 3.0}))
    np.testing.assert_array_equal(a.groups[0].x0, b.groups[0].x0)
    assert a.groups[0].params.keys() == b.groups[0].params.keys()
    for k in a.groups[0].params:
        np.testing.assert_array_equal(a.groups[0].params[k], b.groups[0].params[k])
    kp = [k for k in a.groups[0].params if k.startswith("position")]
    assert kp and not np.array_equal(a.groups[0].params[kp[0]],
                                     build_run_set(one).groups[0].params[kp[0]])   # the patch did change a row


@pytest.mark.parametrize("patch, field, words", [
    ({"where": {"protocol": "fixed"}, "set": {"coordination.alpha1": 1.0}}, "patches[0].where",
     "matches no run (the runs' labels: preset: ['paper-literal', 'paper-literal-ff', 'repro']; "
     "protocol: ['finite-time', 'fixed-time', 'linear']"),
    ({"where": {"protocol": "finite-time"}, "set": {"coordination.alpha1": 1.0}}, "patches[0]: coordination.alpha1",
     "unknown field"),
    ({"set": {"coordination.alpha1": -1.0}, "where": {"protocol": "fixed-time"}}, "patches[0]: coordination.alpha1",
     ""),
    ({"set": {}}, "patches[0].set", "at least 1"),
    ({"set": {"batch": []}}, "patches[0].set", "not name, batch or patches"),
])
def test_a_bad_patch_names_it(patch, field, words):
    with pytest.raises(ConfigError) as e:
        with_overrides(comparison(), {"patches": [patch]})
    assert field in str(e.value.field) and words in e.value.message, str(e.value)
