"""Engine: RK4 order, multi-rate hold, recording, divergence reporting."""

import math

import numba
import numpy as np
import pytest

from quadswarm.scenarios import build_run_set as build_runs
from quadswarm.scenarios.loader import load_scenario, with_overrides
from quadswarm.sim import engine
from quadswarm.sim.runner import simulate


@numba.njit(cache=True)
def osc_rhs(t, x, dx, diag, held, mode, work, r, model):
    """Harmonic oscillators: agent i has angular frequency model[0][r] * i."""
    w0 = model[0][r]
    for i in range(x.shape[0]):
        w = w0 * (i + 1)
        dx[i, 0] = x[i, 1]
        dx[i, 1] = -w * w * x[i, 0]
        diag[i, 0] = t


@numba.njit(cache=True)
def osc_post(t, x, work, r, model):
    if abs(x[0, 0]) > model[1][r]:
        return engine.DIVERGED_ATTITUDE, 0
    return engine.RUNNING, -1


OSC_INTEGRATE = engine.make_integrator(osc_rhs, osc_post, "test_oscillator")


def run_osc(dt, T, w0=1.0, limit=1e9, rec_every=1):
    n = int(round(T / dt))
    x = np.zeros((2, 3, 2))
    x[:, :, 0] = 1.0
    model = (np.array([w0, 2 * w0]), np.array([limit, limit]))
    rec = np.full((n // rec_every + 1, 2, 3, 3), np.nan)
    st, stt, sta = np.zeros(2, np.int64), np.full(2, np.nan), np.full(2, -1, np.int64)
    OSC_INTEGRATE(model, x, np.zeros((2, 3, 1)), 1, 1, 0.0, dt, 0, n, n, rec_every, 1,
                     np.array([0, 1, 2], np.int64), rec, st, stt, sta)
    return x, rec, st, stt, sta


def test_rk4_global_error_falls_16x_when_dt_halves():
    errs = []
    for dt in (0.02, 0.01, 0.005):
        x, *_ = run_osc(dt, 5.0)
        w = np.array([[1, 2, 3], [2, 4, 6]], float)
        errs.append(np.max(np.abs(x[:, :, 0] - np.cos(w * 5.0))))
    ratios = [errs[0] / errs[1], errs[1] / errs[2]]
    # fourth order: 2^4 = 16; the leading-term asymptotics hold to within ~10 % at these steps
    for q in ratios:
        assert 14.0 < q < 18.0, ratios


def test_recording_is_decimated_and_includes_final_sample():
    _, rec, *_ = run_osc(0.01, 1.0, rec_every=10)
    assert rec.shape[0] == 11
    np.testing.assert_allclose(rec[:, 0, 0, 2], np.arange(11) * 0.1, atol=1e-12)  # diag = time
    assert np.all(np.isfinite(rec))


def test_divergence_stops_only_the_bad_run_and_reports_time_and_agent():
    # agent 0 oscillates as cos(t): run 0's limit 2 is never reached, run 1's limit 0.9 trips
    # after the first step (|x| = cos(0.01) > 0.9)
    n = 100
    x = np.zeros((2, 1, 2))
    x[:, :, 0] = 1.0
    model = (np.array([1.0, 1.0]), np.array([2.0, 0.9]))  # run 1 trips as soon as |x| > 0.9
    rec = np.full((n + 1, 2, 1, 1), np.nan)
    st, stt, sta = np.zeros(2, np.int64), np.full(2, np.nan), np.full(2, -1, np.int64)
    OSC_INTEGRATE(model, x, np.zeros((x.shape[0], x.shape[1], 1)), 1, 1, 0.0, 0.01, 0, n, n, 1, 1,
                     np.array([0], np.int64), rec, st, stt, sta)
    assert st[0] == engine.RUNNING
    assert st[1] == engine.DIVERGED_ATTITUDE and sta[1] == 0
    assert stt[1] == pytest.approx(0.01)
    assert np.isnan(rec[5, 1, 0, 0]) and np.isfinite(rec[5, 0, 0, 0])


def test_non_finite_state_is_reported():
    n = 10
    x = np.zeros((1, 1, 2))
    x[0, 0, 0] = np.inf
    model = (np.array([1.0]), np.array([np.inf]))
    rec = np.full((n + 1, 1, 1, 1), np.nan)
    st, stt, sta = np.zeros(1, np.int64), np.full(1, np.nan), np.full(1, -1, np.int64)
    OSC_INTEGRATE(model, x, np.zeros((x.shape[0], x.shape[1], 1)), 1, 1, 0.0, 0.01, 0, n, n, 1, 1,
                     np.array([0], np.int64), rec, st, stt, sta)
    assert st[0] == engine.DIVERGED_NONFINITE and sta[0] == 0


def _smooth_closed_loop(dt, control_rate=None):
    """Closed loop of paper 000 in a smooth regime (linear protocol, no safeguard active)."""
    s = load_scenario("paper-000-feasibility")
    over = {"coordination.protocol": "linear", "simulation.dt": dt, "simulation.duration": 2.0,
            "simulation.record_rate_hz": 10.0, "simulation.record": ["position", "attitude"],
            "initial.positions": [[0.6, 0.4, 0.05], [-0.4, 0.6, 0.0], [-0.5, -0.4, 0.0], [0.45, -0.6, 0.0]]}
    if control_rate is not None:
        over["simulation.control_rate_hz"] = control_rate
    return simulate(build_runs(with_overrides(s, over)))


def test_closed_loop_rk4_converges_at_fourth_order():
    ref = _smooth_closed_loop(0.00025)
    errs = []
    for dt in (0.004, 0.002, 0.001):
        ds = _smooth_closed_loop(dt)
        errs.append(float(np.abs(ds.position.values[-1] - ref.position.values[-1]).max()))
    r1, r2 = errs[0] / errs[1], errs[1] / errs[2]
    # the t = 0 ... 2 s window has no acceleration switch, so the right-hand side is smooth
    assert 12.0 < r1 < 20.0 and 12.0 < r2 < 20.0, (errs, r1, r2)


def test_zero_order_hold_controller_is_first_order_in_its_period():
    cont = _smooth_closed_loop(0.001)
    e = []
    for rate in (250.0, 500.0):
        ds = _smooth_closed_loop(0.001, control_rate=rate)
        e.append(float(np.abs(ds.position.values[-1] - cont.position.values[-1]).max()))
    # halving the hold period roughly halves the deviation from the continuous controller
    assert 1.6 < e[0] / e[1] < 2.6, e
    assert math.isfinite(e[1]) and e[1] > 0


def test_zero_order_hold_does_not_depend_on_how_the_horizon_is_chunked():
    """The held command persists across kernel calls (controller ticks not aligned with chunks)."""
    s = load_scenario("paper-000-feasibility")
    s = with_overrides(s, {"simulation.control_rate_hz": 150.0, "simulation.duration": 2.0,
                           "simulation.record": ["position", "thrust"]})
    rs = build_runs(s)
    one = simulate(rs, chunks=1)
    many = simulate(rs, chunks=37)   # 37 does not divide the 1000 steps nor the controller period
    np.testing.assert_array_equal(one.position.values, many.position.values)
    assert np.nanmin(many.thrust.values[:, :, 1:]) > 0.0
