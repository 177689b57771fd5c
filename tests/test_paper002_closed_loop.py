"""Paper 002 closed loop on `paper-002-open` (spec 002 Sec. 9.2 checks 16, 19, 20, 21).

Thresholds are the spec's (recommended tolerances, set from two independent sanity runs);
none of them is an output of this code.
"""

import math

import numpy as np
import pytest

from quadswarm import pipeline
from quadswarm.analysis.metrics import formation_error
from quadswarm.cli import main
from quadswarm.io.jsonfmt import read_json
from quadswarm.scenarios import build_run_set
from quadswarm.scenarios.loader import load_scenario
from quadswarm.sim.runner import simulate


@pytest.fixture(scope="module")
def open_run():
    s = load_scenario("paper-002-open")
    ds = simulate(build_run_set(s))
    return s, ds


@pytest.mark.slow
def test_check16_paper_preset_converges_slowly(open_run):
    s, ds = open_run
    r = list(ds.preset.values).index("paper")
    t = ds.time.values
    fe = formation_error(ds.position, ds.reference_position)[:, r]
    assert fe[(t >= 30) & (t <= 35)].mean() <= 0.3
    assert fe[t >= 25].max() <= 0.15 * fe[t <= 5].max()
    assert np.linalg.norm(ds.position.values[-1, r, 0] - np.asarray(s.leader.goal)) <= 0.3   # check 17 (open)


@pytest.mark.slow
def test_check20_hummingbird_preset_converges_within_5s(open_run):
    _, ds = open_run
    r = list(ds.preset.values).index("hummingbird")
    t = ds.time.values
    fe = formation_error(ds.position, ds.reference_position)[:, r]
    assert fe[t >= 10].max() <= 0.05
    assert fe[(t >= 30) & (t <= 35)].max() <= 0.02


@pytest.mark.slow
def test_check21_no_nan_assumption4_and_saturation_reported(open_run):
    s, ds = open_run
    assert np.all(ds.status.values == 0)
    for v in ("position", "rotation", "rotor_speed", "thrust_vector"):
        assert np.all(np.isfinite(ds[v].values)), v
    # Assumption 4: ||A_i|| > 0.05 g always
    assert np.linalg.norm(ds.thrust_vector.values, axis=-1).min() > 0.05 * 9.81
    pm = {m["preset"]: m for m in pipeline.analyse(ds, s)["runs"]}
    for m in pm.values():
        assert 0.0 <= m["motor_saturation_fraction_after_3s"] < 0.01
    # check 19 (report, not assert a value): the paper preset passes close to another agent
    assert pm["paper"]["min_pairwise_distance_m"] < pm["hummingbird"]["min_pairwise_distance_m"]


@pytest.mark.slow
def test_run_writes_metrics_json_per_preset(tmp_path):
    out = tmp_path / "o"
    assert main(["run", "paper-002-open", "--out", str(out), "--quiet", "--no-figures",
                 "--set", "simulation.duration=6.0"]) == 0
    m = read_json(out / "metrics.json")
    runs = {r["preset"]: r for r in m["runs"]}
    assert set(runs) == {"paper", "hummingbird"}
    keys = {"final_formation_error_m", "max_formation_error_m", "min_pairwise_distance_m",
            "formation_time_s@0.05", "motor_saturation_fraction"}
    for p in runs.values():
        assert keys <= set(p)
    assert runs["paper"]["formation_time_s@0.05"] == math.inf        # not within 6 s (written as "inf")
    assert runs["hummingbird"]["formation_time_s@0.05"] < 6.0
    assert set(m["certificates"]) == {"paper", "hummingbird"}


def test_gains_command_reports_failed_conditions(capsys):
    assert main(["gains", "paper-002-open"]) == 0
    out = capsys.readouterr().out
    assert "do NOT satisfy Theorem 2" in out and "(38)" in out and "(33)" in out
    assert main(["gains", "paper-002-open", "--select"]) == 0
    assert "selected gains (Algorithm 1):" in capsys.readouterr().out
    assert main(["gains", "paper-000-feasibility"]) == 2


@pytest.mark.parametrize("overrides,field", [
    (["vehicle.inertia=[0.001, -0.002, 0.003]"], "vehicle.inertia"),
    (["position_law.kp=0"], "position_law.kp"),
    (["attitude_law.kw=-1"], "attitude_law.kw"),
    (["topology.leader_links=[[1, 1.0]]", "topology.edges=[[1, 2]]"], "topology.edges"),  # 3 unreachable
    (["initial.positions=[[0, 0, 1]]"], "initial.positions"),
    (["attitude_law.law=euler-pid"], "attitude_law.law"),      # needs the Euler-angle vehicle
])
def test_invalid_paper002_input_names_the_field(capsys, tmp_path, overrides, field):
    args = ["run", "paper-002-open", "--out", str(tmp_path / "x"), "--quiet", "--no-figures",
            "--set", "simulation.duration=0.01"]
    for o in overrides:
        args += ["--set", o]
    code = main(args)
    err = capsys.readouterr().err
    assert code == 2 and err.startswith(f"error: {field}"), err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "x" / "result.nc").exists()


def test_leader_links_to_one_follower_is_a_valid_chain(tmp_path):
    assert main(["run", "paper-002-open", "--out", str(tmp_path / "c"), "--quiet", "--no-figures",
                 "--set", "topology.leader_links=[[1, 1.0]]", "--set", "simulation.duration=0.05"]) == 0


def test_non_symmetric_follower_block_is_refused(capsys, tmp_path):
    code = main(["gains", "paper-002-open", "--set", "topology.directed=true"])
    assert code == 2 and "topology.directed" in capsys.readouterr().err


def test_motor_time_constant_shorter_than_dt_is_refused(tmp_path, capsys):
    code = main(["run", "paper-002-open", "--out", str(tmp_path / "m"), "--quiet", "--no-figures",
                 "--set", "actuation.motor_time_constant=1e-6"])
    assert code == 2 and capsys.readouterr().err.startswith("error: actuation.motor_time_constant")
