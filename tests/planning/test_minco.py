"""MINCO (spec 002 Sec. 3.2-3.6; checks 2-5 of Sec. 9.2).

The constraint rows, the energy and the optimality are verified *independently* of the
implementation's band matrix and closed forms: polynomial derivatives come from
``numpy.polynomial.polynomial``, integrals from Gauss-Legendre quadrature and the optimum from
a dense KKT solve of the equality-constrained QP.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.polynomial.polynomial as P
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from scipy.linalg import null_space, solve_banded

from quadswarm.planning.minco import (
    Minco,
    backward_T,
    band_system,
    beta,
    forward_T,
    grad_T,
    rhs_vector,
    smoothed_l1,
)

GL_X, GL_W = np.polynomial.legendre.leggauss(12)  # exact for polynomials of degree <= 23


# --------------------------------------------------------------------------- helpers


def finite(lo: float, hi: float) -> st.SearchStrategy[float]:
    """Finite floats; subnormals excluded (they carry fewer than 53 bits, so no relative bound)."""
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False, allow_subnormal=False)


@st.composite
def problems(draw, s_values=(3, 4), max_pieces: int = 8, t_lo: float = 0.2, t_hi: float = 10.0):
    """Random MINCO problem: (s, head (s,3), tail (s,3), q (Np-1,3), T (Np,))."""
    s = draw(st.sampled_from(s_values))
    npc = draw(st.integers(1, max_pieces))
    head = draw(hnp.arrays(float, (s, 3), elements=finite(-10, 10)))
    tail = draw(hnp.arrays(float, (s, 3), elements=finite(-10, 10)))
    q = draw(hnp.arrays(float, (npc - 1, 3), elements=finite(-20, 20)))
    T = draw(hnp.arrays(float, (npc,), elements=finite(t_lo, t_hi)))
    return s, head, tail, q, T


def random_problem(rng: np.random.Generator, s: int, npc: int, t_lo: float = 0.2, t_hi: float = 10.0):
    head = rng.uniform(-5, 5, (s, 3))
    tail = rng.uniform(-5, 5, (s, 3))
    q = rng.uniform(-10, 10, (npc - 1, 3))
    T = rng.uniform(t_lo, t_hi, npc)
    return head, tail, q, T


def dval(c: np.ndarray, k: int, t: float | np.ndarray) -> np.ndarray:
    """k-th derivative of the ascending-coefficient polynomials ``c`` (n, 3) at t (numpy only)."""
    return np.stack([P.polyval(t, P.polyder(c[:, a], k)) if k < c.shape[0] else 0.0 * np.asarray(t)
                     for a in range(3)], axis=-1)


def quad_energy(c_piece: np.ndarray, T: float, s: int) -> float:
    """int_0^T ||p^(s)||^2 dt by Gauss-Legendre (independent of the closed form)."""
    t = 0.5 * T * (GL_X + 1.0)
    ps = dval(c_piece, s, t)  # (nodes, 3)
    return float(0.5 * T * np.sum(GL_W[:, None] * ps**2))


def dense_rows(s: int, T: np.ndarray, kmax_cont: int):
    """Equality constraints of the QP (independent of the implementation), per axis.

    Head (orders 0..s-1), waypoints, continuity of orders 0..kmax_cont at the junctions, tail.
    Returns (A, rows_fn) where rows_fn(head, tail, q) gives the right-hand side (n_rows, 3).
    """
    npc, nc = T.size, 2 * s

    def drow(k: int, t: float) -> np.ndarray:
        return np.array([math.factorial(n) / math.factorial(n - k) * t ** (n - k) if n >= k else 0.0
                         for n in range(nc)])

    A = []
    for k in range(s):
        r = np.zeros(nc * npc)
        r[k] = math.factorial(k)
        A.append(r)
    for i in range(npc - 1):
        r = np.zeros(nc * npc)
        r[nc * i: nc * i + nc] = drow(0, T[i])
        A.append(r)
        for k in range(kmax_cont + 1):
            r = np.zeros(nc * npc)
            r[nc * i: nc * i + nc] = drow(k, T[i])
            r[nc * (i + 1) + k] = -math.factorial(k)
            A.append(r)
    for k in range(s):
        r = np.zeros(nc * npc)
        r[nc * (npc - 1): nc * npc] = drow(k, T[-1])
        A.append(r)
    A = np.array(A)

    def rhs(head, tail, q):
        b = [head[k] for k in range(s)]
        for i in range(npc - 1):
            b.append(q[i])
            b.extend([np.zeros(3)] * (kmax_cont + 1))
        b.extend(tail[k] for k in range(s))
        return np.array(b)

    return A, rhs


def hessian(s: int, T: np.ndarray) -> np.ndarray:
    """Block-diagonal H with E = c^T H c per axis, by quadrature of beta^(s) beta^(s)^T."""
    nc = 2 * s
    H = np.zeros((nc * T.size, nc * T.size))
    for i, Ti in enumerate(T):
        t = 0.5 * Ti * (GL_X + 1.0)
        B = np.stack([P.polyval(t, P.polyder(np.eye(nc)[n], s)) for n in range(nc)], axis=1)
        H[nc * i: nc * i + nc, nc * i: nc * i + nc] = 0.5 * Ti * (B.T * GL_W) @ B
    return H


# --------------------------------------------------------------------------- construction


def test_rejects_bad_orders_and_shapes():
    with pytest.raises(ValueError, match="s must be 3 or 4"):
        Minco(2, np.zeros((2, 3)), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="s must be 3 or 4"):
        Minco(5, np.zeros((5, 3)), np.zeros((5, 3)))
    with pytest.raises(ValueError, match="head"):
        Minco(3, np.zeros((2, 3)), np.zeros((3, 3)))
    m = Minco(3, np.zeros((3, 3)), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="T"):
        m.solve(np.zeros((1, 3)), np.array([1.0, 0.0]))
    with pytest.raises(ValueError, match="q must have shape"):
        m.solve(np.zeros((2, 3)), np.array([1.0, 1.0]))


@given(k=st.integers(0, 8), n=st.integers(1, 9),
       t=hnp.arrays(float, st.integers(0, 5), elements=finite(-3, 3)))
def test_beta_is_derivative_of_monomials(k, n, t):
    b = beta(k, t, n)
    assert b.shape == (*t.shape, n)
    for j in range(n):
        e = np.zeros(n)
        e[j] = 1.0
        ref = P.polyval(t, P.polyder(e, k)) if k < n else np.zeros_like(t)
        # exact small-integer arithmetic except t^j rounding: 1e-12 relative to |t|^n scale
        np.testing.assert_allclose(b[..., j], ref, rtol=1e-12, atol=1e-12)


def test_band_matrix_matches_row_ordering_of_gcopter():
    """Rows in GCOPTER's order: s=3 junction i rows 6i+3 (jerk), 6i+4 (snap), 6i+5 (waypoint)."""
    T = np.array([1.5, 2.0, 0.7])
    for s in (3, 4):
        ab, abT, w = band_system(s, T)
        assert w == 2 * s and ab.shape == (4 * s + 1, 2 * s * T.size)
        n = 2 * s * T.size
        M = np.zeros((n, n))
        for j in range(n):  # unpack: ab[w + i - j, j] = M[i, j]
            for i in range(max(0, j - w), min(n, j + w + 1)):
                M[i, j] = ab[w + i - j, j]
        MT = np.zeros((n, n))
        for j in range(n):
            for i in range(max(0, j - w), min(n, j + w + 1)):
                MT[i, j] = abT[w + i - j, j]
        np.testing.assert_array_equal(MT, M.T)
        # independent dense system with GCOPTER's row order
        A, _ = dense_rows(s, T, 2 * s - 2)
        order = list(range(s))
        for i in range(T.size - 1):
            base = s + (2 * s) * i
            # dense_rows order per junction: waypoint, cont 0..2s-2
            wp = base
            cont = {k: base + 1 + k for k in range(2 * s - 1)}
            order += [cont[k] for k in range(s, 2 * s - 1)] + [wp] + [cont[k] for k in range(s)]
        order += list(range(A.shape[0] - s, A.shape[0]))
        # exact: both evaluate the same integer-weighted powers of T
        np.testing.assert_allclose(M, A[order], rtol=1e-14, atol=0)
        # the full banded system gives the same coefficients as the head-eliminated solve
        rng = np.random.default_rng(s)
        head, tail, q = rng.normal(size=(s, 3)), rng.normal(size=(s, 3)), rng.normal(size=(T.size - 1, 3))
        full = solve_banded((w, w), ab, rhs_vector(s, head, tail, q))
        c = Minco(s, head, tail).solve(q, T).reshape(-1, 3)
        np.testing.assert_allclose(c, full, rtol=0, atol=1e-12 * np.abs(full).max())  # rounding
        # waypoint rows as listed in spec 3.2 (s=3: 6i+5, s=4: 8i+7)
        b = rhs_vector(s, np.zeros((s, 3)), np.zeros((s, 3)), np.arange(6.0).reshape(2, 3) + 1)
        assert np.flatnonzero(b[:, 0]).tolist() == [2 * s * i + 2 * s - 1 for i in range(2)]


# --------------------------------------------------------------------------- check 2


@settings(max_examples=80)
@given(problems())
def test_check2_constraints_backward_error_and_continuity(prob):
    s, head, tail, q, T = prob
    m = Minco(s, head, tail)
    c = m.solve(q, T)
    npc = T.size
    assert c.shape == (npc, 2 * s, 3)
    fk = [math.factorial(k) for k in range(2 * s)]
    res, den = [], []
    worst_cont: list[float] = []
    # head rows: k! c_{0,k} = head_k
    for k in range(s):
        res.append(fk[k] * c[0, k] - head[k])
        den.append(fk[k] * np.abs(c[0, k]) + np.abs(head[k]))
    for i in range(npc - 1):
        ci, cn = c[i], c[i + 1]
        # waypoint row
        res.append(dval(ci, 0, T[i]) - q[i])
        den.append(dval(np.abs(ci), 0, T[i]) + np.abs(q[i]))
        # continuity rows 0..2s-2: |M||c| = polyval(T, polyder(|c|, k)) + k! |c_{i+1,k}| (T > 0)
        for k in range(2 * s - 1):
            res.append(dval(ci, k, T[i]) - fk[k] * cn[k])
            den.append(dval(np.abs(ci), k, T[i]) + fk[k] * np.abs(cn[k]))
            # continuity to 1e-9 relative to 1 + |scale| (spec check 2).  The spec's scale is the
            # junction value itself; that is too strict when a derivative vanishes at a junction
            # while being huge elsewhere (e.g. s = 4, 0 -> 1 -> 0 at rest with T = 0.25 s:
            # p^(5)(junction) = 0 by symmetry, |p^(5)| ~ 1e7 on the pieces, rounding 2.6e-9).
            # The scale is therefore the larger of |value| and max |p^(k)| on the two pieces.
            scale = max(np.abs(dval(ci, k, np.linspace(0, T[i], 33))).max(axis=0).max(),
                        np.abs(dval(cn, k, np.linspace(0, T[i + 1], 33))).max(axis=0).max())
            assert np.all(np.abs(res[-1]) <= 1e-9 * (1.0 + np.maximum(np.abs(fk[k] * cn[k]), scale))), (i, k)
            worst_cont.append(float(np.max(np.abs(res[-1]) / (1.0 + np.maximum(np.abs(fk[k] * cn[k]), scale)))))
    for k in range(s):
        res.append(dval(c[-1], k, T[-1]) - tail[k])
        den.append(dval(np.abs(c[-1]), k, T[-1]) + np.abs(tail[k]))
    res, den = np.abs(np.array(res)), np.array(den)
    bwd = np.divide(res, den, out=np.zeros_like(res), where=den > 0)
    assert np.all(res[den == 0] == 0)
    # row-wise backward error of a backward-stable banded LU: a few eps times growth
    assert bwd.max() <= 1e-9, bwd.max()


# --------------------------------------------------------------------------- check 3


@settings(max_examples=60)
@given(problems())
def test_check3_energy_equals_quadrature(prob):
    s, head, tail, q, T = prob
    m = Minco(s, head, tail)
    c = m.solve(q, T)
    e_ref = sum(quad_energy(c[i], T[i], s) for i in range(T.size))
    # 12-point Gauss-Legendre is exact for the degree-(2s-2) integrand; only rounding remains
    assert m.energy(c, T) == pytest.approx(e_ref, rel=1e-9, abs=1e-300)


@pytest.mark.parametrize("s", [3, 4])
@pytest.mark.parametrize("seed,npc", [(0, 1), (1, 2), (2, 5), (3, 6)])
def test_check3_energy_gradients_match_finite_differences(s, seed, npc):
    rng = np.random.default_rng(seed)
    # The finite differences, not the gradient, limit the agreement: their error grows as 1/h
    # (rounding of E(q, T), whose evaluation loses ~cond(M) eps for long septic pieces).  Over
    # 60 random problems the worst was 1.7e-7 (s = 3, T <= 10 s) and 3.5e-7 (s = 4, T <= 3 s)
    # but 1.7e-6 for s = 4 with T up to 10 s; hence the shorter range for s = 4.
    head, tail, q, T = random_problem(rng, s, npc, 0.2, 10.0 if s == 3 else 3.0)
    m = Minco(s, head, tail)

    def energy(qq, TT):
        return m.energy(m.solve(qq, TT), TT)

    c = m.solve(q, T)
    gq, gT = m.propagate_gradient(c, T, *m.energy_partials(c, T))
    fq, fT = fd_grad(energy, q, T)
    # h = 1e-6 (spec check 3): 1e-6 relative to the gradient max-norm (truncation h^2 E''' plus
    # rounding of E / h, see above)
    if npc > 1:
        assert np.abs(fq - gq).max() <= 1e-6 * np.abs(gq).max()
    assert np.abs(fT - gT).max() <= 1e-6 * np.abs(gT).max()


def fd_grad(f, q, T, h=1e-6):
    """Central finite differences of f(q, T) with respect to q and T."""
    fq = np.zeros_like(q)
    for idx in np.ndindex(*q.shape):
        qp, qm = q.copy(), q.copy()
        qp[idx] += h
        qm[idx] -= h
        fq[idx] = (f(qp, T) - f(qm, T)) / (2 * h)
    fT = np.zeros_like(T)
    for i in range(T.size):
        Tp, Tm = T.copy(), T.copy()
        Tp[i] += h
        Tm[i] -= h
        fT[i] = (f(q, Tp) - f(q, Tm)) / (2 * h)
    return fq, fT


def energy_partials_fd(m, c, T, h=1e-6):
    """Partials of E(c, T) at fixed T (resp. c) by central differences."""
    dc = np.zeros_like(c)
    for idx in np.ndindex(*c.shape):
        cp, cm = c.copy(), c.copy()
        cp[idx] += h
        cm[idx] -= h
        dc[idx] = (m.energy(cp, T) - m.energy(cm, T)) / (2 * h)
    dT = np.zeros_like(T)
    for i in range(T.size):
        Tp, Tm = T.copy(), T.copy()
        Tp[i] += h
        Tm[i] -= h
        dT[i] = (m.energy(c, Tp) - m.energy(c, Tm)) / (2 * h)
    return dc, dT


@pytest.mark.parametrize("s", [3, 4])
def test_energy_partials_closed_form(s):
    rng = np.random.default_rng(10 + s)
    T = rng.uniform(0.5, 2.0, 3)
    c = rng.normal(size=(3, 2 * s, 3))
    m = Minco(s, np.zeros((s, 3)), np.zeros((s, 3)))
    dc, dT = m.energy_partials(c, T)
    fdc, fdT = energy_partials_fd(m, c, T)
    assert np.all(dc[:, :s] == 0.0)  # E does not depend on c_{i,k}, k < s
    # central differences of a polynomial of low degree: rounding ~ eps E / h only
    np.testing.assert_allclose(dc, fdc, rtol=0, atol=1e-6 * np.abs(dc).max())
    np.testing.assert_allclose(dT, fdT, rtol=0, atol=1e-6 * np.abs(dT).max())
    # spec 3.3 hard-coded s = 3 / s = 4 coefficients (GCOPTER minco.hpp), piece 0, axis-summed
    c0, t = c[0], T[0]
    dot = lambda a, b: float(c0[a] @ c0[b])  # noqa: E731
    if s == 3:
        e = (36 * dot(3, 3) * t + 144 * dot(3, 4) * t**2 + 192 * dot(4, 4) * t**3 + 240 * dot(3, 5) * t**3
             + 720 * dot(4, 5) * t**4 + 720 * dot(5, 5) * t**5)
        de = (36 * dot(3, 3) + 288 * dot(3, 4) * t + 576 * dot(4, 4) * t**2 + 720 * dot(3, 5) * t**2
              + 2880 * dot(4, 5) * t**3 + 3600 * dot(5, 5) * t**4)
        assert dT[0] == pytest.approx(de, rel=1e-12)  # same sums in another order: rounding only
    else:
        e = (576 * dot(4, 4) * t + 2880 * dot(4, 5) * t**2 + 4800 * dot(5, 5) * t**3 + 5760 * dot(4, 6) * t**3
             + 21600 * dot(5, 6) * t**4 + 10080 * dot(4, 7) * t**4 + 25920 * dot(6, 6) * t**5
             + 40320 * dot(5, 7) * t**5 + 100800 * dot(6, 7) * t**6 + 100800 * dot(7, 7) * t**7)
    assert m.energy(c[:1], T[:1]) == pytest.approx(e, rel=1e-12)  # rounding only


# --------------------------------------------------------------------------- generic K(c, T)


def sampled_cost(c: np.ndarray, T: np.ndarray, kappa: int = 16):
    """K = sum_i (T_i/kappa) sum_j w_j (||p_i(t_ij)||^2 + ||v_i(t_ij)||^2), t_ij = j T_i/kappa.

    The trapezoid sampling of spec 3.6, so K depends on T explicitly.  Returns K and its
    partials (dK/dc (Np, n, 3), dK/dT|_c (Np,)), derived by hand here.
    """
    npc, nc, _ = c.shape
    j = np.arange(kappa + 1)
    w = np.ones(kappa + 1)
    w[[0, -1]] = 0.5
    powers = np.arange(nc)
    K, dc, dT = 0.0, np.zeros_like(c), np.zeros(npc)
    for i in range(npc):
        t = j * T[i] / kappa
        V0 = t[:, None] ** powers                                          # (J, n)
        V1 = np.where(powers > 0, powers * t[:, None] ** np.maximum(powers - 1, 0), 0.0)
        V2 = np.where(powers > 1, powers * (powers - 1) * t[:, None] ** np.maximum(powers - 2, 0), 0.0)
        p, v, a = V0 @ c[i], V1 @ c[i], V2 @ c[i]
        f = np.sum(p * p + v * v, axis=1)                                  # (J,)
        K += T[i] / kappa * np.sum(w * f)
        dc[i] = T[i] / kappa * (V0.T @ (2 * w[:, None] * p) + V1.T @ (2 * w[:, None] * v))
        dfdt = np.sum(2 * p * v + 2 * v * a, axis=1)
        dT[i] = np.sum(w * f) / kappa + T[i] / kappa * np.sum(w * dfdt * j / kappa)
    return K, dc, dT


@pytest.mark.parametrize("s", [3, 4])
@pytest.mark.parametrize("seed,npc", [(4, 1), (5, 3), (6, 7)])
def test_gradient_propagation_for_arbitrary_cost(s, seed, npc):
    """dK/d(q, T) of a sampled cost through one adjoint solve vs finite differences (spec 3.4)."""
    rng = np.random.default_rng(seed)
    head, tail, q, T = random_problem(rng, s, npc, 0.3, 3.0)
    m = Minco(s, head, tail)

    def total(qq, TT):
        cc = m.solve(qq, TT)
        return sampled_cost(cc, TT)[0] + m.energy(cc, TT)

    c = m.solve(q, T)
    _, dKc, dKT = sampled_cost(c, T)
    dEc, dET = m.energy_partials(c, T)
    gq, gT = m.propagate_gradient(c, T, dKc + dEc, dKT + dET)
    fq, fT = fd_grad(total, q, T)
    # h = 1e-6 central differences (see check 3); relative to the gradient's max-norm
    if npc > 1:
        assert np.abs(fq - gq).max() <= 1e-6 * np.abs(gq).max()
    assert np.abs(fT - gT).max() <= 1e-6 * np.abs(gT).max()
    # the sampled cost alone (no energy) also propagates correctly
    gq2, gT2 = m.propagate_gradient(c, T, dKc, dKT)
    fq2, fT2 = fd_grad(lambda qq, TT: sampled_cost(m.solve(qq, TT), TT)[0], q, T)
    if npc > 1:
        assert np.abs(fq2 - gq2).max() <= 1e-6 * np.abs(gq2).max()
    assert np.abs(fT2 - gT2).max() <= 1e-6 * np.abs(gT2).max()


def test_propagation_through_time_map():
    """Chain rule through T = forward_T(tau): dK/dtau = dK/dT * grad_T(tau) (spec 3.5, 3.8)."""
    rng = np.random.default_rng(7)
    s, npc = 3, 4
    head, tail, q, _ = random_problem(rng, s, npc)
    tau = rng.uniform(-1.0, 1.0, npc)
    m = Minco(s, head, tail)
    T = forward_T(tau)
    c = m.solve(q, T)
    _, gT = m.propagate_gradient(c, T, *m.energy_partials(c, T))
    gtau = gT * grad_T(tau)
    h = 1e-6
    fd = np.array([(m.energy(m.solve(q, forward_T(tau + h * e)), forward_T(tau + h * e))
                    - m.energy(m.solve(q, forward_T(tau - h * e)), forward_T(tau - h * e))) / (2 * h)
                   for e in np.eye(npc)])
    assert np.abs(fd - gtau).max() <= 1e-6 * np.abs(gtau).max()  # h = 1e-6 central differences


# --------------------------------------------------------------------------- check 4


def test_check4_single_piece_min_jerk():
    head = np.zeros((3, 3))
    tail = np.zeros((3, 3))
    tail[0, 0] = 1.0
    m = Minco(3, head, tail)
    c = m.solve(np.zeros((0, 3)), np.array([2.0]))
    # min-jerk rest-to-rest: 10 s^3 - 15 s^4 + 6 s^5 with s = t/2; rounding only
    np.testing.assert_allclose(c[0, :, 0], [0, 0, 0, 1.25, -0.9375, 0.1875], rtol=0, atol=1e-13)
    np.testing.assert_array_equal(c[0, :, 1:], 0.0)


def test_check4_single_piece_perturbations_never_lower_energy():
    rng = np.random.default_rng(11)
    T = 2.0
    head = np.zeros((3, 3))
    tail = np.zeros((3, 3))
    tail[0, 0] = 1.0
    m = Minco(3, head, tail)
    c = m.solve(np.zeros((0, 3)), np.array([T]))
    e_opt = quad_energy(c[0], T, 3)
    base = P.polymul(P.polypow([0.0, 1.0], 3), P.polypow([T, -1.0], 3))  # t^3 (T-t)^3
    c9 = np.zeros((9, 3))
    c9[:6] = c[0]
    for _ in range(50):
        delta = np.stack([P.polymul(base, rng.normal(size=3)) for _ in range(3)], axis=1)  # degree 8
        for eps in (1e-4, 1e-2, 1.0):
            e = quad_energy(c9 + eps * delta, T, 3)
            e_delta = quad_energy(eps * delta, T, 3)
            assert e >= e_opt  # admissible perturbation: never lower
            # the cross term vanishes at the optimum: E(c*+d) = E(c*) + E(d); rounding of E ~ 1e-15 E
            assert e == pytest.approx(e_opt + e_delta, rel=1e-10)


@pytest.mark.parametrize("s", [3, 4])
@pytest.mark.parametrize("seed,npc", [(20, 2), (21, 4)])
def test_check4_multi_piece_is_the_qp_optimum(s, seed, npc):
    """MINCO equals the dense KKT solution of min E s.t. boundary, waypoints, C^(s-1) continuity."""
    rng = np.random.default_rng(seed)
    head, tail, q, T = random_problem(rng, s, npc, 0.5, 2.0)
    m = Minco(s, head, tail)
    c = m.solve(q, T).reshape(-1, 3)
    A, rhs = dense_rows(s, T, s - 1)  # only C^(s-1): C^(2s-2) must come out of optimality
    b = rhs(head, tail, q)
    H = hessian(s, T)
    n, r = H.shape[0], A.shape[0]
    kkt = np.block([[2 * H, A.T], [A, np.zeros((r, r))]])
    sol = np.linalg.solve(kkt, np.vstack([np.zeros((n, 3)), b]))[:n]
    # cond(KKT) reaches ~5e11 for s = 4 (observed agreement ~2e-13 relative); 1e-8 relative to
    # the coefficient scale leaves margin for the dense solve's eps * cond error
    np.testing.assert_allclose(c, sol, rtol=0, atol=1e-8 * np.abs(sol).max())
    # perturbations in the null space of the constraints never lower the energy
    N = null_space(A)
    e0 = float(np.einsum("na,nm,ma->", c, H, c))
    for _ in range(30):
        d = N @ rng.normal(size=(N.shape[1], 3))
        for eps in (1e-3, 1e-1, 1.0):
            cp = c + eps * d
            e = float(np.einsum("na,nm,ma->", cp, H, cp))
            ed = eps**2 * float(np.einsum("na,nm,ma->", d, H, d))
            # E(c + d) = E(c) + E(d) + 2 d^T H c with the cross term ~0 at the optimum; the
            # allowance is rounding of E (1e-10 relative)
            assert e >= e0 + ed - 1e-10 * (e0 + ed)


# --------------------------------------------------------------------------- trajectory


def test_trajectory_matches_coefficients_and_waypoints():
    rng = np.random.default_rng(30)
    s, npc = 3, 4
    head, tail, q, T = random_problem(rng, s, npc, 0.5, 3.0)
    m = Minco(s, head, tail)
    c = m.solve(q, T)
    pp = m.trajectory(c, T, t0=1.5)
    np.testing.assert_allclose(pp.breaks, 1.5 + np.concatenate([[0], np.cumsum(T)]), rtol=1e-15)
    assert pp.coeffs.shape == (npc, 3, 2 * s)
    # positions at junctions = waypoints; 1e-9 relative (rounding of the polynomial evaluation)
    np.testing.assert_allclose(pp(pp.breaks[1:-1])[0], q, rtol=1e-9, atol=1e-9)
    d0 = pp(pp.breaks[0], order=s - 1)
    d1 = pp(pp.breaks[-1] - 1e-12, order=s - 1)
    np.testing.assert_allclose(d0, head, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(d1, tail, rtol=1e-6, atol=1e-6)  # 1e-12 s before the end
    t = 1.5 + np.sort(rng.uniform(0, T.sum(), 20))
    k = np.searchsorted(pp.breaks, t, side="right") - 1
    ref = np.array([dval(c[ki], 2, ti - pp.breaks[ki]) for ki, ti in zip(k, t, strict=True)])
    np.testing.assert_allclose(pp(t, order=2)[2], ref, rtol=1e-9, atol=1e-9)  # evaluation rounding


def test_fifty_pieces_sanity():
    """A 50-piece solve plus one gradient propagation (milliseconds; no timing assertion)."""
    rng = np.random.default_rng(40)
    for s in (3, 4):
        head, tail, q, T = random_problem(rng, s, 50, 0.5, 2.0)
        m = Minco(s, head, tail)
        c = m.solve(q, T)
        gq, gT = m.propagate_gradient(c, T, *m.energy_partials(c, T))
        assert np.all(np.isfinite(c)) and np.all(np.isfinite(gq)) and np.all(np.isfinite(gT))
        pos = np.array([dval(c[i], 0, T[i]) for i in range(49)])
        np.testing.assert_allclose(pos, q, rtol=0, atol=1e-9 * (1 + np.abs(q).max()))  # rounding


# --------------------------------------------------------------------------- check 5


@given(tau=finite(-30.0, 30.0), t_min=st.sampled_from([0.0, 0.05, 1.0]))
def test_check5_time_map_round_trip_and_gradient(tau, t_min):
    T = forward_T(tau, t_min)
    assert T > t_min
    # round trip: a few ulps of sqrt/divide amplified by at most |tau| ~ 30
    assert abs(backward_T(T, t_min) - tau) <= 1e-12 * max(1.0, abs(tau))
    h = 1e-6
    fd = (forward_T(tau + h) - forward_T(tau - h)) / (2 * h)
    g = grad_T(tau)
    assert g > 0
    # central differences: truncation h^2 |T'''| (T is only C^2 at 0: still O(h^2)) + eps T / h
    assert abs(fd - g) <= 1e-7 * max(1.0, abs(g)) + 1e-9 * float(T)


def test_check5_time_map_vectorised_and_c2_at_zero():
    tau = np.linspace(-5, 5, 101)
    np.testing.assert_allclose(backward_T(forward_T(tau)), tau, rtol=0, atol=1e-12)  # rounding
    assert forward_T(tau).shape == tau.shape and grad_T(tau).shape == tau.shape
    e = 1e-9
    assert forward_T(e) == pytest.approx(forward_T(-e), abs=1e-8)  # |T'| e on both sides
    assert grad_T(e) == pytest.approx(grad_T(-e), abs=1e-8)        # |T''| e on both sides
    h = 1e-5
    d2_right = (grad_T(2 * h) - grad_T(h)) / h
    d2_left = (grad_T(-h) - grad_T(-2 * h)) / h
    assert d2_right == pytest.approx(1.0, abs=1e-4) and d2_left == pytest.approx(1.0, abs=1e-4)  # O(h)
    with pytest.raises(ValueError):
        backward_T(0.5, T_min=0.5)


MU = 1e-2


@given(x=finite(-3 * MU, 4 * MU))
def test_smoothed_l1_derivative_matches_fd(x):
    h = 1e-8
    v, d = smoothed_l1(x, MU)
    fd = (smoothed_l1(x + h, MU)[0] - smoothed_l1(x - h, MU)[0]) / (2 * h)
    # |l''| <= 1.5/mu, so truncation h^2 |l'''| ~ 1e-12 and rounding eps |l| / h ~ 1e-10
    assert abs(fd - d) <= 1e-6
    assert v >= 0 and 0 <= d <= 1


def test_smoothed_l1_is_c2_at_zero_and_mu():
    e = 1e-12
    for x0, v_expect, d_expect in ((0.0, 0.0, 0.0), (MU, MU / 2, 1.0)):
        vl, dl = smoothed_l1(x0 - e, MU)
        vr, dr = smoothed_l1(x0 + e, MU)
        assert vl == pytest.approx(v_expect, abs=1e-10) and vr == pytest.approx(v_expect, abs=1e-10)
        assert dl == pytest.approx(d_expect, abs=1e-8) and dr == pytest.approx(d_expect, abs=1e-8)
        # second derivative 6 x (mu - x)/mu^3 vanishes at both knots: one-sided FD of l' -> 0
        h = 1e-7
        d2l = (smoothed_l1(x0, MU)[1] - smoothed_l1(x0 - h, MU)[1]) / h
        d2r = (smoothed_l1(x0 + h, MU)[1] - smoothed_l1(x0, MU)[1]) / h
        assert abs(d2l) <= 1e-2 and abs(d2r) <= 1e-2  # O(h l''') = 6 h / mu^2 = 6e-3, vs l'' ~ 150
    x = np.linspace(-1, 1, 11)
    v, d = smoothed_l1(x, MU)
    assert v.shape == x.shape and d.shape == x.shape
    np.testing.assert_allclose(v[x > MU], x[x > MU] - MU / 2)
    with pytest.raises(ValueError):
        smoothed_l1(0.0, 0.0)
