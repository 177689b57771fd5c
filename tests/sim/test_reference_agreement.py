"""The compiled kernel against an independent numpy implementation of the same equations."""

import sys
from pathlib import Path

import numpy as np
import pytest

from quadswarm.scenarios import build_run_set
from quadswarm.scenarios.batching import restrict, with_draws
from quadswarm.scenarios.loader import load_scenario, with_overrides
from quadswarm.sim.paper000_view import view
from quadswarm.sim.runner import simulate

sys.path.insert(0, str(Path(__file__).parents[2] / "benchmarks"))
from reference_numpy import simulate_reference  # noqa: E402

DURATION = 0.3   # s


@pytest.mark.parametrize("kernel", ["generated", "composed"])
@pytest.mark.parametrize("protocol", ["fixed-time", "finite-time", "linear"])
def test_kernel_matches_numpy_reference(protocol, kernel):
    s = restrict(with_draws(load_scenario("paper-000-comparison"), 0), protocol=[protocol])
    # 0.3 s: before the fast (0,2)-range runs settle.  Once the error is at the chatter floor of the
    # non-Lipschitz fixed-time law |e|^(p/q) rounding differences are amplified (observed 5e-5 m at
    # 1 s with the 0.5 ms step of `repro`); before that the two agree to ~4e-13
    s = with_overrides(s, {"simulation.duration": DURATION, "simulation.record": "all",
                           "simulation.record_dtype": "float64", "simulation.record_rate_hz": 10.0})
    rs = build_run_set(s).groups[0]
    ds = simulate(rs, kernel=kernel)
    dt = rs.simulation.dt                 # the group's own step (each preset sets one)
    steps = int(round(DURATION / dt))
    ref = simulate_reference(view(rs), steps, dt)
    got = np.concatenate([ds[k].values[-1] for k in ("position", "velocity", "attitude", "attitude_rate",
                                                      "virtual_position", "virtual_velocity")], -1)
    want = ref[..., :18]
    # same equations and step: the only differences are rounding (FMA contraction, pow
    # implementations); observed <= 4e-13 after 600 steps, 1e-9 leaves room for other CPUs/libms
    np.testing.assert_allclose(got, want, atol=1e-9, rtol=0)
