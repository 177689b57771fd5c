"""Rotor model of paper 002 (docs/paper-002.md): "+" mixer, first-order motor lag, rpm limits.

Rotor speeds ``w_k`` are in rpm; rotor 0 on +x_B, 1 on -x_B, 2 on +y_B, 3 on -y_B, each at
arm length ``d`` (m).  Forward model (the so3 simulator's ``Quadrotor.cpp``)::

    f   = kF (w0^2 + w1^2 + w2^2 + w3^2)          [N]
    M_x = kF d (w2^2 - w3^2)
    M_y = kF d (w1^2 - w0^2)
    M_z = kM (w0^2 + w1^2 - w2^2 - w3^2)         [N m]

The mixer is its exact inverse; negative squared speeds are clipped to 0 and the commanded
speed is clamped to ``[w_min, w_max]``.  Motor dynamics ``w_dot = (w_cmd - w) / tau``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._jit import njit_inline

# columns of a rotor parameter row
M_KF = 0      # thrust constant, N / rpm^2
M_KM = 1      # torque constant, N m / rpm^2
M_ARM = 2     # arm length d, m
M_TAU = 3     # motor time constant, s
M_WMIN = 4    # rpm
M_WMAX = 5    # rpm
N_ROTOR = 6


@dataclass(frozen=True)
class RotorParams:
    """Actuator constants (paper 002 Sec. 5 values)."""

    kF: float = 8.98e-9          # N / rpm^2
    kM: float = 2.5e-9           # N m / rpm^2
    arm_length: float = 0.2      # m
    time_constant: float = 0.033  # s
    rpm_min: float = 1200.0
    rpm_max: float = 35000.0

    def row(self) -> np.ndarray:
        """Parameter row for the compiled kernel, shape ``(N_ROTOR,)``."""
        return np.array([self.kF, self.kM, self.arm_length, self.time_constant, self.rpm_min, self.rpm_max])


@njit_inline
def rotor_wrench(w0, w1, w2, w3, rp):
    """Forward model: rotor speeds (rpm) -> ``(f, M_x, M_y, M_z)`` in N and N m."""
    kf, km, d = rp[M_KF], rp[M_KM], rp[M_ARM]
    s0, s1, s2, s3 = w0 * w0, w1 * w1, w2 * w2, w3 * w3
    return (kf * (s0 + s1 + s2 + s3), kf * d * (s2 - s3), kf * d * (s1 - s0), km * (s0 + s1 - s2 - s3))


@njit_inline
def mixer_squared(f, mx, my, mz, rp):
    """Inverse of :func:`rotor_wrench`: squared rotor speeds (rpm^2), before any clipping."""
    kf, km, d = rp[M_KF], rp[M_KM], rp[M_ARM]
    a = f / (4.0 * kf)
    bx = mx / (2.0 * d * kf)
    by = my / (2.0 * d * kf)
    c = mz / (4.0 * km)
    return a - by + c, a + by + c, a + bx - c, a - bx - c


@njit_inline
def command_speed(w2, rp):
    """Commanded speed of one rotor from its squared speed: clip at 0, root, clamp to limits.

    Returns ``(w_cmd, w_raw)`` where ``w_raw = sqrt(max(w2, 0))`` is the unclamped command
    (used for the saturation statistics).
    """
    raw = math.sqrt(w2 if w2 > 0.0 else 0.0)   # the select first: branch-free (sqrt speculated)
    return min(max(raw, rp[M_WMIN]), rp[M_WMAX]), raw


def hover_rpm(mass: float, g: float, rp: RotorParams) -> float:
    """Rotor speed at hover, ``sqrt(m g / (4 kF))`` (16 360 rpm for the paper's values)."""
    return math.sqrt(mass * g / (4.0 * rp.kF))
