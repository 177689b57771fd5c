"""The compiled kernel against an independent numpy implementation of the same equations."""

import sys
from pathlib import Path

import numpy as np
import pytest

from quadswarm.scenarios import build_run_set
from quadswarm.scenarios.batching import restrict, with_draws
from quadswarm.scenarios.loader import load_scenario, with_overrides
from quadswarm.sim.paper000_kernels import view
from quadswarm.sim.runner import simulate

sys.path.insert(0, str(Path(__file__).parents[2] / "benchmarks"))
from reference_numpy import simulate_reference  # noqa: E402


@pytest.mark.parametrize("kernel", ["hierarchical", "composed"])
@pytest.mark.parametrize("protocol", ["fixed-time", "finite-time", "linear"])
def test_kernel_matches_numpy_reference(protocol, kernel):
    s = restrict(with_draws(load_scenario("paper-000-comparison"), 0), protocol=[protocol])
    s = with_overrides(s, {"simulation.duration": 1.0, "simulation.record": "all", "simulation.record_dtype": "float64",
                           "simulation.record_rate_hz": 1.0})
    rs = build_run_set(s).groups[0]
    ds = simulate(rs, kernel=kernel)  # the per-run kernels (libm, like numpy); lanes: test_lanes.py
    steps = int(round(1.0 / s.simulation.dt))
    ref = simulate_reference(view(rs), steps, s.simulation.dt)
    got = np.concatenate([ds[k].values[-1] for k in ("position", "velocity", "attitude", "attitude_rate",
                                                      "virtual_position", "virtual_velocity")], -1)
    want = ref[..., :18]
    # same equations and step: the only differences are rounding (FMA contraction, pow
    # implementations); observed ~1e-11 after 500 steps, 1e-9 leaves room for other CPUs/libms
    np.testing.assert_allclose(got, want, atol=1e-9, rtol=0)
