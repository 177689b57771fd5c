"""Counter-based random numbers: uniforms and standard normals that are pure functions of integer keys.

Every random draw of a simulation (packet losses and jitter, quadswarm.network; Dryden gusts,
quadswarm.wind; sensor noise, quadswarm.sensors) is a function of ``(seed, key, counter, salt)``, never
of a generator's state, so a run draws the same numbers whatever the batch it shares, the chunk size,
the lane width or the number of threads (docs/robustness.md).

* :func:`bits` hashes the keys into 64 random bits: the keys are combined by odd multipliers (Weyl
  sequences, distinct per key) and mixed twice by the splitmix64 finaliser (a bijection of uint64 with
  full avalanche).
* :func:`uniform` is a number in [0, 1) from the top 53 bits.
* :func:`normal` is a standard normal by the ziggurat method of Marsaglia & Tsang (2000, "The Ziggurat
  Method for Generating Random Variables", J. Stat. Softw. 5(8)) with 256 layers: one hash, a table
  look-up and a comparison for 98.8 % of the draws, an exponential or logarithm only in the wedges and
  the tail.  The method is exact: its output has the normal distribution to the resolution of the 52-bit
  mantissa (tests/sim/test_counter_rng.py: Kolmogorov-Smirnov, a chi-square of |x|, moments, the tail
  beyond the base strip).  Box-Muller costs a logarithm, a square root and a cosine per sample, which the
  compiled kernels call one lane at a time (no vector maths library here); with the ziggurat the sensor
  stage of benchmarks/throughput.py --cases conditions costs x1.07 of the ideal rigid-body run instead of
  x1.25 (9 samples per lane and step; docs/robustness.md, Cost).

The tables are computed here at import from the layer recurrence (``x_1 = r``, ``x_{i+1} =
f^-1(v / x_i + f(x_i))``, ``f(x) = exp(-x^2/2)``, every layer of area ``v``) and checked to close
(``x_256 = 0`` to 1e-9).
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import njit, njit_inline

__all__ = ["bits", "uniform", "normal", "ZIG_R", "ZIG_LAYERS"]

ZIG_LAYERS = 256
#: the base strip's edge for 256 layers (Marsaglia & Tsang 2000, Table 1); the layer area follows from it
ZIG_R = 3.6541528853610088
#: a normal draw's retries are keyed ``salt + _ATTEMPT * n`` (salts below 16384 stay distinct streams)
_ATTEMPT = 1 << 16
_MAX_ATTEMPTS = 64    # a draw is rejected with probability 0.012: 64 rejections in a row never happen (1e-123)


def _tables() -> tuple[np.ndarray, np.ndarray]:
    """``X (257,)``: ``X[0] = v / f(r)`` (the base strip's width), ``X[i]`` the layers' edges, ``X[256] = 0``;
    ``F (257,)``: ``f(X)`` (``F[0] = f(r)``: the base strip's top is the curve at ``r``)."""
    r = ZIG_R
    f_r = math.exp(-0.5 * r * r)
    v = r * f_r + math.sqrt(math.pi / 2.0) * math.erfc(r / math.sqrt(2.0))
    x = np.empty(ZIG_LAYERS + 1)
    x[0] = v / f_r
    x[1] = r
    for i in range(1, ZIG_LAYERS - 1):
        x[i + 1] = math.sqrt(-2.0 * math.log(v / x[i] + math.exp(-0.5 * x[i] * x[i])))
    top = v / x[ZIG_LAYERS - 1] + math.exp(-0.5 * x[ZIG_LAYERS - 1] ** 2)   # f at the top layer's upper edge
    if abs(top - 1.0) > 1e-9:
        raise AssertionError(f"ziggurat tables do not close: f(x_256) = {top!r}")
    x[ZIG_LAYERS] = 0.0
    fx = np.exp(-0.5 * x * x)
    fx[0] = f_r
    return x, fx


ZIG_X, ZIG_F = _tables()


@njit_inline
def _mix(z):
    """The splitmix64 finaliser (a bijection of uint64 with full avalanche)."""
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@njit_inline
def bits(seed, key, counter, salt):
    """64 random bits (uint64) from the integers ``(seed, key, counter, salt)`` (module docstring)."""
    z = (np.uint64(seed) * np.uint64(0x9E3779B97F4A7C15) + np.uint64(key) * np.uint64(0xD1B54A32D192ED03)
         + np.uint64(salt) * np.uint64(0x8CB92BA72F3D8DD7))
    return _mix(_mix(z) ^ (np.uint64(counter) * np.uint64(0xAEF17502108EF2D9)))


@njit_inline
def uniform(seed, key, counter, salt):
    """A uniform number in [0, 1) (53 random bits) from the integers ``(seed, key, counter, salt)``."""
    return float(bits(seed, key, counter, salt) >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit
def _normal_attempts(seed, key, counter, salt):
    """The ziggurat's attempts from the first (the whole draw of :func:`normal`, called when its first attempt
    falls outside the layer's rectangle: 1.2 % of the draws; not inlined, so that every call site of
    :func:`normal` stays small to compile)."""
    X = ZIG_X
    F = ZIG_F
    x = 0.0
    neg = np.uint64(0)
    for n in range(_MAX_ATTEMPTS):
        sa = salt + _ATTEMPT * n
        b = bits(seed, key, counter, sa)
        i = int(b & np.uint64(255))
        neg = (b >> np.uint64(8)) & np.uint64(1)
        u = float(b >> np.uint64(12)) * (1.0 / 4503599627370496.0)
        x = u * X[i]
        if x < X[i + 1]:                       # inside the layer's rectangle under the curve
            break
        if i == 0:                             # the tail beyond r (Marsaglia 1964)
            a = 0.0
            for k in range(_MAX_ATTEMPTS):
                a = -math.log1p(-uniform(seed, key, counter, sa + 32768 + 2 * k)) / ZIG_R
                c = -math.log1p(-uniform(seed, key, counter, sa + 32769 + 2 * k))
                if c + c > a * a:
                    break
            x = ZIG_R + a
            break
        y = F[i] + uniform(seed, key, counter, sa + 49152) * (F[i + 1] - F[i])
        if y < math.exp(-0.5 * x * x):         # the wedge, under the curve
            break
    return -x if neg else x


@njit_inline
def normal(seed, key, counter, salt):
    """A standard normal from the integers ``(seed, key, counter, salt)`` (ziggurat, module docstring).

    Each attempt hashes ``salt + 65536 n``: bits 0-7 pick the layer, bit 8 the sign, bits 12-63 the
    abscissa; a wedge or tail test draws further uniforms of the same attempt (salts ``+ 32768``,
    ``+ 49152``).  ``salt`` must be below 16384 (the salts of different draws stay distinct).  The first
    attempt's rectangle test is inlined; the rest is :func:`_normal_attempts`."""
    b = bits(seed, key, counter, salt)
    i = int(b & np.uint64(255))
    x = float(b >> np.uint64(12)) * (1.0 / 4503599627370496.0) * ZIG_X[i]
    if x < ZIG_X[i + 1]:
        return -x if (b >> np.uint64(8)) & np.uint64(1) else x
    return _normal_attempts(seed, key, counter, salt)
