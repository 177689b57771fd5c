"""The sampled (digital) controller kernel: convergence to the continuous loop, batching, divergence."""

import numpy as np
import pytest

from quadswarm.analysis.metrics import run_metrics
from quadswarm.errors import ConfigError
from quadswarm.scenarios import build_run_set, load_scenario, with_overrides
from quadswarm.scenarios.loader import parse_scenario
from quadswarm.sim.hierarchical_sampled import protocol_coefficients
from quadswarm.sim.runner import simulate


def _feasibility(**over):
    s = load_scenario("paper-000-feasibility")
    return with_overrides(s, {"simulation.record": ["position", "virtual_position", "thrust"],
                              "simulation.record_rate_hz": 20.0, **over})


def test_sampled_loop_converges_to_the_continuous_loop():
    """As the controller period h = dt shrinks, the sampled loop approaches the continuous one.

    The closed loop is not smooth (sig^mu with mu < 1 at consensus, the tilt cone, the leader's
    acceleration jumps), so the order is below one: observed max position errors 0.022, 0.015,
    0.0105 m at h = 2, 1, 0.5 ms against the continuous loop at dt = 0.25 ms, i.e. a factor ~1.4 per
    halving.  The continuous RK4 loop itself is 0.020 / 0.015 m away at dt = 2 / 1 ms: at the
    paper's rates the sampling error is the size of the integration error.
    """
    ref = simulate(build_run_set(_feasibility(**{"simulation.dt": 0.00025})))
    errs = []
    for dt in (0.002, 0.001, 0.0005):
        b = simulate(build_run_set(_feasibility(**{"simulation.controller": "sampled", "simulation.dt": dt})))
        assert (b.status.values == 0).all()
        errs.append(float(np.abs(ref.position - b.position).max()))
    assert errs[0] > errs[1] > errs[2]
    assert errs[0] / errs[1] > 1.2 and errs[1] / errs[2] > 1.2
    assert errs[0] < 0.05    # 5 cm on a 24 m flight: the formation metrics' threshold


def test_hover_is_an_equilibrium_of_the_sampled_loop():
    """Leader at rest, followers exactly at their offsets at rest: u = m g, nothing moves."""
    s = _feasibility(**{"simulation.controller": "sampled", "simulation.duration": 2.0,
                        "leader.segments": [{"start": 0.0, "acceleration": [0.0, 0.0, 0.0]}],
                        "leader.velocity": [0.0, 0.0, 0.0]})
    rs = build_run_set(s)
    rs.x0[:, 1:, 0:3] = rs.x0[:, :1, 0:3] + rs.offsets[:, 1:]
    rs.x0[:, 1:, 12:15] = rs.x0[:, 1:, 0:3]
    rs.x0[:, 1:, 3:12] = 0.0
    rs.x0[:, 1:, 15:24] = 0.0
    out = simulate(rs)
    drift = np.abs(out.position.values - out.position.values[:1]).max()
    assert drift < 1e-12                        # rounding only (the hold is exact at equilibrium)
    m, g = s.vehicle.mass, s.vehicle.g
    np.testing.assert_allclose(out.thrust.values[:, :, 1:], m * g, rtol=1e-14)


def test_a_split_simulation_equals_one_call_and_batches_do_not_mix():
    """The held commands persist across kernel calls; a run's result does not depend on its batch."""
    s = load_scenario("paper-000-comparison")
    s = with_overrides(s, {"comparison.monte_carlo.draws": 2, "simulation.duration": 2.0,
                           "comparison.protocols": ["fixed-time", "finite-time", "linear"],
                           "simulation.controller": "sampled", "simulation.control_rate_hz": 250.0,
                           "simulation.record": ["position", "virtual_acceleration"],
                           "simulation.record_dtype": "float64"})
    rs = build_run_set(s)
    one = simulate(rs, chunks=1)
    split = simulate(rs, chunks=7)
    np.testing.assert_array_equal(one.position.values, split.position.values)
    np.testing.assert_array_equal(one.virtual_acceleration.values, split.virtual_acceleration.values)
    # a run alone (its own parameter group) equals the same run inside the mixed batch
    for r in (0, rs.n_runs // 2, rs.n_runs - 1):
        alone = type(rs)(**{**rs.__dict__, **{k: getattr(rs, k)[r:r + 1] for k in
                                               ("x0", "offsets", "coord", "track", "vehicle", "limits", "protocol",
                                                "preset", "range", "draw")}})
        np.testing.assert_array_equal(simulate(alone).position.values[:, 0], one.position.values[:, r])


def test_sampled_settling_times_match_the_continuous_loop():
    """Table 2 quantity (repro preset): the 1 kHz sampled loop settles like the continuous loop.

    Observed at dt = h = 1 ms: finite-time (34) identical within 0.01 s; fixed-time (8) within
    0.08 s (0.89/1.65/2.65/3.61 s continuous against 0.88/1.71/2.72/3.69 s sampled): the sampled
    fixed-time layer chatters more near consensus, which moves the 0.05 m crossing by a few
    hundredths.  Tolerances: 0.1 s and 0.02 s (10 and 2 recording periods).  The paper-literal
    preset is far more sensitive (its settling is set by slow PID tails at the threshold) and is
    reported, not asserted, in docs/architecture.md.
    """
    s = load_scenario("paper-000-comparison")
    s = with_overrides(s, {"comparison.monte_carlo.draws": 0, "simulation.record": ["position"],
                           "comparison.protocols": ["fixed-time", "finite-time"], "comparison.presets": ["repro"]})
    a = simulate(build_run_set(s))
    b = simulate(build_run_set(with_overrides(s, {"simulation.controller": "sampled", "simulation.dt": 0.001})))
    ma = run_metrics(a, pairs=s.formation.adjacent_pairs, d_star=1.0)
    mb = run_metrics(b, pairs=s.formation.adjacent_pairs, d_star=1.0)
    for x, y in zip(ma, mb, strict=True):
        assert x["protocol"] == y["protocol"]
        tol = 0.1 if x["protocol"] == "fixed-time" else 0.02
        assert abs(x["convergence_time_s@0.05"] - y["convergence_time_s@0.05"]) <= tol


def test_sampled_kernel_reports_divergence_per_run():
    s = load_scenario("paper-000-comparison")
    s = with_overrides(s, {"comparison.monte_carlo.draws": 3, "comparison.presets": ["repro"],
                           "comparison.protocols": ["linear"], "simulation.duration": 1.0,
                           "simulation.attitude_limit_deg": 60.0, "simulation.record": ["position"],
                           "simulation.controller": "sampled"})
    out = simulate(build_run_set(s))
    bad = out.status.values != 0
    assert bad.any() and not bad.all()
    # the same runs exceed 60 deg of tilt in the continuous loop
    ref = simulate(build_run_set(with_overrides(s, {"simulation.controller": "continuous"})))
    np.testing.assert_array_equal(out.status.values, ref.status.values)
    assert np.isfinite(out.status_time.values[bad]).all()
    assert (out.status_agent.values[bad] >= 1).all()
    k = int(np.flatnonzero(bad)[0])
    t_stop = out.status_time.values[k]
    after = out.time.values > t_stop + 1e-9
    assert np.isnan(out.position.values[after, k, 1:]).all()          # a diverged run is stopped (NaN)
    assert np.isfinite(out.position.values[:, ~bad]).all()             # the others are untouched


@pytest.mark.parametrize("proto", [0, 1, 2, 3])
def test_protocol_coefficients_reproduce_each_law(proto):
    """The one branch-free formula of the kernel equals each protocol's own right-hand side."""
    from quadswarm.coordination import protocols as P
    rng = np.random.default_rng(proto)
    cp = np.zeros(P.N_COORD)
    cp[P.C_PROTOCOL] = proto
    cp[[P.C_GV_MU, P.C_GV_NU, P.C_GP_MU, P.C_GP_NU, P.C_K1, P.C_K2]] = rng.uniform(0.5, 3.0, 6)
    cp[P.C_MU], cp[P.C_GAMMA1] = 0.6, 0.5
    cp[P.C_GAMMA2] = 2 * 0.5 / 1.5
    c = protocol_coefficients(cp[None])[:, 0]
    a1, a2, a3, b1, b2, ep, ev = c[:7]
    # one follower, leader as the only neighbour (weight 1), zero offset
    phat = np.array([[0.0, 0.0, 0.0], rng.uniform(-3, 3, 3)])
    vhat = np.array([[0.0, 0.0, 0.0], rng.uniform(-3, 3, 3)])
    out = np.zeros(6)
    zeros = np.zeros(3)
    P.coordinate_agent(1, phat, vhat, np.zeros((2, 3)), zeros, zeros, zeros, np.array([0, 0, 1]), np.array([0]),
                       np.array([1.0]), cp, out)
    dp, dv = phat[1], vhat[1]
    sig = P.sig_np
    vd = -(a1 * sig(dv, ev) + a2 * sig(dv, 2 - ev) + a3 * sig(dp, ep))
    pd = vhat[1] - (b1 * sig(dp, ep) + b2 * sig(dp, 2 - ep))
    np.testing.assert_allclose(out[3:], vd, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(out[:3], pd, rtol=1e-13, atol=1e-13)


def test_sampled_controller_is_refused_for_paper_002():
    s = load_scenario("paper-002-open").model_dump(mode="json")
    s["simulation"]["controller"] = "sampled"
    with pytest.raises(ConfigError) as e:
        parse_scenario(s)
    assert "simulation" in str(e.value) and "controller" in str(e.value)
