"""`paper-002-forest`: MINCO leader through the forest, formation tracking (spec 002 checks 16-18)."""

import json

import numpy as np
import pytest

from quadswarm.analysis.clearance import clearance_series
from quadswarm.analysis.metrics import formation_error
from quadswarm.cli import main
from quadswarm.scenarios import build_run_set
from quadswarm.scenarios.batching import restrict
from quadswarm.scenarios.loader import load_scenario, with_overrides
from quadswarm.sim.runner import simulate


@pytest.fixture(scope="module")
def forest_run():
    s = load_scenario("paper-002-forest")
    rs = build_run_set(s).groups[0]
    ds = simulate(rs)
    return rs, ds


@pytest.mark.slow
def test_hummingbird_checks_16_to_18(forest_run):
    rs, ds = forest_run
    s = rs.runs[0].scenario
    r = list(ds.preset.values).index("hummingbird")
    t = ds.time.values
    fe = formation_error(ds.position, ds.reference_position)[:, r]
    assert ds.status.values[r] == 0
    # check 16
    assert fe[(t >= 30) & (t <= 35)].mean() <= 0.3
    assert fe[t >= 25].max() <= 0.15 * fe[t <= 5].max()
    # check 17: the leader reaches the goal (the plan ends before 35 s)
    assert rs.plan.result.total_duration <= 35.0
    assert np.linalg.norm(ds.position.values[-1, r, 0] - np.asarray(s.leader.goal)) <= 0.3
    # check 18: leader >= r_inf - 0.3 from the raw cylinders, every follower >= 0.25 m
    lead, fol = clearance_series(ds, rs.plan.cylinders, s.leader.corridor.inflation)
    assert np.nanmin(lead[:, r]) >= -0.3
    assert np.nanmin(fol[:, r]) >= 0.25


@pytest.mark.slow
def test_simulation_covers_the_plan(forest_run):
    rs, ds = forest_run
    assert ds.time.values[-1] >= max(35.0, rs.plan.result.total_duration + 2.0) - 1e-9
    assert json.loads(ds.attrs["plan"])["converged"] is True
    assert len(json.loads(ds.attrs["obstacles"])) == 100


@pytest.mark.slow
def test_run_forest_metrics_json(tmp_path):
    out = tmp_path / "f"
    assert main(["run", "paper-002-forest", "--out", str(out), "--quiet", "--no-figures",
                 "--set", "simulation.duration=5", "--set", "simulation.extend_to_plan_s=null"]) == 0
    m = json.loads((out / "metrics.json").read_text())
    for k in ("duration_s", "planning_time_s", "compile_time_s", "converged"):
        assert k in m["plan"], k
    for p in m["runs"]:
        for k in ("min_leader_clearance_inflated_m", "min_follower_clearance_m", "leader_goal_error_m",
                  "final_formation_error_m"):
            assert k in p, k


def test_forest_without_a_path_is_a_clear_error(capsys, tmp_path):
    wall = [[0.0, float(y), 0.5] for y in np.arange(-25.0, 25.5, 0.8)]   # across the whole map
    code = main(["run", "paper-002-forest", "--out", str(tmp_path / "x"), "--quiet",
                 "--set", "obstacles.kind=cylinders", "--set", f"obstacles.cylinders={json.dumps(wall)}",
                 "--set", "leader.corridor.resolution=0.25"])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("error: obstacles"), err
    assert not (tmp_path / "x" / "result.nc").exists()


@pytest.mark.slow
def test_formation_change_in_flight():
    """Triangle radius 1.0 -> 0.5 between t = 10 and 15 s (scenario option, Corollary 1 with K = 1)."""
    s = load_scenario("paper-002-open")
    small = [[-0.5, 0.0, 0.0], [0.25, 0.433, 0.0], [0.25, -0.433, 0.0]]
    s = restrict(with_overrides(s, {"formation.transition": {"start": 10.0, "end": 15.0, "to": small},
                                    "simulation.duration": 20.0}), preset=["hummingbird"])
    ds = simulate(build_run_set(s))
    t = ds.time.values
    h = ds.formation_reference.values[:, 0, 1:]
    np.testing.assert_allclose(h[t <= 10.0][-1], s.formation.offsets, atol=1e-12)
    np.testing.assert_allclose(h[t >= 15.0][0], small, atol=1e-12)
    p = ds.position.values[:, 0]
    radius = np.linalg.norm(p[:, 1:] - p[:, :1], axis=-1)
    assert np.allclose(radius[(t > 8) & (t < 10)], 1.0, atol=0.02)
    assert np.allclose(radius[t > 18], 0.5, atol=0.02)
    assert formation_error(ds.position, ds.reference_position)[t >= 10, 0].max() < 0.05   # tracked through the change
