"""Rotation helpers: hat/vee, Euler conventions, SO(3) exp/log round trips."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from quadswarm import rotations as rot

vec3 = arrays(np.float64, 3, elements=st.floats(-3, 3))


@given(vec3, vec3)
def test_hat_is_cross_product_and_vee_inverts_it(a, b):
    np.testing.assert_allclose(rot.hat(a) @ b, np.cross(a, b), atol=1e-12)
    np.testing.assert_array_equal(rot.vee(rot.hat(a)), a)


def test_zyx_matches_paper000_eq1():
    phi, th, psi = 0.3, -0.4, 1.1
    c, s = np.cos, np.sin
    ref = np.array([
        [c(th) * c(psi), s(phi) * s(th) * c(psi) - c(phi) * s(psi), c(phi) * s(th) * c(psi) + s(phi) * s(psi)],
        [c(th) * s(psi), s(phi) * s(th) * s(psi) + c(phi) * c(psi), c(phi) * s(th) * s(psi) - s(phi) * c(psi)],
        [-s(th), s(phi) * c(th), c(phi) * c(th)]])
    np.testing.assert_allclose(rot.euler_zyx_to_matrix([phi, th, psi]), ref, atol=1e-15)


def test_zxy_matches_paper002_eq2():
    phi, th, psi = 0.3, -0.4, 1.1
    c, s = np.cos, np.sin
    ref = np.array([
        [c(psi) * c(th) - s(phi) * s(psi) * s(th), -c(phi) * s(psi), c(psi) * s(th) + c(th) * s(phi) * s(psi)],
        [c(th) * s(psi) + c(psi) * s(phi) * s(th), c(phi) * c(psi), s(psi) * s(th) - c(psi) * c(th) * s(phi)],
        [-c(phi) * s(th), s(phi), c(phi) * c(th)]])
    np.testing.assert_allclose(rot.euler_zxy_to_matrix([phi, th, psi]), ref, atol=1e-15)


@settings(max_examples=200)
@given(st.floats(-1.5, 1.5), st.floats(-1.5, 1.5), st.floats(-3.1, 3.1))
def test_euler_round_trips(phi, th, psi):
    eta = np.array([phi, th, psi])
    np.testing.assert_allclose(rot.matrix_to_euler_zyx(rot.euler_zyx_to_matrix(eta)), eta, atol=1e-9)
    np.testing.assert_allclose(rot.matrix_to_euler_zxy(rot.euler_zxy_to_matrix(eta)), eta, atol=1e-9)


@given(arrays(np.float64, 3, elements=st.floats(-3.0, 3.0)))
def test_exp_log_round_trip_and_orthonormal(w):
    r = rot.so3_exp(w)
    np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-12)
    assert abs(np.linalg.det(r) - 1) < 1e-12
    if np.linalg.norm(w) < np.pi - 1e-3:
        np.testing.assert_allclose(rot.so3_log(r), w, atol=1e-8)


def test_orthonormalize_projects_perturbed_matrix():
    rng = np.random.default_rng(0)
    r = rot.so3_exp(rng.normal(size=(10, 3)))
    noisy = r + 1e-6 * rng.normal(size=r.shape)
    q = rot.orthonormalize(noisy)
    np.testing.assert_allclose(np.swapaxes(q, -1, -2) @ q, np.broadcast_to(np.eye(3), q.shape), atol=1e-13)
    np.testing.assert_allclose(q, r, atol=1e-5)


def test_attitude_error_and_psi():
    rd = rot.so3_exp(np.array([0.1, -0.2, 0.3]))
    assert np.allclose(rot.attitude_error(rd, rd), 0) and abs(rot.psi_distance(rd, rd)) < 1e-15
    # rotation by angle a about an axis: Psi = 1 - cos a, |e_R| = sin a
    a = 0.7
    r = rd @ rot.so3_exp(np.array([0, 0, a]))
    assert abs(rot.psi_distance(r, rd) - (1 - np.cos(a))) < 1e-12
    assert abs(np.linalg.norm(rot.attitude_error(r, rd)) - np.sin(a)) < 1e-12


def test_the_compiled_face_agrees_with_the_numpy_face():
    """The kernels' scalar functions on 9-vectors against the vectorised numpy ones (rounding only)."""
    rng = np.random.default_rng(42)
    for _ in range(30):
        a, b = rot.so3_exp(rng.normal(size=3)), rot.so3_exp(rng.normal(size=3))
        np.testing.assert_allclose(np.array(rot.mat3_tn9(a.ravel(), b.ravel())).reshape(3, 3), a.T @ b, atol=1e-15)
        drift = a + 1e-6 * rng.normal(size=(3, 3))     # far more than an RK4 step leaves (~1e-12)
        r9 = drift.ravel().copy()
        rot.orthonormalize9(r9)
        np.testing.assert_allclose(r9.reshape(3, 3), rot.orthonormalize(drift), atol=1e-13)
    ang = rng.uniform(-50.0, 50.0, 200)
    for x in ang:
        assert rot.wrap(x) == pytest.approx(float(rot.wrap_angle(x)), abs=1e-12)
        assert rot.wrap_select(x) == pytest.approx(float(rot.wrap_angle(x)), abs=1e-12)
    assert rot.wrap(np.pi) == pytest.approx(np.pi) and rot.wrap(-np.pi) == pytest.approx(np.pi)
