"""Piecewise polynomials: derivatives at many times, hold after the end, open-ended pieces."""

import numpy as np
from numpy.polynomial import polynomial as P

from quadswarm.planning.polynomial import PiecewisePolynomial, piecewise_constant_acceleration


def test_derivatives_match_numpy_polynomial_and_hold_after_the_end():
    rng = np.random.default_rng(0)
    breaks = np.array([0.0, 1.0, 2.5, 4.0])
    coeffs = rng.normal(size=(3, 3, 6))
    pp = PiecewisePolynomial(breaks, coeffs)
    t = np.linspace(-0.5, 5.0, 301)
    got = pp(t, order=4)
    for n, ti in enumerate(t):
        k = 0 if ti <= 0 else (2 if ti >= 4.0 else int(np.searchsorted(breaks, ti, side="right") - 1))
        tau = np.clip(ti, 0.0, 4.0) - breaks[k]
        for d in range(5):
            want = [P.polyval(tau, P.polyder(coeffs[k, a], d)) if d else P.polyval(tau, coeffs[k, a]) for a in range(3)]
            if ti >= 4.0 and d > 0:
                want = [0.0, 0.0, 0.0]  # held after the end
            np.testing.assert_allclose(got[d, n], want, atol=1e-9 * (1 + np.abs(want).max()))


def test_piecewise_constant_acceleration_is_continuous_and_open_ended():
    lead = piecewise_constant_acceleration([0, 0, 0], [0.5, 0.5, 0], [0, 3, 12],
                                           [[0.1, 0.1, 0.05], [-0.1, 0.1, 0], [0, -0.1, -0.05]])
    # spec 000 Sec. 9 closed forms
    np.testing.assert_allclose(lead(3.0)[0], [1.95, 1.95, 0.225], atol=1e-12)
    np.testing.assert_allclose(lead(12.0)[0], [5.1, 13.2, 1.575], atol=1e-12)
    sig = 5.0
    np.testing.assert_allclose(lead(12.0 + sig)[0], [5.1 - 0.1 * sig, 13.2 + 1.7 * sig - 0.05 * sig**2,
                                                     1.575 + 0.15 * sig - 0.025 * sig**2], atol=1e-12)
    d = lead(np.array([3.0 - 1e-9, 3.0 + 1e-9]), order=1)
    np.testing.assert_allclose(d[:, 0], d[:, 1], atol=1e-8)  # position and velocity continuous
