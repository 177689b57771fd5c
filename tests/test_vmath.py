"""Branch-free elementary functions of the vectorised kernel against numpy."""

import importlib
import pkgutil

import numpy as np
import pytest
from numba import njit
from numba.core import compiler
from numba.core.analysis import compute_cfg_from_blocks
from numba.core.errors import TypingError
from numba.core.registry import CPUDispatcher

import quadswarm
from quadswarm import _vmath as vm


@njit(cache=True)
def _apply(fn_id, x, y, out):
    for i in range(x.size):
        if fn_id == 0:
            out[i] = vm.exp(x[i])
        elif fn_id == 1:
            out[i] = vm.log(x[i])
        elif fn_id == 2:
            out[i] = vm.pow_pos(x[i], y[i])
        elif fn_id == 3:
            out[i] = vm.sincos(x[i])[0]
        elif fn_id == 4:
            out[i] = vm.sincos(x[i])[1]
        elif fn_id == 5:
            out[i] = vm.atan2(x[i], y[i])
        else:
            out[i] = vm.asin(x[i])


def run(fn_id, x, y=None):
    out = np.empty_like(x)
    _apply(fn_id, x, x if y is None else y, out)
    return out


TINY = np.finfo(float).tiny


def ulps(got, want, floor=TINY):
    return np.abs(got - want) / np.spacing(np.maximum(np.abs(want), floor))


RNG = np.random.default_rng(0)


def test_exp_log():
    x = np.concatenate([RNG.uniform(-700, 700, 20000), RNG.uniform(-1, 1, 20000), [0.0]])
    assert ulps(run(0, x), np.exp(x)).max() <= 4
    y = np.concatenate([10.0 ** RNG.uniform(-300, 300, 20000), RNG.uniform(0.5, 2, 20000)])
    err = np.abs(run(1, y) - np.log(y))
    # relative to |log y| away from y = 1, absolute (~1e-16) near it
    assert np.all(err <= 4 * np.spacing(np.maximum(np.abs(np.log(y)), 0.25)))


def test_pow_pos_for_consensus_exponents():
    a = 10.0 ** RNG.uniform(-12, 6, 40000)
    b = RNG.choice([0.2, 1.8, 0.5, 2 / 3, 43 / 49, 55 / 49, 0.6, 1.4, 1.0], a.size)
    e = ulps(run(2, a, b), a**b)
    # the rounding of y = b log a (|y| <= 33 here) is an absolute error ulp(32) = 7e-15 in y,
    # i.e. up to ~64 ulp relative in e^y, plus the roundings of log and exp: bound 128 ulp
    assert e.max() <= 128 and np.median(e) <= 2


def test_sin_cos():
    x = np.concatenate([RNG.uniform(-4, 4, 40000), RNG.uniform(-1e3, 1e3, 20000), [0.0, np.pi / 2, -np.pi]])
    scale = np.spacing(np.maximum(1.0, np.abs(x)))
    assert np.max(np.abs(run(3, x) - np.sin(x)) / scale) <= 4
    assert np.max(np.abs(run(4, x) - np.cos(x)) / scale) <= 4


def test_atan2_and_asin():
    y = RNG.normal(size=40000) * 10.0 ** RNG.uniform(-3, 3, 40000)
    x = RNG.normal(size=40000) * 10.0 ** RNG.uniform(-3, 3, 40000)
    assert np.max(np.abs(run(5, y, x) - np.arctan2(y, x))) <= 8 * np.spacing(np.pi)
    for yy, xx in ((0.0, 1.0), (1.0, 0.0), (0.0, -1.0), (-1.0, 0.0), (1.0, -1.0)):
        assert abs(run(5, np.array([yy]), np.array([xx]))[0] - np.arctan2(yy, xx)) <= 4 * np.spacing(np.pi)
    s = np.concatenate([RNG.uniform(-1, 1, 40000), [-1.0, 1.0, 0.0, 0.999999]])
    assert np.max(np.abs(run(6, s) - np.arcsin(s))) <= 8 * np.spacing(np.pi / 2)


@njit(cache=True)
def _shift(x, d, out):
    for i in range(x.size):
        s, c = vm.sincos(x[i])
        out[0, i], out[1, i] = vm.sincos_shift(s, c, d[i])


def test_sincos_shift_is_the_angle_addition_within_its_bound():
    """sin/cos(x + d) from sin/cos x: rounding only for |d| <= SHIFT_MAX, the stated truncation
    bound |d|^11/11! beyond (Runge-Kutta stage angles from the step's; the deleted sampled kernel used it)."""
    x = RNG.uniform(-4, 4, 40000)
    for dmax, tol in ((vm.SHIFT_MAX, 8 * np.spacing(1.0)), (0.5, 0.5**11 / 39916800 + 8 * np.spacing(1.0))):
        d = RNG.uniform(-dmax, dmax, x.size)
        out = np.empty((2, x.size))
        _shift(x, d, out)
        # tolerance: the few roundings of s cd + c sd (|s|, |c| <= 1), plus the truncation
        assert np.max(np.abs(out[0] - np.sin(x + d))) <= tol
        assert np.max(np.abs(out[1] - np.cos(x + d))) <= tol
    # the truncation is real: at |d| = 1 the error exceeds rounding (the test can fail)
    d = np.full(x.size, 1.0)
    _shift(x, d, out)
    assert np.max(np.abs(out[0] - np.sin(x + d))) > 1e-9


def test_polynomial_kernels_are_the_economised_series():
    """The coefficients in _vmath are what tools/fit_vmath.py derives (exact rational economisation),
    and its error bounds are below the double-precision rounding of each kernel."""
    import importlib.util
    from pathlib import Path
    path = Path(__file__).parents[1] / "tools" / "fit_vmath.py"
    spec = importlib.util.spec_from_file_location("fit_vmath", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    for name, (coef, bound) in mod.kernels().items():
        assert getattr(vm, name) == tuple(coef), name
        assert bound < 5e-16 * abs(coef[0]), name      # below the rounding of the leading term


@njit
def _select_and_conditional(c, a, b):
    return vm.select(c, a, b), (a if c else b)


def test_select_is_the_conditional_expression_bit_for_bit():
    # signed zeros, infinities, NaN and a subnormal: the select must pick the same bits as `a if c else b`
    vals = [0.0, -0.0, 1.5, -2.25, np.inf, -np.inf, np.nan, 5e-324]
    for c in (True, False):
        for a in vals:
            for b in vals:
                s, t = _select_and_conditional(c, a, b)
                assert np.float64(s).tobytes() == np.float64(t).tobytes(), (c, a, b)
    s, t = _select_and_conditional(True, 2, 3)          # integers stay integers
    assert (s, t) == (2, 2) and isinstance(s, int)


def test_select_refuses_a_condition_that_is_not_a_boolean():
    @njit
    def f(q):
        return vm.select(q & 1, 1.0, 2.0)     # an integer condition: must be written (q & 1) != 0

    with pytest.raises(TypingError, match="must be a boolean"):
        f(3)


def test_every_inlined_law_without_a_loop_is_one_basic_block():
    """The compile-time property of `select` (docs/architecture.md, "Selects without basic blocks"): numba's IR
    inliner copies a callee block by block with its whole scope, so a conditional expression (three blocks) in a
    law inlined at many sites costs compile time.  A law with a loop has blocks of its own; the two listed
    functions branch on purpose."""
    branchy = {"quadswarm.counter_rng.normal",      # the ziggurat's rare slow path is a call, not inlined
               "quadswarm.coordination.protocols.sig"}  # scalar reference form (libm power), not a lane law
    seen, offenders = 0, []
    for info in pkgutil.walk_packages(quadswarm.__path__, "quadswarm."):
        if ".reproduce" in info.name or info.name.endswith("__main__"):
            continue
        mod = importlib.import_module(info.name)
        for name, obj in vars(mod).items():
            if not (isinstance(obj, CPUDispatcher) and obj.py_func.__module__ == mod.__name__
                    and obj.targetoptions.get("inline") == "always"):
                continue
            fir = compiler.run_frontend(obj.py_func)
            seen += 1
            if len(fir.blocks) > 1 and not compute_cfg_from_blocks(fir.blocks).loops() \
                    and f"{mod.__name__}.{name}" not in branchy:
                offenders.append(f"{mod.__name__}.{name} ({len(fir.blocks)} blocks)")
    assert seen > 50, "the package's inlined laws were found"
    assert not offenders, "conditional expressions or and/or in inlined laws (use _vmath.select, &, |): " + \
        ", ".join(offenders)
