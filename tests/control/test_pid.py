"""Tracking layer (9)-(14): exact inversion of the model and the safeguards."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from quadswarm.control.attitude_laws import euler_pid_t
from quadswarm.control.pid import TRACKING_PRESETS, TrackingGains, pid_thrust_vector_t, thrust_angles_t, torques
from quadswarm.control.position_laws import pid_t
from quadswarm.vehicles.euler_drag import EulerDragParams, derivative

VEH = EulerDragParams()
VP = VEH.row()


def thrust_and_attitude(ux, uy, uz, vx, vy, vz, vp, row):
    """Eqs. (10)-(12) of the lane laws with a tracking row (gains, safeguards, yaw)."""
    m = vp[0]
    b = pid_thrust_vector_t(ux, uy, uz, vx, vy, vz, vp[5] / m, vp[6] / m, vp[7] / m, vp[1], row[8], row[7] > 0.0,
                            row[12])
    return thrust_angles_t(*b, m, row[13], row[14])


acc = st.floats(-6.0, 6.0)


@settings(max_examples=300)
@given(acc, acc, st.floats(-5.0, 8.0), acc, acc, acc, st.floats(-math.pi, math.pi))
def test_thrust_and_attitude_reproduce_commanded_U_exactly(ux, uy, uz, vx, vy, vz, psi_d):
    """Eqs. (10)-(12): with eta = (phi_d, theta_d, psi_d) and thrust u, model (3) gives p_ddot = U."""
    row = TrackingGains(tilt_max_deg=None, uz_min_g=None, integrator_clamp=None, psi_d=psi_d).row(VEH.g)
    u, phi_d, theta_d = thrust_and_attitude(ux, uy, uz, vx, vy, vz, VP, row)
    x = np.zeros(12)
    x[3:6] = (vx, vy, vz)
    x[6:9] = (phi_d, theta_d, psi_d)
    d = np.empty(12)
    derivative(x, u, 0.0, 0.0, 0.0, VP, d)
    # 1e-12: a handful of roundings on quantities of order 10 m/s^2
    np.testing.assert_allclose(d[3:6], [ux, uy, uz], atol=1e-12)


@settings(max_examples=200)
@given(acc, acc, acc, st.floats(-3, 3), st.floats(-3, 3), st.floats(-3, 3))
def test_torque_inversion_gives_commanded_angular_acceleration(a, b, c, p, q, r):
    """Eq. (14) inverts (4): eta_ddot = U_eta for any rates."""
    tau = torques(a, b, c, p, q, r, VP)
    x = np.zeros(12)
    x[9:12] = (p, q, r)
    d = np.empty(12)
    derivative(x, VEH.mass * VEH.g, *tau, VP, d)
    np.testing.assert_allclose(d[9:12], [a, b, c], atol=1e-12)


def test_tilt_cone_and_thrust_floor():
    row = TrackingGains().row(VEH.g)  # 70 deg, 0.1 g floor
    u, phi, theta = thrust_and_attitude(100.0, -80.0, -50.0, 0.0, 0.0, 0.0, VP, row)
    tilt = math.acos(math.cos(phi) * math.cos(theta))
    assert tilt <= math.radians(70.0) + 1e-12
    # the floor makes U_bar_z = 0.1 g, so the vertical thrust component is m * 0.1 g
    assert u * math.cos(phi) * math.cos(theta) / VEH.mass == __import__("pytest").approx(0.1 * VEH.g, rel=1e-12)


PH, VH, IP, IA = 12, 15, 18, 21  # column offsets of the closed-loop state row


def _track(state, vhat_dot, row):
    """The pid and euler-pid lane laws (position_laws.pid_t, attitude_laws.euler_pid_t) on a closed-loop state row:
    ``cmd = [U (3), u, eta_d (3), tau (3)]`` and the integrator rates at ``IP``, ``IA``."""
    m = VP[0]
    prow = np.array([row[0], row[1], row[2], row[3], row[7], row[8], row[9], row[12], VP[5] / m, VP[6] / m, VP[7] / m])
    arow = np.array([row[4], row[5], row[6], row[11]])
    o = pid_t(state, state[IP:IP + 3], state[PH:PH + 3], state[VH:VH + 3], np.asarray(vhat_dot, float), prow, VP)
    a = euler_pid_t(state, state[IA:IA + 3], np.array(o[3:6]), np.array([row[10], 0.0, 0.0]),
                    np.array([row[13], row[14]]), VP, arow)
    cmd = np.array([*o[0:3], a[0], *a[4:7], *a[1:4]])
    dx = np.zeros(24)
    dx[IP:IP + 3] = o[6:9]
    dx[IA:IA + 3] = a[7:10]
    return cmd, dx


def test_integrator_clamp_stops_outward_integration():
    row = TrackingGains(ki=1.0).row(VEH.g)
    x = np.zeros(24)
    x[IP:IP + 3] = (0.5, -0.5, 0.2)
    x[PH:PH + 3] = (1.0, -1.0, 1.0)
    _, dx = _track(x, np.zeros(3), row)
    # x, y at the clamp and error pushing outward: frozen; z below clamp: integrates the error
    np.testing.assert_array_equal(dx[IP:IP + 3], [0.0, 0.0, 1.0])
    x[PH:PH + 3] = (-1.0, 1.0, 1.0)
    _, dx = _track(x, np.zeros(3), row)
    np.testing.assert_array_equal(dx[IP:IP + 3], [-1.0, 1.0, 1.0])


def test_hover_at_reference_commands_hover():
    row = TRACKING_PRESETS["repro"].row(VEH.g)
    x = np.zeros(24)
    x[:3] = (1.0, 2.0, 3.0)
    x[PH:PH + 3] = x[:3]
    cmd, dx = _track(x, np.zeros(3), row)
    np.testing.assert_allclose(cmd[:3], 0.0, atol=1e-15)
    assert cmd[3] == __import__("pytest").approx(VEH.mass * VEH.g, rel=1e-15)
    np.testing.assert_allclose(cmd[4:10], 0.0, atol=1e-12)
    np.testing.assert_allclose(dx[IP:], 0.0, atol=0)


def test_feedforward_adds_virtual_acceleration():
    x = np.zeros(24)
    on = _track(x, (0.3, -0.2, 0.1), TrackingGains(feedforward=True).row(VEH.g))[0]
    off = _track(x, (0.3, -0.2, 0.1), TrackingGains(feedforward=False).row(VEH.g))[0]
    np.testing.assert_allclose(on[:3] - off[:3], [0.3, -0.2, 0.1], atol=1e-15)


def test_presets_are_the_spec_values():
    r, lit, ff = (TRACKING_PRESETS[k] for k in ("repro", "paper-literal", "paper-literal-ff"))
    assert (r.kp, r.ki, r.kd, r.feedforward) == (49.0, 0.0, 14.0, True)
    # the paper's law (22)-(23) has no acceleration feed-forward; paper-literal-ff adds it
    assert (lit.kp, lit.ki, lit.kd, lit.feedforward) == (6.0, 5.0, 8.0, False)
    assert (ff.kp, ff.ki, ff.kd, ff.feedforward) == (6.0, 5.0, 8.0, True)
    assert (r.kp_att, r.ki_att, r.kd_att) == (500.0, 300.0, 30.0)


def test_tilt_cone_holds_without_the_thrust_floor():
    """With the floor off and a downward demand (U_bar_z < 0) the commanded tilt stays in the cone."""
    row = TrackingGains(uz_min_g=None).row(VEH.g)
    u, phi, theta = thrust_and_attitude(3.0, -2.0, -20.0, 0.0, 0.0, 0.0, VP, row)
    tilt = math.acos(math.cos(phi) * math.cos(theta))
    assert tilt <= math.radians(70.0) + 1e-9 and u >= 0.0


_WRAP_HUGE = """
import math, sys
from quadswarm.rotations import wrap
for a in (1e300, -1e300, 2.0 ** 60, 1e20, -7e16):
    w = wrap(a)
    assert -math.pi < w <= math.pi, (a, w)
assert math.isnan(wrap(math.inf)) and math.isnan(wrap(math.nan))
print("done")
"""


def test_wrap_terminates_for_huge_angles():
    """wrap(1e300) looped forever (a - 2 pi == a): a run with an inertia of 1e300 kg m^2 hung the kernel.

    In a subprocess with a timeout: the compiled loop cannot be interrupted in-process.
    """
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-c", _WRAP_HUGE], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == "done", r.stderr[-2000:]


@settings(max_examples=300, deadline=None)
@given(st.floats(-3 * math.pi, 3 * math.pi))
def test_wrap_is_unchanged_near_the_range(a):
    """For |a| <= 3 pi wrap is the plain loop it always was (bit for bit): no result of a normal run moves."""
    from quadswarm.rotations import wrap

    ref = a
    while ref > math.pi:
        ref -= 2.0 * math.pi
    while ref <= -math.pi:
        ref += 2.0 * math.pi
    assert wrap(a) == ref


@settings(max_examples=300, deadline=None)
@given(st.floats(-1e4, 1e4))
def test_wrap_select_is_the_wrapped_angle(a):
    """The lane laws' branch-free yaw-error wrap: in (-pi, pi] and congruent to ``a`` mod 2 pi (to the rounding of
    ``a`` itself: |a| <= 1e4 rad, 4e-12 rad)."""
    from quadswarm.rotations import wrap_select
    w = wrap_select(a)
    assert -math.pi < w <= math.pi
    k = round((a - w) / (2.0 * math.pi))
    assert abs(a - w - 2.0 * math.pi * k) <= 4e-12
