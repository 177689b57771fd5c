"""sig^gamma: odd, exact at 0, and the one-power pair identity used by protocol (8)."""

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from quadswarm.coordination.protocols import sig, sig_np

finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False)
gammas = st.floats(min_value=0.05, max_value=1.95)


@given(finite, gammas)
def test_sig_is_odd(x, g):
    assert sig(-x, g) == -sig(x, g)


def test_sig_exact_at_zero_and_real_for_negative_arguments():
    for g in (0.2, 0.5, 1.0, 1.8):
        assert sig(0.0, g) == 0.0 and sig(-0.0, g) == 0.0
        assert math.isfinite(sig(-2.0, g))
    assert sig(-8.0, 1.0 / 3.0) == -2.0 or abs(sig(-8.0, 1.0 / 3.0) + 2.0) < 1e-15
    # numpy's power would give NaN here; sig must not
    assert np.all(np.isfinite(sig_np(np.array([-3.0, -1e-9, 0.0]), 0.2)))


def test_odd_odd_exponent_equals_real_power():
    # (q -/+ p)/q with p even, q odd: x^mu is a real odd function (spec 000 Sec. 5.2)
    x = -0.37
    mu = 1 - 4 / 5
    assert abs(sig(x, mu) - (-(abs(x) ** (1 / 5)))) < 1e-15


def test_branch_free_sig_of_the_vectorised_kernels():
    """sig_pair_select / sig_select (x |x|^(mu-1) and x / |x|^(mu-1), used by the lane kernels)
    equal sig: odd, exact zeros at +-0, within the power's few-ulp error elsewhere."""
    from numba import njit

    from quadswarm.coordination.protocols import sig_pair_select, sig_select

    @njit
    def pairs(x, mu, out):
        for i in range(x.size):
            out[0, i], out[1, i] = sig_pair_select(x[i], mu)
            out[2, i] = sig_select(x[i], mu)

    rng = np.random.default_rng(3)
    x = rng.choice([-1.0, 1.0], 4000) * 10.0 ** rng.uniform(-12, 6, 4000)
    x = np.concatenate([x, -x[:50], [0.0, -0.0, 1.0, -1.0]])
    for mu in (0.2, 43 / 49, 0.5, 1.0, 1.8):
        out = np.empty((3, x.size))
        pairs(x, mu, out)
        want1 = np.array([sig(v, mu) for v in x])
        want2 = np.array([sig(v, 2.0 - mu) for v in x])
        # 256 ulp: the power's rounding of b log2 a (|b log2 a| <= 40 here, see test_vmath) and a product
        np.testing.assert_allclose(out[0], want1, rtol=256 * 2.2e-16, atol=0)
        np.testing.assert_allclose(out[1], want2, rtol=256 * 2.2e-16, atol=0)
        np.testing.assert_allclose(out[2], want1, rtol=256 * 2.2e-16, atol=0)
        assert np.all(out[:, x == 0.0] == 0.0)
        np.testing.assert_array_equal(out[:, 4000:4050], -out[:, :50])          # odd, exactly
        if mu == 1.0:
            np.testing.assert_array_equal(out[0], x)                            # the linear protocol: exact
