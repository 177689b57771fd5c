"""Differential-flatness map of the swarm: paper 002 eqs. (8)-(12) (docs/paper-002.md).

Flat outputs: the leader position ``p0`` (derivatives 0..4), the formation vectors ``h_i``
(derivatives 0..4, ``h_0 = 0``) and the yaws ``psi_i`` (derivatives 0..2).  For agent i

* eq. (8): ``p_i = p0 + h_i``, ``v_i = p0' + h_i'``, ``c_vec = p0'' + h_i'' + g e3``;
* eq. (9) (RECONSTRUCTED, Z-X-Y / x_C construction): ``c = |c_vec|``, ``z_B = c_vec / c``,
  ``x_C = (cos psi, sin psi, 0)``, ``y_B = z_B x x_C / |.|``, ``x_B = y_B x z_B``;
* eq. (10): ``h_w = (c_vec' - (z_B . c_vec') z_B) / c``, ``p = -h_w . y_B``, ``q = h_w . x_B``;
  the yaw rate ``r`` exact (default) ``r = (p (z_B . x_C) + psi' (y_B . y_C)) / (x_B . x_C)`` or
  Mellinger's approximation ``r = psi' z_B . e3``;
* eq. (11): ``h_w' = (1/c)[c_vec'' - (z_B . c_vec'' + c |h_w|^2) z_B - 2 (z_B . c_vec') h_w]
  - w_W x (w_W x z_B)``, ``omega_dot = (-h_w' . y_B, h_w' . x_B, r_dot)``;
  ``M = J omega_dot + omega x J omega``.

Singularities (Assumption 4): ``c_vec = 0`` and ``z_B || x_C``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .._jit import njit, njit_inline
from .._vmath import select

YAW_EXACT = 0
YAW_MELLINGER = 1

# layout of the output vector of :func:`flat_agent`
F_R = 0        # 9, row-major R
F_OMEGA = 9    # 3, body rates
F_OMEGA_DOT = 12  # 3
F_C = 15       # mass-normalised thrust, m/s^2
F_M = 16       # 3, torque, N m
N_FLAT = 19


@njit
def flat_agent(acc, jerk, snap, psi, dpsi, ddpsi, g, jm, yaw_mode, out):
    """Eqs. (9)-(11) for one agent from its flat derivatives: :func:`flat_agent_trig` with
    ``cos psi, sin psi`` evaluated here (the other arguments and the return value are the same)."""
    return flat_agent_trig(acc, jerk, snap, math.cos(psi), math.sin(psi), dpsi, ddpsi, g, jm, yaw_mode, out)


@njit
def flat_agent_trig(acc, jerk, snap, cps, sps, dpsi, ddpsi, g, jm, yaw_mode, out):
    """Eqs. (9)-(11) for one agent from its flat derivatives and the yaw's cosine and sine
    (:func:`flat_agent_t` written into ``out``).

    Parameters
    ----------
    acc, jerk, snap : (3,) float
        ``p0'' + h_i''`` (m/s^2), ``p0''' + h_i'''`` (m/s^3), ``p0'''' + h_i''''`` (m/s^4).
    cps, sps : float
        ``cos psi``, ``sin psi`` of the yaw reference (the composed loop evaluates them once
        per run, signal ``plan.yaw_trig``, instead of once per law and RK4 stage).
    dpsi, ddpsi : float
        Yaw derivatives (rad/s, rad/s^2).
    g : float
        Gravity, m/s^2.
    jm : (9,) float
        Inertia, row-major (kg m^2).
    yaw_mode : int
        ``YAW_EXACT`` or ``YAW_MELLINGER``.
    out : (N_FLAT,) float
        Written: R (9, row-major), omega (3), omega_dot (3), c, M (3).

    Returns
    -------
    bool
        False where Assumption 4 fails (``c_vec = 0`` or ``z_B || x_C``); ``out`` is then NaN.
    """
    f = flat_agent_t(acc, jerk, snap, cps, sps, dpsi, ddpsi, g, jm, yaw_mode)
    for k in range(N_FLAT):
        out[k] = f[1 + k]
    return f[0] != 0.0


@njit_inline
def flat_agent_t(acc, jerk, snap, cps, sps, dpsi, ddpsi, g, jm, yaw_mode):
    """Eqs. (9)-(11) of one agent as a branch-free function of scalars (the lane form).

    Arguments as :func:`flat_agent_trig` (any indexables: array rows or tuples of lane values).
    Returns a tuple of ``1 + N_FLAT`` floats: ``ok`` (1.0, or 0.0 where Assumption 4 fails and the
    rest is NaN), then R (9, row-major), omega (3, rad/s), omega_dot (3, rad/s^2), c (m/s^2),
    M (3, N m).
    """
    exact = yaw_mode == YAW_EXACT
    cx, cy, cz = acc[0], acc[1], acc[2] + g
    c = math.sqrt(cx * cx + cy * cy + cz * cz)
    ic = 1.0 / c                       # one division, multiplications after (docs/architecture.md)
    zx, zy, zz = cx * ic, cy * ic, cz * ic
    # y_B = z_B x x_C / |.|, x_C = (cps, sps, 0)
    yx, yy, yz = -zz * sps, zz * cps, zx * sps - zy * cps
    ny = math.sqrt(yx * yx + yy * yy + yz * yz)
    bad = (c == 0.0) | (ny < 1e-12)
    iny = 1.0 / ny
    yx, yy, yz = yx * iny, yy * iny, yz * iny
    # x_B = y_B x z_B
    xx, xy, xz = yy * zz - yz * zy, yz * zx - yx * zz, yx * zy - yy * zx
    jx, jy, jz = jerk[0], jerk[1], jerk[2]
    zj = zx * jx + zy * jy + zz * jz
    hx, hy, hz = (jx - zj * zx) * ic, (jy - zj * zy) * ic, (jz - zj * zz) * ic
    p = -(hx * yx + hy * yy + hz * yz)
    q = hx * xx + hy * xy + hz * xz
    zxc = zx * cps + zy * sps          # z_B . x_C
    xxc = xx * cps + xy * sps          # x_B . x_C
    yyc = -yx * sps + yy * cps         # y_B . y_C
    ixxc = 1.0 / xxc
    r = select(exact, (p * zxc + dpsi * yyc) * ixxc, dpsi * zz)
    # w_W = p x_B + q y_B + r z_B
    wx = p * xx + q * yx + r * zx
    wy = p * xy + q * yy + r * zy
    wz = p * xz + q * yz + r * zz
    sx, sy, sz = snap[0], snap[1], snap[2]
    zs = zx * sx + zy * sy + zz * sz
    hh = hx * hx + hy * hy + hz * hz
    # w_W x (w_W x z_B) = w_W (w_W . z_B) - z_B |w_W|^2
    wz_dot = wx * zx + wy * zy + wz * zz
    ww = wx * wx + wy * wy + wz * wz
    k1 = zs + c * hh
    dhx = (sx - k1 * zx - 2.0 * zj * hx) * ic - (wx * wz_dot - zx * ww)
    dhy = (sy - k1 * zy - 2.0 * zj * hy) * ic - (wy * wz_dot - zy * ww)
    dhz = (sz - k1 * zz - 2.0 * zj * hz) * ic - (wz * wz_dot - zz * ww)
    dp = -(dhx * yx + dhy * yy + dhz * yz)
    dq = dhx * xx + dhy * xy + dhz * xz
    # exact yaw rate: x_B_dot = w_W x x_B etc.; x_C_dot = dpsi y_C; y_C_dot = -dpsi x_C
    # (only the x, y components enter, since x_C and y_C lie in the horizontal plane)
    dzx, dzy = wy * zz - wz * zy, wz * zx - wx * zz
    dxx, dxy = wy * xz - wz * xy, wz * xx - wx * xz
    dyx, dyy = wy * yz - wz * yy, wz * yx - wx * yz
    dzxc = dzx * cps + dzy * sps + dpsi * (-zx * sps + zy * cps)      # d/dt (z_B . x_C)
    dyyc = -dyx * sps + dyy * cps - dpsi * (yx * cps + yy * sps)      # d/dt (y_B . y_C)
    dxxc = dxx * cps + dxy * sps + dpsi * (-xx * sps + xy * cps)      # d/dt (x_B . x_C)
    dr = select(exact, (dp * zxc + p * dzxc + ddpsi * yyc + dpsi * dyyc - r * dxxc) * ixxc, ddpsi * zz)
    jw0 = jm[0] * p + jm[1] * q + jm[2] * r
    jw1 = jm[3] * p + jm[4] * q + jm[5] * r
    jw2 = jm[6] * p + jm[7] * q + jm[8] * r
    m0 = jm[0] * dp + jm[1] * dq + jm[2] * dr + (q * jw2 - r * jw1)
    m1 = jm[3] * dp + jm[4] * dq + jm[5] * dr + (r * jw0 - p * jw2)
    m2 = jm[6] * dp + jm[7] * dq + jm[8] * dr + (p * jw1 - q * jw0)
    nan = np.nan
    # R = [x_B y_B z_B] (columns), row-major
    return (select(bad, 0.0, 1.0),
            select(bad, nan, xx), select(bad, nan, yx), select(bad, nan, zx), select(bad, nan, xy),
            select(bad, nan, yy), select(bad, nan, zy), select(bad, nan, xz), select(bad, nan, yz),
            select(bad, nan, zz), select(bad, nan, p), select(bad, nan, q), select(bad, nan, r),
            select(bad, nan, dp), select(bad, nan, dq), select(bad, nan, dr), select(bad, nan, c),
            select(bad, nan, m0), select(bad, nan, m1), select(bad, nan, m2))


@njit
def _reverse_batch(p0d, hd, psid, g, jm, yaw_mode, out):
    acc = np.empty(3)
    jerk = np.empty(3)
    snap = np.empty(3)
    for n in range(p0d.shape[0]):
        for k in range(3):
            acc[k] = p0d[n, 2, k] + hd[n, 2, k]
            jerk[k] = p0d[n, 3, k] + hd[n, 3, k]
            snap[k] = p0d[n, 4, k] + hd[n, 4, k]
        flat_agent(acc, jerk, snap, psid[n, 0], psid[n, 1], psid[n, 2], g, jm, yaw_mode, out[n])


@dataclass(frozen=True)
class SwarmFlatness:
    """The flat system of the swarm, shaped like python-control's ``flatsys``.

    ``reverse(flat) -> (state, input)`` maps flat outputs to states and inputs (eq. 12);
    ``forward(state, input) -> flat`` recovers the flat outputs where they are defined.
    """

    inertia: np.ndarray = field(default_factory=lambda: np.diag([2.64e-3, 2.64e-3, 4.96e-3]))  # kg m^2
    g: float = 9.81
    yaw_mode: str = "exact"  # or "mellinger"

    def reverse(self, p0: np.ndarray, h: np.ndarray, psi: np.ndarray) -> dict[str, np.ndarray]:
        """Flat outputs -> states and inputs, vectorised over leading axes.

        Parameters
        ----------
        p0 : (..., 5, 3)
            Leader position and its derivatives 0..4 (m, m/s, ...).
        h : (..., 5, 3)
            Formation vector ``h_i`` and derivatives 0..4 (zero for the leader).
        psi : (..., 3)
            Yaw and derivatives 0..2.

        Returns
        -------
        dict with ``p (...,3), v (...,3), R (...,3,3), omega (...,3), omega_dot (...,3),
        c (...), M (...,3), ok (...)`` (``ok`` False where Assumption 4 fails).
        """
        p0, h, psi = np.broadcast_arrays(np.asarray(p0, float), np.asarray(h, float),
                                         np.asarray(psi, float)[..., None, :])
        psi = psi[..., 0, :]
        shape = p0.shape[:-2]
        a = np.array(p0.reshape(-1, 5, 3), dtype=float)   # copies: inputs may be broadcast views
        b = np.array(h.reshape(-1, 5, 3), dtype=float)
        y = np.array(psi.reshape(-1, 3), dtype=float)
        out = np.empty((a.shape[0], N_FLAT))
        mode = YAW_EXACT if self.yaw_mode == "exact" else YAW_MELLINGER
        _reverse_batch(a, b, y, float(self.g), np.ascontiguousarray(self.inertia, float).ravel(), mode, out)
        out = out.reshape(*shape, N_FLAT)
        return {
            "p": (p0[..., 0, :] + h[..., 0, :]), "v": (p0[..., 1, :] + h[..., 1, :]),
            "R": out[..., F_R:F_R + 9].reshape(*shape, 3, 3), "omega": out[..., F_OMEGA:F_OMEGA + 3],
            "omega_dot": out[..., F_OMEGA_DOT:F_OMEGA_DOT + 3], "c": out[..., F_C],
            "M": out[..., F_M:F_M + 3], "ok": np.isfinite(out[..., F_C]),
        }

    def forward(self, p: np.ndarray, v: np.ndarray, R: np.ndarray, omega: np.ndarray, c: np.ndarray,
                leader_index: int = 0) -> dict[str, np.ndarray]:
        """States and thrust -> flat outputs up to the orders they determine.

        Parameters
        ----------
        p, v : (..., N+1, 3)
            Positions and velocities of all agents (agent ``leader_index`` is the leader).
        R : (..., N+1, 3, 3)
        omega : (..., N+1, 3)
            Body rates.
        c : (..., N+1)
            Mass-normalised thrust, m/s^2.

        Returns
        -------
        dict with ``p0 (..., 3, 3)`` (leader position, velocity, acceleration), ``h (..., N+1, 3, 3)``
        (formation vectors and derivatives 0..2), ``psi (..., N+1, 2)`` (yaw, yaw rate), Z-X-Y yaw.
        """
        p, v, R = np.asarray(p, float), np.asarray(v, float), np.asarray(R, float)
        omega, c = np.asarray(omega, float), np.asarray(c, float)
        acc = c[..., None] * R[..., :, 2] - np.array([0.0, 0.0, self.g])
        lead = np.stack([p[..., leader_index, :], v[..., leader_index, :], acc[..., leader_index, :]], -2)
        h = np.stack([p, v, acc], -2) - lead[..., None, :, :]
        from ..rotations import matrix_to_euler_zxy
        phi, theta, psi = np.moveaxis(matrix_to_euler_zxy(R), -1, 0)
        # Z-X-Y Euler rates: omega = [c_th, 0, -c_phi s_th; 0, 1, s_phi; s_th, 0, c_phi c_th] [phid, thd, psid]
        wx, wz = omega[..., 0], omega[..., 2]
        psid = (wz * np.cos(theta) - wx * np.sin(theta)) / np.cos(phi)
        return {"p0": lead, "h": h, "psi": np.stack([psi, psid], -1)}
