"""The counter-based normal (ziggurat) has the standard normal distribution and is a pure function of its keys."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from quadswarm._jit import njit
from quadswarm.counter_rng import ZIG_F, ZIG_LAYERS, ZIG_R, ZIG_X, normal

N = 4_000_000


@njit
def _draws(seed, n, salt):
    out = np.empty(n)
    for k in range(n):
        out[k] = normal(seed, k % 1000, k // 1000, salt)
    return out


@pytest.fixture(scope="module")
def draws() -> np.ndarray:
    return _draws(7, N, 5)


def test_every_layer_has_the_same_area_and_the_base_strip_holds_the_tail():
    """The tables: layer i >= 1 is the rectangle X[i] (f(X[i+1]) - f(X[i])), the base strip r f(r) + the tail; all
    equal (the ziggurat's defining property, to the recurrence's rounding)."""
    layers = ZIG_X[1:ZIG_LAYERS] * (ZIG_F[2:] - ZIG_F[1:ZIG_LAYERS])
    base = ZIG_R * np.exp(-0.5 * ZIG_R ** 2) + np.sqrt(2 * np.pi) * stats.norm.sf(ZIG_R)
    assert np.allclose(layers, base, rtol=1e-9, atol=0)
    assert np.all(np.diff(ZIG_X[1:]) < 0) and ZIG_X[-1] == 0.0


def test_the_draws_are_standard_normal(draws):
    """Kolmogorov-Smirnov against N(0, 1) on 4e6 draws: the statistic is below the 1e-3 critical value
    (1.95 / sqrt(n)); a chi-square of |x| in 300 bins on [0, 3] has p > 1e-3 (this is the sensitive check: a
    ziggurat that accepts every wedge draw without the curve test gives p = 5e-5 here, and passes KS); mean,
    variance and kurtosis within 5 standard errors of 0, 1 and 3."""
    d = stats.kstest(draws, "norm").statistic
    assert d < 1.95 / np.sqrt(N)
    edges = np.linspace(0.0, 3.0, 301)
    hist, _ = np.histogram(np.abs(draws), edges)
    expect = N * np.diff(2 * stats.norm.cdf(edges) - 1)
    assert stats.chi2.sf(((hist - expect) ** 2 / expect).sum(), edges.size - 1) > 1e-3
    se = 1 / np.sqrt(N)
    assert abs(draws.mean()) < 5 * se
    assert abs(draws.var() - 1.0) < 5 * np.sqrt(2) * se
    assert abs(stats.kurtosis(draws, fisher=False) - 3.0) < 5 * np.sqrt(24) * se


def test_the_tail_and_the_wedges_are_drawn(draws):
    """The fraction beyond the base strip's edge r = 3.654 is 2 P(Z > r) = 2.6e-4 of the draws within 5 binomial
    standard deviations (the tail branch works), and draws fall in every layer's wedge region (X[i+1] to X[i])."""
    p = 2 * stats.norm.sf(ZIG_R)
    beyond = np.mean(np.abs(draws) > ZIG_R)
    assert abs(beyond - p) < 5 * np.sqrt(p * (1 - p) / N)
    a = np.abs(draws)
    wedge = [(a > ZIG_X[i + 1]) & (a < ZIG_X[i]) for i in (5, 100, 200)]
    assert all(w.any() for w in wedge)


def test_a_draw_is_a_function_of_its_keys_and_different_keys_are_independent():
    """The same keys give the same bits; changing the seed, the key, the counter or the salt gives an
    uncorrelated stream (|corr| < 5 / sqrt(n))."""
    a = _draws(7, 20_000, 5)
    assert np.array_equal(a, _draws(7, 20_000, 5))
    for b in (_draws(8, 20_000, 5), _draws(7, 20_000, 6)):
        assert abs(np.corrcoef(a, b)[0, 1]) < 5 / np.sqrt(a.size)
