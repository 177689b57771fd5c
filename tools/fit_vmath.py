"""Near-minimax polynomial coefficients of :mod:`quadswarm._vmath` (run: ``python tools/fit_vmath.py``).

Each kernel is fitted by least squares in the Chebyshev basis on 4000 Chebyshev points of its
reduced interval (within a small factor of the minimax error) and converted to monomial
coefficients, which the module evaluates by Horner's rule.  Reference values come from series
summed smallest term first (``exp``, ``log``) or from numpy (``atan``); their rounding (~1e-16
relative) is damped by the factor the kernel is multiplied with (``r^2``, ``f^3``, ``u``), see
the printed error estimates.  ``tests/test_vmath.py`` checks the resulting functions against numpy.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.polynomial import Chebyshev, Polynomial


def _cheb_points(a: float, b: float, n: int = 4000) -> np.ndarray:
    k = np.arange(n)
    return 0.5 * (a + b) + 0.5 * (b - a) * np.cos(np.pi * (k + 0.5) / n)


def _series(terms, x):
    """Sum a series given as a function of j (j = 0..59) at x, smallest term first."""
    out = np.zeros_like(x)
    for j in range(59, -1, -1):
        out += terms(j, x)
    return out


def fit(name: str, x: np.ndarray, y: np.ndarray, deg: int, damp: np.ndarray) -> np.ndarray:
    c = Chebyshev.fit(x, y, deg, domain=[x.min(), x.max()]).convert(kind=Polynomial, domain=[-1, 1], window=[-1, 1])
    coef = c.coef
    err = np.abs(Polynomial(coef)(x) - y) / np.abs(y)
    print(f"{name}: degree {deg}, max relative error of the kernel {err.max():.2e}, "
          f"damped to {np.max(err * damp):.2e} in the function")
    print("    " + ", ".join(repr(float(v)) for v in coef))
    return coef


def main() -> None:
    # exp: e^r = 1 + r + r^2 T(r), T(r) = sum_j r^j / (j + 2)!, |r| <= ln2 / 2
    h = 0.5 * math.log(2.0)
    r = _cheb_points(-h, h)
    t = _series(lambda j, x: x**j / math.factorial(j + 2), r)
    fit("exp tail T(r)", r, t, 9, r * r * 0.5)
    # log m = 2 f + 2 f t S(t), t = f^2, f = (m - 1)/(m + 1) for m in [sqrt(1/2), sqrt(2)]
    tmax = ((math.sqrt(2.0) - 1.0) / (math.sqrt(2.0) + 1.0)) ** 2
    tt = _cheb_points(0.0, tmax)
    s = _series(lambda j, x: x**j / (2 * j + 3), tt)
    fit("log series S(t)", tt, s, 6, tt)
    # atan u = u P(u^2), |u| <= tan(pi / 8)
    umax = math.tan(math.pi / 8.0) ** 2
    uu = _cheb_points(1e-12, umax)
    p = np.arctan(np.sqrt(uu)) / np.sqrt(uu)
    fit("atan P(t)", uu, p, 11, np.ones_like(uu))


if __name__ == "__main__":
    main()
