"""Leader trajectory optimisation through a corridor: problem (6) of paper 002 (docs/paper-002.md).

MINCO with s = 3 (quintic pieces, C^4 at the waypoints) parameterised by the interior
waypoints ``q`` and durations ``T = T(tau)`` (GCOPTER's diffeomorphic time map).  The cost is

    K = E(c, T) + rho sum_i T_i + sum_i sum_j w_j (T_i / kappa) P(t_ij)

with the smoothed-L1 penalties ``P = sum chi l_mu(g)`` of the violations ``g`` (<= 0 feasible)
of the corridor polytope of the piece, the speed ``|v|^2 - v_max^2``, the tilt rate
``|z_B'|^2 - omega_max^2`` (yaw-free substitute for the body-rate bound, docs/paper-002.md), the tilt
``acos(z_B . e3) - theta_max`` and the thrust ``(f - f_mid)^2 - f_r^2`` with ``f = m |a + g e3|``,
sampled at ``kappa + 1`` points per piece with trapezoid weights.  All gradients are analytic
and reach ``(q, T)`` through one adjoint solve; L-BFGS (scipy) minimises over ``(tau, q)`` with
a bounded number of iterations and GCOPTER's relative-cost stopping test.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize

from .._jit import njit
from .corridor import Corridor, CorridorSpec
from .corridor import build_corridor as _build_corridor
from .minco import Minco, backward_T, forward_T, grad_T
from .polynomial import PiecewisePolynomial

__all__ = ["PlannerSpec", "PlanResult", "LeaderPlanner", "plan_leader"]


@njit
def _sl1(x, mu):
    """Smoothed L1 (docs/paper-002.md), scalar: ``(value, derivative)``."""
    if x < 0.0:
        return 0.0, 0.0
    if x > mu:
        return x - 0.5 * mu, 1.0
    r = x / mu
    return (mu - 0.5 * x) * r * r * r, r * r * (3.0 * (mu - 0.5 * x) / mu - 0.5 * r)


@njit
def _penalty_kernel(coeffs, T, rows, kappa, par, dc, dT, terms):
    """Penalty of problem (6) sampled with trapezoid weights, and its partials (docs/paper-002.md).

    ``coeffs (Np, 6, 3)`` ascending powers; ``rows (Np, K, 4)`` corridor half-spaces of each
    piece; ``par = [v_max, omega_max, theta_max, f_min, f_max, m, g, mu, chi (5)]``.
    Accumulates ``dc`` (dP/dc) and ``dT`` (dP/dT at fixed c) in place and the per-term
    values in ``terms``; returns the total.
    """
    vmax, wmax, thmax, fmin, fmax, m, g, mu = par[0], par[1], par[2], par[3], par[4], par[5], par[6], par[7]
    c0, c1, c2, c3, c4 = par[8], par[9], par[10], par[11], par[12]
    fm = 0.5 * (fmin + fmax)
    fr = 0.5 * (fmax - fmin)
    total = 0.0
    d = np.zeros((5, 3))
    b = np.zeros((4, 6))
    for i in range(coeffs.shape[0]):
        Ti = T[i]
        h = Ti / kappa
        for j in range(kappa + 1):
            w = 0.5 if (j == 0 or j == kappa) else 1.0
            t = j * h
            # basis rows beta^(k)(t) for k = 0..3 and the derivatives p..snap
            tp = 1.0
            pw = np.empty(6)
            for n in range(6):
                pw[n] = tp
                tp *= t
            for k in range(4):
                for n in range(6):
                    if n < k:
                        b[k, n] = 0.0
                    else:
                        f = 1.0
                        for q in range(n - k + 1, n + 1):
                            f *= q
                        b[k, n] = f * pw[n - k]
            for k in range(5):
                for a in range(3):
                    acc = 0.0
                    for n in range(k, 6):
                        f = 1.0
                        for q in range(n - k + 1, n + 1):
                            f *= q
                        acc += f * pw[n - k] * coeffs[i, n, a]
                    d[k, a] = acc
            px, py, pz = d[0, 0], d[0, 1], d[0, 2]
            vx, vy, vz = d[1, 0], d[1, 1], d[1, 2]
            ax, ay, az = d[2, 0], d[2, 1], d[2, 2]
            jx, jy, jz = d[3, 0], d[3, 1], d[3, 2]
            gpx = gpy = gpz = 0.0
            pen = 0.0
            # corridor
            pc = 0.0
            for r in range(rows.shape[1]):
                gk = rows[i, r, 0] * px + rows[i, r, 1] * py + rows[i, r, 2] * pz + rows[i, r, 3]
                lv, ld = _sl1(gk, mu)
                if lv != 0.0 or ld != 0.0:
                    pc += c0 * lv
                    gpx += c0 * ld * rows[i, r, 0]
                    gpy += c0 * ld * rows[i, r, 1]
                    gpz += c0 * ld * rows[i, r, 2]
            # speed
            lv, ld = _sl1(vx * vx + vy * vy + vz * vz - vmax * vmax, mu)
            pv = c1 * lv
            gvx, gvy, gvz = c1 * ld * 2.0 * vx, c1 * ld * 2.0 * vy, c1 * ld * 2.0 * vz
            # thrust direction
            ux, uy, uz = ax, ay, az + g
            nu = math.sqrt(ux * ux + uy * uy + uz * uz)
            zx, zy, zz = ux / nu, uy / nu, uz / nu
            # tilt rate |z_dot|^2 = (|j|^2 - s^2)/|u|^2
            s_ = zx * jx + zy * jy + zz * jz
            jj = jx * jx + jy * jy + jz * jz
            lv, ld = _sl1((jj - s_ * s_) / (nu * nu) - wmax * wmax, mu)
            pr = c2 * lv
            qx, qy, qz = jx - s_ * zx, jy - s_ * zy, jz - s_ * zz
            k2 = c2 * ld * 2.0 / (nu * nu)
            gjx, gjy, gjz = k2 * qx, k2 * qy, k2 * qz
            k3 = -c2 * ld * 2.0 / (nu * nu * nu)
            e = jj - s_ * s_
            gax, gay, gaz = k3 * (s_ * qx + e * zx), k3 * (s_ * qy + e * zy), k3 * (s_ * qz + e * zz)
            # tilt acos(z . e3) - theta_max
            cth = min(1.0, max(-1.0, zz))
            lv, ld = _sl1(math.acos(cth) - thmax, mu)
            pt = c3 * lv
            if ld != 0.0:
                sth = math.sqrt(max(1.0 - cth * cth, 1e-300))
                kk = -c3 * ld / (nu * sth)
                gax += kk * (0.0 - cth * zx)
                gay += kk * (0.0 - cth * zy)
                gaz += kk * (1.0 - cth * zz)
            # thrust (f - f_mid)^2 - f_r^2, f = m |u|
            fth = m * nu
            lv, ld = _sl1((fth - fm) * (fth - fm) - fr * fr, mu)
            pf = c4 * lv
            kf = c4 * ld * 2.0 * (fth - fm) * m / nu
            gax += kf * ux
            gay += kf * uy
            gaz += kf * uz
            pen = pc + pv + pr + pt + pf
            wt = w * h
            total += wt * pen
            terms[0] += wt * pc
            terms[1] += wt * pv
            terms[2] += wt * pr
            terms[3] += wt * pt
            terms[4] += wt * pf
            for n in range(6):
                dc[i, n, 0] += wt * (b[0, n] * gpx + b[1, n] * gvx + b[2, n] * gax + b[3, n] * gjx)
                dc[i, n, 1] += wt * (b[0, n] * gpy + b[1, n] * gvy + b[2, n] * gay + b[3, n] * gjy)
                dc[i, n, 2] += wt * (b[0, n] * gpz + b[1, n] * gvz + b[2, n] * gaz + b[3, n] * gjz)
            chain = (gpx * vx + gpy * vy + gpz * vz + gvx * ax + gvy * ay + gvz * az
                     + gax * jx + gay * jy + gaz * jz + gjx * d[4, 0] + gjy * d[4, 1] + gjz * d[4, 2])
            dT[i] += w * (h * (j / kappa) * chain + pen / kappa)
    return total


@dataclass(frozen=True)
class PlannerSpec:
    """Parameters of problem (6) (docs/paper-002.md)."""

    v_max: float = 1.5              # m/s
    omega_max: float = 2.1          # rad/s, tilt-rate bound
    theta_max: float = 1.05         # rad
    f_min: float = 2.0              # N
    f_max: float = 20.0             # N
    mass: float = 0.98              # kg
    g: float = 9.81                 # m/s^2
    weight_T: float = 20.0          # rho
    chi: tuple[float, float, float, float, float] = (1e4, 1e4, 1e4, 1e4, 1e5)  # corridor, v, tilt rate, tilt, f
    mu: float = 1e-2                # smoothing of the L1 penalty
    kappa: int = 16                 # samples per piece
    rel_cost_tol: float = 1e-5      # stop when the cost changes less than this over 3 iterations
    max_iter: int = 3000
    piece_length: float = 3.0       # pieces per polytope = floor(len / piece_length) + 1
    initial_speed: float = 1.0      # initial T_i = len_i / (initial_speed v_max)


@dataclass(frozen=True)
class PlanResult:
    """Result of :meth:`LeaderPlanner.plan`."""

    trajectory: PiecewisePolynomial
    durations: np.ndarray          # (Np,) s
    waypoints: np.ndarray          # (Np-1, 3) m
    piece_polytope: np.ndarray     # (Np,) polytope index of every piece
    converged: bool
    iterations: int
    evaluations: int
    message: str
    cost: float
    planning_time_s: float         # s, the optimisation (planning.components.plan_minco: corridor + optimisation)
    cost_terms: dict[str, float] = field(default_factory=dict)
    compile_time_s: float = 0.0    # s, compiling / loading the compiled functions before the timer (warm_up)

    @property
    def total_duration(self) -> float:
        return float(self.durations.sum())


class LeaderPlanner:
    """MINCO (s = 3) through a corridor; see module docstring."""

    def __init__(self, corridor: Corridor, head: np.ndarray, tail: np.ndarray, spec: PlannerSpec = PlannerSpec()):
        self.corridor = corridor
        self.spec = spec
        self.s = 3
        self.minco = Minco(3, np.asarray(head, float), np.asarray(tail, float))
        path = corridor.path
        seg_len = np.linalg.norm(np.diff(path, axis=0), axis=1)
        counts = (np.floor(seg_len / spec.piece_length) + 1).astype(int)
        self.piece_polytope = np.repeat(np.arange(len(counts)), counts)
        # initial waypoints: evenly spaced along each segment
        pts = []
        for k, (a, b) in enumerate(zip(path[:-1], path[1:], strict=True)):
            for m in range(1, counts[k] + 1):
                pts.append(a + (b - a) * m / counts[k])
        self.q0 = np.asarray(pts[:-1])
        lens = np.repeat(seg_len / counts, counts)
        self.T0 = np.maximum(lens / (spec.initial_speed * spec.v_max), 0.2)
        # corridor rows per piece, padded with inactive rows
        kmax = max(len(h) for h in corridor.polytopes)
        rows = np.zeros((len(self.piece_polytope), kmax, 4))
        rows[:, :, 3] = -1e9
        for i, k in enumerate(self.piece_polytope):
            h = corridor.polytopes[k]
            rows[i, :len(h)] = h
        self.rows = rows
        self.n_eval = 0

    @property
    def n_pieces(self) -> int:
        return len(self.piece_polytope)

    # --------------------------------------------------------------------- cost
    def penalty(self, coeffs: np.ndarray, T: np.ndarray, *, grad: bool = True):
        """Sampled penalty and its partials ``(value, dP/dc (Np,6,3), dP/dT (Np,), terms)``."""
        sp = self.spec
        par = np.array([sp.v_max, sp.omega_max, sp.theta_max, sp.f_min, sp.f_max, sp.mass, sp.g, sp.mu,
                        *sp.chi], float)
        dc = np.zeros_like(coeffs)
        dT = np.zeros(len(T))
        terms = np.zeros(5)
        value = _penalty_kernel(np.ascontiguousarray(coeffs), np.ascontiguousarray(T, float), self.rows,
                                sp.kappa, par, dc, dT, terms)
        names = ("corridor", "speed", "tilt_rate", "tilt", "thrust")
        return value, (dc if grad else None), (dT if grad else None), dict(zip(names, map(float, terms), strict=True))

    def unpack(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = self.n_pieces
        return forward_T(x[:n]), x[n:].reshape(n - 1, 3)

    def pack(self, T: np.ndarray, q: np.ndarray) -> np.ndarray:
        return np.concatenate([backward_T(T), np.asarray(q, float).ravel()])

    def cost(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        """Total cost and its gradient with respect to ``x = [tau, q]``."""
        self.n_eval += 1
        n = self.n_pieces
        tau = x[:n]
        T, q = self.unpack(x)
        c = self.minco.solve(q, T)
        E = self.minco.energy(c, T)
        dEc, dET = self.minco.energy_partials(c, T)
        P, dPc, dPT, _ = self.penalty(c, T)
        K = E + P + self.spec.weight_T * T.sum()
        dq, dT = self.minco.propagate_gradient(c, T, dEc + dPc, dET + dPT + self.spec.weight_T)
        return K, np.concatenate([dT * grad_T(tau), dq.ravel()])

    # --------------------------------------------------------------------- optimise
    def plan(self) -> PlanResult:
        """Minimise the cost with L-BFGS-B (bounded iterations, relative-cost stop)."""
        t0 = time.perf_counter()
        self.n_eval = 0
        x0 = self.pack(self.T0, self.q0)
        hist: list[float] = []
        stopped = {"rel": False}

        def callback(intermediate_result):
            hist.append(float(intermediate_result.fun))
            if len(hist) > 3 and abs(hist[-4] - hist[-1]) <= self.spec.rel_cost_tol * max(abs(hist[-1]), 1e-12):
                stopped["rel"] = True
                raise StopIteration

        res = minimize(self.cost, x0, jac=True, method="L-BFGS-B", callback=callback,
                       options=dict(maxcor=64, maxiter=self.spec.max_iter, maxls=64, ftol=1e-12, gtol=1e-8))
        T, q = self.unpack(res.x)
        c = self.minco.solve(q, T)
        E = self.minco.energy(c, T)
        P, _, _, terms = self.penalty(c, T, grad=False)
        terms = {"energy": E, "time": self.spec.weight_T * float(T.sum()), **terms}
        converged = bool(stopped["rel"] or res.status == 0)
        msg = "relative cost change below tolerance" if stopped["rel"] else str(res.message)
        return PlanResult(trajectory=self.minco.trajectory(c, T), durations=T, waypoints=q,
                          piece_polytope=self.piece_polytope.copy(), converged=converged, iterations=int(res.nit),
                          evaluations=self.n_eval, message=msg, cost=float(E + P + self.spec.weight_T * T.sum()),
                          planning_time_s=time.perf_counter() - t0, cost_terms=terms)


def warm_up() -> float:
    """Compile (or load from cache) everything a plan compiles; returns the seconds it took.

    Runs the whole pipeline once on a tiny problem -- a corridor on an empty 4 m x 4 m map and a
    three-piece MINCO plan with two L-BFGS iterations -- so every compiled function the corridor
    and the planner call (the penalty kernel, MINCO's basis kernel, ...) is compiled or loaded
    from the cache, with the argument types of a real plan.  Called before timing a plan, so that
    ``planning_time_s`` measures the planner, not numba; the seconds returned are reported as
    ``compile_time_s`` (a few ms once everything is loaded).
    """
    t0 = time.perf_counter()
    start, goal = np.array([-1.0, 0.0, 1.0]), np.array([1.0, 0.0, 1.0])
    cor = _build_corridor(np.zeros((0, 3)), start, goal,
                          CorridorSpec(inflation=0.5, resolution=0.5, bounds=(-2.0, 2.0, -2.0, 2.0),
                                       z_range=(0.5, 1.5), box_range=1.0))
    head, tail = np.zeros((3, 3)), np.zeros((3, 3))
    head[0], tail[0] = start, goal
    LeaderPlanner(cor, head, tail, PlannerSpec(max_iter=2, piece_length=0.8)).plan()
    return time.perf_counter() - t0


def plan_leader(corridor: Corridor, start: np.ndarray, goal: np.ndarray,
                spec: PlannerSpec = PlannerSpec()) -> PlanResult:
    """Plan a rest-to-rest leader trajectory from ``start`` to ``goal`` (m) through ``corridor``."""
    head = np.zeros((3, 3))
    tail = np.zeros((3, 3))
    head[0] = start
    tail[0] = goal
    return LeaderPlanner(corridor, head, tail, spec).plan()
