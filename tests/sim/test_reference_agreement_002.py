"""The composed kernel (paper 002's composition) against an independent numpy implementation of the same closed loop."""

import sys
from pathlib import Path

import numpy as np

from quadswarm.scenarios import build_run_set
from quadswarm.scenarios.loader import load_scenario, with_overrides
from quadswarm.sim.runner import simulate

sys.path.insert(0, str(Path(__file__).parents[2] / "benchmarks"))
from reference_numpy_002 import simulate_reference_002  # noqa: E402


def test_kernel_matches_numpy_reference_002():
    s = with_overrides(load_scenario("paper-002-open"), {"simulation.duration": 1.0, "simulation.record_rate_hz": 1.0,
                                                          "formation.yaw": 0.3})
    rs = build_run_set(s).groups[0]
    ds = simulate(rs)
    ref = simulate_reference_002(rs, 1000, s.simulation.dt)
    got = np.concatenate([ds.position.values[-1], ds.velocity.values[-1],
                          ds.rotation.values[-1].reshape(2, 4, 9), ds.angular_velocity.values[-1],
                          ds.rotor_speed.values[-1] / 1e4], -1)
    want = np.concatenate([ref[..., :18], ref[..., 18:22] / 1e4], -1)
    # same equations; differences: rounding, and Newton-Schulz vs SVD projection of R (both the
    # polar factor); rotor speeds compared in units of 1e4 rpm
    np.testing.assert_allclose(got, want, atol=1e-9, rtol=0)
