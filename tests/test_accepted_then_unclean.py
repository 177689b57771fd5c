"""Scenarios the loader accepted that then failed uncleanly (found by a fuzzer).

Each is now either refused at load (exit 2, the field named) or runs to a clean end: metrics
without KeyError for channels that were not recorded, no numpy RuntimeWarning on the user's
terminal, no overflow from a long leader reference.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from quadswarm.cli import main
from quadswarm.io.jsonfmt import read_json
from quadswarm.scenarios import build_run_set
from quadswarm.scenarios.loader import load_scenario, with_overrides
from quadswarm.sim.runner import simulate


def run(tmp_path, scenario: str, *sets: str, figures: bool = False, extra: tuple = ()) -> tuple[int, str]:
    import contextlib
    import io

    err = io.StringIO()
    argv = ["run", scenario, "--out", str(tmp_path / "o"), "--quiet"] + ([] if figures else ["--no-figures"])
    for t in sets:
        argv += ["--set", t]
    argv += list(extra)
    with contextlib.redirect_stderr(err):
        code = main(argv)
    return code, err.getvalue()


def assert_refused(code: int, err: str, field: str) -> None:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2 and len(lines) == 1 and lines[0].startswith(f"error: {field}"), err


def test_a_long_paper002_leader_reference_does_not_overflow(tmp_path):
    code, err = run(tmp_path, "paper-002-open", "simulation.duration=0.05", "leader.duration=1e300")
    assert code == 0 and "internal error" not in err, err
    m = read_json(tmp_path / "o" / "metrics.json")
    assert m["runs"] and all(p["status"] == 0 for p in m["runs"])


@pytest.mark.parametrize("scenario", ["paper-000-feasibility", "paper-002-open"])
def test_an_empty_record_list_is_refused(tmp_path, scenario):
    assert_refused(*run(tmp_path, scenario, "simulation.duration=0.05", "simulation.record=[]"), "simulation.record")


@pytest.mark.parametrize("scenario,channels", [
    ("paper-002-open", "[velocity]"), ("paper-002-open", "[rotor_speed, attitude_error_psi]"),
    ("paper-000-feasibility", "[velocity]"), ("paper-000-comparison", "[thrust]")])
def test_metrics_skip_channels_that_were_not_recorded(tmp_path, scenario, channels):
    sets = ["simulation.duration=0.05", f"simulation.record={channels}"]
    extra = ("--draws", "1", "--only", "preset=repro") if scenario == "paper-000-comparison" else ()
    code, err = run(tmp_path, scenario, *sets, figures=True, extra=extra)
    assert code == 0 and "internal error" not in err and "Traceback" not in err, err
    m = read_json(tmp_path / "o" / "metrics.json")
    rows = m["runs"]
    assert rows and all("status" in r for r in rows)
    if "velocity" in channels or "thrust" in channels:
        assert all("final_formation_error_m" not in r for r in rows)


@pytest.mark.parametrize("sets,field", [
    (["leader.planner.v_max=1e-300"], "leader.planner.v_max"),
    (["leader.planner.v_max=1e-3"], "leader.planner.v_max"),              # 30 m at 1 mm/s: 30 000 s
    (["leader.planner.initial_speed=1e-300"], "leader.planner.initial_speed"),
])
def test_a_minco_leader_that_cannot_be_simulated_is_refused_before_planning(tmp_path, sets, field):
    assert_refused(*run(tmp_path, "paper-002-forest", "simulation.duration=0.05", *sets), field)


@pytest.mark.parametrize("transition,field", [
    ("{start: 1.0e+300, end: 2.0e+300, to: [[-1, 0, 0], [0.5, 0.8, 0], [0.5, -0.8, 0]]}", "formation.transition.end"),
    ("{start: 0, end: 1.0e-300, to: [[-1, 0, 0], [0.5, 0.8, 0], [0.5, -0.8, 0]]}", "formation.transition.end"),
])
def test_a_formation_transition_that_cannot_be_planned_is_refused(tmp_path, transition, field):
    assert_refused(*run(tmp_path, "paper-002-open", "simulation.duration=0.05", f"formation.transition={transition}"),
                   field)


def test_a_leader_reference_shorter_than_a_step_is_refused(tmp_path):
    assert_refused(*run(tmp_path, "paper-002-open", "simulation.duration=0.05", "leader.duration=1e-300"),
                   "leader.duration")


def _diverged_000():
    s = with_overrides(load_scenario("paper-000-feasibility"), {"simulation.duration": 6.0,
                                                               "simulation.attitude_limit_deg": 1.0})
    return s, simulate(build_run_set(s))


def test_metrics_of_diverged_and_far_runs_print_no_numpy_warnings(tmp_path):
    from quadswarm.analysis.metrics import run_metrics
    from quadswarm.pipeline import metric_options

    s, ds = _diverged_000()                           # NaN after the divergence, also after 5 s
    assert int(ds.status.values[0]) != 0
    s2 = with_overrides(load_scenario("paper-002-open"), {"simulation.duration": 0.05, "vehicle.mass": 1e-300})
    ds2 = simulate(build_run_set(s2))
    pos = ds2.position.values.copy()
    pos[-1, 0, 1] = 1e300                              # a norm that overflows
    ds2 = ds2.assign(position=(ds2.position.dims, pos))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m = run_metrics(ds, **metric_options(s))
        pm = run_metrics(ds2, **metric_options(s2))
    assert math.isinf(m[0]["convergence_time_s@0.05"])
    assert pm and all(np.isnan(p["final_formation_error_m"]) for p in pm)


def test_cli_run_of_a_diverging_scenario_prints_only_its_warnings(tmp_path):
    # a formation vector of 1e300 m overflowed a norm in the metrics: numpy printed a RuntimeWarning
    code, err = run(tmp_path, "paper-002-open", "simulation.duration=0.05",
                    "formation.offsets=[[-1, 0, 0], [0.5, 1.0e+300, 0], [0.5, -0.866, 0]]")
    assert code == 1                                  # every run diverged (non-finite record)
    assert "RuntimeWarning" not in err
    assert all(ln.startswith("warning: run ") for ln in err.splitlines() if ln.strip()), err


def test_a_batch_of_two_durations_measures_each_run_on_its_own_horizon():
    """A batch axis over simulation.duration: the shorter run's records are NaN after its horizon (one shared time
    axis), and its final formation error was NaN in an ok run (the independent fuzzer).  Its metrics now equal
    those of the same run simulated alone."""
    from quadswarm.analysis.metrics import run_metrics
    from quadswarm.pipeline import metric_options

    s = with_overrides(load_scenario("paper-000-feasibility"),
                       {"simulation.record": ["position", "reference_position"]})
    both = with_overrides(s, {"batch": [{"axes": [{"name": "horizon_axis", "field": "simulation.duration",
                                                    "values": [0.6, 1.0]}]}]})
    ds = simulate(build_run_set(both))
    assert (ds.status.values == 0).all() and ds.horizon.values.tolist() == pytest.approx([0.6, 1.0])
    assert np.isnan(ds.position.values[-1, 0]).all()                     # padding after the shorter horizon
    m = run_metrics(ds, **metric_options(both))
    alone = run_metrics(simulate(build_run_set(with_overrides(s, {"simulation.duration": 0.6}))), **metric_options(s))
    for key in ("final_formation_error_m", "formation_time_s@0.05", "final_adjacent_distance_error_m",
                "convergence_time_s@0.05", "velocity_consensus_time_s"):
        if key in alone[0]:
            assert m[0][key] == alone[0][key], key
    assert math.isfinite(m[0]["final_formation_error_m"])


def test_a_batch_recorded_at_two_rates_is_refused():
    """Runs of one batch share one time axis: two record periods would interleave NaN into every run."""
    from quadswarm.errors import ConfigError
    s = with_overrides(load_scenario("paper-000-feasibility"),
                       {"batch": [{"axes": [{"name": "rate_axis", "field": "simulation.record_rate_hz",
                                             "values": [100.0, 50.0]}]}]})
    with pytest.raises(ConfigError) as e:
        build_run_set(s)
    assert e.value.field == "simulation.record_rate_hz"
