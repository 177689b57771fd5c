"""Rigid body on SO(3) (eq. 3 of paper 002) and the rotor chain (spec 002 Sec. 2.3)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from quadswarm import rotations as rot
from quadswarm.vehicles.motors import (
    RotorParams,
    command_speed,
    hover_rpm,
    mixer_squared,
    rotor_wrench,
)
from quadswarm.vehicles.rigid_body import (
    S_OMEGA,
    S_ROT,
    S_ROTOR,
    RigidBodyParams,
    derivative,
    orthonormalize_inplace,
)

RP = RotorParams()
RPR = RP.row()


def test_hover_speed_is_16360_rpm_and_gives_mg():
    w = hover_rpm(0.98, 9.81, RP)
    assert round(w) == 16360  # spec 002 Sec. 2.3 derived value
    f, mx, my, mz = rotor_wrench(w, w, w, w, RPR)
    assert f == pytest.approx(0.98 * 9.81, rel=1e-12) and mx == my == 0.0 and mz == 0.0


@settings(max_examples=300)
@given(st.floats(2.0, 40.0), st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), st.floats(-0.03, 0.03))
def test_mixer_inverts_the_forward_model_when_no_rotor_saturates(f, mx, my, mz):
    q = mixer_squared(f, mx, my, mz, RPR)
    w = [command_speed(qk, RPR) for qk in q]
    if any(raw != cmd for cmd, raw in w):
        return  # a rotor saturates: the inverse is not exact there (checked below)
    back = rotor_wrench(*(cmd for cmd, _ in w), RPR)
    # relative 1e-9: squares and square roots of ~1e8 rpm^2 in double precision
    np.testing.assert_allclose(back, (f, mx, my, mz), rtol=1e-9, atol=1e-12)


def test_rotor_limits_clamp_the_command():
    assert command_speed(-5.0, RPR) == (1200.0, 0.0)
    cmd, raw = command_speed(40000.0**2, RPR)
    assert cmd == 35000.0 and raw == pytest.approx(40000.0)


def _state(r=None, w=(0.0, 0.0, 0.0), rotors=None):
    x = np.zeros(22)
    x[S_ROT:S_ROT + 9] = (np.eye(3) if r is None else r).ravel()
    x[S_OMEGA:S_OMEGA + 3] = w
    if rotors is not None:
        x[S_ROTOR:] = rotors
    return x


def test_hover_equilibrium_with_motors():
    p = RigidBodyParams()
    w = hover_rpm(p.mass, p.g, p.rotor)
    x = _state(rotors=(w, w, w, w))
    d = np.empty(22)
    derivative(x, 0.0, 0.0, 0.0, 0.0, w, w, w, w, p.row(), p.rotor.row(), d)
    np.testing.assert_allclose(d, 0.0, atol=1e-12)


def test_motor_lag_is_first_order():
    p = RigidBodyParams()
    x = _state(rotors=(10000.0,) * 4)
    d = np.empty(22)
    derivative(x, 0, 0, 0, 0, 12000.0, 12000.0, 12000.0, 12000.0, p.row(), p.rotor.row(), d)
    np.testing.assert_allclose(d[S_ROTOR:], 2000.0 / 0.033, rtol=1e-12)


def _integrate_free(x, bp, rp, dt, n):
    k = [np.empty(22) for _ in range(4)]
    for _ in range(n):
        derivative(x, 0, 0, 0, 0, 0, 0, 0, 0, bp, rp, k[0])
        derivative(x + dt / 2 * k[0], 0, 0, 0, 0, 0, 0, 0, 0, bp, rp, k[1])
        derivative(x + dt / 2 * k[1], 0, 0, 0, 0, 0, 0, 0, 0, bp, rp, k[2])
        derivative(x + dt * k[2], 0, 0, 0, 0, 0, 0, 0, 0, bp, rp, k[3])
        x = x + dt / 6 * (k[0] + 2 * k[1] + 2 * k[2] + k[3])
        orthonormalize_inplace(x)
    return x


def test_torque_free_rotation_conserves_energy_and_angular_momentum():
    """Euler's equations with an asymmetric J: kinetic energy and world angular momentum are invariants."""
    j = np.diag([2.64e-3, 3.1e-3, 4.96e-3])
    p = RigidBodyParams(inertia=tuple(map(tuple, j)), motors=False)
    bp = p.row()
    bp[1] = 0.0  # no gravity: free rigid body
    x0 = _state(r=rot.so3_exp(np.array([0.3, -0.2, 0.5])), w=(3.0, -1.0, 2.0))
    x = _integrate_free(x0.copy(), bp, p.rotor.row(), 1e-3, 2000)
    r0, r1 = x0[S_ROT:S_ROT + 9].reshape(3, 3), x[S_ROT:S_ROT + 9].reshape(3, 3)
    w0, w1 = x0[S_OMEGA:S_OMEGA + 3], x[S_OMEGA:S_OMEGA + 3]
    # RK4 at dt = 1 ms over 2 s: invariants drift ~1e-10 relative
    assert abs(w1 @ j @ w1 - w0 @ j @ w0) / (w0 @ j @ w0) < 1e-8
    np.testing.assert_allclose(r1 @ j @ w1, r0 @ j @ w0, rtol=1e-8)
    np.testing.assert_allclose(r1.T @ r1, np.eye(3), atol=1e-14)


def test_orthonormalize_equals_svd_projection():
    rng = np.random.default_rng(2)
    for _ in range(20):
        r = rot.so3_exp(rng.normal(size=3))
        x = _state(r=r + 1e-7 * rng.normal(size=(3, 3)))
        want = rot.orthonormalize(x[S_ROT:S_ROT + 9].reshape(3, 3))
        orthonormalize_inplace(x)
        np.testing.assert_allclose(x[S_ROT:S_ROT + 9].reshape(3, 3), want, atol=1e-14)


def test_thrust_acts_along_body_z_and_drag_option():
    r = rot.so3_exp(np.array([0.4, 0.1, -0.3]))
    p = RigidBodyParams(motors=False)
    x = _state(r=r)
    x[3:6] = (2.0, 0.0, 0.0)
    d = np.empty(22)
    derivative(x, 12.0, 0, 0, 0, 0, 0, 0, 0, p.row(), p.rotor.row(), d)
    np.testing.assert_allclose(d[3:6], 12.0 / 0.98 * r[:, 2] - [0, 0, 9.81], atol=1e-13)
    pd = RigidBodyParams(motors=False, drag=True)
    derivative(x, 12.0, 0, 0, 0, 0, 0, 0, 0, pd.row(), pd.rotor.row(), d)
    drag = -0.1 * math.pi * 0.2**2 * 2.0 * 2.0 / 0.98
    assert d[3] == pytest.approx(12.0 / 0.98 * r[0, 2] + drag, rel=1e-12)
