"""Branch-free elementary functions that LLVM can inline and vectorise.

numba's PyPI wheels ship llvmlite without SVML, so ``math.exp``/``log``/``pow``/``sin``/
``cos``/``asin``/``atan2`` compile to scalar libm calls, which stop LLVM from vectorising a
loop.  The batched paper-000 kernel (:mod:`quadswarm.sim.hierarchical_lanes`) loops over
runs innermost and uses these instead.  They use only arithmetic, selects and bit
reinterpretation.  Accuracy (tests/test_vmath.py, against numpy): exp, log, sin, cos within a
few ulp; pow_pos within ~1e-15 relative for |b log a| < 50; atan2, asin within a few ulp.

Algorithms (textbook; Muller, *Elementary Functions*, 2016): exp by ``x = k ln2 + r`` and a
Taylor polynomial of degree 13; log by ``x = 2^e m``, ``log m = 2 atanh((m-1)/(m+1))``;
sin/cos by a three-part reduction by pi/2 and Taylor polynomials on [-pi/4, pi/4];
atan by the reductions ``t -> 1/t`` and ``t -> (t - 1)/(t + 1)`` and an odd series on
``|t| <= tan(pi/8)``.
"""

from __future__ import annotations

import math

import numba
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from ._jit import FASTMATH

__all__ = ["exp", "log", "pow_pos", "sincos", "sincos_shift", "atan", "atan2", "asin", "sign"]

_inl = numba.njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")


@intrinsic
def _f2i(typingctx, x):
    sig = types.int64(types.float64)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))

    return sig, codegen


@intrinsic
def _i2f(typingctx, x):
    sig = types.float64(types.int64)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return sig, codegen


LN2_HI = 6.93147180369123816490e-01
LN2_LO = 1.90821492927058770002e-10
INV_LN2 = 1.44269504088896338700e+00


@_inl
def exp(x):
    """``e^x``; arguments are clamped to [-708, 708] (results 3e-308 .. 3e307).

    The Taylor polynomial of ``(e^r - 1 - r) / r^2`` is evaluated by Estrin's scheme (independent
    pairs combined by ``r^2, r^4, r^8``): a third of the dependent-FMA latency of Horner's rule,
    which is what bounds a loop that feeds this into further work (``pow_pos``).
    """
    x = min(max(x, -708.0), 708.0)
    k = math.floor(x * INV_LN2 + 0.5)
    r = (x - k * LN2_HI) - k * LN2_LO
    r2 = r * r
    r4 = r2 * r2
    r8 = r4 * r4
    # 1/j! for j = 2..13 as pairs (c_j + c_{j+1} r)
    p23 = 0.5 + r * (1.0 / 6.0)
    p45 = 1.0 / 24.0 + r * (1.0 / 120.0)
    p67 = 1.0 / 720.0 + r * (1.0 / 5040.0)
    p89 = 1.0 / 40320.0 + r * (1.0 / 362880.0)
    p1011 = 1.0 / 3628800.0 + r * (1.0 / 39916800.0)
    p1213 = 1.0 / 479001600.0 + r * (1.0 / 6227020800.0)
    tail = ((p23 + r2 * p45) + r4 * (p67 + r2 * p89)) + r8 * (p1011 + r2 * p1213)
    p = 1.0 + (r + r2 * tail)
    return p * _i2f((numba.int64(k) + 1023) << 52)


@_inl
def _log_hi_lo(x):
    """``log x = hi + lo`` for normal ``x > 0`` (the series in ``f^2`` by Estrin's scheme, see :func:`exp`)."""
    b = _f2i(x)
    e = ((b >> 52) & 0x7FF) - 1023
    m = _i2f((b & 0x000FFFFFFFFFFFFF) | 0x3FF0000000000000)  # [1, 2)
    big = m > 1.4142135623730951
    m = m * 0.5 if big else m
    ef = float(e + 1 if big else e)
    f = (m - 1.0) / (m + 1.0)
    t = f * f
    t2 = t * t
    t4 = t2 * t2
    t8 = t4 * t4
    # s = sum_j t^j / (2 j + 3), j = 0..9, as pairs
    p01 = 1.0 / 3.0 + t * (1.0 / 5.0)
    p23 = 1.0 / 7.0 + t * (1.0 / 9.0)
    p45 = 1.0 / 11.0 + t * (1.0 / 13.0)
    p67 = 1.0 / 15.0 + t * (1.0 / 17.0)
    p89 = 1.0 / 19.0 + t * (1.0 / 21.0)
    s = ((p01 + t2 * p23) + t4 * (p45 + t2 * p67)) + t8 * p89
    return ef * LN2_HI + 2.0 * f, ef * LN2_LO + 2.0 * f * t * s


@_inl
def log(x):
    """Natural logarithm for normal ``x > 0`` (callers guarantee the domain)."""
    hi, lo = _log_hi_lo(x)
    return hi + lo


@_inl
def pow_pos(a, b):
    """``a^b`` for normal ``a > 0`` (callers handle ``a = 0``)."""
    hi, lo = _log_hi_lo(a)
    return exp(b * hi + b * lo)


PIO2_1 = 1.57079632673412561417e+00
PIO2_2 = 6.07710050650619224932e-11
PIO2_3 = 2.02226624879595063154e-21
TWO_OVER_PI = 6.36619772367581382433e-01


@_inl
def sincos(x):
    """``(sin x, cos x)`` for ``|x| <= 1e5``."""
    k = math.floor(x * TWO_OVER_PI + 0.5)
    r = ((x - k * PIO2_1) - k * PIO2_2) - k * PIO2_3
    r2 = r * r
    s = 1.0 / 355687428096000.0
    s = -s * r2 + 1.0 / 1307674368000.0
    s = s * r2 - 1.0 / 6227020800.0
    s = s * r2 + 1.0 / 39916800.0
    s = s * r2 - 1.0 / 362880.0
    s = s * r2 + 1.0 / 5040.0
    s = s * r2 - 1.0 / 120.0
    s = s * r2 + 1.0 / 6.0
    sn = r - r * r2 * s
    c = -1.0 / 6402373705728000.0
    c = c * r2 + 1.0 / 20922789888000.0
    c = c * r2 - 1.0 / 87178291200.0
    c = c * r2 + 1.0 / 479001600.0
    c = c * r2 - 1.0 / 3628800.0
    c = c * r2 + 1.0 / 40320.0
    c = c * r2 - 1.0 / 720.0
    c = c * r2 + 1.0 / 24.0
    cs = 1.0 - 0.5 * r2 + r2 * r2 * c
    q = numba.int64(k) & 3
    sa = cs if (q & 1) else sn      # sin(x) = sin r, cos r, -sin r, -cos r for q = 0..3
    ca = sn if (q & 1) else cs      # cos(x) = cos r, -sin r, -cos r, sin r
    sgs = -1.0 if (q & 2) else 1.0
    sgc = -1.0 if ((q + 1) & 2) else 1.0
    return sgs * sa, sgc * ca


SHIFT_MAX = 0.2   # |d| (rad) up to which sincos_shift is within 1 ulp-level of sincos(x + d)


@_inl
def sincos_shift(s, c, d):
    """``(sin(x + d), cos(x + d))`` from ``s = sin x``, ``c = cos x`` and a small shift ``d``.

    The angle-addition formulas with Taylor polynomials of ``sin d`` (to ``d^9``) and ``cos d``
    (to ``d^10``): truncation below ``|d|^11 / 11! = 5e-16`` for ``|d| <= SHIFT_MAX = 0.2``
    (2e-11 at 0.5, 3e-8 at 1), at about half the operations of :func:`sincos`.  Used for the
    Runge-Kutta stage angles ``x + h w``, where ``|h w|`` is the attitude change over a step.
    """
    d2 = d * d
    sd = 1.0 / 362880.0
    sd = sd * d2 - 1.0 / 5040.0
    sd = sd * d2 + 1.0 / 120.0
    sd = sd * d2 - 1.0 / 6.0
    sd = d + d * d2 * sd
    cd = -1.0 / 3628800.0
    cd = cd * d2 + 1.0 / 40320.0
    cd = cd * d2 - 1.0 / 720.0
    cd = cd * d2 + 1.0 / 24.0
    cd = (1.0 - 0.5 * d2) + d2 * d2 * cd
    return s * cd + c * sd, c * cd - s * sd


TAN_PI_8 = 0.41421356237309503
PI_4 = 0.78539816339744830962
PI_2 = 1.57079632679489661923


@_inl
def _atan_unit(t):
    """atan on [0, 1]."""
    big = t > TAN_PI_8
    return _atan_poly((t - 1.0) / (t + 1.0) if big else t, big)


@_inl
def _atan_poly(u, big):
    """``atan(u) (+ pi/4 when big)`` for ``|u| <= tan(pi/8)``."""
    u2 = u * u
    p = 1.0 / 41.0
    for n in range(39, 0, -2):
        p = p * u2 + (1.0 / n if (n // 2) % 2 == 0 else -1.0 / n)
    # p = 1 - u^2/3 + u^4/5 - ... (alternating)
    return (PI_4 if big else 0.0) + u * p


@_inl
def sign(x):
    """+1 for x >= 0, -1 otherwise (a select: ``math.copysign`` is a libm call that stops vectorisation)."""
    return 1.0 if x >= 0.0 else -1.0


@_inl
def atan(x):
    ax = abs(x)
    inv = ax > 1.0
    t = 1.0 / ax if inv else ax
    a = _atan_unit(t)
    a = PI_2 - a if inv else a
    return sign(x) * a


@_inl
def atan2(y, x):
    """``atan2(y, x)`` for finite arguments, not both zero."""
    ax, ay = abs(x), abs(y)
    swap = ay > ax
    num = ax if swap else ay
    den = ay if swap else ax
    # reduced argument of _atan_unit with a single division: t = num/den, u = (t - 1)/(t + 1)
    big = num > TAN_PI_8 * den
    u = (num - den if big else num) / (num + den if big else den)
    a = _atan_poly(u, big)
    a = PI_2 - a if swap else a
    a = math.pi - a if x < 0.0 else a
    return sign(y) * a


@_inl
def asin(x):
    """``asin(x)`` for ``|x| <= 1``."""
    return atan2(x, math.sqrt(max(0.0, (1.0 - x) * (1.0 + x))))
