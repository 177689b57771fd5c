"""Formation-configuration planning, problem (7) / Corollary 1 (spec 002 Sec. 4; check 8 of 9.2).

Derivatives are taken with ``numpy.polynomial.polynomial`` and the optimum is cross-checked
against a dense KKT solve of the Q-weighted QP, independently of the banded solver.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.polynomial.polynomial as P
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from quadswarm.planning.formation_shape import plan_formation, transition

GL_X, GL_W = np.polynomial.legendre.leggauss(12)  # exact up to degree 23


def finite(lo: float, hi: float) -> st.SearchStrategy[float]:
    """Finite floats without subnormals (no relative accuracy for those)."""
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False, allow_subnormal=False)


@st.composite
def formation_problems(draw, m_values=(1, 2, 3, 4), max_k: int = 5):
    m = draw(st.sampled_from(m_values))
    K = draw(st.integers(1, max_k))
    q0 = draw(hnp.arrays(float, (m, 3), elements=finite(-3, 3)))
    qK = draw(hnp.arrays(float, (m, 3), elements=finite(-3, 3)))
    refs = draw(hnp.arrays(float, (K - 1, 3), elements=finite(-3, 3)))
    t0 = draw(finite(-5, 20))
    gaps = draw(hnp.arrays(float, (K,), elements=finite(0.2, 5.0)))
    return m, q0, qK, refs, t0 + np.concatenate([[0.0], np.cumsum(gaps)])


def dval(c: np.ndarray, k: int, t) -> np.ndarray:
    """k-th derivative at t of per-axis ascending coefficients ``c`` (3, n)."""
    return np.stack([P.polyval(t, P.polyder(c[a], k)) for a in range(3)], axis=-1)


def random_problem(rng, m, K):
    q0 = rng.uniform(-2, 2, (m, 3))
    qK = rng.uniform(-2, 2, (m, 3))
    refs = rng.uniform(-2, 2, (K - 1, 3))
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.5, 3.0, K))])
    return q0, qK, refs, t


# --------------------------------------------------------------------------- check 8


@settings(max_examples=80)
@given(formation_problems())
def test_check8_structure_continuity_and_conditions(prob):
    m, q0, qK, refs, t = prob
    pp = plan_formation(q0, qK, refs, t, m=m, hold_before=False)
    K = t.size - 1
    c = pp.coeffs
    assert c.shape == (K, 3, 2 * m)  # degree 2m - 1 pieces
    np.testing.assert_array_equal(pp.breaks, t)
    tau = np.diff(t)
    fk = [math.factorial(k) for k in range(2 * m)]
    # boundary conditions: exact up to rounding of k! c_k and of the end-point polynomial sums
    for k in range(m):
        np.testing.assert_allclose(fk[k] * c[0, :, k], q0[k], rtol=1e-12, atol=1e-12)
        end = dval(c[-1], k, tau[-1])
        scale = 1.0 + dval(np.abs(c[-1]), k, tau[-1])  # sum of |terms|: the rounding scale
        assert np.all(np.abs(end - qK[k]) <= 1e-9 * scale), k
    for i in range(K - 1):
        # interpolation of the reference point
        end = dval(c[i], 0, tau[i])
        assert np.all(np.abs(end - refs[i]) <= 1e-9 * (1.0 + dval(np.abs(c[i]), 0, tau[i])))
        # C^(2m-2) at the reference point: jump < 1e-9 relative to 1 + the derivative's scale on
        # the two pieces (rounding of sums of |c_n| tau^n terms)
        for k in range(2 * m - 1):
            jump = dval(c[i], k, tau[i]) - fk[k] * c[i + 1, :, k]
            scale = max(np.abs(dval(c[i], k, np.linspace(0, tau[i], 17))).max(),
                        np.abs(dval(c[i + 1], k, np.linspace(0, tau[i + 1], 17))).max())
            assert np.all(np.abs(jump) <= 1e-9 * (1.0 + scale)), (i, k)


@pytest.mark.parametrize("m", [1, 2, 3, 4])
def test_check8_highest_derivative_jumps(m):
    """The (2m-1)-th derivative is generally discontinuous at the reference points."""
    rng = np.random.default_rng(m)
    q0, qK, refs, t = random_problem(rng, m, 4)
    pp = plan_formation(q0, qK, refs, t, m=m, hold_before=False)
    c, tau = pp.coeffs, np.diff(t)
    k = 2 * m - 1
    jumps = [np.abs(dval(c[i], k, tau[i]) - math.factorial(k) * c[i + 1, :, k]).max() for i in range(3)]
    # random data: the jumps are O(1) (generic), far from rounding
    assert min(jumps) > 1e-3


def kkt_solution(m: int, q0, qK, refs, t, Q: np.ndarray) -> np.ndarray:
    """Dense minimiser of sum_k int h^(m)T Q h^(m) subject to the constraints of problem (7).

    Unknowns: degree-(2m-1) pieces (the minimiser lies in that space by Corollary 1), stacked
    as x[3 (2m k + n) + a].  Constraints: boundary states, interpolation and continuity of
    orders 0..m-1 only (the function space of (7)); the higher continuity must come out.
    """
    K, nc = t.size - 1, 2 * m
    tau = np.diff(t)
    n = nc * K

    def drow(k, tt):
        return np.array([math.factorial(j) / math.factorial(j - k) * tt ** (j - k) if j >= k else 0.0
                         for j in range(nc)])

    A, b = [], []
    for k in range(m):
        r = np.zeros(n)
        r[k] = math.factorial(k)
        A.append(r)
        b.append(q0[k])
        r = np.zeros(n)
        r[nc * (K - 1): nc * K] = drow(k, tau[-1])
        A.append(r)
        b.append(qK[k])
    for i in range(K - 1):
        r = np.zeros(n)
        r[nc * i: nc * i + nc] = drow(0, tau[i])
        A.append(r)
        b.append(refs[i])
        for k in range(m):
            r = np.zeros(n)
            r[nc * i: nc * i + nc] = drow(k, tau[i])
            r[nc * (i + 1) + k] = -math.factorial(k)
            A.append(r)
            b.append(np.zeros(3))
    A, b = np.array(A), np.array(b)
    H = np.zeros((n, n))  # per-axis Gram matrix of the m-th derivatives, by quadrature
    for i in range(K):
        x = 0.5 * tau[i] * (GL_X + 1.0)
        B = np.stack([P.polyval(x, P.polyder(np.eye(nc)[j], m)) for j in range(nc)], axis=1)
        H[nc * i: nc * i + nc, nc * i: nc * i + nc] = 0.5 * tau[i] * (B.T * GL_W) @ B
    # cost x^T (H kron Q) x with x = vec(c) row-major over (coefficient, axis)
    Hq = np.kron(H, Q)
    Aq = np.kron(A, np.eye(3))
    r = Aq.shape[0]
    kkt = np.block([[2 * Hq, Aq.T], [Aq, np.zeros((r, r))]])
    sol = np.linalg.solve(kkt, np.concatenate([np.zeros(3 * n), b.ravel()]))[: 3 * n]
    return sol.reshape(K, nc, 3)


@pytest.mark.parametrize("m,K,seed", [(2, 3, 0), (3, 1, 1), (3, 3, 2), (4, 2, 3)])
def test_check8_q_does_not_change_the_solution(m, K, seed):
    """Q drops out of the minimiser.

    On each interval the Euler-Lagrange equation of int h^(m)T Q h^(m) is
    (-1)^m 2 Q h^(2m) = 0; Q is invertible, so h^(2m) = 0 (degree 2m-1 pieces), and the
    natural junction conditions (continuity of h^(m)..h^(2m-2) after multiplying by Q^-1) are
    also Q-free.  Q only scales the optimal cost, so any SPD Q (even one coupling the axes)
    gives the same h*.  Checked against a dense KKT solve with a random SPD Q.
    """
    rng = np.random.default_rng(seed)
    q0, qK, refs, t = random_problem(rng, m, K)
    pp = plan_formation(q0, qK, refs, t, m=m, hold_before=False)
    c = np.transpose(pp.coeffs, (0, 2, 1))  # (K, 2m, 3)
    for _ in range(3):
        L = rng.normal(size=(3, 3))
        Q = L @ L.T + 0.1 * np.eye(3)  # random SPD, coupling the axes
        sol = kkt_solution(m, q0, qK, refs, t, Q)
        # dense KKT (eps * cond error; observed agreement <= 5e-13): 1e-8 relative to the coefficient scale
        np.testing.assert_allclose(c, sol, rtol=0, atol=1e-8 * (1 + np.abs(sol).max()))


@pytest.mark.parametrize("h", [[-1.0, 0.0, 0.0], [0.5, 0.866, 0.0], [0.5, -0.866, 0.0]])
def test_check8_constant_boundary_returns_the_constant(h):
    """Scenario formation vectors: q_0 = q_K = [h*, 0, 0], K = 1 over [0, 35] s (spec Sec. 4)."""
    q = np.vstack([h, np.zeros((2, 3))])
    pp = plan_formation(q, q, np.zeros((0, 3)), [0.0, 35.0])
    t = np.linspace(-1.0, 36.0, 75)
    d = pp(t, order=4)
    # h^(k) = 0 exactly in exact arithmetic; rounding of the solve at tau = 35 s is ~1e-16 |h|
    np.testing.assert_allclose(d[0], np.broadcast_to(h, d[0].shape), rtol=0, atol=1e-12)
    np.testing.assert_allclose(d[1:], 0.0, rtol=0, atol=1e-12)


def test_check8_transition_matches_closed_form():
    h_a = np.array([1.0, 0.0, 0.2])
    h_b = np.array([0.5, -0.3, 0.0])
    t0, t1 = 10.0, 15.0
    pp = transition(h_a, h_b, t0, t1)
    t = np.linspace(5.0, 20.0, 301)
    s = np.clip((t - t0) / (t1 - t0), 0.0, 1.0)
    ref = h_a + (h_b - h_a) * (10 * s**3 - 15 * s**4 + 6 * s**5)[:, None]
    dref = (h_b - h_a) * ((30 * s**2 - 60 * s**3 + 30 * s**4) / (t1 - t0))[:, None]
    d = pp(t, order=1)
    # rounding of the solve and of Horner's evaluation only
    np.testing.assert_allclose(d[0], ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(d[1], dref, rtol=0, atol=1e-12)
    # the same through plan_formation's coefficients: (h_b - h_a) [0, 0, 0, 10, -15, 6] / T^k
    T = t1 - t0
    expect = np.outer(h_b - h_a, np.array([0, 0, 0, 10, -15, 6]) / T ** np.arange(6))
    expect[:, 0] += h_a
    np.testing.assert_allclose(pp.coeffs[1], expect, rtol=0, atol=1e-14)  # rounding only
    np.testing.assert_array_equal(pp.breaks, [t0 - 1.0, t0, t1])  # constant lead-in piece first
    raw = transition(h_a, h_b, t0, t1, hold_before=False)
    np.testing.assert_array_equal(raw.breaks, [t0, t1])
    np.testing.assert_array_equal(raw.coeffs[0], pp.coeffs[1])


def test_held_outside_the_window():
    """Before t_0 and after t_K the boundary position is held with zero derivatives (spec Sec. 4).

    Without the lead-in piece, PiecewisePolynomial would return the first piece's start state
    before t_0, whose jerk and snap are non-zero (checked below with hold_before=False).
    """
    rng = np.random.default_rng(9)
    z = np.zeros((2, 3))
    q0 = np.vstack([rng.normal(size=3), z])
    qK = np.vstack([rng.normal(size=3), z])
    pp = plan_formation(q0, qK, rng.normal(size=(2, 3)), [1.0, 2.0, 3.5, 4.0])
    before = pp(np.array([-10.0, 0.0, 0.999]), order=4)
    after = pp(np.array([4.0, 5.0, 100.0]), order=4)
    np.testing.assert_allclose(before[0], np.broadcast_to(q0[0], (3, 3)), rtol=0, atol=1e-14)
    np.testing.assert_allclose(after[0], np.broadcast_to(qK[0], (3, 3)), rtol=0, atol=1e-12)
    # zero boundary derivatives: a hold (rounding of the solved c_1, c_2 and of the end sums)
    np.testing.assert_allclose(before[1:], 0.0, rtol=0, atol=0)  # constant lead-in piece: exact
    np.testing.assert_allclose(after[1:], 0.0, rtol=0, atol=0)   # PiecewisePolynomial's end hold
    assert pp.coeffs.shape == (4, 3, 6)
    np.testing.assert_array_equal(pp.breaks, [0.0, 1.0, 2.0, 3.5, 4.0])
    raw = plan_formation(q0, qK, rng.normal(size=(2, 3)), [1.0, 2.0, 3.5, 4.0], hold_before=False)
    d = raw(np.array([-10.0, 0.0]), order=4)
    np.testing.assert_allclose(d[1:3], 0.0, rtol=0, atol=1e-12)  # zero boundary v, a (rounding)
    assert np.abs(d[3:]).max() > 1e-3  # but the raw extrapolation carries the start jerk/snap


def test_rejects_bad_inputs():
    z = np.zeros((3, 3))
    for m in (0, -1):
        with pytest.raises(ValueError, match="m"):
            plan_formation(np.zeros((1, 3)), np.zeros((1, 3)), np.zeros((0, 3)), [0.0, 1.0], m=m)
    with pytest.raises(ValueError, match="m"):
        plan_formation(z, z, np.zeros((0, 3)), [0.0, 1.0], m=2)  # q0 has m = 3 rows
    with pytest.raises(ValueError, match="increasing"):
        plan_formation(z, z, np.zeros((1, 3)), [0.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="refs"):
        plan_formation(z, z, np.zeros((2, 3)), [0.0, 1.0, 2.0])


def test_m_equals_one_is_piecewise_linear():
    """m = 1: minimum-velocity interpolation is the polyline through the points."""
    refs = np.array([[1.0, 2.0, 0.0], [3.0, -1.0, 1.0]])
    pp = plan_formation(np.zeros((1, 3)), np.ones((1, 3)), refs, [0.0, 1.0, 3.0, 4.0], m=1)
    pts = np.vstack([np.zeros(3), refs, np.ones(3)])
    t = np.array([0.5, 2.0, 3.5])
    np.testing.assert_allclose(pp(t)[0], 0.5 * (pts[:-1] + pts[1:]), rtol=0, atol=1e-14)  # rounding
