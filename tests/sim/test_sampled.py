"""The sampled (digital) controller (quadswarm.sim.sampled): the generated backend against the reference, the exact
hold of the controller's memory, convergence to the continuous loop, batching, divergence."""

import numpy as np
import pytest
from agreement import assert_agree

from quadswarm.analysis.metrics import run_metrics
from quadswarm.scenarios import build_run_set, load_scenario, with_overrides
from quadswarm.scenarios.batching import restrict, with_draws
from quadswarm.sim.hierarchical_sampled import protocol_coefficients
from quadswarm.sim.paper000_kernels import view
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
    # a run alone (its own group, run-major layout) equals the same run inside the mixed batch (block
    # layout): the same operations in the same order; bit for bit with 256-bit vectors, to a few ulp
    # with 512-bit ones (a lone run's 4 lanes go through the loops' 256-bit remainder code, whose
    # instruction selection differs; observed max 2.2e-16 m)
    for r in (0, rs.n_runs // 2, rs.n_runs - 1):
        alone = rs.subset([r])
        np.testing.assert_allclose(simulate(alone).position.values[:, 0], one.position.values[:, r],
                                   rtol=0, atol=1e-13)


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


@pytest.mark.parametrize("name,over", [
    ("paper-000-feasibility", {"simulation.control_rate_hz": 250.0}),     # prescribed leader, virtual layer, PID
    ("paper-002-open", {"simulation.control_rate_hz": 100.0}),            # tracked leader, (18) + SE(3), rotors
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


def test_the_old_hand_written_sampled_kernel_agrees():
    """Temporary (deleted with the kernel): the hand-written paper-000 sampled kernel (hierarchical_sampled) and
    the generated sampled controller to rounding (observed 1.9e-14 m).  The vehicles and the commands agree at every
    sample; the controller's memory at the ticks (the old kernel advanced it by a whole tick at the tick, so between
    ticks it recorded the next tick's value, the generated kernel integrates the hold through the tick)."""
    s = with_overrides(_feasibility(), {"simulation.controller": "sampled", "simulation.duration": 2.0,
                                        "simulation.control_rate_hz": 250.0, "simulation.record_rate_hz": 50.0})
    rs = build_run_set(s)
    a = simulate(rs)
    b = simulate(rs, kernel="sampled")
    assert a.kernel.values[0] == "generated"
    np.testing.assert_allclose(a.position.values, b.position.values, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.thrust.values, b.thrust.values, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(a.virtual_position.values, b.virtual_position.values, rtol=0, atol=1e-12)


def _graph_runs(directed: bool, protocol: str):
    edges = [[1, 2, 1.0], [2, 3, 2.0], [3, 4, 0.5], [4, 5, 1.0], [5, 6, 1.5], [6, 1, 1.0], [1, 4, 0.7]]
    if directed:
        edges = [[1, 2, 1.0], [2, 1, 0.3], [2, 3, 2.0], [3, 4, 0.5], [4, 3, 0.5], [4, 5, 1.0], [5, 6, 1.5],
                 [6, 1, 1.0], [2, 5, 0.8]]
    rng = np.random.default_rng(7)
    s = load_scenario("paper-000-feasibility")
    s = with_overrides(s, {"topology.followers": 6, "topology.edges": edges, "topology.directed": directed,
                           "topology.require_undirected": not directed,
                           "topology.leader_links": [[1, 1.0], [4, 0.5]],
                           "formation.offsets": rng.uniform(-2, 2, (6, 3)).tolist(), "formation.adjacent_pairs": [],
                           "initial.positions": rng.uniform(-5, 5, (6, 3)).tolist(),
                           "coordination.protocol": protocol, "simulation.controller": "sampled"})
    return view(build_run_set(s).groups[0])


_PER_RUN = ("x0", "offsets", "coord", "track", "vehicle", "limits")


@pytest.mark.parametrize("runs", [1, 6])
@pytest.mark.parametrize("protocol", ["fixed-time", "finite-time", "linear"])
@pytest.mark.parametrize("directed", [False, True])
def test_edge_coordination_equals_the_per_agent_protocol(directed, protocol, runs):
    """The kernel's edge form (each edge's sig terms once, signed incidence sums) reproduces
    coordinate_agent, the per-agent right-hand side of (7)/(8)/(34)/linear, for a weighted graph
    with a chord, several leader links and (directed) one-way and unequal-weight links; one run
    uses the run-major layout (indirect gathers), six runs with their own offsets the block layout.
    Tolerance: 1e-12 relative, the summation order differs (rounding only)."""
    from quadswarm.coordination.protocols import coordinate_agent
    from quadswarm.sim import hierarchical_sampled as S
    rs = _graph_runs(directed, protocol)
    rng = np.random.default_rng(11)
    for k in _PER_RUN:
        setattr(rs, k, np.repeat(getattr(rs, k), runs, axis=0))
    rs.offsets[:, 1:] += rng.uniform(-1, 1, rs.offsets[:, 1:].shape) * (np.arange(runs) > 0)[:, None, None]
    lay = S.lane_layout(rs)
    assert (lay["group_block"] > 0).all() == (runs >= S.W)
    n, ne = lay["n"], lay["EA"].shape[1]
    n1 = rs.x0.shape[1]
    phat = rng.uniform(-3, 3, (runs, n1, 3))
    vhat = rng.uniform(-2, 2, (runs, n1, 3))
    lead = rng.uniform(-1, 1, (3, 3))
    phat[:, 0], vhat[:, 0] = lead[0], lead[1]
    Z = np.zeros((S.N_Z, n))
    lanes = np.flatnonzero(lay["run_of"][0] >= 0)
    agents, rr = lay["agent_of"][0, lanes], lay["run_of"][0, lanes]
    assert sorted(zip(rr, agents, strict=True)) == [(r, i) for r in range(runs) for i in range(1, n1)]
    Z[S.Z_XC:S.Z_XC + 3, lanes] = phat[rr, agents].T
    Z[S.Z_XC + 3:S.Z_XC + 6, lanes] = vhat[rr, agents].T
    Z = Z.ravel()
    EW = np.zeros(S.N_EW * ne)
    EW[:S.N_ECONST * ne] = lay["ECONST"][0]
    args = (Z, EW, lay["EA"][0], lay["EB"][0], lay["INC"][0], lay["CF"][0], np.zeros(S.N_CW * n), lead,
            lay["PAR"][0], n, ne)
    if lay["group_block"][0]:
        S.coordinate_blocks(*args, lay["n_inc"], lay["nf"], lay["n_er"], lay["group_block"][0])
    else:
        S.coordinate(*args, lay["INC"].shape[1] // n)
    Z = Z.reshape(S.N_Z, n)
    indptr, indices, weights = rs.topology.csr()
    out = np.zeros(6)
    for lane, r, i in zip(lanes, rr, agents, strict=True):
        coordinate_agent(i, phat[r], vhat[r], rs.offsets[r], lead[0], lead[1], lead[2], indptr, indices, weights,
                         rs.coord[r], out)
        np.testing.assert_allclose(Z[S.Z_VD:S.Z_VD + 3, lane], out[3:], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(Z[S.Z_CORR:S.Z_CORR + 3, lane], out[:3] - vhat[r, i], rtol=1e-12, atol=1e-12)


def test_identical_rows_partitions_like_numpy_unique():
    """The hashed grouping of parameter rows gives numpy.unique's classes (rows differing in a single
    entry, by one ulp, are different classes)."""
    from quadswarm.sim.hierarchical_sampled import identical_rows
    rng = np.random.default_rng(5)
    base = rng.normal(size=(9, 40))
    base[8] = base[7]
    base[8, 13] = np.nextafter(base[7, 13], np.inf)
    rows = base[rng.integers(0, 9, 3000)]
    first, inverse = identical_rows(rows)
    _, f_np, inv_np = np.unique(rows, axis=0, return_index=True, return_inverse=True)
    assert len(first) == len(f_np) == len(np.unique(rows, axis=0))
    np.testing.assert_array_equal(rows[first[inverse]], rows)          # every row is its class's first row
    # the same partition: two rows share a class here iff they do in numpy's
    pairs = rng.integers(0, rows.shape[0], (5000, 2))
    np.testing.assert_array_equal(inverse[pairs[:, 0]] == inverse[pairs[:, 1]],
                                  inv_np.ravel()[pairs[:, 0]] == inv_np.ravel()[pairs[:, 1]])
