"""Stability certificates of paper 002: Lemma 2, Theorems 1-2, Algorithm 1 (spec 002 Sec. 7)."""

import math

import numpy as np
import pytest

from quadswarm.control.gains import (
    U1_matrix,
    U2_matrix,
    U2_prime_matrix,
    b_window,
    check_theorem1,
    check_theorem2,
    format_certificate,
    kR_lower_bound,
    lemma2_condition,
    omega1_max,
    pi_of_a,
    select_gains,
    theorem2_quantities,
)
from quadswarm.errors import ConfigError
from quadswarm.graph import Topology

# scenario (spec 002 Sec. 8): every follower hears the leader, undirected chain 1-2-3
SCENARIO = Topology.from_edges(3, [(1, 2), (2, 3)], [(1,), (2,), (3,)])
CHAIN = Topology.from_edges(3, [(1, 2), (2, 3)], [(1,)])          # leader -> 1 only
JXX, JZZ = 2.64e-3, 4.96e-3                                       # kg m^2
J = np.diag([JXX, JXX, JZZ])
J_LIST = [J, J, J]
D = 11.0                                                          # m/s^2, per follower
KP, KV = 2.0, 1.8
PAPER = {"kR": 1.0, "kw": 0.7}

# Spec 002 Sec. 7 "Reference numbers" (a = a_max/2, ev0 = 0, v_sign = +1)
REFERENCE = {
    1e-4: {"alpha_max": 0.0141418, "U": 0.377762, "V": 4.62224, "a_max": 0.028444, "e_vmax": 194.126,
           "lambda_min_U1": 5.44394e-3, "norm_U12": 17085.5, "Pi": 1.34054e10, "kw_min": 2.68108e10,
           "kR_min": 5.03719e10},
    1e-5: {"alpha_max": 0.00447212, "U": 0.803227, "V": 4.19677, "a_max": 0.146326, "e_vmax": 91.2984,
           "lambda_min_U1": 0.0593832, "norm_U12": 8045.0, "Pi": 2.72477e8, "kw_min": 5.44953e8,
           "kR_min": 1.02385e9},
}


def sig(x: float, n: int) -> float:
    """x rounded to n significant digits."""
    return float(f"{x:.{n - 1}e}")


# ---------------------------------------------------------------- 1. reference table
@pytest.mark.parametrize("omega1", sorted(REFERENCE))
def test_reference_table(omega1):
    q = theorem2_quantities(SCENARIO, J_LIST, D, omega1, KP, KV)
    assert q["a_source"] == "a_max/2"
    assert q["a"] == pytest.approx(q["a_max"] / 2, rel=1e-15)
    for key, expected in REFERENCE[omega1].items():
        # the table prints 5-6 significant digits: half a unit in the last printed digit is
        # at most 1.8e-5 relative (a_max = 0.028444), so 1e-4 relative checks every printed digit
        assert q[key] == pytest.approx(expected, rel=1e-4), key


def test_reference_quantities_accept_a_plain_L1_array_and_a_single_inertia():
    L1 = np.array([[2.0, -1.0, 0.0], [-1.0, 3.0, -1.0], [0.0, -1.0, 2.0]])     # spec 8.2
    np.testing.assert_array_equal(SCENARIO.H(), L1)
    q1 = theorem2_quantities(L1, J, np.full(3, D), 1e-5, KP, KV)
    q2 = theorem2_quantities(SCENARIO, J_LIST, D, 1e-5, KP, KV)
    for key in ("U", "V", "a_max", "e_vmax", "Pi", "kw_min", "kR_min"):
        # same inputs, same arithmetic up to eigvalsh roundings
        assert q1[key] == pytest.approx(q2[key], rel=1e-12), key


def test_graph_numbers_and_the_U_threshold():
    q = theorem2_quantities(SCENARIO, J_LIST, D, 1e-5, KP, KV)
    # eigvalsh of a 3x3 integer matrix: a few roundings
    np.testing.assert_allclose(q["lambda_L1"], [1.0, 2.0, 4.0], atol=1e-12)
    assert q["chi"] == 11.0
    # U > 0 iff alpha_max < lmin/(chi lmax) = 1/44 iff Omega1 < 1 - sqrt(1 - 1/44^2) ~ 2.58e-4
    threshold = 1.0 - math.sqrt(1.0 - (1.0 / 44.0) ** 2)
    assert omega1_max(SCENARIO) == pytest.approx(threshold, rel=1e-9)   # cancellation in 1 - sqrt(.)
    assert 2.5e-4 < threshold < 2.6e-4
    below = theorem2_quantities(SCENARIO, J_LIST, D, 0.99 * threshold, KP, KV)
    above = theorem2_quantities(SCENARIO, J_LIST, D, 1.01 * threshold, KP, KV)
    assert below["alpha_max"] < 1 / 44 < above["alpha_max"]
    assert below["U"] > 0 > above["U"]
    assert theorem2_quantities(SCENARIO, J_LIST, D, 2.5e-4, KP, KV)["U"] > 0
    assert theorem2_quantities(SCENARIO, J_LIST, D, 2.7e-4, KP, KV)["U"] < 0


def test_chain_topology_has_U_negative_at_1e_4():
    q = theorem2_quantities(CHAIN, J_LIST, D, 1e-4, KP, KV)
    # spec 9.2 check 1: eig(L1) ~ {0.198, 1.555, 3.247} for the chain
    np.testing.assert_allclose(q["lambda_L1"], [0.198, 1.555, 3.247], atol=1e-3)
    assert q["U"] < 0
    assert q["kw_min"] == math.inf
    r = check_theorem2(CHAIN, J_LIST, D, 1e-4, KP, KV, **PAPER)
    assert "(29) U>0" in {c["condition"] for c in r["failed"]}


# ---------------------------------------------------------------- 2. the paper's gains
@pytest.mark.parametrize("omega1", [1e-4, 1e-5, 1e-6])
def test_paper_gains_fail_theorem2_with_38_and_33(omega1):
    r = check_theorem2(SCENARIO, J_LIST, D, omega1, KP, KV, **PAPER)
    assert r["ok"] is False
    failed = {c["condition"]: c for c in r["failed"]}
    assert {"(38)", "(33)"} <= set(failed)
    # (38): first term kw lmax(J)/lmin(J) - lmax(J) exceeds kR = 1 for any Omega1
    required_38 = 0.7 * 4.96e-3 / 2.64e-3 - 4.96e-3
    expected_margin = 0.7 * 4.96 / 2.64 - 0.00496 - 1          # = 0.3102...
    c38 = failed["(38)"]
    # a few roundings on O(1) numbers
    assert c38["required"] == pytest.approx(required_38, rel=1e-12)
    assert c38["actual"] == 1.0
    assert c38["margin"] == pytest.approx(expected_margin, rel=1e-12)
    assert c38["margin"] == pytest.approx(0.3102, abs=1e-4)
    assert c38["slack"] == pytest.approx(-expected_margin, rel=1e-12)
    # (33): shortfall is kw_min - 0.7, kw_min ~ 1e8 .. 1e10
    c33 = failed["(33)"]
    assert c33["required"] > 1e8
    assert c33["margin"] == pytest.approx(c33["required"] - 0.7, rel=1e-15)
    # the other structural conditions hold in the scenario
    passed = {c["condition"] for c in r["passed"]}
    assert {"Assumption 1", "0<Omega1<1", "(29) U>0", "(30) 0<a<a_max", "lambda_min(U1)>0"} <= passed


def test_paper_gains_33_margin_matches_reference_table():
    r = check_theorem2(SCENARIO, J_LIST, D, 1e-5, KP, KV, **PAPER)
    c33 = next(c for c in r["failed"] if c["condition"] == "(33)")
    # kw_min printed to 6 significant digits in the spec table
    assert c33["required"] == pytest.approx(5.44953e8, rel=1e-5)


def test_paper_initial_attitudes_violate_28():
    # spec Sec. 7: Psi_i(0) = 0.374, 0.151, 0.570 for the scenario start
    r = check_theorem2(SCENARIO, J_LIST, D, 1e-5, KP, KV, **PAPER, Psi0=[0.374, 0.151, 0.570])
    c = next(c for c in r["failed"] if c["condition"] == "(28) Psi0<=Omega1")
    assert c["actual"] == 0.570
    assert c["margin"] == pytest.approx(0.570 - 1e-5, rel=1e-12)   # subtraction of two given numbers


def test_paper_gains_satisfy_theorem1_and_the_b_window():
    r = check_theorem1(J_list=J_LIST, **PAPER)
    assert r["ok"] is True
    assert r["failed"] == []
    assert sig(r["b_upper"], 3) == 7.94e-3
    # written out: 4 kR kw lmin^2/(kw^2 lmax + 4 kR lmin^2); the other terms (kw, sqrt(kR lmin)) are larger
    b2 = 4 * 1.0 * 0.7 * JXX**2 / (0.7**2 * JZZ + 4 * 1.0 * JXX**2)
    assert r["b_upper"] == pytest.approx(b2, rel=1e-12)
    assert r["U2_positive_definite"] is True
    r07 = check_theorem1(1.0, 0.07, J_LIST)
    assert r07["ok"] is True
    assert sig(r07["b_upper"], 3) == 0.0374


def test_format_certificate_states_the_failure_plainly():
    r = check_theorem2(SCENARIO, J_LIST, D, 1e-5, KP, KV, **PAPER)
    text = format_certificate(r, label="paper")
    assert "FAIL - the paper gains do NOT satisfy Theorem 2" in text
    lines = {ln.split()[0]: ln for ln in text.splitlines() if ln.startswith("  (")}
    assert "FAIL" in lines["(38)"] and "0.310192 short" in lines["(38)"]
    assert "FAIL" in lines["(33)"]
    assert "PASS" in lines["(29)"]
    assert "Theorem 1 (attitude subsystem alone): PASS" in text
    t1 = format_certificate(check_theorem1(J_list=J_LIST, **PAPER))
    assert "RESULT: PASS" in t1 and "0.00793843" in t1


# ---------------------------------------------------------------- 3. Algorithm 1
def test_select_gains_passes_theorem2_with_the_requested_margin():
    res = select_gains(SCENARIO, J_LIST, D, Omega1=1e-5)
    g = res["gains"]
    assert res["ok"] is True
    # independent re-check of the returned gains
    chk = check_theorem2(SCENARIO, J_LIST, D, g["Omega1"], g["kp"], g["kv"], g["kR"], g["kw"], a=g["a"])
    assert chk["ok"] is True and chk["failed"] == []
    q = theorem2_quantities(SCENARIO, J_LIST, D, g["Omega1"], g["kp"], g["kv"], a=g["a"])
    # kw = 1.05 (2 Pi + 2 lmin(J)) and kR = 1.05 x (38) at that kw: same formula, roundings only
    assert g["kw"] == pytest.approx(1.05 * (2 * q["Pi"] + 2 * JXX), rel=1e-12)
    assert g["kR"] == pytest.approx(1.05 * (g["kw"] * JZZ / JXX - JZZ), rel=1e-12)
    assert g["kR"] == pytest.approx(1.05 * kR_lower_bound(g["kw"], J_LIST, g["Omega1"]), rel=1e-12)
    # (54)-(56): lmin(U2') = kw/2 - lmin(J) > Pi
    u2p = chk["U2_prime"]
    assert np.linalg.eigvalsh(u2p)[0] == pytest.approx(g["kw"] / 2 - JXX, rel=1e-12)
    assert chk["lambda_min_U2_prime"] > q["Pi"]


def test_a_max_half_is_within_0p15_percent_of_the_Pi_optimum():
    res = select_gains(SCENARIO, J_LIST, D, Omega1=1e-5)
    q = theorem2_quantities(SCENARIO, J_LIST, D, 1e-5, KP, KV)       # a = a_max/2
    grid = np.linspace(0.0, q["a_max"], 200_002)[1:-1]
    pis, _, _ = pi_of_a(grid, KP, KV, q["U"], q["V"], q["lmax"], q["chi"], q["e_vmax"], q["sum_D"])
    # the bounded minimiser is at least as good as a dense grid (Pi is smooth; the grid spacing
    # a_max/2e5 changes Pi by ~1e-10 relative near the flat minimum)
    assert res["Pi_opt"] <= pis.min() * (1 + 1e-9)
    assert abs(res["a_opt"] - grid[np.argmin(pis)]) < 1e-3 * q["a_max"]
    assert q["Pi"] <= 1.0015 * res["Pi_opt"]
    assert q["Pi"] == pytest.approx(res["Pi_at_a_max_half"], rel=1e-15)
    # the grid minimiser reported by theorem2_quantities agrees with the optimum to the grid's resolution
    assert q["Pi_at_argmin"] == pytest.approx(res["Pi_opt"], rel=1e-6)


def test_select_gains_without_Omega1_is_grid_dependent_and_certifies_a_tiny_domain():
    res = select_gains(SCENARIO, J_LIST, D, Omega1=None, n_omega=12)
    s = res["Omega1_search"]
    assert res["ok"] is True
    assert s["grid_dependent"] is True and s["at_lower_edge"] is True
    assert s["kw_min_increasing_in_Omega1"] is True
    assert res["gains"]["Omega1"] == pytest.approx(1e-8, rel=1e-12)
    assert s["grid"].max() < omega1_max(SCENARIO)
    assert "GRID-DEPENDENT" in res["notes"][0]
    dom = res["domain_of_attraction"]
    # Psi = 1 - cos(theta): Omega1 = 1e-8 -> theta = sqrt(2e-8) rad = 0.0081 deg
    assert dom["attitude_error_max_deg"] == pytest.approx(math.degrees(math.sqrt(2e-8)), rel=1e-6)
    assert "GRID-DEPENDENT" in format_certificate(res)


def test_select_gains_refuses_an_Omega1_with_U_nonpositive():
    with pytest.raises(ConfigError) as e:
        select_gains(CHAIN, J_LIST, D, Omega1=1e-4)
    assert e.value.field == "gains.Omega1"


# ---------------------------------------------------------------- 4. monotonicity in Omega1
def test_kw_min_falls_monotonically_as_Omega1_goes_to_zero():
    kw = [theorem2_quantities(SCENARIO, J_LIST, D, om, KP, KV)["kw_min"] for om in (1e-4, 1e-5, 1e-6)]
    assert kw[0] > kw[1] > kw[2]
    # spec: 2.68e10, 5.45e8, 2.43e8 (3 significant digits)
    np.testing.assert_allclose(kw, [2.68e10, 5.45e8, 2.43e8], rtol=5e-3)
    for k, order in zip(kw, (10, 8, 8), strict=True):
        assert math.floor(math.log10(k)) == order
    fine = np.geomspace(1e-8, 2.5e-4, 25)
    kws = np.array([theorem2_quantities(SCENARIO, J_LIST, D, om, KP, KV, n_grid=50)["kw_min"] for om in fine])
    assert np.all(np.diff(kws) > 0)


def test_kw_infimum_with_optimal_a():
    # spec Sec. 7: infimum as Omega1 -> 0 is 1.74e8 (D_i = 11) and 1.38e8 (D_i = g), a chosen optimally
    kw11 = select_gains(SCENARIO, J_LIST, 11.0, Omega1=1e-14)["quantities"]["kw_min"]
    kwg = select_gains(SCENARIO, J_LIST, 9.81, Omega1=1e-14)["quantities"]["kw_min"]
    # the spec prints 3 significant digits
    assert kw11 == pytest.approx(1.74e8, rel=5e-3)
    assert kwg == pytest.approx(1.38e8, rel=5e-3)


# ---------------------------------------------------------------- 5. bad input
@pytest.mark.parametrize(
    "call, field",
    [
        (lambda: theorem2_quantities(SCENARIO, J_LIST, D, 1e-5, 0.0, KV), "gains.kp"),
        (lambda: theorem2_quantities(SCENARIO, J_LIST, D, 1e-5, -2.0, KV), "gains.kp"),
        (lambda: select_gains(SCENARIO, J_LIST, D, 1e-5, kp=0.0), "gains.kp"),
        (lambda: theorem2_quantities(SCENARIO, J_LIST, D, 1e-5, KP, 0.0), "gains.kv"),
        (lambda: check_theorem1(0.0, 0.7, J_LIST), "gains.kR"),
        (lambda: check_theorem1(-1.0, 0.7, J_LIST), "gains.kR"),
        (lambda: check_theorem2(SCENARIO, J_LIST, D, 1e-5, KP, KV, 0.0, 0.7), "gains.kR"),
        (lambda: check_theorem1(1.0, 0.0, J_LIST), "gains.kw"),
        (lambda: check_theorem1(1.0, 0.7, np.diag([JXX, -JXX, JZZ])), "vehicle.inertia"),
        (lambda: check_theorem1(1.0, 0.7, np.diag([JXX, 0.0, JZZ])), "vehicle.inertia"),
        (lambda: theorem2_quantities(SCENARIO, [J, J, np.diag([JXX, JXX, -JZZ])], D, 1e-5, KP, KV),
         "vehicle.inertia"),
        (lambda: check_theorem1(1.0, 0.7, J + np.triu(np.full((3, 3), 1e-3), 1)), "vehicle.inertia"),
        (lambda: theorem2_quantities(SCENARIO, [J, J], D, 1e-5, KP, KV), "vehicle.inertia"),
        (lambda: theorem2_quantities(SCENARIO, J_LIST, D, 1.0, KP, KV), "gains.Omega1"),
        (lambda: theorem2_quantities(SCENARIO, J_LIST, D, 1.5, KP, KV), "gains.Omega1"),
        (lambda: check_theorem2(SCENARIO, J_LIST, D, 0.0, KP, KV, 1.0, 0.7), "gains.Omega1"),
        (lambda: select_gains(SCENARIO, J_LIST, D, 1.0), "gains.Omega1"),
        (lambda: theorem2_quantities(SCENARIO, J_LIST, 0.0, 1e-5, KP, KV), "gains.D"),
        (lambda: select_gains(SCENARIO, J_LIST, D, 1e-5, margin=1.0), "gains.margin"),
        (lambda: theorem2_quantities(SCENARIO, J_LIST, D, 1e-5, KP, KV, v_sign=0), "gains.v_sign"),
    ],
)
def test_bad_input_raises_config_error_naming_the_field(call, field):
    with pytest.raises(ConfigError) as e:
        call()
    assert e.value.field == field


def test_unreachable_follower_and_asymmetric_L1_are_refused():
    lost = Topology.from_edges(3, [(1, 2)], [(1,)])                  # follower 3 is isolated
    for call in (lambda t: theorem2_quantities(t, J_LIST, D, 1e-5, KP, KV),
                 lambda t: check_theorem2(t, J_LIST, D, 1e-5, KP, KV, 1.0, 0.7),
                 lambda t: select_gains(t, J_LIST, D, 1e-5)):
        with pytest.raises(ConfigError) as e:
            call(lost)
        assert e.value.field.startswith("topology")
        assert "[3]" in e.value.message
    # the same graph given as its (singular) L1 matrix
    with pytest.raises(ConfigError) as e:
        theorem2_quantities(lost.H(), J_LIST, D, 1e-5, KP, KV)
    assert e.value.field.startswith("topology")
    directed = Topology.from_edges(3, [(2, 1), (3, 2)], [(1,)], directed=True)
    with pytest.raises(ConfigError) as e:
        theorem2_quantities(directed, J_LIST, D, 1e-5, KP, KV)
    assert e.value.field == "topology.directed"
    with pytest.raises(ConfigError) as e:
        theorem2_quantities(directed.H(), J_LIST, D, 1e-5, KP, KV)
    assert e.value.field == "topology.directed"


# ---------------------------------------------------------------- 6. matrices
def random_spd(rng: np.random.Generator) -> np.ndarray:
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return q @ np.diag(rng.uniform(1e-3, 1e-1, 3)) @ q.T


@pytest.mark.parametrize("omega1", [1e-4, 1e-5, 1e-7])
def test_U1_definiteness_matches_eigvalsh(omega1):
    q0 = theorem2_quantities(SCENARIO, J_LIST, D, omega1, KP, KV)
    for frac in (-0.1, 1e-3, 0.25, 0.5, 0.9, 0.999, 1.0, 1.2, 3.0):
        a = frac * q0["a_max"]
        q = theorem2_quantities(SCENARIO, J_LIST, D, omega1, KP, KV, a=a)
        u1 = q["U1"]
        lam = np.linalg.eigvalsh(u1)[0]
        # same 2x2 symmetric eigenproblem; eigvalsh rounding only
        assert q["lambda_min_U1"] == pytest.approx(lam, rel=1e-12, abs=1e-15)
        assert (q["lambda_min_U1"] > 0) == bool(lam > 0)
        np.testing.assert_array_equal(u1, u1.T)
        written = np.array([[a * KP * q["U"], -a * KV * q["V"] / 2], [-a * KV * q["V"] / 2, KV * q["U"] - a]])
        np.testing.assert_allclose(u1, written, rtol=1e-14, atol=0)
        np.testing.assert_array_equal(u1, U1_matrix(a, KP, KV, q["U"], q["V"]))
        # inside (0, a_max) U1 > 0 (that is what a_max (31) is for); (30) holds iff 0 < frac < 1
        if 0 < frac < 1:
            assert lam > 0
        r = check_theorem2(SCENARIO, J_LIST, D, omega1, KP, KV, 1.0, 0.7, a=a)
        assert ("(30) 0<a<a_max" in {c["condition"] for c in r["passed"]}) == (0 < frac < 1)
        if q["lambda_min_U1"] <= 0:
            assert q["Pi"] == math.inf


def test_U2_and_U2_prime_match_the_written_formulas():
    rng = np.random.default_rng(20240602)
    for _ in range(50):
        kR, kw = rng.uniform(1e-3, 1e3), rng.uniform(1e-3, 1e3)
        js = [random_spd(rng) for _ in range(3)]
        ev = np.array([np.linalg.eigvalsh(j) for j in js])
        lmn, lmx = ev[:, 0].min(), ev[:, -1].max()
        b_up, terms = b_window(kR, kw, js)
        b = rng.uniform(0, 1) * b_up
        u2 = U2_matrix(kR, kw, js, b)
        u2p = U2_prime_matrix(kR, kw, js)
        np.testing.assert_array_equal(u2, u2.T)
        np.testing.assert_array_equal(u2p, u2p.T)
        # (26) and (53) written out; lmin/lmax from eigvalsh in both: roundings only
        w26 = np.array([[b * kR / lmx, -b * kw / (2 * lmn)], [-b * kw / (2 * lmn), kw - b]])
        w53 = np.array([[lmn * kR / lmx - kw / 2, 0.0], [0.0, kw / 2 - lmn]])
        np.testing.assert_allclose(u2, w26, rtol=1e-10)
        np.testing.assert_allclose(u2p, w53, rtol=1e-10, atol=1e-12 * (kw + lmn * kR / lmx))
        # (27) written out
        w27 = min(kw, 4 * kR * kw * lmn**2 / (kw**2 * lmx + 4 * kR * lmn**2), math.sqrt(kR * lmn))
        assert b_up == pytest.approx(w27, rel=1e-10)
        # every b in the window makes U2 positive definite; at the 2nd term det(U2) = 0
        assert np.linalg.eigvalsh(u2)[0] > 0 or b == 0
        b2 = terms["4 kR kw lmin^2/(kw^2 lmax + 4 kR lmin^2)"]
        m = U2_matrix(kR, kw, js, b2)
        # det = product of O(|m|) entries cancelling to 0: relative to the product of the diagonal
        assert abs(np.linalg.det(m)) <= 1e-9 * abs(m[0, 0] * m[1, 1])
        r = check_theorem1(kR, kw, js)
        assert r["ok"] is True                      # Theorem 1 holds for any kR, kw > 0
        np.testing.assert_allclose(r["U2"], U2_matrix(kR, kw, js, b_up / 2), rtol=1e-15)


def test_initial_condition_checks_21_and_domain():
    psi0 = np.array([0.1, 0.3, 0.2])
    # (21): ||e_w||^2 < (2/lmin(J_i)) kR (2 - Psi_i(0)); put follower 2 at 0.99 and 1.01 of the bound
    bound2 = 2.0 / JXX * 1.0 * (2 - 0.3)
    for f, ok in ((0.99, True), (1.01, False)):
        ew0 = np.zeros((3, 3))
        ew0[1, 0] = math.sqrt(f * bound2)
        r = check_theorem1(1.0, 0.7, J_LIST, Psi0=psi0, ew0=ew0)
        assert r["ok"] is ok
        c = next(c for c in r["conditions"] if c["condition"] == "(21) ew0")
        assert c["required"] == pytest.approx(bound2, rel=1e-12)
        assert c["margin"] == pytest.approx(abs(1 - f) * bound2, rel=1e-9)
        assert lemma2_condition(1.0, J, 0.3, ew0[1])["ok"] is ok
    # Theorem 2 domain: (2/lmin(J_i)) kR (1 - Psi_i(0)), with Psi_i(0) = Omega1 when not given
    res = select_gains(SCENARIO, J_LIST, D, Omega1=1e-5)
    g = res["gains"]
    bound = 2.0 / JXX * g["kR"] * (1 - 1e-5)
    for f, ok in ((0.99, True), (1.01, False)):
        ew0 = np.zeros((3, 3))
        ew0[2, 2] = math.sqrt(f * bound)
        r = check_theorem2(SCENARIO, J_LIST, D, g["Omega1"], g["kp"], g["kv"], g["kR"], g["kw"], a=g["a"],
                           ew0=ew0)
        assert r["ok"] is ok
        c = next(c for c in r["conditions"] if c["condition"] == "(domain) ew0")
        assert c["required"] == pytest.approx(bound, rel=1e-12)
    # the inertia_bound="max" option is more conservative: 35^2 = 1225 lies between 4/lmax = 806 and 4/lmin = 1515
    assert (lemma2_condition(1.0, J, 0.0, [0, 0, 35.0], inertia_bound="min")["ok"]
            and not lemma2_condition(1.0, J, 0.0, [0, 0, 35.0], inertia_bound="max")["ok"])
