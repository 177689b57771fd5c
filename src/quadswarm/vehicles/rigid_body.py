"""Rigid-body quadrotor on SO(3): paper 002 eq. (3), with the rotor chain of docs/paper-002.md.

Per-agent state (22 values)::

    0:3   p      position, m (world, z up)
    3:6   v      velocity, m/s
    6:15  R      rotation body -> world, row-major (R[a, b] at 6 + 3a + b)
    15:18 omega  body angular velocity, rad/s
    18:22 w      rotor speeds, rpm

Dynamics (eq. 3): ``p_ddot = -g e3 + (f/m) R e3``, ``R_dot = R hat(omega)``,
``J omega_dot + omega x J omega = M``.  With the motor model on, ``(f, M)`` come from the
rotor speeds and ``w_dot = (w_cmd - w)/tau``; with it off, ``(f, M)`` are applied directly.
Options (off by default): quadratic drag ``-0.1 pi d^2 |v| v`` (N) and a floor at z = 0.
``R`` is re-orthonormalised after every step (:func:`orthonormalize_inplace`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._jit import njit, njit_inline
from .._vmath import select
from ..rotations import orthonormalize9
from .motors import M_ARM, M_TAU, RotorParams, rotor_wrench

N_STATE = 22
S_POS, S_VEL, S_ROT, S_OMEGA, S_ROTOR = 0, 3, 6, 15, 18

# columns of a rigid-body parameter row
B_MASS = 0
B_G = 1
B_J = 2       # 9 entries, row-major inertia, kg m^2
B_JINV = 11   # 9 entries, inverse inertia
B_DRAG = 20   # 1.0: quadratic drag on
B_FLOOR = 21  # 1.0: floor at z = 0
B_MOTORS = 22  # 1.0: rotor model on
B_ARM = 23    # arm length d, m (the drag option's reference length)
B_YAW_MODE = 24  # yaw-rate formula of a prescribed (flat) agent's feed-forward (control.flatness YAW_*)
B_CD = 25     # 3 entries: parasitic drag coefficients c_Dx, c_Dy, c_Dz (body axes), N / (m/s)^2
N_BODY = 28


@dataclass(frozen=True)
class RigidBodyParams:
    """Physical parameters of eq. (3) (paper 002 Sec. 5; J from the so3 simulator, docs/paper-002.md)."""

    mass: float = 0.98                                            # kg
    g: float = 9.81                                               # m/s^2
    inertia: tuple[tuple[float, float, float], ...] = ((2.64e-3, 0, 0), (0, 2.64e-3, 0), (0, 0, 4.96e-3))
    drag: bool = False
    floor: bool = False
    motors: bool = True
    rotor: RotorParams = RotorParams()
    yaw_mode: int = 0                                             # control.flatness.YAW_EXACT
    parasitic_drag: tuple[float, float, float] = (0.0, 0.0, 0.0)  # c_D per body axis, N / (m/s)^2

    def row(self) -> np.ndarray:
        """Body parameter row, shape ``(N_BODY,)``."""
        j = np.asarray(self.inertia, float)
        return np.concatenate([[self.mass, self.g], j.ravel(), np.linalg.inv(j).ravel(),
                               [float(self.drag), float(self.floor), float(self.motors), self.rotor.arm_length,
                                float(self.yaw_mode)], np.asarray(self.parasitic_drag, float)])


@njit
def body_wrench(x, f, mx, my, mz, bp, rp):
    """The wrench acting on the body: from the rotor speeds (motors on) or the inputs (off)."""
    if bp[B_MOTORS] != 0.0:
        return rotor_wrench(x[S_ROTOR], x[S_ROTOR + 1], x[S_ROTOR + 2], x[S_ROTOR + 3], rp)
    return f, mx, my, mz


@njit_inline
def body_derivative_t(x, ft, tx, ty, tz, d, bp):
    """Eq. (3) in still air: :func:`body_derivative_air_t` with zero wind."""
    return body_derivative_air_t(x, ft, tx, ty, tz, (0.0, 0.0, 0.0), d, bp)


@njit_inline
def body_derivative_air_t(x, ft, tx, ty, tz, wind, d, bp):
    """:func:`body_derivative_aero_t` with no force besides the thrust."""
    return body_derivative_aero_t(x, ft, tx, ty, tz, (0.0, 0.0, 0.0), wind, d, bp)


@njit_inline
def body_derivative_aero_t(x, ft, tx, ty, tz, fb, wind, d, bp):
    """Eq. (3) for one vehicle under the body wrench ``(ft, tx, ty, tz)`` (N, N m), as a tuple.

    ``fb`` (3, N, body axes) is a force besides the thrust (the rotors' drag, ``actuator.force``), acting
    as ``R fb / m`` (zeros add exact zeros).

    Drag acts on the velocity relative to the air ``u = v - wind`` (``wind`` m/s, 3; docs/robustness.md):
    the optional sphere drag ``-0.1 pi d^2 |u| u`` (``drag``) and the parasitic drag of RotorPy's multirotor,
    ``R (-|u| diag(c_D) R^T u)`` (``B_CD``; 0 by default, when it adds exact zeros).

    Parameters
    ----------
    x : (>=18,) indexable of float
        State (module docstring): an array row, or a tuple of lane values.
    ft, tx, ty, tz : float
        Thrust (N) along z_B and body torque (N m).
    d : float
        Arm length (m), the drag option's reference length.
    bp
        Body parameter row (indexable).

    Returns
    -------
    tuple of 18 float
        Time derivative of p (m/s), v (m/s^2), R (row-major, 1/s) and omega (rad/s^2).
    """
    m = bp[B_MASS]
    im = 1.0 / m                  # loop-invariant in a lane loop: hoisted, no division per lane
    a = ft * im
    vx, vy, vz = x[3], x[4], x[5]
    ux, uy, uz = vx - wind[0], vy - wind[1], vz - wind[2]
    r00, r01, r02 = x[S_ROT], x[S_ROT + 1], x[S_ROT + 2]
    r10, r11, r12 = x[S_ROT + 3], x[S_ROT + 4], x[S_ROT + 5]
    r20, r21, r22 = x[S_ROT + 6], x[S_ROT + 7], x[S_ROT + 8]
    # thrust along z_B = third column of R
    ax = a * x[S_ROT + 2]
    ay = a * x[S_ROT + 5]
    az = a * x[S_ROT + 8] - bp[B_G]
    sp = math.sqrt(ux * ux + uy * uy + uz * uz)
    drag = bp[B_DRAG] != 0.0
    k = select(drag, -0.1 * math.pi * d * d * sp * im, 0.0)
    ax = select(drag, ax + k * ux, ax)
    ay = select(drag, ay + k * uy, ay)
    az = select(drag, az + k * uz, az)
    # parasitic drag in body axes: D_b = -|u| diag(c_D) R^T u, acting as R D_b
    q0 = -sp * bp[B_CD] * (r00 * ux + r10 * uy + r20 * uz) * im
    q1 = -sp * bp[B_CD + 1] * (r01 * ux + r11 * uy + r21 * uz) * im
    q2 = -sp * bp[B_CD + 2] * (r02 * ux + r12 * uy + r22 * uz) * im
    ax = ax + (r00 * q0 + r01 * q1 + r02 * q2)
    ay = ay + (r10 * q0 + r11 * q1 + r12 * q2)
    az = az + (r20 * q0 + r21 * q1 + r22 * q2)
    f0, f1, f2 = fb[0] * im, fb[1] * im, fb[2] * im
    ax = ax + (r00 * f0 + r01 * f1 + r02 * f2)
    ay = ay + (r10 * f0 + r11 * f1 + r12 * f2)
    az = az + (r20 * f0 + r21 * f1 + r22 * f2)
    wx, wy, wz = x[S_OMEGA], x[S_OMEGA + 1], x[S_OMEGA + 2]
    # R_dot = R hat(omega)
    # J omega_dot = M - omega x J omega
    j = bp
    jw0 = j[B_J] * wx + j[B_J + 1] * wy + j[B_J + 2] * wz
    jw1 = j[B_J + 3] * wx + j[B_J + 4] * wy + j[B_J + 5] * wz
    jw2 = j[B_J + 6] * wx + j[B_J + 7] * wy + j[B_J + 8] * wz
    g0 = tx - (wy * jw2 - wz * jw1)
    g1 = ty - (wz * jw0 - wx * jw2)
    g2 = tz - (wx * jw1 - wy * jw0)
    ji = B_JINV
    return (vx, vy, vz, ax, ay, az,
            r01 * wz - r02 * wy, r02 * wx - r00 * wz, r00 * wy - r01 * wx,
            r11 * wz - r12 * wy, r12 * wx - r10 * wz, r10 * wy - r11 * wx,
            r21 * wz - r22 * wy, r22 * wx - r20 * wz, r20 * wy - r21 * wx,
            bp[ji] * g0 + bp[ji + 1] * g1 + bp[ji + 2] * g2,
            bp[ji + 3] * g0 + bp[ji + 4] * g1 + bp[ji + 5] * g2,
            bp[ji + 6] * g0 + bp[ji + 7] * g1 + bp[ji + 8] * g2)


@njit
def body_derivative(x, ft, tx, ty, tz, d, bp, out, wind=(0.0, 0.0, 0.0), fb=(0.0, 0.0, 0.0)):
    """:func:`body_derivative_aero_t` written into ``out[0:18]`` (the reference engine's row form)."""
    dx = body_derivative_aero_t(x, ft, tx, ty, tz, fb, wind, d, bp)
    for k in range(18):
        out[k] = dx[k]


@njit
def derivative(x, f, mx, my, mz, wc0, wc1, wc2, wc3, bp, rp, out):
    """Right-hand side of eq. (3) and the motor lag for one vehicle (:func:`body_derivative` + the lag).

    Parameters
    ----------
    x : (>=22,) float
        State (module docstring).
    f, mx, my, mz : float
        Thrust (N) and body torque (N m); used only when the rotor model is off.
    wc0..wc3 : float
        Commanded rotor speeds (rpm), clamped; used only when the rotor model is on.
    bp, rp
        Body and rotor parameter rows.
    out : (>=22,) float
        Written: time derivative in columns 0:22.
    """
    ft, tx, ty, tz = body_wrench(x, f, mx, my, mz, bp, rp)
    body_derivative(x, ft, tx, ty, tz, rp[M_ARM], bp, out)
    if bp[B_MOTORS] != 0.0:
        tau = rp[M_TAU]
        out[S_ROTOR] = (wc0 - x[S_ROTOR]) / tau
        out[S_ROTOR + 1] = (wc1 - x[S_ROTOR + 1]) / tau
        out[S_ROTOR + 2] = (wc2 - x[S_ROTOR + 2]) / tau
        out[S_ROTOR + 3] = (wc3 - x[S_ROTOR + 3]) / tau
    else:
        for k in range(4):
            out[S_ROTOR + k] = 0.0


@njit
def orthonormalize_inplace(x):
    """Project ``R`` (columns 6:15) onto SO(3): :func:`quadswarm.rotations.orthonormalize9`."""
    orthonormalize9(x[S_ROT:S_ROT + 9])


@njit
def apply_floor(x):
    """Floor at z = 0: if below and descending, set ``z = v_z = 0``."""
    if x[2] < 0.0 and x[5] < 0.0:
        x[2] = 0.0
        x[5] = 0.0
