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
from .._jit import njit_inline
from ..vehicles.euler_drag import (
    V_ARM,
    V_CYAW,
    V_IX,
    V_IY,
    V_IZ,
    V_K4,
    V_K5,
    V_K6,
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
    return vm.select((abs(integral) >= clamp) & (integral * error > 0.0), 0.0, error)


@njit_inline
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


@njit_inline
def pid_thrust_vector_t(ux, uy, uz, vx, vy, vz, k1d, k2d, k3d, g, uz_min, tilt_on, tan_tilt):
    """Eq. (10) with the safeguards, branch-free (selects): the thrust vector ``U_bar`` (m/s^2).

    The law of :func:`thrust_vector` (``U_bar = U + (K/m) v + g e3``, floor ``U_bar_z >= uz_min``,
    tilt cone ``sqrt(U_bar_x^2 + U_bar_y^2) <= tan_tilt U_bar_z`` by scaling the horizontal part when
    ``tilt_on``) in the form the vectorised kernels inline.  Returns ``(bx, by, bz)``.
    """
    bx = ux + k1d * vx
    by = uy + k2d * vy
    bz = max(uz + g + k3d * vz, uz_min)
    bz = vm.select(tilt_on, max(bz, 1e-6), bz)    # the cone needs an upward component (thrust floor off)
    h2 = bx * bx + by * by
    hmax = tan_tilt * bz
    sc = vm.select(tilt_on & (h2 > hmax * hmax), hmax / math.sqrt(max(h2, 1e-300)), 1.0)
    return bx * sc, by * sc, bz


@njit_inline
def thrust_angles_t(bx, by, bz, m, cps, sps):
    """Eqs. (11)-(12), branch-free: thrust ``u = m |U_bar|`` (N) and desired roll/pitch (rad) for yaw
    ``(cos, sin)``; ``phi_d = asin(sr / |U_bar|)`` as ``atan2(sr, sqrt(|U_bar|^2 - sr^2))`` (no division),
    ``theta_d = atan2(bx cps + by sps, bz)`` (quadrant-safe).  Returns ``(u, phi_d, theta_d)``."""
    n2 = bx * bx + by * by + bz * bz
    sr = bx * sps - by * cps                      # |U_bar| sin(phi_d)
    phi_d = vm.atan2(sr, math.sqrt(max(n2 - sr * sr, 0.0)))
    return m * math.sqrt(n2), phi_d, vm.atan2(bx * cps + by * sps, bz)


#: named tracking presets (docs/paper-000.md, "Tracking gains")
TRACKING_PRESETS: dict[str, TrackingGains] = {
    # calibrated default: omega_n = 7 rad/s, zeta = 1, v_hat_dot feed-forward
    "repro": TrackingGains(kp=49.0, ki=0.0, kd=14.0, feedforward=True),
    # the paper's law (9) with its Table-1 values 6, 5, 8 read as the position PID: no feed-forward
    "paper-literal": TrackingGains(kp=6.0, ki=5.0, kd=8.0, feedforward=False),
    # the same gains with the v_hat_dot feed-forward added to (9) (quadswarm 0.1's "paper-literal")
    "paper-literal-ff": TrackingGains(kp=6.0, ki=5.0, kd=8.0, feedforward=True),
}
