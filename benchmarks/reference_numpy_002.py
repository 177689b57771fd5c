"""Independent numpy reference of the paper-002 closed loop (one Python step at a time).

Same equations as the compiled kernel (flatness feed-forward, distributed law (17)-(18),
mixer, motor lag, rigid body (3)), written separately with numpy arrays over all runs and
agents, and the SVD for re-orthonormalisation.  Used as the baseline of ``throughput.py``
and by ``tests/sim/test_reference_agreement_002.py``.  Tracked leader, exact yaw rate,
continuous controller, no drag/floor.
"""

from __future__ import annotations

import numpy as np

from quadswarm.planning.polynomial import PiecewisePolynomial


def _cross(a, b):
    return np.cross(a, b)


def _dot(a, b):
    return np.sum(a * b, axis=-1, keepdims=True)


def _flat(acc, jerk, snap, psi, dpsi, ddpsi, g, J):
    """Vectorised eqs. (9)-(11): returns omega, omega_dot (..., 3) (exact yaw rate)."""
    cv = acc + np.array([0.0, 0.0, g])
    c = np.linalg.norm(cv, axis=-1, keepdims=True)
    zb = cv / c
    xc = np.stack([np.cos(psi), np.sin(psi), np.zeros_like(psi)], -1)
    yc = np.stack([-np.sin(psi), np.cos(psi), np.zeros_like(psi)], -1)
    yb = _cross(zb, xc)
    yb /= np.linalg.norm(yb, axis=-1, keepdims=True)
    xb = _cross(yb, zb)
    hw = (jerk - _dot(zb, jerk) * zb) / c
    p = -_dot(hw, yb)
    q = _dot(hw, xb)
    dp_, ddp = dpsi[..., None], ddpsi[..., None]
    r = (p * _dot(zb, xc) + dp_ * _dot(yb, yc)) / _dot(xb, xc)
    ww = p * xb + q * yb + r * zb
    dh = ((snap - (_dot(zb, snap) + c * _dot(hw, hw)) * zb - 2 * _dot(zb, jerk) * hw) / c
          - _cross(ww, _cross(ww, zb)))
    dpp = -_dot(dh, yb)
    dq = _dot(dh, xb)
    dxc, dyc = dp_ * yc, -dp_ * xc
    dzb, dxb, dyb = _cross(ww, zb), _cross(ww, xb), _cross(ww, yb)
    dr = (dpp * _dot(zb, xc) + p * (_dot(dzb, xc) + _dot(zb, dxc)) + ddp * _dot(yb, yc)
          + dp_ * (_dot(dyb, yc) + _dot(yb, dyc)) - r * (_dot(dxb, xc) + _dot(xb, dxc))) / _dot(xb, xc)
    return np.concatenate([p, q, r], -1), np.concatenate([dpp, dq, dr], -1)


def simulate_reference_002(rs, steps: int, dt: float) -> np.ndarray:
    """Integrate ``steps`` RK4 steps of a run set of the paper-002 composition (distributed law, SE(3),
    rotors, rigid body; ``quadswarm.scenarios.build.RunSet``); returns the final state ``(R, N+1, 22)``."""
    from quadswarm.vehicles.models import rigid_body_params
    x = rs.x0.copy()
    n1 = x.shape[1]
    a = rs.topology.adjacency
    params = rigid_body_params(rs.runs[0].scenario)
    g = params.g
    m = params.mass
    J = np.asarray(params.inertia, float)
    Ji = np.linalg.inv(J)
    rp = params.rotor
    kF, kM, d, tau = rp.kF, rp.kM, rp.arm_length, rp.time_constant
    gains = np.array([[r.scenario.position_law.kp, r.scenario.position_law.kv, r.scenario.attitude_law.kR,
                       r.scenario.attitude_law.kw] for r in rs.runs])
    kp, kv, kR, kw = (gains[:, k][:, None, None] for k in range(4))
    hpp = [PiecewisePolynomial(rs.h_breaks, rs.h_coeffs[i]) for i in range(n1)]
    psi = rs.yaw[0]

    def refs(t):
        lead = rs.leader(t, order=4)                                    # (5, 3)
        href = np.stack([h(t, order=4) for h in hpp])                   # (N+1, 5, 3)
        return lead, href

    def rhs(t, x):
        lead, href = refs(t)
        p, v = x[..., 0:3], x[..., 3:6]
        R = x[..., 6:15].reshape(*x.shape[:2], 3, 3)
        w = x[..., 15:18]
        rot = x[..., 18:22]
        acc = lead[2] + href[:, 2]
        wd, wdd = _flat(acc, lead[3] + href[:, 3], lead[4] + href[:, 4], psi[:, 0], psi[:, 1], psi[:, 2], g, J)
        # e_p, e_v: followers from neighbours (adjacency), leader from its plan
        q = p - href[None, :, 0]
        u = v - href[None, :, 1]
        ep = np.einsum("ij,rjk->rik", np.diag(a.sum(1)) - a, q)
        ev = np.einsum("ij,rjk->rik", np.diag(a.sum(1)) - a, u)
        ep[:, 0] = p[:, 0] - lead[0]
        ev[:, 0] = v[:, 0] - lead[1]
        A = -kp * ep - kv * ev + (acc + np.array([0, 0, g]))[None]
        zb = A / np.linalg.norm(A, axis=-1, keepdims=True)
        xc = np.stack([np.cos(psi[:, 0]), np.sin(psi[:, 0]), 0 * psi[:, 0]], -1)[None]
        yb = np.cross(zb, xc)
        yb /= np.linalg.norm(yb, axis=-1, keepdims=True)
        xb = np.cross(yb, zb)
        Rd = np.stack([xb, yb, zb], -1)
        c = np.sum(A * R[..., :, 2], -1)
        E = np.swapaxes(Rd, -1, -2) @ R
        S = E - np.swapaxes(E, -1, -2)
        eR = 0.5 * np.stack([S[..., 2, 1], S[..., 0, 2], S[..., 1, 0]], -1)
        Et = np.swapaxes(E, -1, -2)
        qv = np.einsum("rnij,nj->rni", Et, wd)
        sv = np.einsum("rnij,nj->rni", Et, wdd)
        ew = w - qv
        Jw = w @ J.T
        M = -kR * eR - kw * ew + np.cross(w, Jw) - (np.cross(w, qv) - sv) @ J.T
        f = m * c
        a4 = f / (4 * kF)
        bx, by, cz = M[..., 0] / (2 * d * kF), M[..., 1] / (2 * d * kF), M[..., 2] / (4 * kM)
        w2 = np.stack([a4 - by + cz, a4 + by + cz, a4 + bx - cz, a4 - bx - cz], -1)
        wc = np.clip(np.sqrt(np.maximum(w2, 0.0)), rp.rpm_min, rp.rpm_max)
        s2 = rot**2
        ft = kF * s2.sum(-1)
        tq = np.stack([kF * d * (s2[..., 2] - s2[..., 3]), kF * d * (s2[..., 1] - s2[..., 0]),
                       kM * (s2[..., 0] + s2[..., 1] - s2[..., 2] - s2[..., 3])], -1)
        dx = np.empty_like(x)
        dx[..., 0:3] = v
        dx[..., 3:6] = (ft / m)[..., None] * R[..., :, 2] - np.array([0, 0, g])
        wh = np.zeros(R.shape)
        wh[..., 0, 1], wh[..., 0, 2], wh[..., 1, 2] = -w[..., 2], w[..., 1], -w[..., 0]
        wh[..., 1, 0], wh[..., 2, 0], wh[..., 2, 1] = w[..., 2], -w[..., 1], w[..., 0]
        dx[..., 6:15] = (R @ wh).reshape(*x.shape[:2], 9)
        dx[..., 15:18] = (tq - np.cross(w, Jw)) @ Ji.T
        dx[..., 18:22] = (wc - rot) / tau
        return dx

    for s in range(steps):
        t = s * dt
        k1 = rhs(t, x)
        k2 = rhs(t + dt / 2, x + dt / 2 * k1)
        k3 = rhs(t + dt / 2, x + dt / 2 * k2)
        k4 = rhs(t + dt, x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        R = x[..., 6:15].reshape(*x.shape[:2], 3, 3)
        u_, _, vt = np.linalg.svd(R)
        x[..., 6:15] = (u_ @ vt).reshape(*x.shape[:2], 9)
    return x
