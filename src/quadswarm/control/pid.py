"""PID tracking layer of paper 000: eqs. (9)-(14) (docs/paper-000.md).

Per follower: position PID (9) on the virtual state -> virtual input ``U``;
thrust (11) and desired roll/pitch (12) by inverting the translational model (10);
attitude PID (13) with derivative on measurement; torques (14) by inverting (4).

Safeguards (RECONSTRUCTED, docs/paper-000.md, options): floor ``U_bar_z >= uz_min``,
tilt cone ``|phi_d|, |theta_d| <= tilt_max`` applied by scaling ``(U_bar_x, U_bar_y)``,
conditional-integration clamp ``|int e| <= clamp``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import _vmath as vm
from .._jit import njit, njit_inline
from ..rotations import wrap, wrap_select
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
    """Gains and safeguards of the tracking layer (docs/paper-000.md)."""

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
def thrust_vector(ux, uy, uz, vx, vy, vz, k1d, k2d, k3d, g, uz_min, tilt_on, tan_tilt):
    """Eq. (10) with the safeguards: the thrust vector ``U_bar`` (m/s^2) that realises ``U`` on model (3).

    ``U_bar = U + (K/m) v + g e3`` (drag compensation ``k1d, k2d, k3d = K1/m, K2/m, K3/m``, 1/s),
    then the floor ``U_bar_z >= uz_min`` and, when ``tilt_on``, the tilt cone
    ``sqrt(U_bar_x^2 + U_bar_y^2) <= tan_tilt U_bar_z`` by scaling the horizontal part.

    Returns
    -------
    (bx, by, bz) : the safeguarded thrust vector, m/s^2.
    """
    bx = ux + k1d * vx
    by = uy + k2d * vy
    bz = uz + g + k3d * vz
    if bz < uz_min:
        bz = uz_min
    h2 = bx * bx + by * by
    if tilt_on and bz < 1e-6:
        bz = 1e-6  # the cone needs an upward component (matters only with the thrust floor off)
    hmax = tan_tilt * bz  # tilt cone: sqrt(bx^2 + by^2) <= tan(tilt_max) bz
    if tilt_on and h2 > hmax * hmax:
        s = hmax / math.sqrt(h2)
        bx *= s
        by *= s
    return bx, by, bz


@njit
def thrust_and_angles(bx, by, bz, m, cps, sps):
    """Eqs. (11)-(12): thrust ``u = m |U_bar|`` (N) and desired roll/pitch (rad) for yaw ``(cos, sin)``."""
    nb = math.sqrt(bx * bx + by * by + bz * bz)
    u = m * nb  # eq. (11)
    sphi = (bx * sps - by * cps) / nb if nb > 0.0 else 0.0
    sphi = min(1.0, max(-1.0, sphi))
    return u, math.asin(sphi), math.atan2(bx * cps + by * sps, bz)  # eq. (12), quadrant-safe


@njit
def thrust_and_attitude(ux, uy, uz, vx, vy, vz, vp, tp):
    """Eqs. (10)-(12): thrust and desired roll/pitch that realise ``U`` on model (3).

    :func:`thrust_vector` then :func:`thrust_and_angles`, with the rows of the per-run kernel.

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
    bx, by, bz = thrust_vector(ux, uy, uz, vx, vy, vz, vp[V_K1] / m, vp[V_K2] / m, vp[V_K3] / m, vp[V_G],
                               tp[T_UZ_MIN], tp[T_TILT_MAX] > 0.0, tp[T_TAN_TILT])
    return thrust_and_angles(bx, by, bz, m, tp[T_COS_PSI_D], tp[T_SIN_PSI_D])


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
def pid_position(x, ref_pos, ref_vel, ref_acc, ip, kp, ki, kd, ff, clamp, u_out, dx):
    """Eq. (9), the position PID on the reference (the virtual state of paper 000).

    Parameters
    ----------
    x : (S,) float
        The agent's state row (position at 0:3 m, velocity at 3:6 m/s, integrator at ``ip:ip+3`` m s).
    ref_pos, ref_vel, ref_acc : (3,) float
        Reference position (m), velocity (m/s, the D-reference) and acceleration (m/s^2, the
        feed-forward, weighted by ``ff``).
    ip : int
        Column of the position integrator.
    kp, ki, kd, ff, clamp : float
        Gains (1/s^2, 1/s^3, 1/s), feed-forward weight (0 or 1) and integrator clamp (m s).
    u_out : (3,) float
        Written: the virtual input ``U`` (m/s^2).
    dx : (S,) float
        Written: integrator rates at ``ip:ip+3`` (conditional integration when clamped).
    """
    for k in range(3):
        e = ref_pos[k] - x[k]                 # e = p_hat - p (docs/paper-000.md)
        ed = ref_vel[k] - x[3 + k]            # D-reference: v_hat (docs/paper-000.md)
        u_out[k] = kp * e + ki * x[ip + k] + kd * ed + ff * ref_acc[k]  # eq. (9)
        dx[ip + k] = clamped_rate(x[ip + k], e, clamp)


@njit
def euler_attitude_pid(x, ia, phi_d, theta_d, psi_d, kpa, kia, kda, aclamp, vp, dx):
    """Eqs. (13)-(14): attitude PID (derivative on measurement) and the torque inversion of (4).

    Parameters
    ----------
    x : (S,) float
        The agent's state row (Euler angles at 6:9 rad, rates at 9:12 rad/s, integrator at ``ia:ia+3`` rad s).
    phi_d, theta_d, psi_d : float
        Desired Euler angles (rad); the yaw error is wrapped to (-pi, pi].
    kpa, kia, kda, aclamp : float
        Attitude gains and integrator clamp (rad s).
    vp
        Vehicle parameter row (:mod:`quadswarm.vehicles.euler_drag`).
    dx : (S,) float
        Written: integrator rates at ``ia:ia+3``.

    Returns
    -------
    (tau_phi, tau_theta, tau_psi) : torques of eq. (4).
    """
    e0 = phi_d - x[6]
    e1 = theta_d - x[7]
    e2 = wrap(psi_d - x[8])
    dx[ia] = clamped_rate(x[ia], e0, aclamp)
    dx[ia + 1] = clamped_rate(x[ia + 1], e1, aclamp)
    dx[ia + 2] = clamped_rate(x[ia + 2], e2, aclamp)
    # eq. (13) with derivative on measurement (docs/paper-000.md)
    u0 = kpa * e0 + kia * x[ia] - kda * x[9]
    u1 = kpa * e1 + kia * x[ia + 1] - kda * x[10]
    u2 = kpa * e2 + kia * x[ia + 2] - kda * x[11]
    return torques(u0, u1, u2, x[9], x[10], x[11], vp)


@njit
def track_agent(x, ph, vh, vhat_dot, ip, ia, vp, tp, cmd, dx):
    """Tracking layer (9)-(14) of one follower: :func:`pid_position`, :func:`thrust_and_attitude`,
    :func:`euler_attitude_pid`.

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
    pid_position(x, x[ph:ph + 3], x[vh:vh + 3], vhat_dot, ip, tp[T_KP], tp[T_KI], tp[T_KD], tp[T_FF],
                 tp[T_INT_CLAMP], cmd[0:3], dx)
    psi_d = tp[T_PSI_D]
    u, phi_d, theta_d = thrust_and_attitude(cmd[0], cmd[1], cmd[2], x[3], x[4], x[5], vp, tp)
    cmd[3] = u
    cmd[4] = phi_d
    cmd[5] = theta_d
    cmd[6] = psi_d
    cmd[7], cmd[8], cmd[9] = euler_attitude_pid(x, ia, phi_d, theta_d, psi_d, tp[T_KP_ATT], tp[T_KI_ATT],
                                                tp[T_KD_ATT], tp[T_ATT_INT_CLAMP], vp, dx)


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


#: named tracking presets (docs/paper-000.md, "Tracking gains")
TRACKING_PRESETS: dict[str, TrackingGains] = {
    # calibrated default: omega_n = 7 rad/s, zeta = 1, v_hat_dot feed-forward
    "repro": TrackingGains(kp=49.0, ki=0.0, kd=14.0, feedforward=True),
    # the paper's law (9) with its Table-1 values 6, 5, 8 read as the position PID: no feed-forward
    "paper-literal": TrackingGains(kp=6.0, ki=5.0, kd=8.0, feedforward=False),
    # the same gains with the v_hat_dot feed-forward added to (9) (quadswarm 0.1's "paper-literal")
    "paper-literal-ff": TrackingGains(kp=6.0, ki=5.0, kd=8.0, feedforward=True),
}
