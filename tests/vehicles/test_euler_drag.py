"""Vehicle model (3)-(4): equilibrium, drag decay, torque response."""

import math

import numpy as np
import pytest

from quadswarm.vehicles.euler_drag import EulerDragParams, derivative, hover_thrust

VP = EulerDragParams().row()


def rhs(x, u, tau):
    out = np.empty(12)
    derivative(x, u, *map(float, tau), VP, out)
    return out


def test_hover_is_an_equilibrium():
    x = np.zeros(12)
    x[:3] = (1.0, -2.0, 3.0)
    x[8] = 0.7  # any yaw
    d = rhs(x, hover_thrust(VP), (0.0, 0.0, 0.0))
    np.testing.assert_allclose(d, 0.0, atol=1e-14)


def test_hover_thrust_is_m_g():
    assert hover_thrust(VP) == pytest.approx(2.0 * 9.8, rel=1e-15)


def test_linear_drag_on_each_axis():
    # at hover thrust and level attitude the only force besides thrust-gravity is -K v
    x = np.zeros(12)
    x[3:6] = (1.0, -2.0, 0.5)
    d = rhs(x, hover_thrust(VP), (0, 0, 0))
    np.testing.assert_allclose(d[3:6], -0.01 / 2.0 * x[3:6], rtol=1e-14)


def test_thrust_direction_is_third_column_of_eq1():
    from quadswarm.rotations import euler_zyx_to_matrix
    rng = np.random.default_rng(1)
    for _ in range(20):
        eta = rng.uniform(-1.2, 1.2, 3)
        x = np.zeros(12)
        x[6:9] = eta
        u = 25.0
        d = rhs(x, u, (0, 0, 0))
        expect = u / 2.0 * euler_zyx_to_matrix(eta)[:, 2] - np.array([0, 0, 9.8])
        np.testing.assert_allclose(d[3:6], expect, atol=1e-13)


def test_torque_gives_angular_acceleration_l_over_I():
    x = np.zeros(12)
    d = rhs(x, hover_thrust(VP), (1.0, 2.0, 3.0))
    np.testing.assert_allclose(d[9:12], [0.2 / 1.25 * 1.0, 0.2 / 1.25 * 2.0, 1.0 / 2.5 * 3.0], rtol=1e-14)


def test_gyroscopic_coupling_signs():
    x = np.zeros(12)
    x[9:12] = (0.0, 1.0, 2.0)  # theta_dot, psi_dot -> phi_ddot = (Iy - Iz)/Ix * 2 - K5 drag on theta
    d = rhs(x, 0.0, (0, 0, 0))
    assert d[9] == pytest.approx((1.25 - 2.5) / 1.25 * 1.0 * 2.0, rel=1e-14)
    assert d[10] == pytest.approx(-0.012 * 0.2 / 1.25 * 1.0, rel=1e-14)
    assert d[11] == pytest.approx(-0.012 / 2.5 * 2.0, rel=1e-14)
    assert math.isfinite(d[5])
