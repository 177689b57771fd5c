"""Rotor model of paper 002 (docs/paper-002.md): "+" mixer, first-order motor lag, rpm limits.

Rotor speeds ``w_k`` are in rpm; rotor 0 on +x_B, 1 on -x_B, 2 on +y_B, 3 on -y_B, each at
arm length ``d`` (m).  Forward model (the so3 simulator's ``Quadrotor.cpp``)::

    f   = kF (w0^2 + w1^2 + w2^2 + w3^2)          [N]
    M_x = kF d (w2^2 - w3^2)
    M_y = kF d (w1^2 - w0^2)
    M_z = kM (w0^2 + w1^2 - w2^2 - w3^2)         [N m]

The mixer is its exact inverse; negative squared speeds are clipped to 0 and the commanded
speed is clamped to ``[w_min, w_max]``.  Motor dynamics ``w_dot = (w_cmd - w) / tau``.

Rotor aerodynamics (RotorPy's multirotor model, off by default: coefficients 0; docs/robustness.md).
With ``u_k = u_B + omega x r_k`` the air velocity at rotor ``k`` (body axes; ``u_B = R^T (v - wind)``,
``r_k`` the hub position), each rotor adds

    H_k      = -w_k (k_d u_kx, k_d u_ky, k_z u_kz)      rotor drag (H-force) and induced inflow  [N]
    dT_k     =  k_h (u_kx^2 + u_ky^2)                    translational lift, along z_B           [N]
    M_flap_k = -k_flap w_k (u_ky, -u_kx, 0)             blade flapping moment                   [N m]

and the forces act at the hub (moment ``r_k x (H_k + dT_k e3)``).  Coefficients are per rpm here
(RotorPy's per rad/s times ``2 pi / 60``).

Rotor faults (``faults.rotors``, quadswarm.faults): rotor ``k`` keeps a fraction ``e_k`` of its thrust
and drag torque (efficiency loss), and a stuck rotor ignores its command: it holds its speed
(``w_dot = 0``) or is driven to a fixed speed through the motor lag.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._jit import njit_inline
from .._vmath import select

# columns of a rotor parameter row
M_KF = 0      # thrust constant, N / rpm^2
M_KM = 1      # torque constant, N m / rpm^2
M_ARM = 2     # arm length d, m
M_TAU = 3     # motor time constant, s
M_WMIN = 4    # rpm
M_WMAX = 5    # rpm
M_KD = 6      # rotor drag coefficient k_d, N / (rpm m/s)
M_KZ = 7      # induced inflow coefficient k_z, N / (rpm m/s)
M_KH = 8      # translational lift coefficient k_h, N / (m/s)^2
M_KFLAP = 9   # flapping moment coefficient k_flap, N m / (rpm m/s)
N_ROTOR = 10

#: a lane's rotor-fault values (``faults.rotors``): efficiencies (4), modes (4: FREE, HOLD, DRIVEN), speeds (4, rpm)
N_ROTOR_FAULT = 12
FREE, HOLD, DRIVEN = 0.0, 1.0, 2.0
#: no fault: full efficiency, every rotor free
NO_FAULT = (1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class RotorParams:
    """Actuator constants (paper 002 Sec. 5 values)."""

    kF: float = 8.98e-9          # N / rpm^2
    kM: float = 2.5e-9           # N m / rpm^2
    arm_length: float = 0.2      # m
    time_constant: float = 0.033  # s
    rpm_min: float = 1200.0
    rpm_max: float = 35000.0
    k_d: float = 0.0             # N / (rpm m/s)
    k_z: float = 0.0             # N / (rpm m/s)
    k_h: float = 0.0             # N / (m/s)^2
    k_flap: float = 0.0          # N m / (rpm m/s)

    def row(self) -> np.ndarray:
        """Parameter row for the compiled kernel, shape ``(N_ROTOR,)``."""
        return np.array([self.kF, self.kM, self.arm_length, self.time_constant, self.rpm_min, self.rpm_max,
                         self.k_d, self.k_z, self.k_h, self.k_flap])


@njit_inline
def rotor_wrench(w0, w1, w2, w3, rp):
    """Forward model: rotor speeds (rpm) -> ``(f, M_x, M_y, M_z)`` in N and N m (healthy rotors:
    :func:`rotor_wrench_faulty` at full efficiency, the same bits)."""
    return rotor_wrench_faulty(w0, w1, w2, w3, (1.0, 1.0, 1.0, 1.0), rp)


@njit_inline
def rotor_wrench_faulty(w0, w1, w2, w3, e, rp):
    """The forward model (module docstring) with rotor ``k`` giving the fraction ``e[k]`` of its thrust and
    torque (``e = 1``: healthy rotors, :func:`rotor_wrench`)."""
    kf, km, d = rp[M_KF], rp[M_KM], rp[M_ARM]
    s0, s1, s2, s3 = e[0] * (w0 * w0), e[1] * (w1 * w1), e[2] * (w2 * w2), e[3] * (w3 * w3)
    return (kf * (s0 + s1 + s2 + s3), kf * d * (s2 - s3), kf * d * (s1 - s0), km * (s0 + s1 - s2 - s3))


@njit_inline
def rotor_aero(w0, w1, w2, w3, ub, om, rp):
    """Rotor aerodynamics (module docstring) of the "+" layout: ``(dT, M_x, M_y, M_z, F_x, F_y, F_z)``.

    ``w0..w3`` rotor speeds (rpm), ``ub`` (3) the body's air velocity in body axes (m/s), ``om`` (3) the body
    rates (rad/s).  ``dT`` (N) adds to the thrust along z_B, ``M`` (N m) to the torque, ``F`` (N, body axes)
    is the summed H-force.  All zero (exact zeros) when the four coefficients are 0.
    """
    kd, kz, kh, kfl, d = rp[M_KD], rp[M_KZ], rp[M_KH], rp[M_KFLAP], rp[M_ARM]
    wzd, wyd, wxd = om[2] * d, om[1] * d, om[0] * d
    # u_k = u_B + omega x r_k, r = (d,0,0), (-d,0,0), (0,d,0), (0,-d,0)
    a0x, a0y, a0z = ub[0], ub[1] + wzd, ub[2] - wyd
    a1x, a1y, a1z = ub[0], ub[1] - wzd, ub[2] + wyd
    a2x, a2y, a2z = ub[0] - wzd, ub[1], ub[2] + wxd
    a3x, a3y, a3z = ub[0] + wzd, ub[1], ub[2] - wxd
    l0 = kh * (a0x * a0x + a0y * a0y)
    l1 = kh * (a1x * a1x + a1y * a1y)
    l2 = kh * (a2x * a2x + a2y * a2y)
    l3 = kh * (a3x * a3x + a3y * a3y)
    h0x, h0y, h0z = -w0 * kd * a0x, -w0 * kd * a0y, -w0 * kz * a0z
    h1x, h1y, h1z = -w1 * kd * a1x, -w1 * kd * a1y, -w1 * kz * a1z
    h2x, h2y, h2z = -w2 * kd * a2x, -w2 * kd * a2y, -w2 * kz * a2z
    h3x, h3y, h3z = -w3 * kd * a3x, -w3 * kd * a3y, -w3 * kz * a3z
    # hub force F_k = H_k + l_k e3; r x F = (r_y F_z, -r_x F_z, r_x F_y - r_y F_x)
    f0z, f1z, f2z, f3z = h0z + l0, h1z + l1, h2z + l2, h3z + l3
    mx = d * (f2z - f3z) - kfl * (w0 * a0y + w1 * a1y + w2 * a2y + w3 * a3y)
    my = d * (f1z - f0z) + kfl * (w0 * a0x + w1 * a1x + w2 * a2x + w3 * a3x)
    mz = d * (h0y - h1y) - d * (h2x - h3x)
    return (l0 + l1 + l2 + l3, mx, my, mz, h0x + h1x + h2x + h3x, h0y + h1y + h2y + h3y, h0z + h1z + h2z + h3z)


@njit_inline
def mixer_squared(f, mx, my, mz, rp):
    """Inverse of :func:`rotor_wrench`: squared rotor speeds (rpm^2), before any clipping."""
    kf, km, d = rp[M_KF], rp[M_KM], rp[M_ARM]
    # the reciprocals depend on the parameters only: hoisted out of a lane loop
    a = f * (1.0 / (4.0 * kf))
    ib = 1.0 / (2.0 * d * kf)
    bx = mx * ib
    by = my * ib
    c = mz * (1.0 / (4.0 * km))
    return a - by + c, a + by + c, a + bx - c, a - bx - c


@njit_inline
def command_speed(w2, rp):
    """Commanded speed of one rotor from its squared speed: clip at 0, root, clamp to limits.

    Returns ``(w_cmd, w_raw)`` where ``w_raw = sqrt(max(w2, 0))`` is the unclamped command
    (used for the saturation statistics).
    """
    raw = math.sqrt(select(w2 > 0.0, w2, 0.0))   # the select first: branch-free (sqrt speculated)
    return min(max(raw, rp[M_WMIN]), rp[M_WMAX]), raw


def hover_rpm(mass: float, g: float, rp: RotorParams) -> float:
    """Rotor speed at hover, ``sqrt(m g / (4 kF))`` (16 360 rpm for the paper's values)."""
    return math.sqrt(mass * g / (4.0 * rp.kF))
