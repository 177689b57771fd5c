"""Stability certificates of paper 002: Lemma 2, Theorems 1-2 and Algorithm 1 (docs/paper-002.md).

Paper 002 (differential-flatness distributed formation control) proves exponential
convergence of the leader-follower formation under sufficient conditions on the gains.
This module evaluates those conditions numerically, reports every failed one with its
margin, and selects gains that satisfy them (Algorithm 1).

Notation (docs/paper-002.md)
-----------------------------
* ``L1`` -- leader-extended Laplacian of the followers (eq. 1), symmetric under
  Assumption 1 (undirected follower graph, every follower reachable from the leader);
  ``lmin``, ``lmax`` are its extreme eigenvalues, ``chi = sum_ij |l_ij|``.
* ``J = blockdiag(J_1..J_N)``; ``lmin(J) = min_i lmin(J_i)``, ``lmax(J) = max_i lmax(J_i)``.
* ``D_i`` -- Assumption 5 bound ``||c_i*|| < D_i`` on the reference thrust acceleration.
* ``Omega1`` -- admissible initial attitude error ``Psi(R_i(0), R_i*(0)) <= Omega1 < 1`` (28).

Equations (docs/paper-002.md, with the reconstructions marked there)
-----------------------------------------------------------------
* Lemma 2 / (19), Theorem 1 / (21): ``Psi_i(0) < 2`` and
  ``||e_wi(0)||^2 < (2 / lmin(J_i)) kR (2 - Psi_i(0))``.
* (22)-(25): attitude error dynamics and the Lyapunov function ``V2`` with cross weight b.
* (26) (RECONSTRUCTED): ``U2 = [[b kR/lmax(J), -b kw/(2 lmin(J))], [-b kw/(2 lmin(J)), kw - b]]``.
* (27): ``0 < b < min{kw, 4 kR kw lmin(J)^2/(kw^2 lmax(J) + 4 kR lmin(J)^2), sqrt(kR lmin(J))}``.
* (28): ``Psi_i(0) <= Omega1 < 1``.
* (29): ``U = lmin(L1) - chi lmax(L1) alpha_max > 0`` with ``alpha_max = sqrt(Omega1 (2 - Omega1))``.
* (30)-(31): ``0 < a < a_max = min{sqrt(kp lmin(L1)), U kv, 4 kp kv U^2/(4 U kp + kv^2 V^2)}``
  (the first entry includes ``lmin(L1)``, docs/paper-002.md; it is ``sqrt(kp)`` when lmin = 1).
* (32): ``V = lmax(L1) (1 + v_sign chi alpha_max)`` (``v_sign = +1`` by default, docs/paper-002.md).
* (33)-(34): ``kw > 2 Pi + 2 lmin(J)``, ``Pi = ||U12||^2 / (4 lmin(U1))``.
* (35) (RECONSTRUCTED): ``U1 = [[a kp U, -a kv V/2], [-a kv V/2, kv U - a]]``.
* (36): ``U12 = [[lmax(L1)(chi kp e_vmax + a sum D_i), 0], [lmax(L1) sum D_i, 0]]``.
* (37): ``e_vmax = max{||e_v(0)||, lmax(L1) sum D_i / (U kv)}``.
* (38): ``kR > max{kw lmax(J)/lmin(J) - lmax(J), lmin(J), lmin(J)^2 (2 - Omega1)/(2 lmax(J))}``.
* (41)-(52): the proof (translational error dynamics, ``V1``, ``V3 = V1 + V2`` with
  ``b = lmin(J)``, eq. 49); (53) (RECONSTRUCTED):
  ``U2' = diag(lmin(J) kR/lmax(J) - kw/2, kw/2 - lmin(J))``; (54)-(56): (33) and (38)
  give ``lmin(U2') = kw/2 - lmin(J) > Pi`` so ``dV3/dt < 0``; (57)-(59): ``e_p -> 0``
  implies ``p_i - p_0 -> h_i*`` (Lemma 1).

Units
-----
kp in 1/s^2, kv in 1/s, a in 1/s, kR in N m, kw in N m s, J in kg m^2, D in m/s^2,
Psi and Omega1 dimensionless, e_w in rad/s, e_v in m/s.  The paper adds ``V1`` (per unit
mass) and ``V2`` (energy) without a scale factor, so ``Pi`` and ``U1``, ``U12`` carry
mixed units; ``Pi`` is compared with ``kw`` numerically, as in the paper.

The conditions are sufficient only and extremely conservative: the paper's own gains
(kR = 1, kw = 0.7, kp = 2, kv = 1.8) fail (38) and (33) (docs/paper-002.md, "Finding").
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy.optimize import minimize_scalar

from ..errors import ConfigError
from ..graph import Topology

__all__ = [
    "U1_matrix",
    "U2_matrix",
    "U2_prime_matrix",
    "b_window",
    "check_theorem1",
    "check_theorem2",
    "format_certificate",
    "kR_lower_bound",
    "lemma2_condition",
    "omega1_max",
    "pi_of_a",
    "select_gains",
    "theorem2_quantities",
]

ArrayLike = Any
_INERTIA_BOUNDS = ("min", "max")


# ====================================================================== input validation
def _positive(value: float, field: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigError(field, f"must be a real number, got {value!r}") from None
    if not math.isfinite(v) or v <= 0:
        raise ConfigError(field, f"must be finite and > 0, got {value!r}")
    return v


def _omega1(value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigError("gains.Omega1", f"must be a real number, got {value!r}") from None
    if not math.isfinite(v) or not 0.0 < v < 1.0:
        raise ConfigError("gains.Omega1", f"must satisfy 0 < Omega1 < 1 (Theorem 2, eq. 28), got {value!r}")
    return v


def _v_sign(v_sign: int) -> int:
    if v_sign not in (1, -1):
        raise ConfigError("gains.v_sign", f"must be +1 or -1 (eq. 32), got {v_sign!r}")
    return int(v_sign)


def _inertia_bound(which: str) -> str:
    if which not in _INERTIA_BOUNDS:
        raise ConfigError("inertia_bound", f"must be one of {_INERTIA_BOUNDS}, got {which!r}")
    return which


def _as_L1(L1: np.ndarray | Topology) -> np.ndarray:
    """Validated symmetric ``L1`` (eq. 1) from a Topology or an (N, N) array.

    Raises ConfigError when Assumption 1 fails: asymmetric follower block or a follower
    that the leader does not reach.
    """
    if isinstance(L1, Topology):
        L1.validate(require_undirected=True, field="topology")
        return L1.H()
    m = np.asarray(L1, dtype=float)
    if m.ndim != 2 or m.shape[0] != m.shape[1] or m.shape[0] < 1:
        raise ConfigError("topology", f"L1 must be a square (N, N) matrix, got shape {m.shape}")
    if not np.all(np.isfinite(m)):
        raise ConfigError("topology", "L1 must be finite")
    scale = max(1.0, float(np.max(np.abs(m))))
    if not np.allclose(m, m.T, rtol=0.0, atol=1e-12 * scale):
        raise ConfigError("topology.directed",
                          "L1 must be symmetric (Assumption 1: undirected follower graph)")
    m = 0.5 * (m + m.T)
    off = m - np.diag(np.diag(m))
    if np.any(off > 1e-12 * scale):
        raise ConfigError("topology", "L1 off-diagonal entries must be <= 0 (l_ij = -a_ij)")
    b = m.sum(axis=1)  # row sums = leader weights a_i0 (eq. 1)
    if np.any(b < -1e-12 * scale):
        raise ConfigError("topology", "L1 row sums must be >= 0 (they are the leader weights a_i0)")
    n = m.shape[0]
    adj = np.zeros((n + 1, n + 1))
    adj[1:, 1:] = np.where(-off > 1e-12 * scale, -off, 0.0)
    adj[1:, 0] = np.where(b > 1e-12 * scale, b, 0.0)
    Topology(adj).validate(require_undirected=True, field="topology")
    return m


def _as_inertia(J_list: ArrayLike, n: int | None = None) -> np.ndarray:
    """Inertia matrices as an (N, 3, 3) array; one matrix (or a diagonal 3-vector) is broadcast."""
    try:
        j = np.asarray(J_list, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError("vehicle.inertia", "must be (3, 3) matrices in kg m^2") from None
    if j.shape == (3,):
        j = np.diag(j)
    if j.shape == (3, 3):
        j = np.broadcast_to(j, (1 if n is None else n, 3, 3)).copy()
    if j.ndim != 3 or j.shape[1:] != (3, 3):
        raise ConfigError("vehicle.inertia", f"must be a (3, 3) matrix or a list of them, got shape {j.shape}")
    if n is not None and j.shape[0] != n:
        raise ConfigError("vehicle.inertia", f"need one inertia per follower ({n}), got {j.shape[0]}")
    if not np.all(np.isfinite(j)):
        raise ConfigError("vehicle.inertia", "must be finite")
    for i, ji in enumerate(j):
        s = max(1e-300, float(np.max(np.abs(ji))))
        if not np.allclose(ji, ji.T, rtol=0.0, atol=1e-12 * s):
            raise ConfigError("vehicle.inertia", f"J_{i + 1} must be symmetric")
        if np.linalg.eigvalsh(0.5 * (ji + ji.T))[0] <= 0:
            raise ConfigError("vehicle.inertia", f"J_{i + 1} must be positive definite")
    return 0.5 * (j + np.transpose(j, (0, 2, 1)))


def _inertia_count(J_list: ArrayLike) -> int | None:
    """Number of inertia matrices given, or None for a single matrix (to be broadcast)."""
    try:
        j = np.asarray(J_list, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError("vehicle.inertia", "must be (3, 3) matrices in kg m^2") from None
    return int(j.shape[0]) if j.ndim == 3 else None


def _as_D(D: ArrayLike, n: int) -> np.ndarray:
    d = np.asarray(D, dtype=float)
    if d.ndim == 0:
        d = np.full(n, float(d))
    if d.shape != (n,):
        raise ConfigError("gains.D", f"need a scalar or one bound D_i per follower ({n}), got shape {d.shape}")
    if not np.all(np.isfinite(d)) or np.any(d <= 0):
        raise ConfigError("gains.D", "the Assumption 5 bounds D_i (m/s^2) must be finite and > 0")
    return d


def _as_psi0(Psi0: ArrayLike, n: int) -> np.ndarray:
    p = np.asarray(Psi0, dtype=float)
    if p.ndim == 0:
        p = np.full(n, float(p))
    if p.shape != (n,):
        raise ConfigError("initial.Psi0", f"need a scalar or one value per follower ({n}), got shape {p.shape}")
    if not np.all(np.isfinite(p)) or np.any(p < 0) or np.any(p > 2):
        raise ConfigError("initial.Psi0", "Psi(R_i(0), R_i*(0)) must lie in [0, 2]")
    return p


def _as_ew0_sq(ew0: ArrayLike, n: int) -> np.ndarray:
    """Squared norms ``||e_wi(0)||^2`` from an (N, 3) array (or one 3-vector, broadcast)."""
    w = np.asarray(ew0, dtype=float)
    if w.shape == (3,):
        w = np.broadcast_to(w, (n, 3))
    if w.shape != (n, 3):
        raise ConfigError("initial.ew0", f"need an (N, 3) array of body-rate errors (N = {n}), got shape {w.shape}")
    if not np.all(np.isfinite(w)):
        raise ConfigError("initial.ew0", "must be finite")
    return np.sum(w * w, axis=1)


def _inertia_extremes(j: np.ndarray) -> tuple[float, float, np.ndarray, np.ndarray]:
    ev = np.linalg.eigvalsh(j)  # (N, 3)
    return float(ev[:, 0].min()), float(ev[:, -1].max()), ev[:, 0].copy(), ev[:, -1].copy()


def _lmin_sym2(m11: np.ndarray, m12: np.ndarray, m22: np.ndarray) -> np.ndarray:
    """Smallest eigenvalue of the symmetric 2x2 ``[[m11, m12], [m12, m22]]`` (vectorised)."""
    half_tr = 0.5 * (m11 + m22)
    rad = np.hypot(0.5 * (m11 - m22), m12)
    return half_tr - rad


def _condition(name: str, relation: str, required: Any, actual: Any, slack: float, note: str = "",
               strict: bool = True) -> dict:
    """One checked condition.  ``slack`` > 0 (or >= 0 when not strict) means satisfied."""
    ok = bool(slack > 0) if strict else bool(slack >= 0)
    if isinstance(slack, float) and math.isnan(slack):
        ok = False
    return {
        "condition": name,
        "relation": relation,
        "required": required,
        "actual": actual,
        "slack": float(slack),
        "margin": float(abs(slack)) if not math.isnan(slack) else float("nan"),
        "ok": ok,
        "note": note,
    }


# ====================================================================== small public helpers
def omega1_max(L1: np.ndarray | Topology) -> float:
    """Largest Omega1 with ``U > 0`` in (29): ``alpha_max < lmin(L1)/(chi lmax(L1))``.

    Parameters
    ----------
    L1
        (N, N) symmetric ``L1`` (eq. 1) or a :class:`~quadswarm.graph.Topology`.

    Returns
    -------
    float
        ``1 - sqrt(1 - (lmin/(chi lmax))^2)`` (dimensionless); ``U > 0`` iff ``Omega1`` is below it.
    """
    m = _as_L1(L1)
    ev = np.linalg.eigvalsh(m)
    r = float(ev[0] / (np.abs(m).sum() * ev[-1]))
    # Omega1 (2 - Omega1) = r^2 -> Omega1 = 1 - sqrt(1 - r^2); written stably for small r
    return r * r / (1.0 + math.sqrt(1.0 - r * r))


def kR_lower_bound(kw: float, J_list: ArrayLike, Omega1: float) -> float:
    """Right-hand side of (38): ``max{kw lmax(J)/lmin(J) - lmax(J), lmin(J), lmin(J)^2 (2-Omega1)/(2 lmax(J))}``.

    Parameters
    ----------
    kw
        Angular-rate gain, N m s (> 0; ``inf`` gives ``inf``).
    J_list
        Inertia matrix or list of them, kg m^2.
    Omega1
        Initial attitude-error bound of (28), in (0, 1).

    Returns
    -------
    float
        Strict lower bound on kR, N m.
    """
    kw = float(kw)
    if not kw > 0:
        raise ConfigError("gains.kw", f"must be > 0, got {kw!r}")
    lmn, lmx, _, _ = _inertia_extremes(_as_inertia(J_list))
    om = _omega1(Omega1)
    return max(kw * lmx / lmn - lmx, lmn, lmn * lmn * (2.0 - om) / (2.0 * lmx))


def _kR_terms(kw: float, lmn: float, lmx: float, om: float) -> dict:
    return {
        "kw lmax(J)/lmin(J) - lmax(J)": kw * lmx / lmn - lmx,
        "lmin(J)": lmn,
        "lmin(J)^2 (2 - Omega1)/(2 lmax(J))": lmn * lmn * (2.0 - om) / (2.0 * lmx),
    }


def b_window(kR: float, kw: float, J_list: ArrayLike) -> tuple[float, dict]:
    """Upper end of the b-window (27) of Theorem 1.

    Parameters
    ----------
    kR, kw
        Attitude gains, N m and N m s (> 0).
    J_list
        Inertia matrix or list of them, kg m^2.

    Returns
    -------
    b_upper : float
        ``min{kw, 4 kR kw lmin(J)^2/(kw^2 lmax(J) + 4 kR lmin(J)^2), sqrt(kR lmin(J))}``; every
        ``0 < b < b_upper`` makes ``V2`` (24) positive definite and ``U2`` (26) positive definite.
    terms : dict
        The three entries of the minimum.
    """
    kR = _positive(kR, "gains.kR")
    kw = _positive(kw, "gains.kw")
    lmn, lmx, _, _ = _inertia_extremes(_as_inertia(J_list))
    terms = {
        "kw": kw,
        "4 kR kw lmin^2/(kw^2 lmax + 4 kR lmin^2)": 4 * kR * kw * lmn**2 / (kw**2 * lmx + 4 * kR * lmn**2),
        "sqrt(kR lmin)": math.sqrt(kR * lmn),
    }
    return min(terms.values()), terms


def U2_matrix(kR: float, kw: float, J_list: ArrayLike, b: float) -> np.ndarray:
    """``U2`` of (26) (RECONSTRUCTED, Lee 2010's W2 with c2 -> b), so that ``dV2/dt <= -w2^T U2 w2`` (25).

    Parameters
    ----------
    kR, kw
        Attitude gains, N m and N m s.
    J_list
        Inertia matrix or list of them, kg m^2.
    b
        Cross weight of ``V2`` (24).

    Returns
    -------
    (2, 2) ndarray
        ``[[b kR/lmax(J), -b kw/(2 lmin(J))], [-b kw/(2 lmin(J)), kw - b]]``.
    """
    kR = _positive(kR, "gains.kR")
    kw = _positive(kw, "gains.kw")
    lmn, lmx, _, _ = _inertia_extremes(_as_inertia(J_list))
    off = -b * kw / (2.0 * lmn)
    return np.array([[b * kR / lmx, off], [off, kw - b]])


def U2_prime_matrix(kR: float, kw: float, J_list: ArrayLike) -> np.ndarray:
    """``U2'`` of (53) (RECONSTRUCTED): ``U2`` with ``b = lmin(J)`` after Young's inequality.

    Returns
    -------
    (2, 2) ndarray
        ``diag(lmin(J) kR/lmax(J) - kw/2, kw/2 - lmin(J))``.
    """
    kR = _positive(kR, "gains.kR")
    kw = _positive(kw, "gains.kw")
    lmn, lmx, _, _ = _inertia_extremes(_as_inertia(J_list))
    return np.diag([lmn * kR / lmx - kw / 2.0, kw / 2.0 - lmn])


def U1_matrix(a: float, kp: float, kv: float, U: float, V: float) -> np.ndarray:
    """``U1`` of (35) (RECONSTRUCTED from (46)): ``[[a kp U, -a kv V/2], [-a kv V/2, kv U - a]]``."""
    return np.array([[a * kp * U, -a * kv * V / 2.0], [-a * kv * V / 2.0, kv * U - a]])


def pi_of_a(a: ArrayLike, kp: float, kv: float, U: float, V: float, lmax: float, chi: float,
            e_vmax: float, sum_D: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``Pi(a) = ||U12||^2/(4 lmin(U1))`` of (34), vectorised over ``a``.

    Returns
    -------
    Pi, lambda_min_U1, norm_U12 : ndarray
        ``Pi`` is ``inf`` where ``lmin(U1) <= 0`` (then (33) cannot hold).
    """
    a = np.asarray(a, dtype=float)
    with np.errstate(invalid="ignore", over="ignore"):
        lam = _lmin_sym2(a * kp * U, -a * kv * V / 2.0, kv * U - a)
        norm = lmax * np.hypot(chi * kp * e_vmax + a * sum_D, sum_D)
        pi = np.where(lam > 0, norm * norm / (4.0 * np.where(lam > 0, lam, 1.0)), np.inf)
    return pi, lam, norm


# ====================================================================== Lemma 2 / Theorem 1
def lemma2_condition(kR: float, J_i: ArrayLike, Psi0_i: float, ew0_i: ArrayLike,
                     inertia_bound: str = "min", kw: float | None = None) -> dict:
    """Initial-condition hypothesis (19) of Lemma 2 for one vehicle (Lee 2010, Prop. 1).

    ``Psi(R(0), R*(0)) < 2`` and ``||e_w(0)||^2 < (2/lmin(J_i)) kR (2 - Psi(0))``; then, for any
    ``kR, kw > 0``, ``(e_R, e_w) = 0`` is exponentially stable and ``Psi(t) <= min{2, alpha2 e^{-beta2 t}}``
    (20).  The seed and Lee print ``lmin``; ``inertia_bound="max"`` uses the more conservative ``lmax``.

    Parameters
    ----------
    kR
        Attitude gain, N m.
    J_i
        (3, 3) inertia, kg m^2.
    Psi0_i
        ``Psi(R(0), R*(0))`` in [0, 2].
    ew0_i
        (3,) initial angular-velocity error, rad/s.
    inertia_bound
        ``"min"`` (seed) or ``"max"``.
    kw
        Angular-rate gain (only validated: Lemma 2 holds for any ``kw > 0``).

    Returns
    -------
    dict
        ``ok``, ``ew0_sq``, ``ew0_sq_bound`` and ``slack`` (bound minus ``ew0_sq``).
    """
    kR = _positive(kR, "gains.kR")
    if kw is not None:
        _positive(kw, "gains.kw")
    which = _inertia_bound(inertia_bound)
    j = _as_inertia(J_i, 1)
    psi = float(_as_psi0(Psi0_i, 1)[0])
    w2 = float(_as_ew0_sq(ew0_i, 1)[0])
    ev = np.linalg.eigvalsh(j[0])
    lam = float(ev[0] if which == "min" else ev[-1])
    bound = 2.0 / lam * kR * (2.0 - psi)
    return {"ok": bool(psi < 2.0 and w2 < bound), "Psi0": psi, "ew0_sq": w2, "ew0_sq_bound": bound,
            "slack": bound - w2}


def check_theorem1(kR: float, kw: float, J_list: ArrayLike, Psi0: ArrayLike | None = None,
                   ew0: ArrayLike | None = None, *, inertia_bound: str = "min") -> dict:
    """Check Theorem 1 (attitude subsystem, eqs. 21-27).

    Parameters
    ----------
    kR, kw
        Attitude gains, N m and N m s (> 0).
    J_list
        Follower inertia matrices (list of (3, 3), an (N, 3, 3) array, or one matrix), kg m^2.
    Psi0
        Optional initial errors ``Psi(R_i(0), R_i*(0))``, scalar or (N,).
    ew0
        Optional initial angular-velocity errors, (N, 3) rad/s (requires ``Psi0``).
    inertia_bound
        ``"min"`` (seed, default) or ``"max"`` in the initial-rate condition (21).

    Returns
    -------
    dict
        ``ok``; ``b_upper`` and ``b_terms`` of (27); ``b = b_upper/2`` with the matrix ``U2`` (26),
        its ``lambda_min_U2`` and ``U2_positive_definite``; ``conditions``, ``passed`` and ``failed``
        (dicts with ``condition``, ``relation``, ``required``, ``actual``, ``slack`` (signed, > 0 =
        satisfied), ``margin = |slack|``, ``ok``).  Theorem 1 holds for every ``kR, kw > 0``; only the
        initial-condition check (21) can fail.
    """
    kR = _positive(kR, "gains.kR")
    kw = _positive(kw, "gains.kw")
    which = _inertia_bound(inertia_bound)
    n = _inertia_count(J_list)
    if n is None and Psi0 is not None and np.ndim(Psi0) > 0:
        n = int(np.size(Psi0))
    if n is None and ew0 is not None and np.ndim(ew0) == 2:
        n = int(np.shape(ew0)[0])
    j = _as_inertia(J_list, n)
    n = j.shape[0]
    lmn, lmx, lmin_i, lmax_i = _inertia_extremes(j)
    b_upper, b_terms = b_window(kR, kw, j)
    b = 0.5 * b_upper
    u2 = U2_matrix(kR, kw, j, b)
    lam_u2 = float(np.linalg.eigvalsh(u2)[0])
    conds = [
        _condition("(27) b window", ">", 0.0, b_upper, b_upper,
                   note="window 0 < b < b_upper non-empty; "
                        "b_upper = min{" + ", ".join(f"{k} = {v:.6g}" for k, v in b_terms.items()) + "}"),
        _condition("(26) U2>0 at b=b_upper/2", ">", 0.0, lam_u2, lam_u2,
                   note=f"lambda_min(U2) at b = {b:.6g}"),
    ]
    psi = None
    if Psi0 is not None:
        psi = _as_psi0(Psi0, n)
        worst = float(psi.max())
        conds.append(_condition("(21) Psi0<2", "<", 2.0, worst, 2.0 - worst, note="max_i Psi_i(0)"))
    if ew0 is not None:
        if psi is None:
            raise ConfigError("initial.Psi0", "needed with ew0: condition (21) depends on Psi_i(0)")
        w2 = _as_ew0_sq(ew0, n)
        lam = lmin_i if which == "min" else lmax_i
        bound = 2.0 / lam * kR * (2.0 - psi)
        k = int(np.argmin(bound - w2))
        conds.append(_condition("(21) ew0", "<", float(bound[k]), float(w2[k]), float(bound[k] - w2[k]),
                                note=f"||e_w{k + 1}(0)||^2 < (2/l{which}(J_{k + 1})) kR (2 - Psi_{k + 1}(0)), "
                                     "worst follower"))
    return {
        "theorem": "1",
        "ok": all(c["ok"] for c in conds),
        "kR": kR,
        "kw": kw,
        "lmin_J": lmn,
        "lmax_J": lmx,
        "b_upper": b_upper,
        "b_terms": b_terms,
        "b": b,
        "U2": u2,
        "lambda_min_U2": lam_u2,
        "U2_positive_definite": bool(lam_u2 > 0),
        "conditions": conds,
        "passed": [c for c in conds if c["ok"]],
        "failed": [c for c in conds if not c["ok"]],
    }


# ====================================================================== Theorem 2 / Algorithm 1
def theorem2_quantities(L1: np.ndarray | Topology, J_list: ArrayLike, D: ArrayLike, Omega1: float,
                        kp: float, kv: float, a: float | None = None, ev0_norm: float = 0.0,
                        v_sign: int = +1, *, n_grid: int = 4000) -> dict:
    """Quantities of Theorem 2 and Algorithm 1, eqs. (29)-(38).

    Parameters
    ----------
    L1
        (N, N) symmetric ``L1`` (eq. 1) or a :class:`~quadswarm.graph.Topology` (Assumption 1
        is enforced: ConfigError for an asymmetric ``L1`` or a follower the leader does not reach).
    J_list
        Follower inertias: list of (3, 3), (N, 3, 3), or one (3, 3) matrix broadcast, kg m^2.
    D
        Assumption 5 bounds ``||c_i*|| < D_i``, scalar or (N,), m/s^2.
    Omega1
        Initial attitude-error bound of (28), ``0 < Omega1 < 1``.
    kp, kv
        Position and velocity gains, 1/s^2 and 1/s (> 0).
    a
        Lyapunov cross weight of ``V1`` (43), 1/s; ``None`` uses ``a = a_max/2`` (within 0.15 % of
        the Pi-optimal value for the scenario) and also reports the grid minimiser of ``Pi(a)``.
    ev0_norm
        ``||e_v(0)||``, m/s (>= 0), entering ``e_vmax`` (37).
    v_sign
        Sign in ``V = lmax(L1)(1 + v_sign chi alpha_max)`` (32); +1 follows the derivation, -1 is the
        seed's print.
    n_grid
        Interior grid points of (0, a_max) for ``argmin_a``.

    Returns
    -------
    dict
        ``lmin``, ``lmax``, ``lambda_L1``, ``chi``, ``alpha_max``, ``U`` (29), ``V`` (32), ``a_max`` (31)
        and ``a_max_terms``, ``a``, ``a_source``, ``e_vmax`` (37), ``U1`` (35), ``lambda_min_U1``,
        ``U12`` (36), ``norm_U12``, ``Pi`` (34), ``kw_min = 2 Pi + 2 lmin(J)`` (33), ``kR_min`` = (38) at
        ``kw_min`` (use :func:`kR_lower_bound` for other kw) with ``kR_min_terms``, ``lmin_J``,
        ``lmax_J``, ``sum_D``, ``Omega1_max`` (U > 0 iff Omega1 below it), and when ``a`` is None
        ``argmin_a``, ``Pi_at_argmin``.  If ``U <= 0`` the bound (37) is void: ``e_vmax``, ``Pi``,
        ``kw_min`` and ``kR_min`` are ``inf`` and ``a`` is ``nan`` when defaulted.
    """
    m = _as_L1(L1)
    n = m.shape[0]
    j = _as_inertia(J_list, n)
    d = _as_D(D, n)
    om = _omega1(Omega1)
    kp = _positive(kp, "gains.kp")
    kv = _positive(kv, "gains.kv")
    vs = _v_sign(v_sign)
    ev0 = float(ev0_norm)
    if not math.isfinite(ev0) or ev0 < 0:
        raise ConfigError("initial.ev0_norm", f"||e_v(0)|| must be finite and >= 0, got {ev0_norm!r}")
    if a is not None:
        a = float(a)
        if not math.isfinite(a):
            raise ConfigError("gains.a", f"must be finite, got {a!r}")

    lam_L1 = np.linalg.eigvalsh(m)
    lmin, lmax = float(lam_L1[0]), float(lam_L1[-1])
    chi = float(np.abs(m).sum())
    lmn_J, lmx_J, _, _ = _inertia_extremes(j)
    sum_D = float(d.sum())

    alpha = math.sqrt(om * (2.0 - om))                         # (29), Lee: ||e_R|| <= sqrt(Psi(2 - Psi))
    U = lmin - chi * lmax * alpha                               # (29)
    V = lmax * (1.0 + vs * chi * alpha)                         # (32)
    a_terms = {
        "sqrt(kp lmin(L1))": math.sqrt(kp * lmin),
        "U kv": U * kv,
        "4 kp kv U^2/(4 U kp + kv^2 V^2)": 4 * kp * kv * U**2 / (4 * U * kp + kv**2 * V**2)
        if (4 * U * kp + kv**2 * V**2) != 0 else float("nan"),
    }
    a_max = float(min(a_terms.values()))                         # (31)
    e_vmax = max(ev0, lmax * sum_D / (U * kv)) if U > 0 else float("inf")   # (37)

    out: dict[str, Any] = {
        "N": n,
        "lambda_L1": lam_L1,
        "lmin": lmin,
        "lmax": lmax,
        "chi": chi,
        "Omega1": om,
        "Omega1_max": omega1_max(m),
        "kp": kp,
        "kv": kv,
        "v_sign": vs,
        "ev0_norm": ev0,
        "alpha_max": alpha,
        "U": U,
        "V": V,
        "a_max": a_max,
        "a_max_terms": a_terms,
        "e_vmax": e_vmax,
        "lmin_J": lmn_J,
        "lmax_J": lmx_J,
        "sum_D": sum_D,
        "D": d,
    }
    if a is None:
        a_val = 0.5 * a_max if a_max > 0 else float("nan")
        out["a_source"] = "a_max/2"
        if a_max > 0 and U > 0:
            grid = np.linspace(0.0, a_max, n_grid + 2)[1:-1]
            pis, _, _ = pi_of_a(grid, kp, kv, U, V, lmax, chi, e_vmax, sum_D)
            k = int(np.argmin(pis))
            out["argmin_a"] = float(grid[k])
            out["Pi_at_argmin"] = float(pis[k])
        else:
            out["argmin_a"] = float("nan")
            out["Pi_at_argmin"] = float("inf")
    else:
        a_val = a
        out["a_source"] = "given"
    out["a"] = a_val

    if math.isfinite(a_val) and U > 0:
        u1 = U1_matrix(a_val, kp, kv, U, V)
        lam_u1 = float(np.linalg.eigvalsh(u1)[0])
        u12 = np.array([[lmax * (chi * kp * e_vmax + a_val * sum_D), 0.0], [lmax * sum_D, 0.0]])   # (36)
        norm_u12 = float(np.linalg.norm(u12, 2))
        pi = norm_u12**2 / (4.0 * lam_u1) if lam_u1 > 0 else float("inf")                     # (34)
    else:
        u1 = U1_matrix(a_val, kp, kv, U, V) if math.isfinite(a_val) else np.full((2, 2), np.nan)
        lam_u1 = float(np.linalg.eigvalsh(u1)[0]) if np.all(np.isfinite(u1)) else float("nan")
        u12 = np.full((2, 2), np.inf)
        u12[:, 1] = 0.0
        norm_u12 = float("inf")
        pi = float("inf")
    kw_min = 2.0 * pi + 2.0 * lmn_J                                                            # (33)
    kR_terms = _kR_terms(kw_min, lmn_J, lmx_J, om)
    out.update({
        "U1": u1,
        "lambda_min_U1": lam_u1,
        "U12": u12,
        "norm_U12": norm_u12,
        "Pi": pi,
        "kw_min": kw_min,
        "kR_min": max(kR_terms.values()),                                                      # (38)
        "kR_min_terms": kR_terms,
    })
    return out


def check_theorem2(L1: np.ndarray | Topology, J_list: ArrayLike, D: ArrayLike, Omega1: float, kp: float,
                   kv: float, kR: float, kw: float, a: float | None = None, ev0_norm: float = 0.0,
                   Psi0: ArrayLike | None = None, ew0: ArrayLike | None = None, v_sign: int = +1, *,
                   inertia_bound: str = "min") -> dict:
    """Check every hypothesis of Theorem 2 and Algorithm 1 (eqs. 28-38) and report margins.

    Parameters
    ----------
    L1, J_list, D, Omega1, kp, kv, a, ev0_norm, v_sign
        As in :func:`theorem2_quantities` (``a = None`` means ``a_max/2``).
    kR, kw
        Attitude gains, N m and N m s (> 0).
    Psi0
        Optional initial attitude errors ``Psi(R_i(0), R_i*(0))``, scalar or (N,): checks (28).
    ew0
        Optional initial angular-velocity errors, (N, 3) rad/s: checks the domain of attraction
        ``||e_wi(0)||^2 < (2/lmin(J_i)) kR (1 - Psi_i(0))`` (``Psi_i(0) = Omega1``, the worst case
        (28) allows, when ``Psi0`` is not given).
    inertia_bound
        ``"min"`` (seed) or ``"max"`` in the initial-rate condition.

    Returns
    -------
    dict
        ``ok``; ``conditions`` (in order ``Assumption 1``, ``0<Omega1<1``, ``(29) U>0``,
        ``(30) 0<a<a_max``, ``lambda_min(U1)>0``, ``(33)``, ``(38)`` and, when given,
        ``(28) Psi0<=Omega1``, ``(domain) ew0``), ``passed``, ``failed``: dicts with ``condition``,
        ``relation``, ``required``, ``actual``, ``slack`` (signed, > 0 = satisfied), ``margin`` (>= 0: the
        shortfall of a failed condition, the room left in a passed one), ``ok``, ``note``;
        ``quantities`` (:func:`theorem2_quantities`), ``gains``, ``U2_prime`` (53) and its
        ``lambda_min_U2_prime`` (must exceed Pi, eqs. 54-56), and ``theorem1`` (:func:`check_theorem1`
        for the same attitude gains).

    Notes
    -----
    Violations of Assumption 1 and of ``0 < Omega1 < 1`` are invalid input and raise ConfigError, so
    in a returned result those two conditions always pass.
    """
    kR = _positive(kR, "gains.kR")
    kw = _positive(kw, "gains.kw")
    which = _inertia_bound(inertia_bound)
    q = theorem2_quantities(L1, J_list, D, Omega1, kp, kv, a=a, ev0_norm=ev0_norm, v_sign=v_sign)
    n = q["N"]
    j = _as_inertia(J_list, n)
    lmn, lmx, lmin_i, lmax_i = _inertia_extremes(j)
    om = q["Omega1"]
    a_val = q["a"]

    conds = [
        _condition("Assumption 1", ">", 0.0, q["lmin"], q["lmin"],
                   note="L1 symmetric and every follower reachable from the leader (else ConfigError); "
                        "actual = lambda_min(L1) (Lemma 1)"),
        _condition("0<Omega1<1", "0 < Omega1 < 1", (0.0, 1.0), om, min(om, 1.0 - om)),
        _condition("(29) U>0", ">", 0.0, q["U"], q["U"],
                   note=f"U = lmin(L1) - chi lmax(L1) alpha_max; U > 0 iff Omega1 < {q['Omega1_max']:.6g}"),
        _condition("(30) 0<a<a_max", "0 < a < a_max", (0.0, q["a_max"]), a_val,
                   min(a_val, q["a_max"] - a_val) if math.isfinite(a_val) else min(q["a_max"], 0.0),
                   note=f"a = {q['a_source']}" + ("" if q["a_max"] > 0 else "; a_max <= 0: the interval is empty")),
        _condition("lambda_min(U1)>0", ">", 0.0, q["lambda_min_U1"], q["lambda_min_U1"],
                   note="" if math.isfinite(q["lambda_min_U1"]) else "undefined: no admissible a"),
        _condition("(33)", ">", q["kw_min"], kw, kw - q["kw_min"],
                   note=f"kw > 2 Pi + 2 lmin(J), Pi = ||U12||^2/(4 lmin(U1)) = {q['Pi']:.6g}"),
    ]
    kR_terms = _kR_terms(kw, lmn, lmx, om)
    kR_req = max(kR_terms.values())
    conds.append(_condition("(38)", ">", kR_req, kR, kR - kR_req,
                            note="kR > max{" + ", ".join(f"{k} = {v:.6g}" for k, v in kR_terms.items()) + "}"))
    psi = None
    if Psi0 is not None:
        psi = _as_psi0(Psi0, n)
        worst = float(psi.max())
        k = int(np.argmax(psi))
        conds.append(_condition("(28) Psi0<=Omega1", "<=", om, worst, om - worst, strict=False,
                                note=f"worst follower {k + 1}"))
    if ew0 is not None:
        w2 = _as_ew0_sq(ew0, n)
        p = psi if psi is not None else np.full(n, om)
        lam = lmin_i if which == "min" else lmax_i
        bound = 2.0 / lam * kR * (1.0 - p)
        k = int(np.argmin(bound - w2))
        conds.append(_condition("(domain) ew0", "<", float(bound[k]), float(w2[k]), float(bound[k] - w2[k]),
                                note=f"||e_w{k + 1}(0)||^2 < (2/l{which}(J_{k + 1})) kR (1 - Psi_{k + 1}(0)), "
                                     "worst follower" + ("" if psi is not None else "; Psi0 = Omega1 assumed")))
    u2p = U2_prime_matrix(kR, kw, j)
    return {
        "theorem": "2",
        "ok": all(c["ok"] for c in conds),
        "conditions": conds,
        "passed": [c for c in conds if c["ok"]],
        "failed": [c for c in conds if not c["ok"]],
        "gains": {"kp": q["kp"], "kv": q["kv"], "a": a_val, "kR": kR, "kw": kw, "Omega1": om},
        "quantities": q,
        "U2_prime": u2p,
        "lambda_min_U2_prime": float(np.linalg.eigvalsh(u2p)[0]),
        "theorem1": check_theorem1(kR, kw, j, Psi0=psi if psi is not None else (None if ew0 is None else om),
                                   ew0=ew0, inertia_bound=which),
    }


def _optimal_a(q: dict) -> tuple[float, float]:
    """Bounded 1-D minimisation of Pi(a) over (0, a_max) (Algorithm 1 step 2-3)."""
    args = (q["kp"], q["kv"], q["U"], q["V"], q["lmax"], q["chi"], q["e_vmax"], q["sum_D"])
    a_max = q["a_max"]
    ref = float(pi_of_a(0.5 * a_max, *args)[0])

    def f(x: float) -> float:
        return float(pi_of_a(x, *args)[0]) / ref

    lo, hi = 1e-9 * a_max, (1.0 - 1e-9) * a_max
    res = minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": 1e-12 * a_max})
    cands = [(f(0.5 * a_max), 0.5 * a_max)]
    if res.success and math.isfinite(res.fun):
        cands.append((float(res.fun), float(res.x)))
    if math.isfinite(q.get("argmin_a", float("nan"))):
        cands.append((f(q["argmin_a"]), q["argmin_a"]))
    val, a_opt = min(cands)
    return a_opt, val * ref


def select_gains(L1: np.ndarray | Topology, J_list: ArrayLike, D: ArrayLike, Omega1: float | None = None,
                 kp: float = 2.0, kv: float = 1.8, ev0_norm: float = 0.0, margin: float = 1.05, *,
                 v_sign: int = +1, Omega1_min: float = 1e-8, n_omega: int = 41,
                 Psi0: ArrayLike | None = None) -> dict:
    """Algorithm 1: gains that satisfy Theorem 2 (eqs. 30-38).

    Step 1 keeps the given ``kp, kv``; step 2 chooses ``a`` in (0, a_max) by bounded 1-D
    minimisation of ``Pi(a)`` (scipy ``minimize_scalar``); step 3 sets
    ``kw = margin (2 Pi + 2 lmin(J))``; step 4 sets ``kR = margin max{...}`` of (38) at that kw.

    Parameters
    ----------
    L1, J_list, D, kp, kv, ev0_norm, v_sign
        As in :func:`theorem2_quantities`.
    Omega1
        Initial attitude-error bound (28).  ``None``: search ``n_omega`` log-spaced values in
        ``[Omega1_min, Omega1_max)`` (those with U > 0) for the smallest kw.  Because ``kw_min`` falls
        monotonically as ``Omega1 -> 0`` the search has no interior optimum: the result is decided by
        the grid's lower end (grid-dependent) and certifies only a tiny domain of attraction.
    margin
        Factor > 1 applied to the strict lower bounds (33) and (38).
    Omega1_min, n_omega
        Search grid when ``Omega1`` is None.
    Psi0
        Optional initial attitude errors ``Psi(R_i(0), R_i*(0))`` (dimensionless, scalar or (N,)) of
        the start the gains are for: the certificate then includes (28) ``Psi_i(0) <= Omega1``, as
        :func:`check_theorem2` does for given gains.  No choice of kR, kw changes (28), so with
        ``Psi_i(0) > Omega1`` the selection is returned with ``ok = False`` and a note.

    Returns
    -------
    dict
        ``gains`` (``kp, kv, a, kw, kR, Omega1``), ``ok`` (``check_theorem2(...)['ok']``), ``check``
        (the full :func:`check_theorem2` result), ``quantities`` at the chosen ``a``, ``a_opt``,
        ``Pi_opt``, ``Pi_at_a_max_half``, ``domain_of_attraction`` (the certified set: ``Psi_i(0) <=
        Omega1``, i.e. attitude error below ``attitude_error_max_deg``, ``||e_wi(0)|| <
        ew0_norm_max[i]`` at ``Psi_i(0) = Omega1``, ``||e_v(0)|| <= ev0_norm``), ``notes``, and
        ``Omega1_search`` (None when Omega1 was given).

    Raises
    ------
    ConfigError
        ``gains.Omega1`` when ``U <= 0`` (no gains can satisfy (29)), ``gains.margin`` when
        ``margin <= 1``, and the input errors of :func:`theorem2_quantities`.
    """
    mg = _positive(margin, "gains.margin")
    if mg <= 1.0:
        raise ConfigError("gains.margin", f"must be > 1 (the bounds (33), (38) are strict), got {margin!r}")
    m = _as_L1(L1)
    n = m.shape[0]
    j = _as_inertia(J_list, n)
    if Omega1 is None:
        om_max = omega1_max(m)
        lo = _positive(Omega1_min, "gains.Omega1_min")
        if lo >= om_max:
            raise ConfigError("gains.Omega1_min",
                              f"must be below Omega1_max = {om_max:.3g} (largest Omega1 with U > 0)")
        if int(n_omega) < 2:
            raise ConfigError("gains.n_omega", "need at least 2 grid points")
        grid = np.geomspace(lo, om_max, int(n_omega) + 1)[:-1]
        kws = []
        for om in grid:
            qq = theorem2_quantities(m, j, D, om, kp, kv, ev0_norm=ev0_norm, v_sign=v_sign, n_grid=200)
            _, pi = _optimal_a(qq)
            kws.append(2.0 * pi + 2.0 * qq["lmin_J"])
        kws = np.asarray(kws)
        k = int(np.argmin(kws))
        res = select_gains(m, j, D, float(grid[k]), kp, kv, ev0_norm, mg, v_sign=v_sign, Psi0=Psi0)
        monotone = bool(np.all(np.diff(kws) > 0))
        res["Omega1_search"] = {
            "grid": grid,
            "kw_min": kws,
            "Omega1_max": om_max,
            "chosen_index": k,
            "at_lower_edge": k == 0,
            "kw_min_increasing_in_Omega1": monotone,
            "grid_dependent": True,
        }
        res["notes"].insert(0, (
            f"Omega1 searched on {len(grid)} log-spaced values in [{lo:.3g}, {om_max:.3g}) (U > 0 there); "
            f"chosen Omega1 = {grid[k]:.3g} minimises kw on this grid. The result is GRID-DEPENDENT: kw_min "
            f"{'falls monotonically' if monotone else 'falls'} as Omega1 -> 0, so the search has no interior "
            "optimum and the grid's lower end decides it."))
        return res

    q0 = theorem2_quantities(m, j, D, Omega1, kp, kv, ev0_norm=ev0_norm, v_sign=v_sign)
    if not q0["U"] > 0:
        raise ConfigError("gains.Omega1",
                          f"U = {q0['U']:.6g} <= 0 (condition 29): no gains satisfy Theorem 2 for Omega1 = "
                          f"{q0['Omega1']:.3g} on this topology; need Omega1 < {q0['Omega1_max']:.3g}")
    a_opt, pi_opt = _optimal_a(q0)
    q = theorem2_quantities(m, j, D, Omega1, kp, kv, a=a_opt, ev0_norm=ev0_norm, v_sign=v_sign)
    kw = mg * q["kw_min"]
    kR = mg * kR_lower_bound(kw, j, q["Omega1"])
    chk = check_theorem2(m, j, D, q["Omega1"], q["kp"], q["kv"], kR, kw, a=a_opt, ev0_norm=ev0_norm,
                         v_sign=v_sign, Psi0=Psi0)
    chk["quantities"]["a_source"] = "argmin Pi(a)"
    for c in chk["conditions"]:
        if c["condition"].startswith("(30)"):
            c["note"] = c["note"].replace("a = given", "a = argmin Pi(a)")
    om = q["Omega1"]
    _, _, lmin_i, _ = _inertia_extremes(j)
    ew_max = np.sqrt(2.0 * kR * (1.0 - om) / lmin_i)
    theta = math.degrees(math.acos(1.0 - om))           # Psi = 1 - cos(theta)
    notes = [
        f"a = {a_opt:.6g} 1/s minimises Pi(a) on (0, a_max = {q['a_max']:.6g}); a_max/2 gives Pi "
        f"{q0['Pi'] / pi_opt - 1.0:+.3%} relative to the minimum.",
        f"kw = {mg:g} (2 Pi + 2 lmin(J)), kR = {mg:g} max{{...}} of (38).",
        f"Certified domain of attraction: Psi_i(0) <= Omega1 = {om:.3g} (attitude error <= {theta:.3g} deg), "
        f"||e_wi(0)|| < {ew_max.min():.4g} rad/s at Psi_i(0) = Omega1, ||e_v(0)|| <= {q['ev0_norm']:g} m/s.",
        "Theorem 2 is sufficient only and very conservative: these gains are many orders of magnitude "
        "above any practical attitude gain.",
    ]
    if Psi0 is not None:
        psi = _as_psi0(Psi0, n)
        if float(psi.max()) > om:
            k = int(np.argmax(psi))
            notes.append(f"The initial attitude error Psi_{k + 1}(0) = {psi[k]:.4g} exceeds Omega1 = {om:.3g}: this "
                         "start is outside the certified domain (28), whatever kR and kw are.")
    return {
        "selection": True,
        "ok": chk["ok"],
        "gains": {"kp": q["kp"], "kv": q["kv"], "a": a_opt, "kw": kw, "kR": kR, "Omega1": om},
        "check": chk,
        "quantities": q,
        "a_opt": a_opt,
        "Pi_opt": pi_opt,
        "Pi_at_a_max_half": q0["Pi"],
        "margin": mg,
        "domain_of_attraction": {
            "Psi0_max": om,
            "attitude_error_max_deg": theta,
            "ew0_norm_max": ew_max,
            "ev0_norm_max": q["ev0_norm"],
        },
        "notes": notes,
        "Omega1_search": None,
    }


# ====================================================================== report
def _fmt(x: Any) -> str:
    if isinstance(x, tuple):
        return "(" + ", ".join(_fmt(v) for v in x) + ")"
    if isinstance(x, (float, int, np.floating, np.integer)):
        x = float(x)
        if math.isinf(x) or math.isnan(x):
            return str(x)
        return f"{x:.6g}"
    return str(x)


def _condition_table(conds: Sequence[dict]) -> list[str]:
    w = max([len(c["condition"]) for c in conds] + [9])
    lines = [f"  {'condition':<{w}}  status  {'required':<26}  {'actual':<13}  margin"]
    for c in conds:
        status = "PASS" if c["ok"] else "FAIL"
        rel = c["relation"]
        req = _fmt(c["required"])
        req = req if rel.startswith("0 <") else f"{rel} {req}"
        mtxt = _fmt(c["margin"]) + (" room" if c["ok"] else " short")
        lines.append(f"  {c['condition']:<{w}}  {status:<6}  {req:<26}  {_fmt(c['actual']):<13}  {mtxt}")
        if c.get("note"):
            lines.append(f"  {'':<{w}}          {c['note']}")
    return lines


def format_certificate(result: dict, *, label: str | None = None) -> str:
    """Human-readable report of a Theorem 1/2 check or a gain selection (``quadswarm gains SCENARIO``).

    Parameters
    ----------
    result
        Output of :func:`check_theorem1`, :func:`check_theorem2` or :func:`select_gains`.
    label
        Name of the gain set (e.g. ``"paper"``) used in the verdict line.

    Returns
    -------
    str
        Multi-line text: every condition with PASS/FAIL, required vs actual and margin (the room
        left for a passed condition, the shortfall for a failed one), and a plain verdict.
    """
    lines: list[str] = []
    name = f"the {label} gains" if label else "these gains"
    if result.get("selection"):
        g = result["gains"]
        lines.append("Algorithm 1 gain selection (paper 002, eqs. 30-38)")
        lines.append("  gains: " + ", ".join(f"{k} = {_fmt(v)}" for k, v in g.items()))
        lines.extend("  note: " + s for s in result["notes"])
        lines.append("")
        lines.append(format_certificate(result["check"], label=label or "selected"))
        return "\n".join(lines)

    if result.get("theorem") == "1":
        lines.append("Theorem 1 certificate (attitude subsystem, paper 002 eqs. 21-27)")
        lines.append(f"  kR = {_fmt(result['kR'])} N m, kw = {_fmt(result['kw'])} N m s, "
                     f"lmin(J) = {_fmt(result['lmin_J'])}, lmax(J) = {_fmt(result['lmax_J'])} kg m^2")
        lines.append(f"  b-window (27): 0 < b < {_fmt(result['b_upper'])}")
        lines.extend(_condition_table(result["conditions"]))
        verdict = "PASS" if result["ok"] else "FAIL"
        lines.append(f"RESULT: {verdict} - Theorem 1 "
                     f"{'holds' if result['ok'] else 'does NOT hold'} for {name}.")
        return "\n".join(lines)

    q = result["quantities"]
    g = result["gains"]
    lines.append("Theorem 2 certificate (paper 002 Sec. 4.3, Algorithm 1, eqs. 28-38)")
    lines.append("  gains: " + ", ".join(f"{k} = {_fmt(v)}" for k, v in g.items()) + f" (a = {q['a_source']})")
    lines.append(f"  graph: lambda(L1) = {{{', '.join(_fmt(v) for v in q['lambda_L1'])}}}, chi = {_fmt(q['chi'])}; "
                 f"U > 0 iff Omega1 < {_fmt(q['Omega1_max'])}")
    lines.append(f"  inertia: lmin(J) = {_fmt(q['lmin_J'])}, lmax(J) = {_fmt(q['lmax_J'])} kg m^2; "
                 f"sum D_i = {_fmt(q['sum_D'])} m/s^2")
    lines.append(f"  alpha_max = {_fmt(q['alpha_max'])}, U = {_fmt(q['U'])}, V = {_fmt(q['V'])}, "
                 f"a_max = {_fmt(q['a_max'])}, e_vmax = {_fmt(q['e_vmax'])}")
    lines.append(f"  lambda_min(U1) = {_fmt(q['lambda_min_U1'])}, ||U12|| = {_fmt(q['norm_U12'])}, "
                 f"Pi = {_fmt(q['Pi'])}, kw_min = {_fmt(q['kw_min'])}, kR_min(kw_min) = {_fmt(q['kR_min'])}")
    lines.extend(_condition_table(result["conditions"]))
    if result["ok"]:
        lines.append(f"RESULT: PASS - {name} satisfy every hypothesis of Theorem 2 (sufficient conditions).")
    else:
        failed = ", ".join(c["condition"] for c in result["failed"])
        lines.append(f"RESULT: FAIL - {name} do NOT satisfy Theorem 2 (failed: {failed}). "
                     "Theorem 2 is sufficient only; its failure does not imply instability.")
    t1 = result.get("theorem1")
    if t1 is not None:
        lines.append(f"Theorem 1 (attitude subsystem alone): {'PASS' if t1['ok'] else 'FAIL'}, "
                     f"b-window (27) = (0, {_fmt(t1['b_upper'])}).")
    return "\n".join(lines)
