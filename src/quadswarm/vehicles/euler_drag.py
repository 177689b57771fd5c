"""Euler-angle quadrotor with aerodynamic drag: paper 000 eqs. (3)-(4).

State of one vehicle (12 values): ``[x, y, z, xd, yd, zd, phi, theta, psi, phid, thetad, psid]``
in m, m/s, rad, rad/s (world z up; Z-Y-X Euler angles, eq. 1).  Inputs: total thrust
``u >= 0`` (N) and the three torques ``tau = (tau_phi, tau_theta, tau_psi)`` of eq. (4).

The attitude model treats body rates as Euler rates (the model family's small-angle
simplification, docs/paper-000.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import _vmath as vm
from .._jit import njit, njit_inline

# columns of a vehicle parameter row
V_MASS = 0   # m, kg
V_G = 1      # g, m/s^2
V_IX = 2     # kg m^2
V_IY = 3
V_IZ = 4
V_K1 = 5     # translational drag N s/m (x, y, z)
V_K2 = 6
V_K3 = 7
V_K4 = 8     # rotational drag N s/rad (roll, pitch, yaw)
V_K5 = 9
V_K6 = 10
V_ARM = 11   # l, m: roll/pitch torque coefficient
V_CYAW = 12  # c: yaw torque coefficient
N_VEHICLE = 13

N_STATE = 12


@dataclass(frozen=True)
class EulerDragParams:
    """Physical parameters of eqs. (3)-(4) (docs/paper-000.md defaults)."""

    mass: float = 2.0                                  # kg
    g: float = 9.8                                     # m/s^2
    inertia: tuple[float, float, float] = (1.25, 1.25, 2.5)   # (I_x, I_y, I_z) kg m^2
    drag_translational: tuple[float, float, float] = (0.01, 0.01, 0.01)  # K1..K3 N s/m
    drag_rotational: tuple[float, float, float] = (0.012, 0.012, 0.012)  # K4..K6 N s/rad
    arm_length: float = 0.2                            # l, m
    yaw_torque_coefficient: float = 1.0                # c

    def row(self) -> np.ndarray:
        """Parameter row for the compiled kernel, shape ``(N_VEHICLE,)``."""
        return np.array([self.mass, self.g, *self.inertia, *self.drag_translational,
                         *self.drag_rotational, self.arm_length, self.yaw_torque_coefficient])


@njit_inline
def derivative_t(x, u, tau, vp):
    """Right-hand side of eqs. (3)-(4) in still air: :func:`derivative_air_t` with zero wind."""
    return derivative_air_t(x, u, tau, (0.0, 0.0, 0.0), vp)


@njit_inline
def derivative_air_t(x, u, tau, wind, vp):
    """Right-hand side of eqs. (3)-(4) for one vehicle (lane form, branch-free, inlinable).

    The translational drag of (3) acts on the velocity relative to the air, ``K_i (v_i - w_i)``, with
    ``wind`` the wind velocity (m/s, 3; docs/robustness.md); in still air this is the paper's ``K_i v_i``
    exactly (``v - 0.0 = v``).

    Parameters
    ----------
    x : (>=12,) float (array row or tuple)
        State (see module docstring); only columns 0:12 are read.
    u : float
        Total thrust, N.
    tau : (3,) float
        Torques ``(tau_phi, tau_theta, tau_psi)`` of eq. (4).
    vp : (N_VEHICLE,) float
        Vehicle parameter row.

    Returns
    -------
    The 12 derivatives ``(v, a, eta_dot, eta_ddot)`` (m/s, m/s^2, rad/s, rad/s^2).  The sines and
    cosines come from :func:`quadswarm._vmath.sincos` (a libm call would keep the loops scalar).
    """
    m = vp[V_MASS]
    ix, iy, iz = vp[V_IX], vp[V_IY], vp[V_IZ]
    l_arm = vp[V_ARM]
    dphi, dtheta, dpsi = x[9], x[10], x[11]
    sph, cph = vm.sincos(x[6])
    sth, cth = vm.sincos(x[7])
    sps, cps = vm.sincos(x[8])
    um = u / m
    return (x[3], x[4], x[5],
            # eq. (3): thrust along the third column of R (eq. 1), linear drag
            um * (cph * sth * cps + sph * sps) - vp[V_K1] / m * (x[3] - wind[0]),
            um * (cph * sth * sps - sph * cps) - vp[V_K2] / m * (x[4] - wind[1]),
            um * cph * cth - vp[V_G] - vp[V_K3] / m * (x[5] - wind[2]),
            dphi, dtheta, dpsi,
            # eq. (4)
            (iy - iz) / ix * dtheta * dpsi - vp[V_K4] * l_arm / ix * dphi + l_arm / ix * tau[0],
            (iz - ix) / iy * dphi * dpsi - vp[V_K5] * l_arm / iy * dtheta + l_arm / iy * tau[1],
            (ix - iy) / iz * dphi * dtheta - vp[V_K6] / iz * dpsi + vp[V_CYAW] / iz * tau[2])


@njit
def derivative(x, u, tau_phi, tau_theta, tau_psi, vp, out):
    """:func:`derivative_t` into ``out`` (columns 0:12) for one vehicle (array form)."""
    d = derivative_t(x, u, (tau_phi, tau_theta, tau_psi), vp)
    for k in range(12):
        out[k] = d[k]


@njit
def hover_thrust(vp) -> float:
    """Thrust (N) that holds the vehicle at rest: ``m g`` (equilibrium of eq. 3)."""
    return vp[V_MASS] * vp[V_G]
