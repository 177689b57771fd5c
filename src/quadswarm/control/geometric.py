"""Geometric SE(3) attitude control on one agent (Lee, Leok & McClamroch 2010; paper 002 eqs. 13-17).

Rotations are 9-vectors, row-major (``R[a, b] = r[3a + b]``).

* desired attitude from a thrust vector ``A`` and a yaw (eq. 17's ``R_i*``, x_C construction);
* errors (13)-(16): ``Psi = 1/2 tr(I - R*^T R)``, ``e_R = 1/2 vee(R*^T R - R^T R*)``,
  ``e_w = w - R^T R* w*``;
* torque (17): ``M = -kR e_R - kw e_w + w x J w - J (hat(w) R^T R* w* - R^T R* w*_dot)``.
"""

from __future__ import annotations

import math

from .._jit import njit, njit_inline
from .._vmath import select
from ..rotations import mat3_tn9


@njit_inline
def desired_attitude_t(ax, ay, az, cps, sps, fbx, fby, fbz, g):
    """``R*`` from the thrust vector ``A`` and the yaw (cos, sin), branch-free (the lane form).

    Assumption 4 guards (docs/paper-002.md, RECONSTRUCTED as memoryless): when ``|A|`` is
    below ``0.05 g`` (``g`` in m/s^2) the fallback direction ``(fbx, fby, fbz)`` (the reference thrust
    direction) is used; when ``z_B* || x_C`` the y_C construction (Morrell 2018) is used.

    Returns
    -------
    tuple of 10 float
        The guard flag (0 normal, 1 thrust-direction fallback used, 2 y_C construction used) and
        the 9 entries of ``R*`` (row-major).
    """
    na = math.sqrt(ax * ax + ay * ay + az * az)
    small = na < 0.05 * g
    ax, ay, az = select(small, fbx, ax), select(small, fby, ay), select(small, fbz, az)
    nb = math.sqrt(ax * ax + ay * ay + az * az)
    na = select(small, nb, na)
    # one division per normalisation, then multiplications (docs/architecture.md, "One division per normalisation")
    ina = 1.0 / na
    zx, zy, zz = ax * ina, ay * ina, az * ina
    yx, yy, yz = -zz * sps, zz * cps, zx * sps - zy * cps   # z x x_C
    ny = math.sqrt(yx * yx + yy * yy + yz * yz)
    normal = ny >= 1e-3
    iny = 1.0 / ny
    yx, yy, yz = yx * iny, yy * iny, yz * iny
    xx, xy, xz = yy * zz - yz * zy, yz * zx - yx * zz, yx * zy - yy * zx
    # y_C construction: x_B = y_C x z_B / |.|, y_C = (-sps, cps, 0); y_B = z_B x x_B
    ux, uy, uz = cps * zz, sps * zz, -sps * zy - cps * zx
    nx = math.sqrt(ux * ux + uy * uy + uz * uz)
    inx = 1.0 / nx
    ux, uy, uz = ux * inx, uy * inx, uz * inx
    vx, vy, vz = zy * uz - zz * uy, zz * ux - zx * uz, zx * uy - zy * ux
    xx, xy, xz = select(normal, xx, ux), select(normal, xy, uy), select(normal, xz, uz)
    yx, yy, yz = select(normal, yx, vx), select(normal, yy, vy), select(normal, yz, vz)
    flag = select(normal, select(small, 1.0, 0.0), 2.0)
    return flag, xx, yx, zx, xy, yy, zy, xz, yz, zz


@njit
def desired_attitude(ax, ay, az, cps, sps, fbx, fby, fbz, g, out):
    """:func:`desired_attitude_t` with ``R*`` written into ``out`` (9); returns the guard flag as an int."""
    d = desired_attitude_t(ax, ay, az, cps, sps, fbx, fby, fbz, g)
    for k in range(9):
        out[k] = d[1 + k]
    return int(d[0])


@njit_inline
def attitude_errors_t(r, rd, w, wd, wdd):
    """Errors (13)-(16) and the feed-forward terms of (17), as a tuple (the lane form).

    Parameters
    ----------
    r, rd : (9,) indexable of float
        Actual and desired rotations (row-major).
    w, wd, wdd : (3,) indexable of float
        Body rate, desired body rate and its derivative (rad/s, rad/s^2).

    Returns
    -------
    tuple of 13 float
        ``e_R (3), e_w (3, rad/s), Psi, q = R^T R* w* (3), s = R^T R* w*_dot (3)``.
    """
    # E = R*^T R
    e00, e01, e02, e10, e11, e12, e20, e21, e22 = mat3_tn9(rd, r)
    # R^T R* = E^T
    q0 = e00 * wd[0] + e10 * wd[1] + e20 * wd[2]
    q1 = e01 * wd[0] + e11 * wd[1] + e21 * wd[2]
    q2 = e02 * wd[0] + e12 * wd[1] + e22 * wd[2]
    # e_R = 1/2 vee(E - E^T)
    return (0.5 * (e21 - e12), 0.5 * (e02 - e20), 0.5 * (e10 - e01),
            w[0] - q0, w[1] - q1, w[2] - q2,
            0.5 * (3.0 - (e00 + e11 + e22)),
            q0, q1, q2,
            e00 * wdd[0] + e10 * wdd[1] + e20 * wdd[2],
            e01 * wdd[0] + e11 * wdd[1] + e21 * wdd[2],
            e02 * wdd[0] + e12 * wdd[1] + e22 * wdd[2])


@njit
def attitude_errors(r, rd, w, wd, wdd, out):
    """:func:`attitude_errors_t` written into ``out`` (13)."""
    e = attitude_errors_t(r, rd, w, wd, wdd)
    for k in range(13):
        out[k] = e[k]


@njit_inline
def geometric_torque(err, w, jm, k_r, k_w):
    """Torque law (17) from the output of :func:`attitude_errors`; ``jm`` row-major (9), N m."""
    wx, wy, wz = w[0], w[1], w[2]
    jw0 = jm[0] * wx + jm[1] * wy + jm[2] * wz
    jw1 = jm[3] * wx + jm[4] * wy + jm[5] * wz
    jw2 = jm[6] * wx + jm[7] * wy + jm[8] * wz
    q0, q1, q2 = err[7], err[8], err[9]
    # u = hat(w) q - s
    u0 = (wy * q2 - wz * q1) - err[10]
    u1 = (wz * q0 - wx * q2) - err[11]
    u2 = (wx * q1 - wy * q0) - err[12]
    m0 = -k_r * err[0] - k_w * err[3] + (wy * jw2 - wz * jw1) - (jm[0] * u0 + jm[1] * u1 + jm[2] * u2)
    m1 = -k_r * err[1] - k_w * err[4] + (wz * jw0 - wx * jw2) - (jm[3] * u0 + jm[4] * u1 + jm[5] * u2)
    m2 = -k_r * err[2] - k_w * err[5] + (wx * jw1 - wy * jw0) - (jm[6] * u0 + jm[7] * u1 + jm[8] * u2)
    return m0, m1, m2
