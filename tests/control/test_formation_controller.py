"""Distributed controller (17)-(18) and the SE(3) attitude law (spec 002 Sec. 6, check 13)."""

import numpy as np
import pytest

from quadswarm import rotations as rot
from quadswarm.control.flatness import F_C, F_M, F_OMEGA, F_R, N_FLAT, flat_agent
from quadswarm.control.formation import (
    C_A,
    C_EP,
    C_ER,
    C_EV,
    C_EW,
    C_M,
    C_PSI,
    C_THRUST,
    N_CTRL,
    formation_control_agent,
)
from quadswarm.control.geometric import attitude_errors, desired_attitude
from quadswarm.graph import Topology
from quadswarm.scenarios import build_run_set
from quadswarm.scenarios.loader import load_scenario, with_overrides
from quadswarm.vehicles.rigid_body import S_OMEGA, S_POS, S_ROT, S_VEL

G = 9.81


def _plans(t):
    """Leader plan and a formation transition, evaluated at t (derivatives 0..4)."""
    s = load_scenario("paper-002-open")
    s = with_overrides(s, {"formation.transition": {"start": 5.0, "end": 12.0,
                                                     "to": [[-0.5, 0, 0.2], [0.25, 0.433, 0], [0.25, -0.433, -0.1]]},
                           "formation.yaw": 0.4})
    rs = build_run_set(s).groups[0]
    lead = rs.leader(t, order=4)
    from quadswarm.planning.polynomial import PiecewisePolynomial
    href = np.stack([PiecewisePolynomial(rs.h_breaks, rs.h_coeffs[i])(t, order=4) for i in range(4)])
    return rs, lead, href


def _gains(rs):
    """``kp, kv, kR, kw`` of the first run."""
    r = rs.runs[0].scenario
    return np.array([r.position_law.kp, r.position_law.kv, r.attitude_law.kR, r.attitude_law.kw])


def _reference_state(rs, lead, href):
    """The exact reference state of spec 002 Sec. 6 for every agent, and its flat outputs."""
    jm = rs.params["vehicle"][0, 2:11]
    x = np.zeros((4, 22))
    flats = []
    for i in range(4):
        out = np.empty(N_FLAT)
        assert flat_agent(lead[2] + href[i, 2], lead[3] + href[i, 3], lead[4] + href[i, 4], rs.yaw[0, i, 0],
                          rs.yaw[0, i, 1], rs.yaw[0, i, 2], G, jm, 0, out)
        x[i, S_POS:S_POS + 3] = lead[0] + href[i, 0]
        x[i, S_VEL:S_VEL + 3] = lead[1] + href[i, 1]
        x[i, S_ROT:S_ROT + 9] = out[F_R:F_R + 9]
        x[i, S_OMEGA:S_OMEGA + 3] = out[F_OMEGA:F_OMEGA + 3]
        flats.append(out)
    return x, flats, jm


@pytest.mark.parametrize("t", [3.0, 8.5, 15.0])
def test_at_the_reference_state_errors_vanish_and_torque_is_the_flat_torque(t):
    rs, lead, href = _plans(t)
    x, flats, jm = _reference_state(rs, lead, href)
    indptr, indices, weights = rs.topology.csr()
    work = np.empty(N_FLAT + 40)
    for i in range(4):
        out = np.empty(N_CTRL)
        formation_control_agent(i, x, S_POS, S_VEL, S_ROT, S_OMEGA, href, lead, rs.yaw[0, i], indptr, indices,
                                weights, _gains(rs), G, jm, 0, work, out)
        # 1e-10: the reference state is built from the same map; differences are rounding only
        for k in (C_EP, C_EV, C_ER, C_EW):
            np.testing.assert_allclose(out[k:k + 3], 0.0, atol=1e-10)
        assert out[C_PSI] == pytest.approx(0.0, abs=1e-12)
        np.testing.assert_allclose(out[C_A:C_A + 3], lead[2] + href[i, 2] + [0, 0, G], atol=1e-12)
        assert out[C_THRUST] == pytest.approx(flats[i][F_C], rel=1e-12)
        np.testing.assert_allclose(out[C_M:C_M + 3], flats[i][F_M:F_M + 3], atol=1e-10)


def test_errors_are_local_a_follower_ignores_non_neighbours():
    rs, lead, href = _plans(4.0)
    x, _, jm = _reference_state(rs, lead, href)
    indptr, indices, weights = rs.topology.csr()  # chain 1-2-3, all hear the leader
    work = np.empty(N_FLAT + 40)
    out = np.empty(N_CTRL)
    x2 = x.copy()
    x2[3, S_POS] += 1.0  # move follower 3, not a neighbour of follower 1
    formation_control_agent(1, x2, S_POS, S_VEL, S_ROT, S_OMEGA, href, lead, rs.yaw[0, 1], indptr, indices,
                            weights, _gains(rs), G, jm, 0, work, out)
    np.testing.assert_allclose(out[C_EP:C_EP + 3], 0.0, atol=1e-10)
    formation_control_agent(2, x2, S_POS, S_VEL, S_ROT, S_OMEGA, href, lead, rs.yaw[0, 2], indptr, indices,
                            weights, _gains(rs), G, jm, 0, work, out)
    np.testing.assert_allclose(out[C_EP:C_EP + 3], [-1.0, 0, 0], atol=1e-10)  # e_p2 = a_23 (p2 - p3 ...)


def test_attitude_errors_match_the_numpy_reference_formulas():
    rng = np.random.default_rng(0)
    out = np.empty(13)
    for _ in range(50):
        r, rd = rot.so3_exp(rng.normal(size=3)), rot.so3_exp(rng.normal(size=3))
        w, wd, wdd = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
        attitude_errors(r.ravel(), rd.ravel(), w, wd, wdd, out)
        np.testing.assert_allclose(out[0:3], rot.attitude_error(r, rd), atol=1e-14)   # RotorPy's att_err
        np.testing.assert_allclose(out[3:6], w - r.T @ rd @ wd, atol=1e-14)
        assert out[6] == pytest.approx(rot.psi_distance(r, rd), abs=1e-14)
        assert 0.0 <= out[6] <= 2.0


def test_desired_attitude_points_zB_along_A_with_the_requested_yaw():
    rng = np.random.default_rng(1)
    out = np.empty(9)
    for _ in range(50):
        a = rng.normal(size=3) + [0, 0, 9.81]
        psi = rng.uniform(-np.pi, np.pi)
        flag = desired_attitude(*a, np.cos(psi), np.sin(psi), 0.0, 0.0, 9.81, 9.81, out)
        r = out.reshape(3, 3)
        assert flag == 0
        np.testing.assert_allclose(r[:, 2], a / np.linalg.norm(a), atol=1e-14)
        np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-14)
        # x_C construction: y_B is orthogonal to x_C = (cos psi, sin psi, 0)
        assert abs(r[:, 1] @ [np.cos(psi), np.sin(psi), 0]) < 1e-14


def test_assumption_4_guards():
    out = np.empty(9)
    assert desired_attitude(0.0, 0.0, 0.01, 1.0, 0.0, 0.0, 0.0, 9.81, 9.81, out) == 1  # |A| ~ 0: reference direction
    np.testing.assert_allclose(out.reshape(3, 3)[:, 2], [0, 0, 1], atol=1e-15)
    assert desired_attitude(9.81, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 9.81, 9.81, out) == 2  # z_B || x_C: y_C construction
    r = out.reshape(3, 3)
    np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-14)
    np.testing.assert_allclose(r[:, 2], [1, 0, 0], atol=1e-15)


def test_topology_with_unreachable_follower_is_refused():
    from quadswarm.errors import ConfigError
    s = load_scenario("paper-002-open")
    with pytest.raises(ConfigError) as e:
        with_overrides(s, {"topology.edges": [[1, 2]], "topology.leader_links": [[1, 1.0]]})
    assert e.value.field == "topology.edges"
    assert Topology.from_edges(3, [(1, 2), (2, 3)], [(1,)]).unreachable_followers() == []
