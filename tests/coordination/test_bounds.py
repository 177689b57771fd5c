"""Settling-time bounds of Theorems 1-2 (spec 000 Sec. 4, 6.1-6.3, 13, 13.1 item 8).

No test asserts that anything is <= (15'): it is the paper's figure, not an upper bound.
"""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.integrate import quad, solve_ivp

from quadswarm.coordination.bounds import (
    SettlingBounds,
    fixed_time_bounds,
    format_bounds,
    lemma2_settling_time,
    tight_settling_time,
)
from quadswarm.errors import ConfigError
from quadswarm.graph import Topology

RING = [(1, 2), (2, 3), (3, 4), (4, 1)]
GAINS = (3.0, 0.6, 3.5, 0.7)  # alpha1, beta1, alpha2, beta2 (spec Sec. 5.5)
PQS = [(4, 5), (2, 5), (2, 3), (6, 7), (6, 49)]


def ring() -> Topology:
    return Topology.from_edges(4, RING, [(1, 1.0)])


def weighted_ring(scale: float = 1.0) -> Topology:
    edges = [(1, 2, 1.0), (2, 3, 2.0), (3, 4, 0.5), (4, 1, 3.0)]
    return Topology.from_edges(4, [(i, j, scale * w) for i, j, w in edges],
                               [(1, scale * 2.0), (3, scale * 0.5)])


def close(value: float, printed: float, decimals: int) -> bool:
    """``value`` rounds to ``printed`` at the printed precision."""
    return abs(value - printed) <= 0.5 * 10.0**-decimals + 1e-12


def coefficients(layer) -> tuple[float, float]:
    """``(c_sub, c_sup)`` of ``dV/dt <= -c_sub V^s - c_sup V^r`` (spec Sec. 6.1)."""
    c_sub = layer.gain_sub * (2 * layer.lambda_a) ** layer.s
    c_sup = layer.gain_sup * layer.M ** (1 - layer.r) * (2 * layer.lambda_b) ** layer.r
    return c_sub, c_sup


# ------------------------------------------------------------------ 1. spec Sec. 6.3 / 13
# (p, q, form): (T1 Lemma-2, T1 tight, T2 Lemma-2, T2 tight, decimals)
TABLE_6_3 = {
    (4, 5, "(15)"): (33.1, 10.8, 28.4, 9.3, 1),
    (4, 5, "(15')"): (1.59, 1.05, 1.36, 0.90, 2),
    (2, 5, "(15)"): (41.2, 18.5, 35.4, 15.8, 1),
    (2, 5, "(15')"): (2.81, 1.75, 2.41, 1.50, 2),
}


@pytest.mark.parametrize("key", list(TABLE_6_3))
def test_section_6_3_reference_numbers(key):
    p, q, form = key
    t1_l2, t1_t, t2_l2, t2_t, nd = TABLE_6_3[key]
    b = fixed_time_bounds(ring(), *GAINS, p, q, form=form)
    assert close(b.T1.lemma2_s, t1_l2, nd) and close(b.T2.lemma2_s, t2_l2, nd)
    assert close(b.T2.tight_s, t2_t, nd)
    if key == (2, 5, "(15)"):
        # The spec prints 18.5; the value is 18.4455, i.e. 18.45 at two decimals, which a
        # second rounding turns into 18.5 (to one decimal it is 18.4).  The neighbouring cells
        # pin the inputs: T1 Lemma-2 = 41.2 fixes lambda_min(H) to ~0.02 %, and the tight
        # T1/T2 ratio is exactly sqrt(alpha2 beta2 / (alpha1 beta1)) whatever lambda and M are.
        ratio = math.sqrt(GAINS[2] * GAINS[3] / (GAINS[0] * GAINS[1]))
        assert b.T1.tight_s == pytest.approx(ratio * b.T2.tight_s, rel=1e-12)
        assert close(b.T1.tight_s, 18.45, 2) and abs(b.T1.tight_s - t1_t) < 0.055
    else:
        assert close(b.T1.tight_s, t1_t, nd)


def test_section_6_3_spectral_quantities():
    b15 = fixed_time_bounds(ring(), *GAINS, 4, 5, form="(15)")
    b15p = fixed_time_bounds(ring(), *GAINS, 4, 5, form="(15')")
    # unit weights: every H^[gamma] = H, eig(H) = {0.18639, 2, 2.47068, 4.34292}
    assert b15.T1.lambda_a == pytest.approx(0.18639, abs=5e-6)
    assert b15.T1.lambda_b == pytest.approx(0.18639, abs=5e-6)
    assert b15p.T1.lambda_a == pytest.approx(2.0) and b15p.T1.lambda_b == pytest.approx(2.0)
    assert (b15.T1.M, b15p.T1.M) == (5, 6)
    assert (b15.T1.s, b15.T1.r, b15.T1.eps) == pytest.approx((0.6, 1.4, 0.4))


def test_section_13_totals_and_guarantee_flag():
    b15 = fixed_time_bounds(ring(), *GAINS, 4, 5, form="(15)")
    b15p = fixed_time_bounds(ring(), *GAINS, 4, 5, form="(15')")
    assert close(b15.total_lemma2_s, 61.4, 1) and close(b15.total_tight_s, 20.1, 1)
    assert close(b15p.total_lemma2_s, 2.95, 2)
    assert b15.total_lemma2_s == b15.T1.lemma2_s + b15.T2.lemma2_s
    assert b15.total_tight_s == b15.T1.tight_s + b15.T2.tight_s
    assert b15.is_guarantee is True and b15p.is_guarantee is False
    # the spec's observed plateau (~9.4-9.9 s) lies below (15) and above (15'): (15') is no bound
    assert b15p.total_lemma2_s < 9.4 < b15.total_tight_s


def test_format_bounds_table():
    rows = [fixed_time_bounds(ring(), *GAINS, 4, 5, form=f) for f in ("(15)", "(15')")]
    text = format_bounds(rows)
    lines = text.splitlines()
    row15 = next(line for line in lines if line.startswith("(15) "))
    row15p = next(line for line in lines if line.startswith("(15')"))
    for value in ("33.08", "28.35", "61.44", "10.83", "9.29", "20.12", "yes"):
        assert value in row15
    for value in ("1.59", "1.36", "2.95", "1.05", "0.90", "NO"):
        assert value in row15p
    assert "NOT a guarantee" in text and "paper's figure" in text


# ------------------------------------------------------------------ helpers: Lemma 2 / tight
def test_lemma2_symmetric_exponents_reduce_to_spec_form():
    # Sec. 4: with a = 1 - eps, b = 1 + eps, k = 1, T_max = (1/eps)(1/alpha + 1/beta)
    assert lemma2_settling_time(2.0, 0.5, 0.75, 1.25) == pytest.approx(4 * (0.5 + 2.0), rel=1e-14)
    assert lemma2_settling_time(2.0, 3.0, 0.5, 2.0, k=0.8) == pytest.approx(
        1 / (2.0**0.8 * 0.6) + 1 / (3.0**0.8 * 0.6), rel=1e-14)
    assert tight_settling_time(2.0, 0.5, 0.25) == pytest.approx(2 * math.pi, rel=1e-14)


@pytest.mark.parametrize("args, field", [
    ((0.0, 1.0, 0.5, 1.5), "alpha"), ((1.0, -1.0, 0.5, 1.5), "beta"),
    ((1.0, 1.0, 1.0, 1.5), "a"), ((1.0, 1.0, 0.5, 1.0), "b"), ((1.0, 1.0, 0.5, 1.5, 2.0), "a"),
    ((1.0, 1.0, 0.5, 1.5, 0.5), "b"), ((1.0, 1.0, 0.5, 1.5, math.nan), "k"),
])
def test_lemma2_argument_checks(args, field):
    with pytest.raises(ConfigError) as e:
        lemma2_settling_time(*args)
    assert e.value.field == field


@pytest.mark.parametrize("args, field", [
    ((-1.0, 1.0, 0.2), "alpha"), ((1.0, math.inf, 0.2), "beta"), ((1.0, 1.0, 0.0), "eps"),
    ((1.0, 1.0, 1.0), "eps"),
])
def test_tight_argument_checks(args, field):
    with pytest.raises(ConfigError) as e:
        tight_settling_time(*args)
    assert e.value.field == field


# ------------------------------------------------------------------ 2. tight <= Lemma 2
gain = st.floats(min_value=1e-3, max_value=1e3)


@given(gain, gain, st.floats(min_value=0.01, max_value=0.99))
def test_tight_never_exceeds_lemma2(alpha, beta, eps):
    # AM-GM: (1/a + 1/b) sqrt(ab) = sqrt(b/a) + sqrt(a/b) >= 2, so tight <= (pi/4) Lemma-2
    tight = tight_settling_time(alpha, beta, eps)
    lemma2 = lemma2_settling_time(alpha, beta, 1 - eps, 1 + eps)
    assert tight <= (math.pi / 4) * lemma2 * (1 + 1e-12)
    assert tight < lemma2


@given(gain, gain, gain, gain, st.sampled_from(PQS), st.sampled_from(["(15)", "(15')"]),
       st.sampled_from(["M1", "M3"]), st.floats(min_value=0.01, max_value=100.0))
def test_tight_never_exceeds_lemma2_for_the_theorem_bounds(a1, b1, a2, b2, pq, form, mapping, scale):
    b = fixed_time_bounds(weighted_ring(scale), a1, b1, a2, b2, *pq, form=form, mapping=mapping)
    for layer in (b.T1, b.T2):
        assert 0 < layer.tight_s <= (math.pi / 4) * layer.lemma2_s * (1 + 1e-12)
    assert b.total_tight_s < b.total_lemma2_s


# ------------------------------------------------------------------ 3. tight integral identity
def tight_integral(alpha: float, beta: float, eps: float) -> float:
    """int_0^inf dV / (alpha V^(1-eps) + beta V^(1+eps)), split at V = 1.

    With V = e^x the integrand becomes 1 / (alpha e^(-eps x) + beta e^(eps x)) dx: smooth and
    exponentially decaying at both ends, written overflow-free on each half-line.
    """
    kw = dict(epsabs=0.0, epsrel=1e-13, limit=500)
    low, _ = quad(lambda x: math.exp(eps * x) / (alpha + beta * math.exp(2 * eps * x)), -np.inf, 0.0, **kw)
    high, _ = quad(lambda x: math.exp(-eps * x) / (alpha * math.exp(-2 * eps * x) + beta), 0.0, np.inf, **kw)
    return low + high


@pytest.mark.parametrize("eps", [0.05, 0.2, 0.4, 0.7, 0.95])
@pytest.mark.parametrize("alpha, beta", [(1.0, 1.0), (3.0, 0.6), (0.01, 50.0), (1.6596, 0.0792)])
def test_tight_form_equals_the_integral(alpha, beta, eps):
    assert tight_integral(alpha, beta, eps) == pytest.approx(tight_settling_time(alpha, beta, eps), rel=1e-8)


def test_tight_integral_raw_integrand_cross_check():
    # the same integral without the substitution (plain quad, finite cut-offs + analytic tails)
    alpha, beta, eps = 3.0, 0.6, 0.4
    f = lambda v: 1.0 / (alpha * v ** (1 - eps) + beta * v ** (1 + eps))  # noqa: E731
    lo, hi = 1e-12, 1e12
    mid = sum(quad(f, a, b, epsabs=0, epsrel=1e-12, limit=500)[0]
              for a, b in [(lo, 1e-6), (1e-6, 1.0), (1.0, 1e6), (1e6, hi)])
    tails = lo**eps / (alpha * eps) + hi**-eps / (beta * eps)  # leading-order tails
    assert mid + tails == pytest.approx(tight_settling_time(alpha, beta, eps), rel=1e-6)


# ------------------------------------------------------------------ 4. scalar ODE check of Lemma 2
V_STOP = 1e-10
V0S = (1e-3, 1.0, 1e3, 1e6)


def _ring_layer_case():
    layer = fixed_time_bounds(ring(), *GAINS, 4, 5).T1
    c_sub, c_sup = coefficients(layer)
    return (c_sub, c_sup, layer.s, layer.r, 1.0)


ODE_CASES = [
    (1.0, 1.0, 0.6, 1.4, 1.0),   # symmetric: sup T = tight form
    (2.0, 0.5, 0.5, 1.5, 1.0),   # symmetric, unequal gains
    (1.0, 2.0, 0.3, 1.8, 1.0),   # asymmetric exponents
    (1.5, 0.8, 0.5, 2.0, 0.8),   # k != 1: a k = 0.4, b k = 1.6
    _ring_layer_case(),          # velocity layer of the Sec. 6.3 ring, (p, q) = (4, 5)
]


def time_to_small(alpha, beta, a, b, k, v0) -> float:
    """Time for dV/dt = -(alpha V^a + beta V^b)^k to bring V from v0 to V_STOP."""

    def rhs(_t, y):
        v = max(y[0], 0.0)
        return [-((alpha * v**a + beta * v**b) ** k)]

    def hit(_t, y):
        return y[0] - V_STOP

    hit.terminal, hit.direction = True, -1
    sol = solve_ivp(rhs, (0.0, 1e4), [v0], method="DOP853", events=hit, rtol=1e-11, atol=1e-18)
    assert sol.status == 1 and sol.t_events[0].size == 1
    return float(sol.t_events[0][0])


@pytest.mark.parametrize("case", ODE_CASES)
def test_lemma2_bounds_the_scalar_ode(case):
    alpha, beta, a, b, k = case
    t_max = lemma2_settling_time(alpha, beta, a, b, k)
    # V_STOP -> 0 takes at most int_0^V_STOP dV / (alpha V^a)^k (non-Lipschitz end)
    rest = V_STOP ** (1 - a * k) / (alpha**k * (1 - a * k))
    # dt/dx with V = e^x, overflow-free: e^x (alpha e^(a x) + beta e^(b x))^(-k)
    la, lb = math.log(alpha), math.log(beta)
    rate = lambda x: math.exp(x - k * np.logaddexp(la + a * x, lb + b * x))  # noqa: E731
    kw = dict(epsabs=0.0, epsrel=1e-12, limit=500)
    sup = quad(rate, -np.inf, 0.0, **kw)[0] + quad(rate, 0.0, np.inf, **kw)[0]   # sup over V0 of T
    times = []
    for v0 in V0S:
        t = time_to_small(alpha, beta, a, b, k, v0)
        exact = quad(rate, math.log(V_STOP), math.log(v0), **kw)[0]
        assert t == pytest.approx(exact, rel=1e-8)          # the ODE solve is accurate
        assert t + rest <= t_max                            # Lemma 2, including the unmeasured end
        times.append(t)
    assert all(t0 < t1 for t0, t1 in zip(times, times[1:], strict=False))  # grows with V0 ...
    assert sup <= t_max                                     # ... toward sup T <= Lemma 2,
    assert times[-1] >= 0.9 * sup                           # and V0 = 1e6 is close to sup T
    if k == 1.0 and a + b == 2.0:                           # symmetric: sup T is the tight form
        assert sup == pytest.approx(tight_settling_time(alpha, beta, 1 - a), rel=1e-8)


# ------------------------------------------------------------------ Lyapunov inequality of Sec. 6.1
@given(st.lists(st.floats(min_value=-1e3, max_value=1e3), min_size=4, max_size=4),
       st.sampled_from(PQS), st.sampled_from(["M1", "M3"]), gain, gain)
def test_layer_constants_satisfy_the_lyapunov_inequality(x, pq, mapping, alpha, beta):
    """dV/dt of (26) on V = |x|^2/2 obeys dV/dt <= -c_sub V^s - c_sup V^r with the bound's constants."""
    x = np.asarray(x)
    v = 0.5 * float(x @ x)
    if v < 1e-12:
        return
    topo = weighted_ring()
    p, q = pq
    mu, nu = 1 - p / q, 1 + p / q
    g_mu, g_nu = (alpha, beta) if mapping == "M1" else (beta, alpha)
    a, bpin = topo.follower_adjacency, topo.pinning
    d = x[:, None] - x[None, :]
    sig = lambda z, g: np.sign(z) * np.abs(z) ** g  # noqa: E731
    xdot = -(g_mu * ((a * sig(d, mu)).sum(1) + bpin * sig(x, mu))
             + g_nu * ((a * sig(d, nu)).sum(1) + bpin * sig(x, nu)))
    layer = fixed_time_bounds(topo, alpha, beta, 1.0, 1.0, p, q, mapping=mapping).T1
    c_sub, c_sup = coefficients(layer)
    assert float(x @ xdot) <= -(c_sub * v**layer.s + c_sup * v**layer.r) * (1 - 1e-9)


# ------------------------------------------------------------------ 5. bad input
@pytest.mark.parametrize("p, q, field", [
    (3, 5, "p"), (0, 5, "p"), (-2, 5, "p"), (4.5, 5, "p"), (True, 5, "p"),
    (6, 5, "p"), (4, 3, "p"), (2, 4, "q"), (2, 0, "q"), (2, 5.5, "q"),
])
def test_bad_exponents(p, q, field):
    with pytest.raises(ConfigError) as e:
        fixed_time_bounds(ring(), *GAINS, p, q)
    assert e.value.field == f"coordination.fixed_time.{field}"


@pytest.mark.parametrize("index, name", [(0, "alpha1"), (1, "beta1"), (2, "alpha2"), (3, "beta2")])
@pytest.mark.parametrize("bad", [-0.6, 0.0, math.nan, math.inf])
def test_bad_gains(index, name, bad):
    gains = list(GAINS)
    gains[index] = bad
    with pytest.raises(ConfigError) as e:
        fixed_time_bounds(ring(), *gains, 4, 5)
    assert e.value.field == f"coordination.fixed_time.{name}"


@pytest.mark.parametrize("form", ["(15)", "(15')"])
def test_directed_follower_graph_rejected(form):
    chain = Topology.from_edges(4, [(2, 1), (3, 2), (4, 3)], [(1, 1.0)], directed=True)
    with pytest.raises(ConfigError) as e:
        fixed_time_bounds(chain, *GAINS, 4, 5, form=form)
    assert e.value.field == "topology.directed"


def test_unpinned_component_rejected_for_15():
    # {1, 2} pinned, {3, 4} not: H is singular (spec 13.1 item 9)
    split = Topology.from_edges(4, [(1, 2), (3, 4)], [(1, 1.0)])
    assert np.linalg.eigvalsh(split.H())[0] == pytest.approx(0.0, abs=1e-12)
    for form in ("(15)", "(15')"):  # (15') fails too: lambda_2 = 0 of a disconnected graph
        with pytest.raises(ConfigError) as e:
            fixed_time_bounds(split, *GAINS, 4, 5, form=form)
        assert e.value.field == "topology.edges"
    # no leader at all: (15) needs a pinned follower, the leaderless (15') does not
    leaderless = Topology.from_edges(4, RING, [])
    with pytest.raises(ConfigError) as e:
        fixed_time_bounds(leaderless, *GAINS, 4, 5, form="(15)")
    assert e.value.field == "topology.edges"
    assert fixed_time_bounds(leaderless, *GAINS, 4, 5, form="(15')") == fixed_time_bounds(
        ring(), *GAINS, 4, 5, form="(15')")


def test_bad_form_and_mapping():
    with pytest.raises(ConfigError) as e:
        fixed_time_bounds(ring(), *GAINS, 4, 5, form="(16)")
    assert e.value.field == "bounds.form"
    with pytest.raises(ConfigError) as e:
        fixed_time_bounds(ring(), *GAINS, 4, 5, mapping="M2")
    assert e.value.field == "coordination.fixed_time.mapping"


# ------------------------------------------------------------------ 6. weighted powers
def hand_H(topo: Topology, gamma: float, with_leader: bool) -> np.ndarray:
    """H^[gamma] (or the follower L(A^[gamma])) built directly from the adjacency."""
    a = topo.adjacency
    af = np.where(a[1:, 1:] > 0, a[1:, 1:], 0.0)
    af = np.where(af > 0, af**gamma, 0.0)
    m = np.diag(af.sum(1)) - af
    if with_leader:
        b = a[1:, 0]
        m = m + np.diag(np.where(b > 0, b**gamma, 0.0))
    return m


def hand_bound(alpha, beta, lam_a, lam_b, m, p, q):
    e = p / (2 * q)
    c_sub, c_sup = alpha * (2 * lam_a) ** (1 - e), beta * m**-e * (2 * lam_b) ** (1 + e)
    lemma2 = (2 * q / p) * (1 / (alpha * (2 * lam_a) ** (1 - e)) + m**e / (beta * (2 * lam_b) ** (1 + e)))
    tight = math.pi * q / (p * math.sqrt(c_sub * c_sup))
    return lemma2, tight


@pytest.mark.parametrize("p, q", PQS)
@pytest.mark.parametrize("form", ["(15)", "(15')"])
def test_weighted_powers_match_hand_computation(p, q, form):
    topo = weighted_ring()
    leader = form == "(15)"
    ga, gb = 2 * q / (2 * q - p), 2 * q / (2 * q + p)
    ev = lambda g: np.linalg.eigvalsh(hand_H(topo, g, leader))  # noqa: E731
    lam_a, lam_b = (ev(ga)[0], ev(gb)[0]) if leader else (ev(ga)[1], ev(gb)[1])
    m = 4 + 2 if leader else 4 * 3 // 2
    b = fixed_time_bounds(topo, *GAINS, p, q, form=form)
    assert b.T1.lambda_a == pytest.approx(lam_a, rel=1e-12)
    assert b.T1.lambda_b == pytest.approx(lam_b, rel=1e-12)
    assert b.T1.M == b.T2.M == m
    for layer, (alpha, beta) in ((b.T1, GAINS[:2]), (b.T2, GAINS[2:])):
        lemma2, tight = hand_bound(alpha, beta, lam_a, lam_b, m, p, q)
        assert layer.lemma2_s == pytest.approx(lemma2, rel=1e-12)
        assert layer.tight_s == pytest.approx(tight, rel=1e-12)
    # the powers are not 1: lambda_a != lambda_b, and the bound with lambda(H^[1]) differs
    assert abs(lam_a - lam_b) > 1e-3 * lam_a
    lam1 = ev(1.0)[0 if leader else 1]
    assert abs(hand_bound(*GAINS[:2], lam1, lam1, m, p, q)[0] - b.T1.lemma2_s) > 1e-3 * b.T1.lemma2_s
    # and non-unit weights change the bound versus the unit-weight ring with the same pinned set
    unit = Topology.from_edges(4, RING, [(1, 1.0), (3, 1.0)])
    assert abs(fixed_time_bounds(unit, *GAINS, p, q, form=form).T1.lemma2_s - b.T1.lemma2_s) > 1e-3


@given(st.floats(min_value=1e-2, max_value=1e2), st.sampled_from(PQS), st.sampled_from(["(15)", "(15')"]))
def test_scaling_all_weights_by_c_divides_the_bound_by_c(c, pq, form):
    # H^[1/s] scales by c^(1/s), so (2 lambda_a)^s scales by c; likewise (2 lambda_b)^r:
    # the right powers make every form of the bound exactly proportional to 1/c
    b1 = fixed_time_bounds(weighted_ring(), *GAINS, *pq, form=form)
    bc = fixed_time_bounds(weighted_ring(c), *GAINS, *pq, form=form)
    for x1, xc in ((b1.T1.lemma2_s, bc.T1.lemma2_s), (b1.T1.tight_s, bc.T1.tight_s),
                   (b1.T2.lemma2_s, bc.T2.lemma2_s), (b1.T2.tight_s, bc.T2.tight_s)):
        assert xc == pytest.approx(x1 / c, rel=1e-9)


def test_mapping_m3_swaps_the_gains_in_the_bound():
    for form in ("(15)", "(15')"):
        m3 = fixed_time_bounds(weighted_ring(), *GAINS, 4, 5, form=form, mapping="M3")
        m1 = fixed_time_bounds(weighted_ring(), GAINS[1], GAINS[0], GAINS[3], GAINS[2], 4, 5, form=form)
        assert isinstance(m3, SettlingBounds) and m3.mapping == "M3"
        assert (m3.T1, m3.T2) == (m1.T1, m1.T2)
        assert (m3.T1.gain_sub, m3.T1.gain_sup) == (GAINS[1], GAINS[0])
