"""The paper-000 composition on the generated kernel against the composed reference engine (same lane laws)."""

import numpy as np
import pytest

from quadswarm.analysis.metrics import run_metrics
from quadswarm.scenarios import build_run_set, load_scenario, with_overrides
from quadswarm.scenarios.batching import restrict, with_draws
from quadswarm.sim.runner import simulate

# Tolerances (positions, m, over 4 s): both backends run the same RK4 on the same lane laws (one function, two
# layouts); they differ only by FMA contraction of the fused loop (~1e-16 per operation).  With the linear
# protocol the system is smooth and the difference stays at rounding level.  sig^gamma with gamma < 1 is not
# Lipschitz at consensus, d/dx |x|^0.2 = 0.2 |x|^-0.8, so rounding-level differences of near-zero consensus
# errors are amplified once the virtual layer sits at its chatter floor (libm-vs-_vmath kernels differed by
# 5e-12 m (finite-time) and 2e-6 m (fixed-time) over 15 s).  Settling times must be identical.
TOL = {"linear": 1e-11, "finite-time": 1e-9, "fixed-time": 1e-5}


@pytest.fixture(scope="module", params=list(TOL))
def pair(request):
    s = restrict(with_draws(load_scenario("paper-000-comparison"), 4), protocol=[request.param])
    s = with_overrides(s, {"simulation.duration": 4.0, "simulation.record": "all", "simulation.record_dtype": "float64",
                           "simulation.record_rate_hz": 100.0})
    rs = build_run_set(s)
    return request.param, s, simulate(rs, kernel="composed"), simulate(rs, kernel="generated")


def test_states_agree_with_the_reference(pair):
    proto, _, a, b = pair
    np.testing.assert_allclose(b.position.values, a.position.values, atol=TOL[proto], rtol=0)
    # the virtual layer itself chatters at its RK4 floor (~1e-3 m at dt = 2 ms, docs/paper-000.md) for the
    # fixed-time law; the two backends' chatter may differ within that floor
    vtol = 2e-3 if proto == "fixed-time" else TOL[proto]
    np.testing.assert_allclose(b.virtual_position.values, a.virtual_position.values, atol=vtol, rtol=0)
    # angles and rates follow the positions through the stiff attitude loop (gain ~ 500)
    np.testing.assert_allclose(b.attitude.values, a.attitude.values, atol=1e3 * TOL[proto], rtol=0)
    np.testing.assert_array_equal(a.status.values, b.status.values)


def test_settling_times_are_identical(pair):
    _, s, a, b = pair
    ma = run_metrics(a, pairs=s.formation.adjacent_pairs, d_star=1.0)
    mb = run_metrics(b, pairs=s.formation.adjacent_pairs, d_star=1.0)
    assert [m["convergence_time_s@0.05"] for m in ma] == [m["convergence_time_s@0.05"] for m in mb]
    assert [m["protocol"] for m in ma] == [m["protocol"] for m in mb]


def test_generated_reports_divergence_like_the_reference():
    s = restrict(with_draws(load_scenario("paper-000-comparison"), 3), preset=["repro"], protocol=["linear"])
    s = with_overrides(s, {"simulation.duration": 1.0, "simulation.attitude_limit_deg": 30.0,
                           "simulation.record": ["position"], "simulation.record_dtype": "float64"})
    rs = build_run_set(s)
    a = simulate(rs, kernel="composed")
    b = simulate(rs, kernel="generated")
    assert np.any(a.status.values != 0)
    np.testing.assert_array_equal(a.status.values, b.status.values)
    np.testing.assert_array_equal(a.status_agent.values, b.status_agent.values)
    np.testing.assert_allclose(a.status_time.values, b.status_time.values)
    np.testing.assert_array_equal(np.isnan(a.position.values), np.isnan(b.position.values))
