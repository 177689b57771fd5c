"""Differential-flatness map of paper 002 (spec 002 Sec. 5, checks 9-11 of Sec. 9.2)."""

import numpy as np
import pytest

from quadswarm import rotations as rot
from quadswarm.control.flatness import F_C, F_M, F_OMEGA, F_R, N_FLAT, YAW_EXACT, SwarmFlatness, flat_agent
from quadswarm.vehicles.rigid_body import S_OMEGA, S_ROT, RigidBodyParams, derivative, orthonormalize_inplace

J = np.diag([2.64e-3, 2.64e-3, 4.96e-3])
G = 9.81


class Trajectory:
    """Smooth test trajectory: sums of sinusoids with analytic derivatives (C-infinity)."""

    def __init__(self, seed: int, accel: float):
        rng = np.random.default_rng(seed)
        self.a = rng.uniform(-1, 1, (3, 3)) * accel     # amplitude of the acceleration, m/s^2
        self.w = rng.uniform(0.5, 2.0, (3, 3))          # rad/s
        self.ph = rng.uniform(0, 2 * np.pi, (3, 3))
        self.ya, self.yw, self.yp = rng.uniform(-1.5, 1.5), rng.uniform(0.3, 1.5), rng.uniform(0, 6)

    def derivs(self, t: float) -> np.ndarray:
        """p and derivatives 0..4 at t, (5, 3)."""
        out = np.zeros((5, 3))
        for d in range(5):
            # position = -a/w^2 sin(w t + ph) so that the acceleration amplitude is a
            amp = -self.a / self.w**2 * self.w**d
            out[d] = (amp * np.sin(self.w * t + self.ph + d * np.pi / 2)).sum(axis=1)
        return out

    def psi(self, t: float) -> np.ndarray:
        return np.array([self.ya * np.sin(self.yw * t + self.yp) * self.yw**d * 1.0 for d in (0,)]
                        + [self.ya * self.yw * np.cos(self.yw * t + self.yp),
                           -self.ya * self.yw**2 * np.sin(self.yw * t + self.yp)])


def flat(traj, t, mode=YAW_EXACT):
    d = traj.derivs(t)
    y = traj.psi(t)
    out = np.empty(N_FLAT)
    assert flat_agent(d[2].copy(), d[3].copy(), d[4].copy(), y[0], y[1], y[2], G, J.ravel(), mode, out)
    return out


def max_tilt(traj):
    ts = np.linspace(0, 10, 400)
    return max(np.degrees(np.arccos(flat(traj, t)[F_R + 8])) for t in ts)


def stencil(f, t, h):
    """Five-point central difference of f at t."""
    return (-f(t + 2 * h) + 8 * f(t + h) - 8 * f(t - h) + f(t - 2 * h)) / (12 * h)


@pytest.mark.parametrize("seed,accel,tol_w,tol_dw", [
    (0, 3.0, 1e-7, 1e-6), (1, 6.0, 1e-7, 1e-6),     # moderate tilt (spec: <= 5e-11 / 1.4e-9 observed)
    (2, 25.0, 1e-7, 1e-5), (3, 40.0, 1e-7, 1e-5),   # high tilt (spec: 2.4e-8 / 4.8e-6 at 83 deg)
])
def test_rates_match_finite_differences_of_the_map(seed, accel, tol_w, tol_dw):
    """Check 10: vee(R^T R_dot) = omega and d/dt omega = omega_dot (5-point stencil, h = 1e-4)."""
    traj = Trajectory(seed, accel)
    h = 1e-4
    for t in np.linspace(0.3, 9.7, 15):
        out = flat(traj, t)
        r = out[F_R:F_R + 9].reshape(3, 3)
        rdot = stencil(lambda s: flat(traj, s)[F_R:F_R + 9].reshape(3, 3), t, h)
        np.testing.assert_allclose(rot.vee(r.T @ rdot), out[F_OMEGA:F_OMEGA + 3], atol=tol_w)
        wdot = stencil(lambda s: flat(traj, s)[F_OMEGA:F_OMEGA + 3], t, h)
        np.testing.assert_allclose(wdot, out[F_OMEGA + 3:F_OMEGA + 6], atol=tol_dw)
    if accel >= 25.0:
        assert max_tilt(traj) > 60.0  # the high-tilt cases really are steep


def test_mellinger_yaw_rate_is_an_approximation():
    traj = Trajectory(1, 6.0)
    t, h = 2.0, 1e-4
    from quadswarm.control.flatness import YAW_MELLINGER
    out = flat(traj, t, YAW_MELLINGER)
    rdot = stencil(lambda s: flat(traj, s, YAW_MELLINGER)[F_R:F_R + 9].reshape(3, 3), t, h)
    r = out[F_R:F_R + 9].reshape(3, 3)
    err = np.abs(rot.vee(r.T @ rdot)[2] - out[F_OMEGA + 2])
    assert err > 1e-3  # the approximate r differs from the true body yaw rate


def test_attitude_is_orthonormal_and_thrust_balances_acceleration():
    """Check 9: R in SO(3), R e3 = z_B, c z_B - g e3 = p0'' + h''."""
    traj = Trajectory(4, 8.0)
    for t in np.linspace(0, 10, 50):
        out = flat(traj, t)
        r = out[F_R:F_R + 9].reshape(3, 3)
        np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-12)
        assert np.linalg.det(r) == pytest.approx(1.0, abs=1e-12)
        np.testing.assert_allclose(out[F_C] * r[:, 2] - [0, 0, G], traj.derivs(t)[2], atol=1e-12)
        # Z-X-Y convention: the yaw of R is the flat yaw
        assert rot.wrap_angle(rot.matrix_to_euler_zxy(r)[2] - traj.psi(t)[0]) == pytest.approx(0, abs=1e-9)


def test_open_loop_replay_of_flat_inputs_tracks_the_trajectory():
    """Check 11: feed (c, M) from the map into eq. (3) without motors: error < 1e-4 after 2 s."""
    traj = Trajectory(5, 4.0)
    p = RigidBodyParams(motors=False)
    bp, rp = p.row(), p.rotor.row()
    dt, n = 1e-4, 20000

    def inputs(t):
        o = flat(traj, t)
        return 0.98 * o[F_C], o[F_M], o[F_M + 1], o[F_M + 2]

    o0 = flat(traj, 0.0)
    d0 = traj.derivs(0.0)
    x = np.zeros(22)
    x[0:3], x[3:6] = d0[0], d0[1]
    x[S_ROT:S_ROT + 9] = o0[F_R:F_R + 9]
    x[S_OMEGA:S_OMEGA + 3] = o0[F_OMEGA:F_OMEGA + 3]
    k = [np.empty(22) for _ in range(4)]
    for s in range(n):
        t = s * dt
        u1, u2, u3 = inputs(t), inputs(t + dt / 2), inputs(t + dt)
        derivative(x, *u1, 0, 0, 0, 0, bp, rp, k[0])
        derivative(x + dt / 2 * k[0], *u2, 0, 0, 0, 0, bp, rp, k[1])
        derivative(x + dt / 2 * k[1], *u2, 0, 0, 0, 0, bp, rp, k[2])
        derivative(x + dt * k[2], *u3, 0, 0, 0, 0, bp, rp, k[3])
        x = x + dt / 6 * (k[0] + 2 * k[1] + 2 * k[2] + k[3])
        orthonormalize_inplace(x)
    oT = flat(traj, n * dt)
    assert np.linalg.norm(x[0:3] - traj.derivs(n * dt)[0]) < 1e-4
    r_err = rot.so3_log(oT[F_R:F_R + 9].reshape(3, 3).T @ x[S_ROT:S_ROT + 9].reshape(3, 3))
    assert np.linalg.norm(r_err) < 1e-4


def test_swarm_reverse_and_forward_round_trip():
    """eq. (8): p_i = p0 + h_i; forward() recovers (p0, h, psi) from the states reverse() gives."""
    traj, form = Trajectory(6, 3.0), Trajectory(7, 0.5)
    fl = SwarmFlatness(inertia=J, g=G)
    t = 1.3
    p0 = np.broadcast_to(traj.derivs(t), (4, 5, 3))
    h = np.stack([np.zeros((5, 3))] + [form.derivs(t) * (k + 1) for k in range(3)])
    psi = np.stack([traj.psi(t)] * 4)
    st = fl.reverse(p0, h, psi)
    assert st["ok"].all()
    np.testing.assert_allclose(st["p"], p0[:, 0] + h[:, 0], atol=1e-15)
    back = fl.forward(st["p"], st["v"], st["R"], st["omega"], st["c"], leader_index=0)
    np.testing.assert_allclose(back["h"][:, 0], h[:, 0], atol=1e-12)
    np.testing.assert_allclose(back["h"][:, 1], h[:, 1], atol=1e-12)
    np.testing.assert_allclose(back["h"][:, 2], h[:, 2], atol=1e-10)
    np.testing.assert_allclose(back["psi"][:, 0], psi[:, 0], atol=1e-10)
    np.testing.assert_allclose(back["psi"][:, 1], psi[:, 1], atol=1e-9)


def test_free_fall_violates_assumption_4():
    out = np.empty(N_FLAT)
    ok = flat_agent(np.array([0.0, 0.0, -G]), np.zeros(3), np.zeros(3), 0.0, 0.0, 0.0, G, J.ravel(), 0, out)
    assert not ok and np.isnan(out).all()
