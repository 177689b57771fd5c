"""Independent numpy reference of the paper-000 closed loop (one Python step at a time).

Written separately from the compiled kernel -- same equations, different code -- so it
serves two purposes: the baseline of ``throughput.py`` (a vectorised numpy-per-step
design over runs x agents) and a cross-check of the kernel's trajectories in the tests.

Supports the fixed-time (8), finite-time (34) and linear protocols with the continuous
controller (``control_rate_hz = None``) and all safeguards of the tracking layer.
"""

from __future__ import annotations

import numpy as np

from quadswarm.control import pid as T
from quadswarm.coordination import protocols as P
from quadswarm.vehicles import euler_drag as V


def _sig(x, g):
    return np.sign(x) * np.abs(x) ** g


def simulate_reference(rs, steps: int, dt: float) -> np.ndarray:
    """Integrate ``steps`` RK4 steps of a RunSet; returns the final state ``(R, N+1, 24)``."""
    x = rs.x0.copy()
    a = rs.topology.adjacency
    ii, jj = np.nonzero(a)
    w = a[ii, jj]
    off = rs.offsets
    cp, tp, vp = rs.coord, rs.track, rs.vehicle
    lead = rs.leader
    proto = cp[:, P.C_PROTOCOL].astype(int)

    def leader(t):
        d = lead(t, order=2)
        return d[0], d[1], d[2]

    def rhs(t, x):
        p0, v0, a0 = leader(t)
        ph = x[:, :, 12:15].copy()
        vh = x[:, :, 15:18].copy()
        ph[:, 0] = p0
        vh[:, 0] = v0
        dp = (ph[:, ii] - off[:, ii]) - (ph[:, jj] - off[:, jj])   # (R, E, 3)
        dv = vh[:, ii] - vh[:, jj]
        mu = cp[:, P.C_MU][:, None, None]
        g1 = cp[:, P.C_GAMMA1][:, None, None]
        g2 = cp[:, P.C_GAMMA2][:, None, None]

        def agg(v):
            out = np.zeros_like(ph)
            np.add.at(out, (slice(None), ii), w[None, :, None] * v)
            return out

        fixed = proto[:, None, None] == P.FIXED_TIME
        finite = proto[:, None, None] == P.FINITE_TIME
        lin = proto[:, None, None] == P.LINEAR
        sp_mu = agg(_sig(dp, mu))
        sp_nu = agg(_sig(dp, 2 - mu))
        sv_mu = agg(_sig(dv, mu))
        sv_nu = agg(_sig(dv, 2 - mu))
        c = lambda k: cp[:, k][:, None, None]  # noqa: E731
        vdot = np.where(fixed, -c(P.C_GV_MU) * sv_mu - c(P.C_GV_NU) * sv_nu,
                        np.where(finite, -c(P.C_K1) * agg(_sig(dp, g1)) - c(P.C_K2) * agg(_sig(dv, g2)),
                                 np.where(lin, -c(P.C_GV_MU) * agg(dv), 0.0)))
        pdot = np.where(fixed, vh - c(P.C_GP_MU) * sp_mu - c(P.C_GP_NU) * sp_nu,
                        np.where(finite, vh, np.where(lin, vh - c(P.C_GP_MU) * agg(dp), 0.0)))
        vdot = vdot + c(P.C_LEADER_FF) * a0
        # tracking (9)-(14)
        t_ = lambda k: tp[:, k][:, None]  # noqa: E731
        v_ = lambda k: vp[:, k][:, None]  # noqa: E731
        pos, vel, eta, rate = x[..., 0:3], x[..., 3:6], x[..., 6:9], x[..., 9:12]
        ip, ia = x[..., 18:21], x[..., 21:24]
        e = ph - pos
        u_vec = (t_(T.T_KP)[..., None] * e + t_(T.T_KI)[..., None] * ip
                 + t_(T.T_KD)[..., None] * (vh - vel) + t_(T.T_FF)[..., None] * vdot)
        m = v_(V.V_MASS)
        bx = u_vec[..., 0] + v_(V.V_K1) / m * vel[..., 0]
        by = u_vec[..., 1] + v_(V.V_K2) / m * vel[..., 1]
        bz = np.maximum(u_vec[..., 2] + v_(V.V_G) + v_(V.V_K3) / m * vel[..., 2], t_(T.T_UZ_MIN))
        tilt = t_(T.T_TILT_MAX)
        h = np.hypot(bx, by)
        hmax = np.tan(tilt) * bz
        scale = np.where((tilt > 0) & (h > hmax), hmax / np.where(h > 0, h, 1.0), 1.0)
        bx, by = bx * scale, by * scale
        nb = np.sqrt(bx**2 + by**2 + bz**2)
        u = m * nb
        psi_d = t_(T.T_PSI_D)
        phi_d = np.arcsin(np.clip((bx * np.sin(psi_d) - by * np.cos(psi_d)) / nb, -1, 1))
        th_d = np.arctan2(bx * np.cos(psi_d) + by * np.sin(psi_d), bz)
        e_eta = np.stack([phi_d - eta[..., 0], th_d - eta[..., 1],
                          np.pi - np.mod(np.pi - (psi_d - eta[..., 2]), 2 * np.pi)], -1)
        ua = (t_(T.T_KP_ATT)[..., None] * e_eta + t_(T.T_KI_ATT)[..., None] * ia
              - t_(T.T_KD_ATT)[..., None] * rate)
        ix, iy, iz, la, cy = v_(V.V_IX), v_(V.V_IY), v_(V.V_IZ), v_(V.V_ARM), v_(V.V_CYAW)
        p_, q_, r_ = rate[..., 0], rate[..., 1], rate[..., 2]
        tau0 = ix / la * (ua[..., 0] - (iy - iz) / ix * q_ * r_ + v_(V.V_K4) * la / ix * p_)
        tau1 = iy / la * (ua[..., 1] - (iz - ix) / iy * p_ * r_ + v_(V.V_K5) * la / iy * q_)
        tau2 = iz / cy * (ua[..., 2] - (ix - iy) / iz * p_ * q_ + v_(V.V_K6) / iz * r_)
        clamp = t_(T.T_INT_CLAMP)[..., None]
        dip = np.where((np.abs(ip) >= clamp) & (ip * e > 0), 0.0, e)
        aclamp = t_(T.T_ATT_INT_CLAMP)[..., None]
        dia = np.where((np.abs(ia) >= aclamp) & (ia * e_eta > 0), 0.0, e_eta)
        # plant (3)-(4)
        ph_, th_, ps_ = eta[..., 0], eta[..., 1], eta[..., 2]
        um = u / m
        acc = np.stack([
            um * (np.cos(ph_) * np.sin(th_) * np.cos(ps_) + np.sin(ph_) * np.sin(ps_)) - v_(V.V_K1) / m * vel[..., 0],
            um * (np.cos(ph_) * np.sin(th_) * np.sin(ps_) - np.sin(ph_) * np.cos(ps_)) - v_(V.V_K2) / m * vel[..., 1],
            um * np.cos(ph_) * np.cos(th_) - v_(V.V_G) - v_(V.V_K3) / m * vel[..., 2]], -1)
        ang = np.stack([
            (iy - iz) / ix * q_ * r_ - v_(V.V_K4) * la / ix * p_ + la / ix * tau0,
            (iz - ix) / iy * p_ * r_ - v_(V.V_K5) * la / iy * q_ + la / iy * tau1,
            (ix - iy) / iz * p_ * q_ - v_(V.V_K6) / iz * r_ + cy / iz * tau2], -1)
        dx = np.concatenate([vel, acc, rate, ang, pdot, vdot, dip, dia], -1)
        dx[:, 0] = 0.0
        return dx

    for s in range(steps):
        t = s * dt
        k1 = rhs(t, x)
        k2 = rhs(t + dt / 2, x + dt / 2 * k1)
        k3 = rhs(t + dt / 2, x + dt / 2 * k2)
        k4 = rhs(t + dt, x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        p0, v0, _ = leader(t + dt)
        x[:, 0, 0:3] = p0
        x[:, 0, 3:6] = v0
        x[:, 0, 12:15] = p0
        x[:, 0, 15:18] = v0
    return x
