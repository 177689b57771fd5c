"""Branch-free elementary functions that LLVM can inline and vectorise.

numba's PyPI wheels ship llvmlite without SVML, so ``math.exp``/``log``/``pow``/``sin``/
``cos``/``asin``/``atan2`` compile to scalar libm calls, which stop LLVM from vectorising a
loop.  The lane laws of the generated kernel (:mod:`quadswarm.sim.generated`) and the sampled
paper-000 kernel use these instead.  They use only arithmetic, selects and bit
reinterpretation.  Accuracy (tests/test_vmath.py, against numpy): exp, log, sin, cos within a
few ulp; pow_pos within ~1e-15 relative for |b log a| < 50; atan2, asin within a few ulp.

Algorithms (textbook; Muller, *Elementary Functions*, 2016): exp by ``x = k ln2 + r``; log by
``x = 2^e m``, ``log m = 2 atanh((m-1)/(m+1))``; sin/cos by a three-part reduction by pi/2;
atan by the reductions ``t -> 1/t`` and ``t -> (t - 1)/(t + 1)`` to ``|t| <= tan(pi/8)``.  The
reduced kernels are polynomials from Chebyshev economisation of their Taylor series
(``tools/fit_vmath.py``, exact rational arithmetic, the error bounds are printed beside the
coefficients below), evaluated by Horner's rule: a loop over these is bound by its count of
floating-point operations, which these polynomials keep near the minimum.
"""

from __future__ import annotations

import math

import numba
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from ._jit import FASTMATH

__all__ = ["select", "exp", "log", "pow_pos", "sincos", "sincos_shift", "atan", "atan2", "asin", "sign"]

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


@intrinsic
def select(typingctx, cond, a, b):
    """``a if cond else b`` as one LLVM ``select`` of the already computed ``a`` and ``b`` (compiled code only).

    Same value as the conditional expression (both operands are pure arithmetic here, so computing both
    changes nothing), without its three basic blocks.  numba's IR inliner (``inline="always"``, which the
    lane laws need, :func:`quadswarm._jit.njit_inline`) deep-copies the callee once per block with the whole
    variable scope, so a law's inlining cost grows with blocks x variables; ``flat_agent_t``'s twenty
    selects were 60 of its 67 blocks (docs/architecture.md, "Selects without basic blocks").  ``cond`` must
    be a boolean; ``a`` and ``b`` are unified to one numeric type.
    """
    if not isinstance(cond, types.Boolean):
        raise numba.core.errors.TypingError(f"select: the condition must be a boolean, got {cond}")
    ty = typingctx.unify_pairs(a, b)
    if ty is None:
        raise numba.core.errors.TypingError(f"select: no common type of {a} and {b}")
    ty = types.unliteral(ty)
    sig = ty(types.boolean, ty, ty)

    def codegen(context, builder, signature, args):
        return builder.select(args[0], args[1], args[2])

    return sig, codegen


LN2_HI = 6.93147180369123816490e-01
LN2_LO = 1.90821492927058770002e-10
INV_LN2 = 1.44269504088896338700e+00


# polynomial kernels (monomial coefficients, lowest degree first), from tools/fit_vmath.py
# degree 9, error <= 1.0e-16
EXP_T = (
    0.5000000000000001, 0.1666666666666667, 0.04166666666662374, 0.00833333333332607, 0.0013888888917408333,
    0.00019841269875050602, 2.4801520994318236e-05, 2.7557255109098465e-06, 2.7620231608750013e-07,
    2.5105337938760716e-08)
# degree 9, error <= 5.0e-17
EXP2_T = (
    0.24022650695910075, 0.0555041086648216, 0.009618129107618665, 0.0013333558146416933, 0.000154035304247786,
    1.5252733829837412e-05, 1.3215451631895164e-06, 1.0178062445156362e-07, 7.070978131766354e-09,
    4.454960720750115e-10)
# degree 6, error <= 4.5e-16
LOG2_S = (
    0.961796693925976, 0.5770780163541093, 0.4121985839095457, 0.3205987362003339, 0.2623237688877535,
    0.22118578111154918, 0.21092186957465064)
# degree 6, error <= 1.6e-16
LOG_S = (
    0.3333333333333335, 0.19999999999948842, 0.14285714313385184, 0.11111105504417156, 0.09091449039920253,
    0.07665715027870976, 0.0730999496070508)
# degree 5, error <= 2.1e-17
SIN_S = (
    0.16666666666666666, -0.008333333333330887, 0.0001984126983666713, -2.7557316055157837e-06,
    2.5051121979112955e-08, -1.591741954242571e-10)
# degree 5, error <= 1.3e-18
COS_C = (
    0.041666666666666664, -0.0013888888888887359, 2.4801587298708396e-05, -2.755731724204128e-07,
    2.0876140089178925e-09, -1.1382187942580314e-11)
# degree 10, error <= 3.4e-17
ATAN_P = (
    1.0, -0.33333333333328574, 0.19999999998880624, -0.1428571418286124, 0.11111106251209447,
    -0.09090774601216603, 0.0768997355213338, -0.06640397080889007, 0.0568915148219518, -0.04350236765267998,
    0.021160659406873446)


@_inl
def _horner(x, c):
    """``sum_j c[j] x^j`` for a constant tuple ``c`` (unrolled by LLVM)."""
    p = c[len(c) - 1]
    for j in range(len(c) - 2, -1, -1):
        p = p * x + c[j]
    return p


@_inl
def exp(x):
    """``e^x``; arguments are clamped to [-708, 708] (results 3e-308 .. 3e307).

    ``e^r = 1 + r + r^2 T(r)`` on ``|r| <= ln2 / 2`` with :data:`EXP_T`.
    """
    x = min(max(x, -708.0), 708.0)
    k = math.floor(x * INV_LN2 + 0.5)
    r = (x - k * LN2_HI) - k * LN2_LO
    p = 1.0 + (r + r * r * _horner(r, EXP_T))
    return p * _i2f((numba.int64(k) + 1023) << 52)


@_inl
def _log_reduce(x):
    """``x = 2^e m`` with ``m`` in [sqrt(1/2), sqrt(2)) for normal ``x > 0``: returns ``(e, f)``,
    ``f = (m - 1)/(m + 1)``, so that ``log m = 2 atanh f``."""
    b = _f2i(x)
    e = ((b >> 52) & 0x7FF) - 1023
    m = _i2f((b & 0x000FFFFFFFFFFFFF) | 0x3FF0000000000000)  # [1, 2)
    big = m > 1.4142135623730951
    m = select(big, m * 0.5, m)
    return float(select(big, e + 1, e)), (m - 1.0) / (m + 1.0)


@_inl
def _log_hi_lo(x):
    """``log x = hi + lo`` for normal ``x > 0``; ``log m = 2 f + 2 f t S(t)``, ``t = f^2``, :data:`LOG_S`."""
    ef, f = _log_reduce(x)
    t = f * f
    return ef * LN2_HI + 2.0 * f, ef * LN2_LO + 2.0 * f * t * _horner(t, LOG_S)


@_inl
def log(x):
    """Natural logarithm for normal ``x > 0`` (callers guarantee the domain)."""
    hi, lo = _log_hi_lo(x)
    return hi + lo


LN2 = 0.6931471805599453
LOG2_K = 2.0 / LN2


@_inl
def _log2_pos(x):
    """``log2 x`` for normal ``x > 0``: ``e + f (K + t S2(t))``, ``K = 2/ln2``, :data:`LOG2_S`."""
    ef, f = _log_reduce(x)
    t = f * f
    return ef + f * (LOG2_K + t * _horner(t, LOG2_S))


@_inl
def _exp2(y):
    """``2^y``, ``y`` clamped to [-1022, 1023]: ``2^k (1 + r ln2 + r^2 T2(r))``, ``r = y - k`` exact, EXP2_T."""
    y = min(max(y, -1022.0), 1023.0)
    k = math.floor(y + 0.5)
    r = y - k
    p = 1.0 + r * (LN2 + r * _horner(r, EXP2_T))
    return p * _i2f((numba.int64(k) + 1023) << 52)


@_inl
def pow_pos(a, b):
    """``a^b`` for normal ``a > 0`` (callers handle ``a = 0``): ``2^(b log2 a)``, which needs no
    Cody-Waite split of ``ln 2`` (about a tenth fewer operations than ``exp(b log a)``)."""
    return _exp2(b * _log2_pos(a))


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
    sn = r - r * r2 * _horner(r2, SIN_S)
    cs = (1.0 - 0.5 * r2) + r2 * r2 * _horner(r2, COS_C)
    q = numba.int64(k) & 3
    odd = (q & 1) != 0
    sa = select(odd, cs, sn)        # sin(x) = sin r, cos r, -sin r, -cos r for q = 0..3
    ca = select(odd, sn, cs)        # cos(x) = cos r, -sin r, -cos r, sin r
    sgs = select((q & 2) != 0, -1.0, 1.0)
    sgc = select(((q + 1) & 2) != 0, -1.0, 1.0)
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
    return _atan_poly(select(big, (t - 1.0) / (t + 1.0), t), big)


@_inl
def _atan_poly(u, big):
    """``atan(u) (+ pi/4 when big)`` for ``|u| <= tan(pi/8)``: ``u P(u^2)``, :data:`ATAN_P`."""
    p = _horner(u * u, ATAN_P)
    return select(big, PI_4, 0.0) + u * p


@_inl
def sign(x):
    """+1 for x >= 0, -1 otherwise (a select: ``math.copysign`` is a libm call that stops vectorisation)."""
    return select(x >= 0.0, 1.0, -1.0)


@_inl
def atan(x):
    ax = abs(x)
    inv = ax > 1.0
    t = select(inv, 1.0 / ax, ax)
    a = _atan_unit(t)
    a = select(inv, PI_2 - a, a)
    return sign(x) * a


@_inl
def atan2(y, x):
    """``atan2(y, x)`` for finite arguments, not both zero."""
    ax, ay = abs(x), abs(y)
    swap = ay > ax
    num = select(swap, ax, ay)
    den = select(swap, ay, ax)
    # reduced argument of _atan_unit with a single division: t = num/den, u = (t - 1)/(t + 1)
    big = num > TAN_PI_8 * den
    u = select(big, num - den, num) / select(big, num + den, den)
    a = _atan_poly(u, big)
    a = select(swap, PI_2 - a, a)
    a = select(x < 0.0, math.pi - a, a)
    return sign(y) * a


@_inl
def asin(x):
    """``asin(x)`` for ``|x| <= 1``."""
    return atan2(x, math.sqrt(max(0.0, (1.0 - x) * (1.0 + x))))
