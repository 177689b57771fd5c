"""Settling-time bounds of Theorems 1-2 of paper 000 (docs/paper-000.md).

Per layer and per axis, protocol (8) gives ``V = 1/2 |x|^2`` with

    dV/dt <= -g_sub (2 lambda_a V)^s - g_sup M^(1-r) (2 lambda_b V)^r,
    s = 1 - p/(2q),  r = 1 + p/(2q),  eps = p/(2q),

where ``g_sub`` / ``g_sup`` are the gains of the sub-linear ``sig^mu`` and super-linear
``sig^nu`` terms (mapping M1: ``alpha``/``beta``; M3: ``beta``/``alpha``).  Lemma 2 and the
tight integral then bound the settling time of the layer; the formation settles by
``T1 + T2`` (velocity layer, then position layer).

Two forms are reported (docs/paper-000.md item 13):

* ``"(15)"`` -- rigorous for the leader-following case: ``lambda_a = lambda_min(H^[1/s])``,
  ``lambda_b = lambda_min(H^[1/r])``, ``M = |E| + #{i : b_i > 0}``;
* ``"(15')"`` -- the paper's figure (leaderless derivation): ``lambda_2`` of the weighted
  follower Laplacians ``L(A^[1/s])``, ``L(A^[1/r])`` and ``M = N (N - 1) / 2``.  It is **not**
  an upper bound for leader-following (docs/paper-000.md, "Bound study": settling times near
  10 s against a (15') total of 2.95 s).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from numbers import Real
from typing import Literal

from ..errors import ConfigError
from ..graph import Topology

__all__ = [
    "LayerBound",
    "SettlingBounds",
    "fixed_time_bounds",
    "format_bounds",
    "lemma2_settling_time",
    "tight_settling_time",
]

Form = Literal["(15)", "(15')"]
Mapping = Literal["M1", "M3"]
_FIELD = "coordination.fixed_time"


# ---------------------------------------------------------------------------- helpers
def _positive(value: float, field: str) -> float:
    if isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(value) or value <= 0:
        raise ConfigError(field, f"must be a finite number > 0, got {value!r}")
    return float(value)


def lemma2_settling_time(alpha: float, beta: float, a: float, b: float, k: float = 1.0) -> float:
    """Polyakov's fixed-time bound, Lemma 2 (docs/paper-000.md).

    If ``dV/dt <= -(alpha V^a + beta V^b)^k`` with ``a k < 1 < b k``, then ``V`` reaches 0
    before ``T_max = 1 / (alpha^k (1 - a k)) + 1 / (beta^k (b k - 1))`` whatever ``V(0)``.

    Parameters
    ----------
    alpha, beta
        Gains of the sub- and super-linear terms (units of ``V^(1-a)/s`` and ``V^(1-b)/s``
        for ``k = 1``).
    a, b
        Exponents, ``a > 0``, ``b > 0``.
    k
        Outer exponent, ``k > 0``, with ``a k < 1`` and ``b k > 1``.

    Returns
    -------
    float
        ``T_max`` in seconds.

    Raises
    ------
    ConfigError
        If an argument is not positive or the exponent conditions fail.
    """
    alpha, beta = _positive(alpha, "alpha"), _positive(beta, "beta")
    a, b, k = _positive(a, "a"), _positive(b, "b"), _positive(k, "k")
    if a * k >= 1.0:
        raise ConfigError("a", f"Lemma 2 needs a*k < 1, got a*k = {a * k}")
    if b * k <= 1.0:
        raise ConfigError("b", f"Lemma 2 needs b*k > 1, got b*k = {b * k}")
    return 1.0 / (alpha**k * (1.0 - a * k)) + 1.0 / (beta**k * (b * k - 1.0))


def tight_settling_time(alpha: float, beta: float, eps: float) -> float:
    """Tight fixed-time bound for symmetric exponents (docs/paper-000.md, Parsegov et al.).

    For ``dV/dt <= -(alpha V^(1-eps) + beta V^(1+eps))``,
    ``T_max = int_0^inf dV / (alpha V^(1-eps) + beta V^(1+eps)) = pi / (2 eps sqrt(alpha beta))``.
    By AM-GM it is at most ``pi/4`` times Lemma 2's ``(1/eps)(1/alpha + 1/beta)``.

    Parameters
    ----------
    alpha, beta
        Gains, > 0.
    eps
        Exponent offset, ``0 < eps < 1``.

    Returns
    -------
    float
        ``T_max`` in seconds.
    """
    alpha, beta, eps = _positive(alpha, "alpha"), _positive(beta, "beta"), _positive(eps, "eps")
    if eps >= 1.0:
        raise ConfigError("eps", f"must be < 1, got {eps}")
    return math.pi / (2.0 * eps * math.sqrt(alpha * beta))


# ---------------------------------------------------------------------------- results
@dataclass(frozen=True)
class LayerBound:
    """Settling-time bound of one layer of protocol (8), eq. (15) or (15').

    Attributes
    ----------
    lemma2_s
        Lemma-2 form ``(2q/p) [1/(g_sub (2 lambda_a)^s) + M^(p/2q)/(g_sup (2 lambda_b)^r)]``, s.
    tight_s
        Tight form ``pi q / (p sqrt(g_sub (2 lambda_a)^s g_sup M^(1-r) (2 lambda_b)^r))``, s.
    lambda_a
        ``lambda_min(H^[1/s])`` for (15), ``lambda_2(L(A^[1/s]))`` for (15') (weight units^(1/s)).
    lambda_b
        ``lambda_min(H^[1/r])`` for (15), ``lambda_2(L(A^[1/r]))`` for (15').
    M
        Number of summands in Lemma 3.
    s, r
        Lyapunov exponents ``1 -/+ p/(2q)``.
    gain_sub, gain_sup
        Gains of ``sig^mu`` and ``sig^nu`` after the M1/M3 mapping, 1/s.
    """

    lemma2_s: float
    tight_s: float
    lambda_a: float
    lambda_b: float
    M: int
    s: float
    r: float
    gain_sub: float
    gain_sup: float

    @property
    def eps(self) -> float:
        """``p / (2q) = 1 - s = r - 1``."""
        return 1.0 - self.s


@dataclass(frozen=True)
class SettlingBounds:
    """Theorems 1-2: velocity-layer ``T1`` and position-layer ``T2`` bounds of one form.

    Attributes
    ----------
    form
        ``"(15)"`` (rigorous) or ``"(15')"`` (paper-style, not a guarantee).
    T1, T2
        Velocity layer (``alpha1, beta1``) and position layer (``alpha2, beta2``).
    p, q, mapping
        The inputs they were computed from.
    """

    form: Form
    T1: LayerBound
    T2: LayerBound
    p: int
    q: int
    mapping: Mapping = "M1"

    @property
    def total_lemma2_s(self) -> float:
        """``T1 + T2`` in the Lemma-2 form, s."""
        return self.T1.lemma2_s + self.T2.lemma2_s

    @property
    def total_tight_s(self) -> float:
        """``T1 + T2`` in the tight form, s."""
        return self.T1.tight_s + self.T2.tight_s

    @property
    def is_guarantee(self) -> bool:
        """True for (15); False for (15'), which is not an upper bound here (docs/paper-000.md)."""
        return self.form == "(15)"


# ---------------------------------------------------------------------------- bounds
def _integer(value: object, field: str, parity: int, what: str) -> int:
    ok = not isinstance(value, bool) and isinstance(value, Real) and float(value).is_integer()
    if not ok or int(value) <= 0 or int(value) % 2 != parity:
        raise ConfigError(field, f"must be a positive {what} integer, got {value!r}")
    return int(value)


def _layer(g_sub: float, g_sup: float, lam_a: float, lam_b: float, m: int, s: float, r: float) -> LayerBound:
    c_sub = g_sub * (2.0 * lam_a) ** s                     # dV/dt <= -c_sub V^s - c_sup V^r
    c_sup = g_sup * m ** (1.0 - r) * (2.0 * lam_b) ** r
    eps = 1.0 - s
    return LayerBound(
        lemma2_s=lemma2_settling_time(c_sub, c_sup, s, r),
        tight_s=tight_settling_time(c_sub, c_sup, eps),
        lambda_a=lam_a, lambda_b=lam_b, M=m, s=s, r=r, gain_sub=g_sub, gain_sup=g_sup,
    )


def fixed_time_bounds(
    topology: Topology,
    alpha1: float,
    beta1: float,
    alpha2: float,
    beta2: float,
    p: int,
    q: int,
    *,
    form: Form = "(15)",
    mapping: Mapping = "M1",
) -> SettlingBounds:
    """Settling-time bounds ``T1``, ``T2`` of Theorems 1-2, eq. (15) or (15').

    Parameters
    ----------
    topology
        Leader-follower graph; the follower block must be undirected.
    alpha1, beta1
        Velocity-layer gains of protocol (8), 1/s.
    alpha2, beta2
        Position-layer gains of protocol (8), 1/s.
    p, q
        Even and odd positive integers, ``p < q`` (exponents ``1 -/+ p/q``).
    form
        ``"(15)"``: ``lambda_min`` of ``H^[2q/(2q-p)]`` and ``H^[2q/(2q+p)]``,
        ``M = |E| + #{b_i > 0}``; needs ``H`` positive definite (a pinned follower in every
        connected component).  ``"(15')"``: ``lambda_2`` of the weighted follower
        Laplacians, ``M = N(N-1)/2``; needs a connected follower graph.
    mapping
        ``"M1"``: ``alpha`` multiplies ``sig^mu`` (default); ``"M3"``: ``alpha`` multiplies
        ``sig^nu``, so the sub-linear gain in the bound is ``beta``.

    Returns
    -------
    SettlingBounds
        Both the Lemma-2 and the tight form of each layer, in seconds.

    Raises
    ------
    ConfigError
        Naming the offending field, e.g. ``"coordination.fixed_time.p"`` or ``"topology.directed"``.
    """
    p = _integer(p, f"{_FIELD}.p", 0, "even")
    q = _integer(q, f"{_FIELD}.q", 1, "odd")
    if p >= q:
        raise ConfigError(f"{_FIELD}.p", f"must be < q (got p={p}, q={q})")
    gains = {name: _positive(v, f"{_FIELD}.{name}") for name, v in
             (("alpha1", alpha1), ("beta1", beta1), ("alpha2", alpha2), ("beta2", beta2))}
    if mapping not in ("M1", "M3"):
        raise ConfigError(f"{_FIELD}.mapping", f"must be 'M1' or 'M3', got {mapping!r}")
    if form not in ("(15)", "(15')"):
        raise ConfigError("bounds.form", f"must be \"(15)\" or \"(15')\", got {form!r}")
    if not topology.is_follower_graph_undirected():
        raise ConfigError("topology.directed", "the bounds of Theorems 1-2 need an undirected follower graph")

    s, r = 1.0 - p / (2 * q), 1.0 + p / (2 * q)
    n = topology.n_followers
    if form == "(15)":
        topology.validate(require_undirected=True)          # every component pinned <=> H > 0
        lam_a, lam_b = topology.lambda_min_H(1.0 / s), topology.lambda_min_H(1.0 / r)
        m = topology.n_edges_undirected() + int((topology.pinning > 0).sum())
        what = "H is not positive definite"
    else:
        lam_a, lam_b = topology.lambda_2(1.0 / s), topology.lambda_2(1.0 / r)
        m = n * (n - 1) // 2
        what = "the follower graph is not connected (lambda_2 = 0)"
    tol = 1e-12 * max(1.0, float(abs(topology.adjacency).max()))
    if min(lam_a, lam_b) <= tol:
        raise ConfigError("topology.edges", f"{what}: no fixed-time bound")

    if mapping == "M1":
        (sub1, sup1), (sub2, sup2) = (gains["alpha1"], gains["beta1"]), (gains["alpha2"], gains["beta2"])
    else:
        (sub1, sup1), (sub2, sup2) = (gains["beta1"], gains["alpha1"]), (gains["beta2"], gains["alpha2"])
    return SettlingBounds(
        form=form,
        T1=_layer(sub1, sup1, lam_a, lam_b, m, s, r),
        T2=_layer(sub2, sup2, lam_a, lam_b, m, s, r),
        p=p, q=q, mapping=mapping,
    )


def format_bounds(bounds_list: Iterable[SettlingBounds]) -> str:
    """Plain-text table for ``quadswarm bounds``: one row per form, times in seconds."""
    rows = list(bounds_list)
    head = (f"{'form':<6} {'p/q':>5} {'map':>3} | {'Lemma-2: T1':>11} {'T2':>8} {'total':>8} | "
            f"{'tight: T1':>9} {'T2':>8} {'total':>8} | guarantee")
    lines = [head, "-" * len(head)]
    for b in rows:
        lines.append(
            f"{b.form:<6} {f'{b.p}/{b.q}':>5} {b.mapping:>3} | {b.T1.lemma2_s:>11.2f} {b.T2.lemma2_s:>8.2f} "
            f"{b.total_lemma2_s:>8.2f} | {b.T1.tight_s:>9.2f} {b.T2.tight_s:>8.2f} {b.total_tight_s:>8.2f} | "
            f"{'yes' if b.is_guarantee else 'NO'}"
        )
    lines += [
        "",
        "(15):  rigorous upper bound, lambda_min(H^[.]) and M = |E| + #{b_i > 0}.",
        "(15'): the paper's figure (lambda_2 of the weighted follower Laplacians, M = N(N-1)/2);",
        "       it is NOT a guarantee: leader-following settling times exceed it (docs/paper-000.md).",
    ]
    return "\n".join(lines)
