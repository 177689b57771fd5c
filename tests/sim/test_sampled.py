"""The sampled (digital) controller (quadswarm.sim.sampled): the generated backend against the reference, the exact
hold of the controller's memory, convergence to the continuous loop, batching, divergence."""

import numpy as np
import pytest
from agreement import assert_agree

from quadswarm.analysis.metrics import run_metrics
from quadswarm.scenarios import build_run_set, load_scenario, with_overrides
from quadswarm.scenarios.batching import restrict, with_draws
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
    rs = build_run_set(s).groups[0]
    rs.x0[:, 1:, 0:3] = rs.x0[:, :1, 0:3] + rs.h_coeffs[1:, 0, :, 0]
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
    s = with_draws(load_scenario("paper-000-comparison"), 2)
    s = with_overrides(s, {"simulation.duration": 2.0,
                           "simulation.controller": "sampled", "simulation.control_rate_hz": 250.0,
                           "simulation.record": ["position", "virtual_acceleration"],
                           "simulation.record_dtype": "float64"})
    rs = build_run_set(s).groups[0]
    one = simulate(rs, chunks=1)
    split = simulate(rs, chunks=7)
    np.testing.assert_array_equal(one.position.values, split.position.values)
    np.testing.assert_array_equal(one.virtual_acceleration.values, split.virtual_acceleration.values)
    # a run alone (its own group) equals the same run inside the batch, bit for bit: the same operations
    # in the same order, whichever lanes of the vector loops it occupies (padded to 8 lanes)
    for r in (0, rs.n_runs // 2, rs.n_runs - 1):
        alone = rs.subset([r])
        np.testing.assert_array_equal(simulate(alone).position.values[:, 0], one.position.values[:, r])


def test_real_conditions_under_the_sampled_controller():
    """A network with delay and loss, sensor noise and turbulence run under the sampled controller on the
    generated kernel: a split simulation is the one-call result bit for bit (the held values, packets, gust
    filters and sensor biases persist across calls), the conditions change the flight, and no run is flagged (the
    run status checks divergence, the attitude limit and a runaway error)."""
    s = with_overrides(_feasibility(), {"simulation.controller": "sampled", "simulation.control_rate_hz": 250.0,
                                        "simulation.duration": 3.0})
    noisy = with_overrides(s, {"network": {"delay_s": 0.02, "loss": 0.1},
                               "sensors": {"position_noise_m": 0.01, "velocity_noise_m_s": 0.02},
                               "wind": {"velocity": [2.0, 0.0, 0.0], "turbulence": {"w20_m_s": 5.0}}})
    ideal = simulate(build_run_set(s))
    rs = build_run_set(noisy)
    one = simulate(rs, chunks=1)
    split = simulate(rs, chunks=5)
    assert one.kernel.values[0] == "generated" and (one.status.values == 0).all()
    np.testing.assert_array_equal(one.position.values, split.position.values)
    assert np.abs(one.position.values - ideal.position.values).max() > 1e-4


def test_sampled_settling_times_match_the_continuous_loop():
    """Table 2 quantity (repro preset): the 1 kHz sampled loop settles like the continuous loop.

    Observed at dt = h = 1 ms: finite-time (34) identical within 0.01 s; fixed-time (8) within
    0.08 s (0.89/1.65/2.65/3.61 s continuous against 0.88/1.71/2.72/3.69 s sampled): the sampled
    fixed-time layer chatters more near consensus, which moves the 0.05 m crossing by a few
    hundredths.  Tolerances: 0.1 s and 0.02 s (10 and 2 recording periods).  The paper-literal
    preset is far more sensitive (its settling is set by slow PID tails at the threshold) and is
    reported, not asserted, in docs/architecture.md.
    """
    s = restrict(with_draws(load_scenario("paper-000-comparison"), 0), protocol=["fixed-time", "finite-time"],
                 preset=["repro"])
    s = with_overrides(s, {"simulation.record": ["position"]})
    a = simulate(build_run_set(s))
    # float64 records for the sampled loop as in the other tests of this file (each record dtype is a
    # compiled kernel of its own); float32 rounding (2e-6 m at 24 m) is far below the tolerances
    b = simulate(build_run_set(with_overrides(s, {"simulation.controller": "sampled", "simulation.dt": 0.001,
                                                  "simulation.record_dtype": "float64"})))
    ma = run_metrics(a, pairs=s.formation.adjacent_pairs, d_star=1.0)
    mb = run_metrics(b, pairs=s.formation.adjacent_pairs, d_star=1.0)
    for x, y in zip(ma, mb, strict=True):
        assert x["protocol"] == y["protocol"]
        tol = 0.1 if x["protocol"] == "fixed-time" else 0.02
        assert abs(x["convergence_time_s@0.05"] - y["convergence_time_s@0.05"]) <= tol


def test_sampled_kernel_reports_divergence_per_run():
    s = restrict(with_draws(load_scenario("paper-000-comparison"), 3), preset=["repro"], protocol=["linear"])
    s = with_overrides(s, {"simulation.duration": 1.0, "simulation.attitude_limit_deg": 60.0,
                           "simulation.record": ["position"], "simulation.controller": "sampled",
                           "simulation.record_dtype": "float64"})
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


# paper 002's composition (tracked leader, (18) + SE(3), rotors) at 100 Hz passed this test too (two full runs,
# 2026-12-21); it is left out for the suite's time: its sampled kernels cost ~100 s of compilation
@pytest.mark.parametrize("name,over", [
    ("paper-000-feasibility", {"simulation.control_rate_hz": 250.0}),     # prescribed leader, virtual layer, PID
])
def test_generated_sampled_controller_agrees_with_the_reference(name, over):
    """Both backends hold the same values between ticks (the same laws in the same order): they agree to rounding,
    within 1e-9 m after 1 s (observed ~1e-15 m), and every recorded channel within 1e-9 of its scale."""
    s = with_overrides(load_scenario(name), {"simulation.duration": 1.0, "simulation.record": "all",
                                             "simulation.controller": "sampled", **over})
    for g in build_run_set(s).groups:
        a = simulate(g)
        r = simulate(g, kernel="composed")
        assert a.kernel.values[0] == "generated" and r.kernel.values[0] == "composed"
        assert (a.status.values == 0).all()
        assert_agree(a, r)
        assert np.abs(a.position.values - r.position.values).max() < 1e-9
        # the held commands are piecewise constant: the thrust changes only at the 4 ms / 10 ms ticks
        k = int(round(1.0 / (over["simulation.control_rate_hz"] * s.simulation.dt)))
        rec = int(round(1.0 / (s.simulation.record_rate_hz * s.simulation.dt)))
        if k > rec and k % rec == 0:
            thrust = a.thrust.values[:, :, 1:]
            within = [i for i in range(1, thrust.shape[0]) if (i * rec) % k != 0]
            np.testing.assert_array_equal(thrust[within], thrust[[i - 1 for i in within]])


def test_the_sampled_controllers_memory_advances_by_the_exact_hold():
    """Within a tick the virtual layer is a double integrator under held inputs: the virtual velocity is linear in
    time with the held v_hat_dot as slope, the virtual position quadratic with it as curvature (p += h (v + c) +
    h^2/2 v_hat_dot, not the rectangular rule), the integrators linear.  Checked step by step over a 10-step tick
    to rounding (1e-12 m: positions of ~10 m, steps of 1 ms)."""
    dt, k = 0.001, 10
    s = with_overrides(_feasibility(), {"simulation.controller": "sampled", "simulation.dt": dt,
                                        "simulation.control_rate_hz": 1.0 / (k * dt), "simulation.duration": 0.05,
                                        "simulation.record_rate_hz": 1.0 / dt,
                                        "simulation.record": ["virtual_position", "virtual_velocity",
                                                              "virtual_acceleration", "position_integral"]})
    out = simulate(build_run_set(s))
    p, v = out.virtual_position.values[:, 0, 1:], out.virtual_velocity.values[:, 0, 1:]
    a, ip = out.virtual_acceleration.values[:, 0, 1:], out.position_integral.values[:, 0, 1:]
    assert np.abs(a).max() > 1.0                      # the inputs are not trivial
    for t0 in range(0, 40, k):
        ticks = slice(t0, t0 + k + 1)
        np.testing.assert_array_equal(a[t0 + 1:t0 + k], np.broadcast_to(a[t0], a[t0 + 1:t0 + k].shape))
        np.testing.assert_allclose(np.diff(v[ticks], axis=0), np.broadcast_to(dt * a[t0], (k,) + a[t0].shape),
                                   rtol=0, atol=1e-12)
        curv = np.broadcast_to(dt * dt * a[t0], (k - 1,) + a[t0].shape)
        np.testing.assert_allclose(np.diff(p[ticks], 2, axis=0), curv,
                                   rtol=0, atol=1e-12)
        np.testing.assert_allclose(np.diff(ip[ticks], 2, axis=0), 0.0, rtol=0, atol=1e-12)
    # and the next tick sees new inputs
    assert not np.array_equal(a[k], a[0])


def test_a_plant_that_reads_the_moving_plan_is_refused_under_the_sampled_controller():
    """The generated kernel integrates a whole plant step at once, so the plant may read only the plan rows that
    are constant within a step; one that reads the formation target is refused, naming the field."""
    from dataclasses import replace
    from types import SimpleNamespace

    from quadswarm.components import lookup
    from quadswarm.errors import ConfigError
    from quadswarm.sim.sampled import check
    veh = lookup("vehicle", "euler-drag")
    act = lookup("actuate", "ideal")
    check(SimpleNamespace(components={"actuate": act, "vehicle": veh}))        # the built-in plant passes
    odd = replace(act, reads=act.reads + ("plan.position",))
    with pytest.raises(ConfigError) as e:
        check(SimpleNamespace(components={"actuate": odd, "vehicle": veh}))
    assert e.value.field == "simulation.controller" and "plan.position" in str(e.value)
