"""Compositions across the papers: any coordination law on any vehicle, from YAML through the CLI.

The thresholds are physical (a formation error below the 0.05 m settling tolerance, the obstacle
clearances of paper 002's checks), not outputs of this code.
"""

import json

import numpy as np
import pytest
import yaml

import quadswarm as qs
from quadswarm.analysis.metrics import formation_error
from quadswarm.cli import main
from quadswarm.scenarios.batching import restrict
from quadswarm.sim.status import DIVERGED_ATTITUDE


def _runs(out):
    m = json.loads((out / "metrics.json").read_text())
    return {r["method"]: r for r in m["runs"]}


@pytest.fixture(scope="module")
def methods(tmp_path_factory):
    out = tmp_path_factory.mktemp("methods")
    assert main(["run", "methods-on-rigid-body", "--out", str(out), "--quiet", "--no-figures",
                 "--set", "simulation.duration=12.0"]) == 0
    return out


def test_methods_on_one_rigid_body_all_converge(methods):
    out = methods
    runs = _runs(out)
    assert set(runs) == {"fixed-time", "finite-time", "linear", "distributed"}
    for name, r in runs.items():
        assert r["status"] == 0, name
        assert r["motor_saturation_fraction"] < 0.01, name          # the rotor model is on and not saturated
    # fixed-time, finite-time and the distributed law settle within the 12 s (observed 3-5 s)
    for name in ("fixed-time", "finite-time", "distributed"):
        assert runs[name]["formation_time_s@0.05"] < 8.0, name
        assert runs[name]["final_formation_error_m"] < 0.01, name
    # the linear layer lags the accelerating leader: still converging, well below its start (~3 m)
    assert runs["linear"]["final_formation_error_m"] < 0.5
    comp = {r["method"]: r["composition"] for r in json.loads((out / "metrics.json").read_text())["runs"]}
    assert "coordinate=fixed-time position=se3-tracking attitude=se3 actuate=rotors vehicle=rigid-body" \
        == comp["fixed-time"]
    assert "coordinate=none position=distributed-formation" in comp["distributed"]


def test_a_known_bad_gain_set_diverges_and_is_reported(tmp_path, capsys):
    """An undamped attitude loop (k_omega = 1e-4 N m s) flips the vehicles: a run status, not a crash."""
    s = restrict(qs.load("methods-on-rigid-body", {"simulation.duration": 3.0}), method=["distributed"])
    blocks = [b.model_dump(mode="json") for b in s.batch]
    blocks[0]["axes"][0]["values"]["distributed"]["attitude_law.kw"] = 1e-4
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(qs.load(s, {"batch": blocks}).model_dump(mode="json")))
    code = main(["run", str(p), "--out", str(tmp_path / "o"), "--quiet", "--no-figures"])
    err = capsys.readouterr().err
    assert code == 1                                               # every run diverged
    assert "diverged: attitude beyond limit" in err
    m = json.loads((tmp_path / "o" / "metrics.json").read_text())["runs"][0]
    assert m["status"] == DIVERGED_ATTITUDE
    from quadswarm.io.results import read_result
    res = read_result(tmp_path / "o" / "result.nc")
    assert 0.0 < float(res.status_time.values[0]) < 1.0 and int(res.status_agent.values[0]) >= 1


@pytest.mark.slow
def test_fixed_time_hierarchy_follows_the_minco_leader_through_the_forest(tmp_path):
    out = tmp_path / "forest"
    assert main(["run", "fixed-time-through-forest", "--out", str(out), "--quiet", "--no-figures"]) == 0
    m = json.loads((out / "metrics.json").read_text())
    r = m["runs"][0]
    assert r["status"] == 0 and m["plan"]["converged"] is True
    assert r["leader_goal_error_m"] < 0.3                            # the plan ends at the goal
    # paper 002's check 18: the leader stays outside the inflated obstacles (to 0.3 m), followers 0.25 m clear
    assert r["min_leader_clearance_inflated_m"] >= -0.3
    assert r["min_follower_clearance_m"] >= 0.25
    assert r["formation_time_s@0.05"] < 10.0 and r["final_formation_error_m"] < 0.05


def test_distributed_law_behind_the_piecewise_acceleration_leader():
    s = qs.load("distributed-law-piecewise-leader")
    ds = qs.simulate(qs.build(s))
    m = qs.analyse(ds, s)["runs"][0]
    assert m["status"] == 0
    assert m["convergence_time_s@0.05"] < 15.0                       # adjacent distances (paper 000's metric)
    fe = formation_error(ds.position, ds.reference_position)[:, 0]
    t = ds.time.values
    # the leader reaches only follower 1: the slowest mode of the ring (lambda_min(H) = 0.19) decays over
    # ~10 s after the t = 12 s acceleration switch: it shrinks every 5 s and is inside 0.02 m from t = 25 s
    at = [fe[np.searchsorted(t, T)] for T in (15.0, 20.0, 25.0, 29.99)]
    assert all(a > b for a, b in zip(at, at[1:], strict=False)), at
    assert fe[t >= 25.0].max() < 0.02 and fe[t <= 1.0].max() > 0.5


def test_composed_engine_equals_the_generated_paper000_kernel():
    """The paper-000 composition on the composed reference engine and on the generated kernel: the same lane laws
    in the same order, equal up to FMA contraction (observed 2e-17 m after 1 s); the commands to 1e-12 of their
    largest value: the torque (~860 N m at the start, gain 500 on rounding-level attitude differences) carries a
    rounding error relative to that scale, not to its value at a later sample (observed 8.7e-12 N m on 5.5 N m)."""
    s = qs.load("paper-000-feasibility", {"simulation.duration": 2.0})
    from quadswarm.sim.runner import simulate
    rs = qs.build(s)
    a = simulate(rs, kernel="generated")
    b = simulate(rs, kernel="composed")
    assert a.kernel.values[0] == "generated" and qs.simulate(rs).kernel.values[0] == "generated"   # backend auto
    for v in ("position", "attitude", "virtual_position"):
        np.testing.assert_allclose(b[v].values, a[v].values, atol=1e-12, rtol=1e-12, err_msg=v)
    for v in ("thrust", "torque"):
        scale = float(np.abs(a[v].values).max())
        np.testing.assert_allclose(b[v].values, a[v].values, atol=1e-12 * scale, rtol=0.0, err_msg=v)


def test_a_moving_formation_on_the_consensus_layer():
    """Corollary 1's shape change under paper 000's fixed-time layer: the virtual offsets follow h*(t)
    through its derivatives (the reconstructed extension); after the change the square is 0.5 m wide."""
    small = [[0.25, 0.25, 0.0], [-0.25, 0.25, 0.0], [-0.25, -0.25, 0.0], [0.25, -0.25, 0.0]]
    s = qs.load("paper-000-feasibility", {"formation.transition": {"start": 6.0, "end": 9.0, "to": small},
                                          "simulation.duration": 14.0})
    ds = qs.simulate(qs.build(s))
    assert ds.kernel.values[0] == "generated"                         # a moving formation: plan rows per stage
    t = ds.time.values
    p = ds.position.values[:, 0]
    side = np.linalg.norm(p[:, 1] - p[:, 2], axis=-1)
    assert abs(side[(t > 5.0) & (t < 6.0)].mean() - 1.0) < 0.02
    assert abs(side[t > 12.0].mean() - 0.5) < 0.02
    assert formation_error(ds.position, ds.reference_position)[t > 12.0, 0].max() < 0.05


def test_strict_mode_raises_a_divergence_error_and_writes_nothing(tmp_path, capsys):
    s = restrict(qs.load("methods-on-rigid-body", {"simulation.duration": 1.0}), method=["distributed"])
    blocks = [b.model_dump(mode="json") for b in s.batch]
    blocks[0]["axes"][0]["values"]["distributed"]["attitude_law.kw"] = 1e-4
    bad = qs.load(s, {"batch": blocks})
    from quadswarm.errors import DivergenceError
    with pytest.raises(DivergenceError) as e:
        qs.simulate(qs.build(bad), strict=True)
    assert e.value.run == 0 and e.value.agent >= 1 and 0.0 < e.value.time < 1.0
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(bad.model_dump(mode="json")))
    assert main(["run", str(p), "--out", str(tmp_path / "o"), "--quiet", "--no-figures", "--strict"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("error: 1 of 1 runs diverged") and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "o" / "result.nc").exists()
