"""The point mass (quadswarm.vehicles.point_mass) under a tracking law: its error obeys e'' = -kp e - kv e', solved in
closed form, and the RK4 step's global error falls as dt^4."""

import numpy as np
import pytest

from quadswarm import pipeline
from quadswarm.analysis.bound_study import TRACKING, virtual_layer_scenario
from quadswarm.scenarios.build import build_run_set
from quadswarm.sim.runner import simulate

E0 = np.array([0.3, -0.2, 0.1])     # m, the point mass off its virtual state
W0 = np.array([-0.1, 0.05, 0.2])    # m/s


def _run(dt: float, backend: str = "auto"):
    """The linear consensus layer exactly at consensus behind a constant-velocity leader (the virtual states move at
    the leader's velocity, a_ref = 0; linear, not fixed-time: ``sig^0.2`` would turn the ulp disagreements of
    ``(p_hat_i - h_i) - (p_hat_j - h_j)`` into ~1e-3 m/s^2), each point mass started E0, W0 off its virtual state.
    Returns the time and the position error p - p_hat (T, N, 3)."""
    base = pipeline.load("paper-000-feasibility", {"coordination": {"protocol": "linear"}})
    s = virtual_layer_scenario(base, dt=dt, duration=4.0, record_every=1)
    s = pipeline.load(s, {"simulation.record": ["position", "virtual_position"], "simulation.record_rate_hz": 1.0 / dt,
                          "simulation.backend": backend})
    rs = build_run_set(s).groups[0]
    c0 = rs.composition.offsets["coordinate"]
    lead = rs.x0[0, 0, 0:6]
    off = np.asarray(s.formation.offsets, float)
    rs.x0[0, 1:, c0:c0 + 3] = lead[0:3] + off
    rs.x0[0, 1:, c0 + 3:c0 + 6] = lead[3:6]
    rs.x0[0, 1:, 0:3] = lead[0:3] + off + E0
    rs.x0[0, 1:, 3:6] = lead[3:6] + W0
    ds = simulate(rs)
    return ds.time.values, (ds.position.values - ds.virtual_position.values)[:, 0, 1:]


def _analytic(t: np.ndarray) -> np.ndarray:
    """e(t) = exp(-a t) (E0 cos(w t) + (W0 + a E0) / w sin(w t)), a = kv / 2, w = sqrt(kp - a^2): (T, 3)."""
    a = TRACKING["kv"] / 2
    w = np.sqrt(TRACKING["kp"] - a * a)
    tt = t[:, None]
    return np.exp(-a * tt) * (E0 * np.cos(w * tt) + (W0 + a * E0) / w * np.sin(w * tt))


def test_tracking_error_is_the_damped_oscillator():
    """RK4's global error at dt = 1 ms on this system (|lambda| = 2 1/s) is of order 1e-13 m (measured 3e-14);
    1e-12 leaves room for rounding.  The reference backend gives the same numbers (to rounding: 1e-12 m; measured
    equal)."""
    t, e = _run(1e-3)
    want = _analytic(t)
    for i in range(e.shape[1]):
        assert np.abs(e[:, i] - want).max() < 1e-12
    _, e_ref = _run(1e-3, backend="reference")
    assert np.abs(e_ref - e).max() < 1e-12


@pytest.mark.parametrize("dt", [0.01])
def test_global_error_falls_as_dt_to_the_fourth(dt):
    """Halving the step divides the error at t = 4 s by 2^4 = 16 (12..20: the asymptotic regime at these steps;
    measured 16.1 from 10 ms to 5 ms)."""
    errs = []
    for h in (dt, dt / 2):
        t, e = _run(h)
        errs.append(np.abs(e[-1, 0] - _analytic(t[-1:])[0]).max())
    assert 12.0 < errs[0] / errs[1] < 20.0, errs
