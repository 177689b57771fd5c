"""Polynomial coefficients of :mod:`quadswarm._vmath` by Chebyshev economisation (``python tools/fit_vmath.py``).

For each kernel, a Taylor polynomial of high degree (exact rational coefficients) on the
kernel's reduced interval is rewritten in the Chebyshev basis of that interval, exactly, with
:class:`fractions.Fraction`; the highest Chebyshev terms are dropped and the rest converted back
to monomials and rounded to float64.  Since ``|T_k| <= 1`` on the interval, the sum of the
dropped coefficients plus the Taylor remainder bounds the error -- a guaranteed bound, printed
with the coefficients, within a few per cent of the minimax error for these smooth kernels.
``tests/test_vmath.py`` checks the functions built from them against numpy.
"""

from __future__ import annotations

from fractions import Fraction as Q
from math import comb, factorial

LN2 = Q("0.69314718055994530941723212145817656807550013436026")   # 50 digits


def _shift(coef: list[Q], scale: Q, offset: Q) -> list[Q]:
    """Coefficients of ``p(scale * y + offset)`` in ``y`` for ``p`` given by monomial ``coef``."""
    out = [Q(0)] * len(coef)
    for j, a in enumerate(coef):
        for i in range(j + 1):
            out[i] += a * comb(j, i) * scale**i * offset ** (j - i)
    return out


def _to_chebyshev(coef: list[Q]) -> list[Q]:
    """Monomial -> Chebyshev coefficients on [-1, 1] (``y^j = 2^(1-j) sum_k C(j, (j-k)/2) T_k``)."""
    out = [Q(0)] * len(coef)
    for j, a in enumerate(coef):
        for k in range(j % 2, j + 1, 2):
            c = Q(comb(j, (j - k) // 2), 2 ** (j - 1)) if j else Q(1)
            out[k] += a * (c / 2 if (k == 0 and j) else c)
    return out


def _from_chebyshev(cheb: list[Q]) -> list[Q]:
    """Chebyshev -> monomial coefficients (T_0 = 1, T_1 = y, T_{k+1} = 2 y T_k - T_{k-1})."""
    n = len(cheb)
    t_prev, t_cur = [Q(1)] + [Q(0)] * (n - 1), [Q(0), Q(1)] + [Q(0)] * (n - 2)
    out = [cheb[0] * v for v in t_prev]
    if n > 1:
        out = [o + cheb[1] * v for o, v in zip(out, t_cur, strict=True)]
    for k in range(2, n):
        t_next = [2 * (t_cur[i - 1] if i else Q(0)) - t_prev[i] for i in range(n)]
        out = [o + cheb[k] * v for o, v in zip(out, t_next, strict=True)]
        t_prev, t_cur = t_cur, t_next
    return out


def economise(taylor: list[Q], lo: Q, hi: Q, degree: int, remainder: Q) -> tuple[list[float], float]:
    """Degree-``degree`` polynomial close to ``sum taylor[j] x^j`` on ``[lo, hi]`` and its error bound."""
    half, mid = (hi - lo) / 2, (hi + lo) / 2
    cheb = _to_chebyshev(_shift(taylor, half, mid))                 # x = half * y + mid
    bound = sum(abs(c) for c in cheb[degree + 1:]) + remainder
    mono_y = _from_chebyshev(cheb[:degree + 1])
    mono_x = _shift(mono_y, 1 / half, -mid / half)[:degree + 1]     # y = (x - mid) / half
    return [float(c) for c in mono_x], float(bound)


def kernels() -> dict[str, tuple[list[float], float]]:
    """The kernels of :mod:`quadswarm._vmath`: name -> (monomial coefficients, error bound of the kernel)."""
    n = 40
    out = {}
    # exp: e^r = 1 + r + r^2 T(r), T(r) = sum_j r^j / (j + 2)!, |r| <= 0.347 > ln2 / 2
    h = Q(347, 1000)
    out["EXP_T"] = economise([Q(1, factorial(j + 2)) for j in range(n)], -h, h, 9, 2 * h**n / factorial(n + 2))
    # 2^r = 1 + r ln2 + r^2 T2(r), T2(r) = sum_j ln2^(j+2) r^j / (j + 2)!, |r| <= 1/2 (pow_pos)
    h = Q(1, 2)
    out["EXP2_T"] = economise([LN2 ** (j + 2) / factorial(j + 2) for j in range(n)], -h, h, 9,
                              2 * (LN2 * h) ** n / factorial(n + 2))
    # log2 m = f (K + t S2(t)), K = 2 / ln2, S2 = K S (pow_pos)
    t = Q(295, 10000)
    out["LOG2_S"] = economise([2 / LN2 / (2 * j + 3) for j in range(n)], Q(0), t, 6, 2 * 2 / LN2 * t**n)
    # log m = 2 f + 2 f t S(t), t = f^2 <= 0.0295 (f = (m - 1)/(m + 1), m in [sqrt(1/2), sqrt(2)])
    t = Q(295, 10000)
    out["LOG_S"] = economise([Q(1, 2 * j + 3) for j in range(n)], Q(0), t, 6, 2 * t**n)
    # sin r = r - r t S(t), cos r = 1 - t/2 + t^2 C(t), t = r^2 <= 0.62 > (pi/4)^2
    t = Q(62, 100)
    out["SIN_S"] = economise([Q((-1) ** j, factorial(2 * j + 3)) for j in range(n)], Q(0), t, 5,
                             t**n / factorial(2 * n + 3))
    out["COS_C"] = economise([Q((-1) ** j, factorial(2 * j + 4)) for j in range(n)], Q(0), t, 5,
                             t**n / factorial(2 * n + 4))
    # atan u = u P(u^2), P(t) = sum (-1)^j t^j / (2 j + 1), 0 <= t <= 0.1716 > tan(pi/8)^2
    t = Q(1716, 10000)
    out["ATAN_P"] = economise([Q((-1) ** j, 2 * j + 1) for j in range(n)], Q(0), t, 10, t**n)
    return out


def main() -> None:
    for name, (coef, bound) in kernels().items():
        print(f"{name} = ({', '.join(repr(c) for c in coef)})  # degree {len(coef) - 1}, error <= {bound:.1e}")


if __name__ == "__main__":
    main()
