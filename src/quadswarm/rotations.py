"""Rotations, vectorised over any leading axes.

Frames (DESIGN Sec. 3): world ENU z-up, body FLU, ``R`` maps body to world coordinates,
angular velocity in body coordinates with ``Rdot = R hat(omega)``.

Euler conventions:

* ``zyx``: ``R = Rz(psi) Ry(theta) Rx(phi)`` -- paper 000 eq. (1);
* ``zxy``: ``R = Rz(psi) Rx(phi) Ry(theta)`` -- paper 002 eq. (2) (Mellinger & Kumar 2011).

Angles are ``[..., 3] = (phi, theta, psi)`` = (roll, pitch, yaw) in radians.

Two faces of one set of formulas: numpy functions vectorised over leading axes (analysis, set-up,
tests) and compiled scalar functions on row-major 9-vectors for the kernels (``R[a, b] = r[3a + b]``):
:func:`wrap`, :func:`wrap_select`, :func:`mat3_tn9` (``A^T B``), :func:`orthonormalize9`.  The control
and vehicle modules use these; ``tests/test_rotations.py`` checks the two faces agree.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import njit, njit_inline
from ._vmath import select

__all__ = [
    "hat",
    "vee",
    "rot_x",
    "rot_y",
    "rot_z",
    "euler_zyx_to_matrix",
    "matrix_to_euler_zyx",
    "euler_zxy_to_matrix",
    "matrix_to_euler_zxy",
    "orthonormalize",
    "so3_exp",
    "so3_log",
    "attitude_error",
    "psi_distance",
    "wrap_angle",
    "tilt_from_euler_zyx",
    "tilt_from_matrix",
    "wrap",
    "wrap_select",
    "mat3_tn9",
    "orthonormalize9",
    "orthonormalize9_t",
]


def hat(v: np.ndarray) -> np.ndarray:
    """Skew-symmetric matrix: ``hat(v) @ w == cross(v, w)``. ``(..., 3) -> (..., 3, 3)``."""
    v = np.asarray(v, dtype=float)
    z = np.zeros(v.shape[:-1])
    x, y, w = v[..., 0], v[..., 1], v[..., 2]
    return np.stack(
        [np.stack([z, -w, y], -1), np.stack([w, z, -x], -1), np.stack([-y, x, z], -1)], -2
    )


def vee(s: np.ndarray) -> np.ndarray:
    """Inverse of :func:`hat`: ``vee(S) = [S32, S13, S21]``. ``(..., 3, 3) -> (..., 3)``."""
    s = np.asarray(s, dtype=float)
    return np.stack([s[..., 2, 1], s[..., 0, 2], s[..., 1, 0]], -1)


def _rot(angle: np.ndarray, axis: int) -> np.ndarray:
    a = np.asarray(angle, dtype=float)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    if axis == 0:
        rows = [[o, z, z], [z, c, -s], [z, s, c]]
    elif axis == 1:
        rows = [[c, z, s], [z, o, z], [-s, z, c]]
    else:
        rows = [[c, -s, z], [s, c, z], [z, z, o]]
    return np.stack([np.stack(r, -1) for r in rows], -2)


def rot_x(a: np.ndarray) -> np.ndarray:
    """Elementary rotation about x, ``(...) -> (..., 3, 3)``."""
    return _rot(a, 0)


def rot_y(a: np.ndarray) -> np.ndarray:
    """Elementary rotation about y, ``(...) -> (..., 3, 3)``."""
    return _rot(a, 1)


def rot_z(a: np.ndarray) -> np.ndarray:
    """Elementary rotation about z, ``(...) -> (..., 3, 3)``."""
    return _rot(a, 2)


def euler_zyx_to_matrix(eta: np.ndarray) -> np.ndarray:
    """Paper 000 eq. (1): ``R = Rz(psi) Ry(theta) Rx(phi)``; ``(..., 3) -> (..., 3, 3)``."""
    eta = np.asarray(eta, dtype=float)
    return rot_z(eta[..., 2]) @ rot_y(eta[..., 1]) @ rot_x(eta[..., 0])


def matrix_to_euler_zyx(r: np.ndarray) -> np.ndarray:
    """Inverse of :func:`euler_zyx_to_matrix` for ``|theta| < pi/2``; ``(..., 3, 3) -> (..., 3)``."""
    r = np.asarray(r, dtype=float)
    phi = np.arctan2(r[..., 2, 1], r[..., 2, 2])
    theta = -np.arcsin(np.clip(r[..., 2, 0], -1.0, 1.0))
    psi = np.arctan2(r[..., 1, 0], r[..., 0, 0])
    return np.stack([phi, theta, psi], -1)


def euler_zxy_to_matrix(eta: np.ndarray) -> np.ndarray:
    """Paper 002 eq. (2): ``R = Rz(psi) Rx(phi) Ry(theta)``; ``(..., 3) -> (..., 3, 3)``."""
    eta = np.asarray(eta, dtype=float)
    return rot_z(eta[..., 2]) @ rot_x(eta[..., 0]) @ rot_y(eta[..., 1])


def matrix_to_euler_zxy(r: np.ndarray) -> np.ndarray:
    """Inverse of :func:`euler_zxy_to_matrix` for ``|phi| < pi/2`` (docs/paper-002.md)."""
    r = np.asarray(r, dtype=float)
    phi = np.arcsin(np.clip(r[..., 2, 1], -1.0, 1.0))
    theta = np.arctan2(-r[..., 2, 0], r[..., 2, 2])
    psi = np.arctan2(-r[..., 0, 1], r[..., 1, 1])
    return np.stack([phi, theta, psi], -1)


def orthonormalize(r: np.ndarray) -> np.ndarray:
    """Nearest rotation matrix (polar factor via SVD, ``U V^T`` with det +1); ``(..., 3, 3)``."""
    u, _, vt = np.linalg.svd(np.asarray(r, dtype=float))
    d = np.sign(np.linalg.det(u @ vt))
    u = u.copy()
    u[..., :, 2] *= d[..., None]
    return u @ vt


def so3_exp(w: np.ndarray) -> np.ndarray:
    """Rodrigues' formula ``exp(hat(w))``; ``(..., 3) -> (..., 3, 3)``."""
    w = np.asarray(w, dtype=float)
    th = np.linalg.norm(w, axis=-1)[..., None, None]
    k = hat(w)
    small = th < 1e-8
    ths = np.where(small, 1.0, th)
    a = np.where(small, 1.0 - th**2 / 6.0, np.sin(ths) / ths)
    b = np.where(small, 0.5 - th**2 / 24.0, (1.0 - np.cos(ths)) / ths**2)
    return np.eye(3) + a * k + b * (k @ k)


def so3_log(r: np.ndarray) -> np.ndarray:
    """Rotation vector ``vee(log R)`` with angle in [0, pi]; ``(..., 3, 3) -> (..., 3)``."""
    r = np.asarray(r, dtype=float)
    c = np.clip((np.trace(r, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0)
    th = np.arccos(c)
    v = vee(r - np.swapaxes(r, -1, -2)) / 2.0  # = sin(th) * axis
    s = np.sin(th)
    small = s < 1e-7
    scale = np.where(small, 1.0 + th**2 / 6.0, th / np.where(small, 1.0, s))
    out = v * scale[..., None]
    # near pi the antisymmetric part vanishes: recover the axis from the symmetric part
    near_pi = small & (th > 1.0)
    if np.any(near_pi):
        rs = r[near_pi]
        axis = np.empty((rs.shape[0], 3))
        for k, m in enumerate(rs):
            w_, vecs = np.linalg.eigh((m + m.T) / 2.0)
            axis[k] = vecs[:, np.argmax(w_)]
        out[near_pi] = axis * th[near_pi][:, None]
    return out


def attitude_error(r: np.ndarray, r_des: np.ndarray) -> np.ndarray:
    """Geometric attitude error ``e_R = 1/2 vee(R_d^T R - R^T R_d)`` (Lee et al. 2010, eq. 14 of 002)."""
    r = np.asarray(r, dtype=float)
    rd = np.asarray(r_des, dtype=float)
    m = np.swapaxes(rd, -1, -2) @ r
    return 0.5 * vee(m - np.swapaxes(m, -1, -2))


def psi_distance(r: np.ndarray, r_des: np.ndarray) -> np.ndarray:
    """Attitude error function ``Psi = 1/2 tr(I - R_d^T R)`` in [0, 2] (eq. 13 of 002)."""
    m = np.swapaxes(np.asarray(r_des, float), -1, -2) @ np.asarray(r, float)
    return 0.5 * (3.0 - np.trace(m, axis1=-2, axis2=-1))


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Wrap angles to (-pi, pi]."""
    a = np.asarray(a, dtype=float)
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


def tilt_from_euler_zyx(eta: np.ndarray) -> np.ndarray:
    """Tilt of the body z axis from vertical, ``acos(cos(phi) cos(theta))`` (Z-Y-X angles), ``(..., 3) -> (...)``."""
    a = np.asarray(eta, dtype=float)
    return np.arccos(np.clip(np.cos(a[..., 0]) * np.cos(a[..., 1]), -1.0, 1.0))


def tilt_from_matrix(r: np.ndarray) -> np.ndarray:
    """Tilt of the body z axis from vertical, ``acos(R_33)``, ``(..., 3, 3) -> (...)``."""
    return np.arccos(np.clip(np.asarray(r, dtype=float)[..., 2, 2], -1.0, 1.0))


# --------------------------------------------------------------------------- compiled scalar face
@njit
def wrap(a: float) -> float:
    """Wrap an angle to (-pi, pi] (cheap for angles already near that range); :func:`wrap_angle`.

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


@njit_inline
def wrap_select(a: float) -> float:
    """Wrap an angle to (-pi, pi] with a floor and a select (branch-free form of :func:`wrap`)."""
    a = a - 2.0 * math.pi * math.floor((a + math.pi) / (2.0 * math.pi))
    return select(a <= -math.pi, a + 2.0 * math.pi, a)


@njit_inline
def mat3_tn9(a, b):
    """The 9 entries of ``A^T B`` (row-major) for row-major 9-vectors ``a``, ``b``."""
    return (a[0] * b[0] + a[3] * b[3] + a[6] * b[6], a[0] * b[1] + a[3] * b[4] + a[6] * b[7],
            a[0] * b[2] + a[3] * b[5] + a[6] * b[8],
            a[1] * b[0] + a[4] * b[3] + a[7] * b[6], a[1] * b[1] + a[4] * b[4] + a[7] * b[7],
            a[1] * b[2] + a[4] * b[5] + a[7] * b[8],
            a[2] * b[0] + a[5] * b[3] + a[8] * b[6], a[2] * b[1] + a[5] * b[4] + a[8] * b[7],
            a[2] * b[2] + a[5] * b[5] + a[8] * b[8])


@njit_inline
def orthonormalize9_t(r):
    """Two Newton-Schulz iterations ``R <- R (3 I - R^T R) / 2`` on a row-major 9-vector (any indexable:
    an array or a tuple of lane values); returns the 9 entries of the projected ``R`` (a tuple).

    From the drift an RK4 step leaves (~1e-12) they converge quadratically to the polar factor
    ``U V^T``, so the result equals :func:`orthonormalize` (the SVD projection) to machine precision.
    """
    r0, r1, r2, r3, r4, r5, r6, r7, r8 = r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8]
    for _ in range(2):
        # m = R^T R
        m00 = r0 * r0 + r3 * r3 + r6 * r6
        m01 = r0 * r1 + r3 * r4 + r6 * r7
        m02 = r0 * r2 + r3 * r5 + r6 * r8
        m11 = r1 * r1 + r4 * r4 + r7 * r7
        m12 = r1 * r2 + r4 * r5 + r7 * r8
        m22 = r2 * r2 + r5 * r5 + r8 * r8
        # k = (3 I - m) / 2 (symmetric)
        k00, k11, k22 = (3.0 - m00) * 0.5, (3.0 - m11) * 0.5, (3.0 - m22) * 0.5
        k01, k02, k12 = -m01 * 0.5, -m02 * 0.5, -m12 * 0.5
        r0, r1, r2 = r0 * k00 + r1 * k01 + r2 * k02, r0 * k01 + r1 * k11 + r2 * k12, r0 * k02 + r1 * k12 + r2 * k22
        r3, r4, r5 = r3 * k00 + r4 * k01 + r5 * k02, r3 * k01 + r4 * k11 + r5 * k12, r3 * k02 + r4 * k12 + r5 * k22
        r6, r7, r8 = r6 * k00 + r7 * k01 + r8 * k02, r6 * k01 + r7 * k11 + r8 * k12, r6 * k02 + r7 * k12 + r8 * k22
    return r0, r1, r2, r3, r4, r5, r6, r7, r8


@njit
def orthonormalize9(r):
    """Project a nearly orthonormal row-major 9-vector onto SO(3), in place (:func:`orthonormalize9_t`)."""
    r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8] = orthonormalize9_t(r)
