"""Closest approach between record samples (cubic Hermite interpolation of recorded p, v)."""

import numpy as np
import pytest

from quadswarm.analysis.safety import closest_approach


def _two(t, p1, p2, v1, v2):
    p = np.stack([p1, p2], axis=1)[:, None]       # (T, 1, 2, 3)
    v = np.stack([v1, v2], axis=1)[:, None]
    return p, v


def test_straight_crossing_between_samples_is_exact():
    """Two agents on straight lines whose closest approach (0.05 m at t = 0.4537 s) falls between
    10 Hz samples: the Hermite interpolant of linear motion is exact, so the distance and time are
    exact to rounding (1e-9), while the samples alone miss it by 9 cm."""
    t = np.arange(0.0, 1.0001, 0.1)
    t0, speed, gap = 0.4537, 2.0, 0.05
    p1 = np.stack([speed * (t - t0), 0 * t, 0 * t], -1)
    p2 = np.stack([0 * t, speed * (t - t0), gap + 0 * t], -1)
    v1 = np.tile([speed, 0.0, 0.0], (t.size, 1))
    v2 = np.tile([0.0, speed, 0.0], (t.size, 1))
    p, v = _two(t, p1, p2, v1, v2)
    got = closest_approach(t, p, v)
    assert got["distance"][0] == pytest.approx(gap, abs=1e-9)
    assert got["time"][0] == pytest.approx(t0, abs=1e-7)
    assert tuple(got["pair"][0]) == (0, 1)
    sampled = closest_approach(t, p)["distance"][0]
    assert sampled > gap + 0.08                                    # the record points alone miss it by 9 cm


def test_curved_approach_within_the_interpolation_error_bound():
    """Relative motion on a circle of radius 1 m about a point 1.2 m away (closest 0.2 m): with a
    100 Hz record the Hermite error bound h^4/384 max|d''''| = (0.01)^4/384 * w^4 r is ~1e-9 m."""
    w, r = 3.0, 1.0
    t = np.arange(0.0, 2.0001, 0.01)
    ph = w * t
    rel = np.stack([1.2 - r * np.cos(ph), r * np.sin(ph), 0 * t], -1)
    relv = np.stack([r * w * np.sin(ph), r * w * np.cos(ph), 0 * t], -1)
    p, v = _two(t, rel, np.zeros_like(rel), relv, np.zeros_like(relv))
    got = closest_approach(t, p, v)["distance"][0]
    assert got == pytest.approx(0.2, abs=1e-6)


def test_non_finite_samples_are_ignored_and_an_empty_run_is_nan():
    t = np.arange(0.0, 1.0001, 0.1)
    p = np.zeros((t.size, 2, 3, 3))
    p[:, :, 1, 0], p[:, :, 2, 0] = 1.0, 3.0
    p[5:, 1] = np.nan                                              # run 1 diverged at t = 0.5 s
    p[:, 1, :, :] = np.nan
    got = closest_approach(t, p, np.zeros_like(p))
    assert got["distance"][0] == pytest.approx(1.0)
    assert np.isnan(got["distance"][1]) and tuple(got["pair"][1]) == (-1, -1)


def test_many_pairs_and_runs_agree_with_a_dense_scipy_hermite_search(monkeypatch):
    """7 agents (21 pairs) in 3 runs on smooth random paths sampled at 10 Hz: the closest approach of
    every run equals the minimum of scipy's CubicHermiteSpline of each pair's relative position on
    a grid of 400 points per interval, within that grid's error (0.5 max f'' (h/800)^2 for the distance
    f = |d|, f'' <= max|d''| + max|d'|^2 / f, computed from the spline), with the same pair; processing
    the pairs one at a time gives the same bits."""
    from scipy.interpolate import CubicHermiteSpline

    from quadswarm.analysis import safety

    rng = np.random.default_rng(7)
    t = np.arange(0.0, 3.0001, 0.1)
    n_runs, n_agents = 3, 7
    amp, w, ph = rng.uniform(0.5, 2.0, (3, n_runs, n_agents, 3)), rng.uniform(0.5, 3.0, (n_runs, n_agents, 3)), \
        rng.uniform(0, 2 * np.pi, (n_runs, n_agents, 3))
    arg = w[None] * t[:, None, None, None] + ph[None]
    p = amp[0][None] * np.sin(arg) + amp[1][None] * 0.3
    v = amp[0][None] * w[None] * np.cos(arg)
    got = closest_approach(t, p, v)
    fine = np.linspace(t[0], t[-1], 400 * (t.size - 1) + 1)
    for r in range(n_runs):
        best, best_pair, err = np.inf, None, 0.0
        for a in range(n_agents):
            for b in range(a + 1, n_agents):
                spl = CubicHermiteSpline(t, p[:, r, a] - p[:, r, b], v[:, r, a] - v[:, r, b])
                dmin = np.linalg.norm(spl(fine), axis=-1).min()
                if dmin < best:
                    best, best_pair = dmin, (a, b)
                    curv = (np.linalg.norm(spl(fine, 2), axis=-1).max()
                            + np.linalg.norm(spl(fine, 1), axis=-1).max() ** 2 / dmin)
                    err = 0.5 * curv * ((fine[1] - fine[0]) / 2) ** 2
        assert best - err - 1e-12 <= got["distance"][r] <= best + 1e-12
        assert tuple(got["pair"][r]) == best_pair
    monkeypatch.setattr(safety, "PAIR_CHUNK_BYTES", 1)
    one_by_one = closest_approach(t, p, v)
    for k in got:
        np.testing.assert_array_equal(got[k], one_by_one[k])


def test_pairs_within_a_contact_distance_count_contacts_between_samples():
    """Three agents on straight lines: 0-1 pass 0.05 m apart between 10 Hz samples (the samples alone show
    over 0.13 m), 0-2 and 1-2 stay metres apart.  With contact distances 0.06 / 0.04 / 0.20 m per run (two
    radii) the counts are 1 / 0 / 1; without velocities the between-sample contact is missed at 0.06 m."""
    t = np.arange(0.0, 1.0001, 0.1)
    t0, speed, gap = 0.4537, 2.0, 0.05
    p1 = np.stack([speed * (t - t0), 0 * t, 0 * t], -1)
    p2 = np.stack([0 * t, speed * (t - t0), gap + 0 * t], -1)
    p3 = np.tile([5.0, 5.0, 5.0], (t.size, 1))
    v1 = np.tile([speed, 0.0, 0.0], (t.size, 1))
    v2 = np.tile([0.0, speed, 0.0], (t.size, 1))
    p = np.repeat(np.stack([p1, p2, p3], axis=1)[:, None], 3, axis=1)        # (T, 3 runs, 3 agents, 3)
    v = np.repeat(np.stack([v1, v2, 0 * v1], axis=1)[:, None], 3, axis=1)
    got = closest_approach(t, p, v, within=np.array([0.06, 0.04, 0.20]))
    assert got["pairs_within"].tolist() == [1, 0, 1]
    assert closest_approach(t, p, within=0.06)["pairs_within"].tolist() == [0, 0, 0]
    assert "pairs_within" not in closest_approach(t, p, v)


def test_run_metrics_report_colliding_pairs_with_the_configured_radius():
    """Paper 000's comparison draws: the metric counts, per run, the follower pairs closer than two radii;
    a radius of 0 m can touch nothing, and a larger radius can only count more pairs."""
    from quadswarm.analysis.metrics import run_metrics
    from quadswarm.pipeline import metric_options
    from quadswarm.scenarios import build_run_set
    from quadswarm.scenarios.loader import load_scenario, with_overrides
    from quadswarm.sim.runner import simulate
    s = with_overrides(load_scenario("paper-000-feasibility"), {"simulation.duration": 4.0})
    ds = simulate(build_run_set(s))
    opts = metric_options(s)
    assert opts["vehicle_radius"] == "arm_length"
    m = run_metrics(ds, **opts)[0]
    assert m["collision_radius_m"] == s.vehicle.arm_length == 0.2
    assert (m["colliding_pairs"] > 0) == (m["closest_approach_m"] < 0.4)
    counts = [run_metrics(ds, **{**opts, "vehicle_radius": r})[0]["colliding_pairs"] for r in (1e-9, 0.2, 1.0, 50.0)]
    assert counts[0] == 0 and counts == sorted(counts) and counts[-1] == 6      # 4 followers: 6 pairs
    t = with_overrides(s, {"metrics.vehicle_radius_m": 1.0})
    assert run_metrics(ds, **metric_options(t))[0]["colliding_pairs"] == counts[2]
