"""PID tracking layer of paper 000: eqs. (9)-(14) (spec 000 Sec. 7).

Per follower: position PID (9) on the virtual state -> virtual input ``U``;
thrust (11) and desired roll/pitch (12) by inverting the translational model (10);
attitude PID (13) with derivative on measurement; torques (14) by inverting (4).

Safeguards (RECONSTRUCTED, spec 000 Sec. 7, options): floor ``U_bar_z >= uz_min``,
tilt cone ``|phi_d|, |theta_d| <= tilt_max`` applied by scaling ``(U_bar_x, U_bar_y)``,
conditional-integration clamp ``|int e| <= clamp``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import _vmath as vm
from .._jit import njit, njit_inline
from ..vehicles.euler_drag import (
    V_ARM,
    V_CYAW,
    V_G,
    V_IX,
    V_IY,
    V_IZ,
    V_K1,
    V_K2,
    V_K3,
    V_K4,
    V_K5,
    V_K6,
    V_MASS,
)

# columns of a tracking parameter row
T_KP = 0         # position PID k_p, 1/s^2
T_KI = 1         # position PID k_i, 1/s^3
T_KD = 2         # position PID k_d, 1/s
T_FF = 3         # 1.0: add v_hat_dot feed-forward to (9)
T_KP_ATT = 4     # attitude PID k'_p
T_KI_ATT = 5     # attitude PID k'_i
T_KD_ATT = 6     # attitude PID k'_d
T_TILT_MAX = 7   # rad; <= 0 disables the tilt limit
T_UZ_MIN = 8     # m/s^2; floor on U_bar_z (-inf disables)
T_INT_CLAMP = 9  # m s; clamp on the position integrator (inf disables)
T_PSI_D = 10     # desired yaw, rad
T_ATT_INT_CLAMP = 11  # rad s; clamp on the attitude integrator (inf disables)
T_TAN_TILT = 12  # tan(tilt_max) (precomputed)
T_COS_PSI_D = 13  # cos(psi_d) (precomputed)
T_SIN_PSI_D = 14  # sin(psi_d) (precomputed)
N_TRACK = 15


@dataclass(frozen=True)
class TrackingGains:
    """Gains and safeguards of the tracking layer (spec 000 Sec. 7, 11)."""

    kp: float = 49.0
    ki: float = 0.0
    kd: float = 14.0
    feedforward: bool = True
    kp_att: float = 500.0
    ki_att: float = 300.0
    kd_att: float = 30.0
    tilt_max_deg: float | None = 70.0
    uz_min_g: float | None = 0.1
    integrator_clamp: float | None = 0.5
    psi_d: float = 0.0
    attitude_integrator_clamp: float | None = None

    def row(self, g: float) -> np.ndarray:
        """Parameter row for the compiled kernel, shape ``(N_TRACK,)``; ``g`` in m/s^2."""
        return np.array([
            self.kp, self.ki, self.kd, 1.0 if self.feedforward else 0.0,
            self.kp_att, self.ki_att, self.kd_att,
            math.radians(self.tilt_max_deg) if self.tilt_max_deg else 0.0,
            self.uz_min_g * g if self.uz_min_g is not None else -np.inf,
            self.integrator_clamp if self.integrator_clamp is not None else np.inf,
            self.psi_d,
            self.attitude_integrator_clamp if self.attitude_integrator_clamp is not None else np.inf,
            math.tan(math.radians(self.tilt_max_deg)) if self.tilt_max_deg else np.inf,
            math.cos(self.psi_d), math.sin(self.psi_d),
        ])


@njit_inline
def clamped_rate(integral: float, error: float, clamp: float) -> float:
    """Conditional integration: stop integrating outward once ``|integral| >= clamp`` (a select)."""
    return 0.0 if (abs(integral) >= clamp and integral * error > 0.0) else error


@njit
def thrust_and_attitude(ux, uy, uz, vx, vy, vz, vp, tp):
    """Eqs. (10)-(12): thrust and desired roll/pitch that realise ``U`` on model (3).

    Parameters
    ----------
    ux, uy, uz : float
        Virtual input ``U`` (m/s^2), the commanded acceleration.
    vx, vy, vz : float
        Real velocity (m/s), for the drag compensation of (11).
    vp, tp
        Vehicle and tracking parameter rows (desired yaw ``psi_d`` from ``tp``).

    Returns
    -------
    (u, phi_d, theta_d) : thrust (N) and desired roll, pitch (rad).
    """
    m = vp[V_MASS]
    bx = ux + vp[V_K1] / m * vx
    by = uy + vp[V_K2] / m * vy
    bz = uz + vp[V_G] + vp[V_K3] / m * vz
    if bz < tp[T_UZ_MIN]:
        bz = tp[T_UZ_MIN]
    h2 = bx * bx + by * by
    if tp[T_TILT_MAX] > 0.0 and bz < 1e-6:
        bz = 1e-6  # the cone needs an upward component (matters only with the thrust floor off)
    hmax = tp[T_TAN_TILT] * bz  # tilt cone: sqrt(bx^2 + by^2) <= tan(tilt_max) bz
    if tp[T_TILT_MAX] > 0.0 and h2 > hmax * hmax:
        s = hmax / math.sqrt(h2)
        bx *= s
        by *= s
    nb = math.sqrt(bx * bx + by * by + bz * bz)
    u = m * nb  # eq. (11)
    cps, sps = tp[T_COS_PSI_D], tp[T_SIN_PSI_D]
    sphi = (bx * sps - by * cps) / nb if nb > 0.0 else 0.0
    sphi = min(1.0, max(-1.0, sphi))
    return u, math.asin(sphi), math.atan2(bx * cps + by * sps, bz)  # eq. (12), quadrant-safe


@njit
def torques(u_phi, u_theta, u_psi, p, q, r, vp):
    """Eq. (14): torques that make eq. (4) produce ``eta_ddot = U_eta``.

    Parameters
    ----------
    u_phi, u_theta, u_psi : float
        Attitude virtual input ``U_eta`` (rad/s^2).
    p, q, r : float
        Euler rates ``(phid, thetad, psid)`` (rad/s).
    vp : vehicle parameter row

    Returns
    -------
    (tau_phi, tau_theta, tau_psi)
    """
    ix, iy, iz, l_arm = vp[V_IX], vp[V_IY], vp[V_IZ], vp[V_ARM]
    return (ix / l_arm * (u_phi - (iy - iz) / ix * q * r + vp[V_K4] * l_arm / ix * p),
            iy / l_arm * (u_theta - (iz - ix) / iy * p * r + vp[V_K5] * l_arm / iy * q),
            iz / vp[V_CYAW] * (u_psi - (ix - iy) / iz * p * q + vp[V_K6] / iz * r))


@njit
def wrap(a: float) -> float:
    """Wrap an angle to (-pi, pi] (cheap for angles already near that range).

    Far outside (|a| > 3 pi) it first takes the exact ``np.fmod(a, 2 pi)``: subtracting 2 pi from an
    angle of 1e300 rad changes nothing, so the loops alone never ended (a run with an absurd
    inertia hung the kernel).  ``inf`` gives NaN (the run is then reported non-finite).
    """
    if a > 3.0 * math.pi or a < -3.0 * math.pi:
        a = np.fmod(a, 2.0 * math.pi)
    while a > math.pi:
        a -= 2.0 * math.pi
    while a <= -math.pi:
        a += 2.0 * math.pi
    return a


@njit
def track_agent(x, ph, vh, vhat_dot, ip, ia, vp, tp, cmd, dx):
    """Tracking layer (9)-(14) of one follower.

    Parameters
    ----------
    x : (S,) float
        The agent's state row: real state in columns 0:12 (see
        :mod:`quadswarm.vehicles.euler_drag`); virtual position at ``ph:ph+3`` (m), virtual
        velocity at ``vh:vh+3`` (m/s), position/attitude integrators at ``ip:ip+3``, ``ia:ia+3``.
    ph, vh, ip, ia : int
        Column offsets in ``x``.
    vhat_dot : (3,) float
        Virtual acceleration (m/s^2), for the feed-forward of (9).
    vp, tp
        Vehicle and tracking parameter rows.
    cmd : (10,) float
        Written: ``[U (3), u, phi_d, theta_d, psi_d, tau (3)]``.
    dx : (S,) float
        Written: integrator derivatives at ``ip:ip+3`` and ``ia:ia+3`` (conditional
        integration when clamped).
    """
    clamp = tp[T_INT_CLAMP]
    ff = tp[T_FF]
    kp, ki, kd = tp[T_KP], tp[T_KI], tp[T_KD]
    for k in range(3):
        e = x[ph + k] - x[k]                 # e = p_hat - p (spec 000 Sec. 12.16)
        ed = x[vh + k] - x[3 + k]            # D-reference: v_hat (spec Sec. 7)
        cmd[k] = kp * e + ki * x[ip + k] + kd * ed + ff * vhat_dot[k]  # eq. (9)
        dx[ip + k] = clamped_rate(x[ip + k], e, clamp)
    psi_d = tp[T_PSI_D]
    u, phi_d, theta_d = thrust_and_attitude(cmd[0], cmd[1], cmd[2], x[3], x[4], x[5], vp, tp)
    cmd[3] = u
    cmd[4] = phi_d
    cmd[5] = theta_d
    cmd[6] = psi_d
    aclamp = tp[T_ATT_INT_CLAMP]
    e0 = phi_d - x[6]
    e1 = theta_d - x[7]
    e2 = wrap(psi_d - x[8])
    dx[ia] = clamped_rate(x[ia], e0, aclamp)
    dx[ia + 1] = clamped_rate(x[ia + 1], e1, aclamp)
    dx[ia + 2] = clamped_rate(x[ia + 2], e2, aclamp)
    # eq. (13) with derivative on measurement (spec 000 Sec. 13.1 item 5)
    kpa, kia, kda = tp[T_KP_ATT], tp[T_KI_ATT], tp[T_KD_ATT]
    u0 = kpa * e0 + kia * x[ia] - kda * x[9]
    u1 = kpa * e1 + kia * x[ia + 1] - kda * x[10]
    u2 = kpa * e2 + kia * x[ia + 2] - kda * x[11]
    cmd[7], cmd[8], cmd[9] = torques(u0, u1, u2, x[9], x[10], x[11], vp)


N_SCALAR = 15


@njit
def scalar_params(tp):
    """Tracking row ``(N_TRACK,)`` -> the ``N_SCALAR`` values (a tuple) :func:`track_scalar` takes:
    ``kp, ki, kd, ff, kp', ki', kd', clamp, attitude clamp, U_z floor, tilt on (1/0), tan(tilt_max),
    cos(psi_d), sin(psi_d), psi_d``."""
    return (tp[T_KP], tp[T_KI], tp[T_KD], tp[T_FF], tp[T_KP_ATT], tp[T_KI_ATT], tp[T_KD_ATT], tp[T_INT_CLAMP],
            tp[T_ATT_INT_CLAMP], tp[T_UZ_MIN], 1.0 if tp[T_TILT_MAX] > 0.0 else 0.0, tp[T_TAN_TILT],
            tp[T_COS_PSI_D], tp[T_SIN_PSI_D], tp[T_PSI_D])


@njit_inline
def wrap_select(a: float) -> float:
    """Wrap an angle to (-pi, pi] with a floor and a select (branch-free form of :func:`wrap`)."""
    a = a - 2.0 * math.pi * math.floor((a + math.pi) / (2.0 * math.pi))
    return a + 2.0 * math.pi if a <= -math.pi else a


@njit_inline
def position_scalar(ex, ey, ez, evx, evy, evz, ipx, ipy, ipz, vx, vy, vz, vdx, vdy, vdz, ts, vs):
    """Eqs. (9)-(12) on scalars: virtual input ``U``, thrust ``u`` and desired roll/pitch.

    Branch-free and inlinable (safeguards as selects, :mod:`quadswarm._vmath`); arguments as
    :func:`track_scalar`.  Returns ``(U_x, U_y, U_z, u, phi_d, theta_d)``.
    """
    kp, ki, kd, ff, _, _, _, _, _, uz_min, tilt_on, tan_tilt, cps, sps, _ = ts
    m, _, g, k1d, k2d, k3d = vs[:6]
    ux = kp * ex + ki * ipx + kd * evx + ff * vdx     # eq. (9)
    uy = kp * ey + ki * ipy + kd * evy + ff * vdy
    uz = kp * ez + ki * ipz + kd * evz + ff * vdz
    # eqs. (10)-(12) with the safeguards (thrust floor, tilt cone)
    bx = ux + k1d * vx
    by = uy + k2d * vy
    bz = max(uz + g + k3d * vz, uz_min)
    on = tilt_on > 0.0
    bz = max(bz, 1e-6) if on else bz
    h2 = bx * bx + by * by
    hmax = tan_tilt * bz
    sc = hmax / math.sqrt(max(h2, 1e-300)) if (on and h2 > hmax * hmax) else 1.0
    bx *= sc
    by *= sc
    n2 = bx * bx + by * by + bz * bz
    sr = bx * sps - by * cps                      # |U_bar| sin(phi_d)
    phi_d = vm.atan2(sr, math.sqrt(max(n2 - sr * sr, 0.0)))  # asin(sr / |U_bar|) without a division
    theta_d = vm.atan2(bx * cps + by * sps, bz)
    return ux, uy, uz, m * math.sqrt(n2), phi_d, theta_d


@njit_inline
def attitude_errors(phi_d, theta_d, phi, theta, psi, ts):
    """Attitude errors of (13): ``eta_d - eta``, the yaw error wrapped to (-pi, pi]."""
    return phi_d - phi, theta_d - theta, wrap_select(ts[14] - psi)


@njit_inline
def attitude_scalar(e0, e1, e2, dphi, dtheta, dpsi, ia0, ia1, ia2, ts, vs):
    """Eqs. (13)-(14) on scalars: attitude PID (derivative on measurement) and the torque inversion.

    Returns ``(tau_phi, tau_theta, tau_psi)``; ``vs`` holds the division-free coefficients.
    """
    kpa, kia, kda = ts[4], ts[5], ts[6]
    c0, d0, c1, d1, c2, d2, s0, s1, s2 = vs[6], vs[7], vs[9], vs[10], vs[12], vs[13], vs[15], vs[16], vs[17]
    u0 = kpa * e0 + kia * ia0 - kda * dphi
    u1 = kpa * e1 + kia * ia1 - kda * dtheta
    u2 = kpa * e2 + kia * ia2 - kda * dpsi
    return (s0 * (u0 - c0 * dtheta * dpsi + d0 * dphi),
            s1 * (u1 - c1 * dphi * dpsi + d1 * dtheta),
            s2 * (u2 - c2 * dphi * dtheta + d2 * dpsi))


@njit_inline
def track_scalar(ex, ey, ez, evx, evy, evz, ipx, ipy, ipz, vx, vy, vz, vdx, vdy, vdz,
                 phi, theta, psi, dphi, dtheta, dpsi, ia0, ia1, ia2, ts, vs):
    """Tracking layer (9)-(14) of one follower on scalars: branch-free and inlinable.

    The same law as :func:`track_agent` (safeguards as selects, elementary functions from
    :mod:`quadswarm._vmath`) for the vectorised kernels: :func:`position_scalar`, then
    :func:`attitude_scalar`, and the integrator rates.

    Parameters
    ----------
    ex, ey, ez : float
        Position error ``p_hat - p`` (m).
    evx, evy, evz : float
        Velocity error ``v_hat - v`` (m/s), the D-reference of (9).
    ipx, ipy, ipz, ia0, ia1, ia2 : float
        Position (m s) and attitude (rad s) integrators.
    vx, vy, vz : float
        Velocity (m/s), for the drag compensation of (11).
    vdx, vdy, vdz : float
        Virtual acceleration ``v_hat_dot`` (m/s^2), the feed-forward of (9).
    phi, theta, psi, dphi, dtheta, dpsi : float
        Euler angles (rad) and rates (rad/s).
    ts, vs : tuples
        Tracking values of :func:`scalar_params` and vehicle values of
        :func:`quadswarm.vehicles.euler_drag.scalar_params`.

    Returns
    -------
    ``(U_x, U_y, U_z, u, phi_d, theta_d, tau_phi, tau_theta, tau_psi, dip_x, dip_y, dip_z,
    dia_0, dia_1, dia_2)``: virtual input (m/s^2), thrust (N), desired roll and pitch (rad),
    torques of (14), integrator rates (conditional integration when clamped).
    """
    clamp, aclamp = ts[7], ts[8]
    ux, uy, uz, u, phi_d, theta_d = position_scalar(ex, ey, ez, evx, evy, evz, ipx, ipy, ipz, vx, vy, vz,
                                                    vdx, vdy, vdz, ts, vs)
    e0, e1, e2 = attitude_errors(phi_d, theta_d, phi, theta, psi, ts)
    t0, t1, t2 = attitude_scalar(e0, e1, e2, dphi, dtheta, dpsi, ia0, ia1, ia2, ts, vs)
    return (ux, uy, uz, u, phi_d, theta_d, t0, t1, t2,
            clamped_rate(ipx, ex, clamp), clamped_rate(ipy, ey, clamp), clamped_rate(ipz, ez, clamp),
            clamped_rate(ia0, e0, aclamp), clamped_rate(ia1, e1, aclamp), clamped_rate(ia2, e2, aclamp))


#: named tracking presets (spec 000 Sec. 11 and 13.1 item 2)
TRACKING_PRESETS: dict[str, TrackingGains] = {
    # calibrated default: omega_n = 7 rad/s, zeta = 1, v_hat_dot feed-forward
    "repro": TrackingGains(kp=49.0, ki=0.0, kd=14.0, feedforward=True),
    # Table 1 values 6, 5, 8 read as the position PID (with feed-forward, clamp 0.5, tilt 70 deg)
    "paper-literal": TrackingGains(kp=6.0, ki=5.0, kd=8.0, feedforward=True),
}
