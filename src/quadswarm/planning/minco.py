"""MINCO trajectory class of GCOPTER (docs/paper-002.md; Wang et al., T-RO 2022, ref. [22]).

A MINCO trajectory with ``N_p`` pieces and order ``s`` is the unique minimiser of the control
effort ``int ||p^(s)||^2 dt`` (paper 002 problem 6 with ``W = I``) among trajectories that start
at the head state ``[p, p', ..., p^(s-1)](0)``, end at the tail state, and pass through the
interior waypoints ``q_i`` at the junction times ``T_0 + ... + T_i``.  Piece ``i`` is

    p_i(t) = sum_{k=0}^{2s-1} c_{i,k} t^k ,   t in [0, T_i]  (local time, ascending powers),

and the coefficients solve the banded linear system ``M(T) c = b(q)`` (docs/paper-002.md) whose rows are
ordered exactly as GCOPTER's ``minco.hpp`` (``MINCO_S3NU``, ``MINCO_S4NU``):

1. head, ``s`` rows: ``k! c_{0,k} = head_k``, k = 0..s-1;
2. junction i = 0..N_p-2, ``2s`` rows: continuity of derivatives s..2s-2, the waypoint row
   ``beta^(0)(T_i)^T c_i = q_i``, continuity of derivatives 0..s-1, where a continuity row of
   order k reads ``beta^(k)(T_i)^T c_i - k! c_{i+1,k} = 0``;
3. tail, ``s`` rows: ``beta^(k)(T_{N_p-1})^T c_{N_p-1} = tail_k``, k = 0..s-1.

The matrix has lower and upper bandwidth ``2s``.  The head block is diagonal, so the head
coefficients are set to ``head_k / k!`` and the remaining rows ``M[s:, s:]`` (same band, same
row order) are solved with :func:`scipy.linalg.solve_banded`; see :class:`_System` for why this
matters for the row-wise backward error.  The gradient of any objective ``K(c, T)`` with respect to
``(q, T)`` follows from one adjoint solve with ``M(T)^T`` (docs/paper-002.md, GCOPTER ``propogateGrad``).

Units: positions in m, durations in s; the coefficient ``c_{i,k}`` has units m/s^k.  The
coefficient array layout is ``coeffs[i, k, axis]`` with shape ``(N_p, 2s, 3)``; flattening it
row-major gives the stacked ``c`` of docs/paper-002.md (row ``2s i + k`` belongs to piece i, power k).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import solve_banded

from .._jit import njit
from .polynomial import PiecewisePolynomial

__all__ = [
    "Minco",
    "beta",
    "band_system",
    "rhs_vector",
    "solve_coefficients",
    "junction_orders",
    "forward_T",
    "backward_T",
    "grad_T",
    "smoothed_l1",
]


# --------------------------------------------------------------------------- helpers


def _falling(n: np.ndarray, k: int) -> np.ndarray:
    """Falling factorial ``n!/(n-k)!`` for integer arrays ``n`` (0 where ``n < k``)."""
    n = np.asarray(n)
    out = np.ones(n.shape, dtype=float)
    for j in range(k):
        out = out * (n - j)
    return np.where(n >= k, out, 0.0)


def beta(k: int, t: np.ndarray | float, n: int) -> np.ndarray:
    """k-th derivative of the monomial basis ``[t^0, ..., t^(n-1)]`` (docs/paper-002.md, ``beta^(k)``).

    Entry ``j`` is ``j!/(j-k)! t^(j-k)`` for ``j >= k`` and 0 otherwise (``0^0 = 1``).

    Parameters
    ----------
    k : int
        Derivative order, ``k >= 0``.
    t : float or array of shape (...)
        Local time(s), s.
    n : int
        Number of basis functions (``2s`` for MINCO).

    Returns
    -------
    ndarray, shape (*t.shape, n)
        Row vector(s) ``beta^(k)(t)^T``; ``beta(k, t, n) @ c`` is the k-th derivative of the
        polynomial with ascending coefficients ``c`` (units of ``c_j`` times s^(j-k)).
    """
    if k < 0:
        raise ValueError(f"derivative order k must be >= 0, got {k}")
    t = np.asarray(t, dtype=float)
    j = np.arange(n)
    expo = np.maximum(j - k, 0)
    return _falling(j, k) * np.power(t[..., None], expo)


@njit
def _beta_all_kernel(t, n, kmax, out):
    for i in range(t.shape[0]):
        for k in range(kmax + 1):
            for j in range(n):
                if j < k:
                    out[i, k, j] = 0.0
                    continue
                f = 1.0
                for m in range(j - k + 1, j + 1):
                    f *= m
                out[i, k, j] = f * t[i] ** (j - k)


def _beta_all(t: np.ndarray, n: int, kmax: int) -> np.ndarray:
    """``beta^(k)(t_i)`` for k = 0..kmax: shape ``(len(t), kmax+1, n)`` (equals stacking :func:`beta`)."""
    t = np.ascontiguousarray(t, dtype=float).ravel()
    out = np.empty((t.shape[0], kmax + 1, n))
    _beta_all_kernel(t, n, kmax, out)
    return out


def junction_orders(s: int) -> tuple[np.ndarray, np.ndarray]:
    """Derivative order and kind of the 2s rows of one junction, in GCOPTER's order (docs/paper-002.md).

    Returns
    -------
    orders : (2s,) int
        ``[s, ..., 2s-2, 0, 0, 1, ..., s-1]``: the waypoint row (index ``s-1``) has order 0.
    is_cont : (2s,) bool
        True for continuity rows, False for the waypoint row.
    """
    orders = np.array([*range(s, 2 * s - 1), 0, *range(s)], dtype=int)
    is_cont = np.ones(2 * s, dtype=bool)
    is_cont[s - 1] = False
    return orders, is_cont


def _entries(s: int, T: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Non-zero entries ``(row, col, value)`` of ``M(T)`` (docs/paper-002.md row ordering)."""
    npc = T.shape[0]
    nc = 2 * s
    B = _beta_all(T, nc, 2 * s - 1)  # (Np, 2s, 2s): B[i, k, n] = beta^(k)_n(T_i)
    rows, cols, vals = [], [], []
    # 1. head: k! c_{0,k} = head_k
    kk = np.arange(s)
    rows.append(kk)
    cols.append(kk)
    vals.append(np.array([math.factorial(k) for k in kk], dtype=float))
    # 2. junctions
    if npc > 1:
        orders, is_cont = junction_orders(s)
        i = np.arange(npc - 1)[:, None, None]          # (Np-1, 1, 1)
        j = np.arange(nc)[None, :, None]               # (1, 2s, 1) local row
        n = np.arange(nc)[None, None, :]               # (1, 1, 2s) power
        kj = orders[j]                                 # derivative order of the row
        r = s + nc * i + j
        c = nc * i + n
        v = B[np.arange(npc - 1)[:, None, None], kj, n]
        keep = np.broadcast_to(n >= kj, v.shape)
        rows.append(np.broadcast_to(r, v.shape)[keep])
        cols.append(np.broadcast_to(c, v.shape)[keep])
        vals.append(v[keep])
        # -k! c_{i+1,k} of the continuity rows
        jc = np.nonzero(is_cont)[0]
        ii = np.arange(npc - 1)[:, None]
        rows.append((s + nc * ii + jc[None, :]).ravel())
        cols.append((nc * (ii + 1) + orders[jc][None, :]).ravel())
        vals.append(np.broadcast_to(-np.array([math.factorial(o) for o in orders[jc]], float),
                                    (npc - 1, jc.size)).ravel())
    # 3. tail
    last = npc - 1
    k = np.arange(s)[:, None]
    n = np.arange(nc)[None, :]
    keep = np.broadcast_to(n >= k, (s, nc))
    rows.append(np.broadcast_to(nc * npc - s + k, (s, nc))[keep])
    cols.append(np.broadcast_to(nc * last + n, (s, nc))[keep])
    vals.append(B[last, :s, :][keep])
    return np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)


def _pack(rows: np.ndarray, cols: np.ndarray, vals: np.ndarray, n: int, lo: int, up: int) -> np.ndarray:
    """Band storage of :func:`scipy.linalg.solve_banded`: ``ab[up + i - j, j] = A[i, j]``."""
    ab = np.zeros((lo + up + 1, n))
    d = up + rows - cols
    if np.any(d < 0) or np.any(d > lo + up):
        raise AssertionError("entry outside the declared band")  # internal invariant
    ab[d, cols] = vals
    return ab


def band_system(s: int, T: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """Band forms of ``M(T)`` and of ``M(T)^T`` (docs/paper-002.md).

    Parameters
    ----------
    s : int
        Order (``s >= 1``); unknowns ``2s N_p``.
    T : (N_p,) float
        Piece durations, s, all > 0.

    Returns
    -------
    ab : (4s+1, 2s N_p) float
        ``M(T)`` in the band storage of :func:`scipy.linalg.solve_banded` with
        ``(l, u) = (2s, 2s)``.
    abT : (4s+1, 2s N_p) float
        ``M(T)^T`` in the same storage (lower and upper bandwidths swapped; both are 2s).
    w : int
        The bandwidth ``2s`` (use ``(w, w)`` as ``(l, u)``).
    """
    T = np.asarray(T, dtype=float)
    r, c, v = _entries(s, T)
    n = 2 * s * T.shape[0]
    w = 2 * s
    return _pack(r, c, v, n, w, w), _pack(c, r, v, n, w, w), w


def rhs_vector(s: int, head: np.ndarray, tail: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Right-hand side ``b(q)`` of ``M c = b`` (docs/paper-002.md), shape ``(2s N_p, 3)``.

    Parameters
    ----------
    head, tail : (s, 3)
        ``[p, p', ..., p^(s-1)]`` at the start and at the end (m, m/s, ...).
    q : (N_p-1, 3)
        Interior waypoints, m.
    """
    npc = q.shape[0] + 1
    nc = 2 * s
    b = np.zeros((nc * npc, 3))
    b[:s] = head
    b[s + nc * np.arange(npc - 1) + (s - 1)] = q
    b[nc * npc - s:] = tail
    return b


class _System:
    """``M(T)`` split at the head block (docs/paper-002.md), ready for banded forward and adjoint solves.

    The head rows are ``k! c_{0,k} = head_k`` (a diagonal block ``D``), so with
    ``M = [[D, 0], [C, M']]`` the head coefficients are ``head_k / k!`` exactly and the rest
    solves ``M' c' = b' - C c_head``.  ``M' = M[s:, s:]`` keeps GCOPTER's row order and the
    bandwidth ``(2s, 2s)``; it is solved with :func:`scipy.linalg.solve_banded`.  This
    reproduces what GCOPTER's LU *without* pivoting gives for the head rows (exact), whereas
    partial pivoting on the full M would mix them with the junction rows and perturb the head
    coefficients at rounding level (a 100 % componentwise error when a head entry is 0).
    The adjoint ``M^T G = g`` needs only ``G[s:] = M'^-T g[s:]`` (the head multipliers do not
    enter the gradient).
    """

    def __init__(self, s: int, T: np.ndarray) -> None:
        self.s = s
        self.T = np.array(T, dtype=float)
        r, c, v = _entries(s, self.T)
        self.n = 2 * s * self.T.shape[0]
        self.w = 2 * s
        inner = (r >= s) & (c >= s)
        coup = (r >= s) & (c < s)
        if np.any((r < s) & (c >= s)):
            raise AssertionError("head rows must only touch the head coefficients")  # invariant
        n1 = self.n - s
        self.ab = _pack(r[inner] - s, c[inner] - s, v[inner], n1, self.w, self.w)
        self.abT = _pack(c[inner] - s, r[inner] - s, v[inner], n1, self.w, self.w)
        self.c_rows, self.c_cols, self.c_vals = r[coup] - s, c[coup], v[coup]
        self.fact = np.array([math.factorial(k) for k in range(s)], dtype=float)

    def solve(self, b: np.ndarray) -> np.ndarray:
        """``c = M^-1 b`` for ``b`` of shape (n, 3)."""
        s = self.s
        c = np.empty_like(b)
        c[:s] = b[:s] / self.fact[:, None]
        rhs = b[s:].copy()
        np.subtract.at(rhs, self.c_rows, self.c_vals[:, None] * c[self.c_cols])
        c[s:] = solve_banded((self.w, self.w), self.ab, rhs, check_finite=False)
        return c

    def solve_adjoint_tail(self, g: np.ndarray) -> np.ndarray:
        """Rows ``s..n-1`` of ``G = M^-T g`` (shape (n-s, 3)); these are all the gradient needs."""
        return solve_banded((self.w, self.w), self.abT, g[self.s:], check_finite=False)


def solve_coefficients(s: int, head: np.ndarray, tail: np.ndarray, q: np.ndarray,
                       T: np.ndarray) -> np.ndarray:
    """Solve ``M(T) c = b(q)`` for any order ``s >= 1`` (docs/paper-002.md; also used by the formation planner).

    Parameters
    ----------
    s : int
        Order (``2s`` coefficients per piece).
    head, tail : (s, 3)
        Boundary states ``[p, ..., p^(s-1)]`` (m, m/s, ...).
    q : (N_p-1, 3)
        Interior waypoints, m.
    T : (N_p,)
        Durations, s, > 0.

    Returns
    -------
    coeffs : (N_p, 2s, 3)
        Ascending-power coefficients of each piece (m/s^k).
    """
    T = np.asarray(T, dtype=float)
    c = _System(s, T).solve(rhs_vector(s, head, tail, q))
    return c.reshape(T.shape[0], 2 * s, 3)


# --------------------------------------------------------------------------- MINCO


class Minco:
    """MINCO trajectory of order ``s`` (3: minimum jerk, quintic; 4: minimum snap, septic).

    Parameters
    ----------
    s : int
        Order, 3 or 4 (GCOPTER ``MINCO_S3NU`` / ``MINCO_S4NU``).
    head, tail : array_like, shape (s, 3)
        ``[p, p', ..., p^(s-1)]`` at the start and at the end of the trajectory
        (m, m/s, m/s^2[, m/s^3]).

    Notes
    -----
    The band matrix of the last ``T`` used by :meth:`solve` is cached, so that
    :meth:`propagate_gradient` at the same ``T`` only performs the adjoint solve.
    """

    def __init__(self, s: int, head: np.ndarray, tail: np.ndarray) -> None:
        if s not in (3, 4):
            raise ValueError(f"MINCO order s must be 3 or 4, got {s!r}")
        self.s = int(s)
        self.head = self._state(head, "head")
        self.tail = self._state(tail, "tail")
        self._cache: _System | None = None
        k = np.arange(self.s, 2 * self.s)
        self._alpha = _falling(k, self.s)  # alpha_k = k!/(k-s)!, k = s..2s-1 (docs/paper-002.md)
        self._pw = k[:, None] + k[None, :] - 2 * self.s  # k + l - 2s

    def _state(self, x: np.ndarray, name: str) -> np.ndarray:
        a = np.array(x, dtype=float)
        if a.shape != (self.s, 3):
            raise ValueError(f"{name} must have shape ({self.s}, 3), got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{name} must be finite")
        return a

    @property
    def ncoef(self) -> int:
        """Coefficients per piece and axis, ``2s``."""
        return 2 * self.s

    def _check_T(self, T: np.ndarray) -> np.ndarray:
        T = np.asarray(T, dtype=float)
        if T.ndim != 1 or T.size < 1:
            raise ValueError(f"T must be a non-empty 1-D array of durations, got shape {T.shape}")
        if not np.all(np.isfinite(T)) or np.any(T <= 0.0):
            raise ValueError("all durations T must be finite and > 0")
        return T

    def _check_c(self, coeffs: np.ndarray, T: np.ndarray) -> np.ndarray:
        c = np.asarray(coeffs, dtype=float)
        if c.shape != (T.shape[0], self.ncoef, 3):
            raise ValueError(f"coeffs must have shape ({T.shape[0]}, {self.ncoef}, 3), got {c.shape}")
        return c

    def _system(self, T: np.ndarray) -> _System:
        if self._cache is None or self._cache.T.shape != T.shape or not np.array_equal(self._cache.T, T):
            self._cache = _System(self.s, T)
        return self._cache

    # ------------------------------------------------------------------ solve

    def solve(self, q: np.ndarray, T: np.ndarray) -> np.ndarray:
        """Coefficients of the MINCO trajectory through ``q`` with durations ``T`` (docs/paper-002.md).

        Parameters
        ----------
        q : (N_p-1, 3)
            Interior waypoints, m (an empty ``(0, 3)`` array for a single piece).
        T : (N_p,)
            Piece durations, s, all > 0.

        Returns
        -------
        coeffs : (N_p, 2s, 3)
            ``coeffs[i, k]`` = ``c_{i,k}`` (m/s^k), ascending powers of local time.
        """
        T = self._check_T(T)
        q = np.asarray(q, dtype=float)
        if q.size == 0:
            q = q.reshape(0, 3)
        if q.shape != (T.shape[0] - 1, 3):
            raise ValueError(f"q must have shape ({T.shape[0] - 1}, 3) for {T.shape[0]} pieces, got {q.shape}")
        c = self._system(T).solve(rhs_vector(self.s, self.head, self.tail, q))
        return c.reshape(T.shape[0], self.ncoef, 3)

    # ------------------------------------------------------------------ energy

    def _hankel(self, T: np.ndarray, offset: int) -> np.ndarray:
        """``alpha_k alpha_l T^(k+l-2s+offset) / (k+l-2s+1)^offset``: shape (N_p, s, s)."""
        aa = self._alpha[:, None] * self._alpha[None, :]
        p = self._pw + offset
        den = (self._pw + 1.0) if offset == 1 else 1.0
        return aa * np.power(T[:, None, None], p) / den

    def energy(self, coeffs: np.ndarray, T: np.ndarray) -> float:
        """Control effort ``E = sum_i int_0^{T_i} ||p_i^(s)||^2 dt`` (docs/paper-002.md, ``W = I``).

        ``E = sum_i sum_{k,l=s}^{2s-1} alpha_k alpha_l T_i^(k+l-2s+1)/(k+l-2s+1) c_{i,k}.c_{i,l}``
        with ``alpha_k = k!/(k-s)!``.

        Parameters
        ----------
        coeffs : (N_p, 2s, 3)
        T : (N_p,)
            Durations, s.

        Returns
        -------
        float
            Energy, m^2/s^(2s-1).
        """
        T = self._check_T(T)
        c = self._check_c(coeffs, T)[:, self.s:, :]  # (Np, s, 3), powers s..2s-1
        H = self._hankel(T, 1)
        return float(np.einsum("ikd,ikl,ild->", c, H, c))

    def energy_partials(self, coeffs: np.ndarray, T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Partial derivatives of :meth:`energy` at fixed ``c`` and at fixed ``T`` (docs/paper-002.md).

        Returns
        -------
        dE_dc : (N_p, 2s, 3)
            ``2 sum_l alpha_k alpha_l T_i^(k+l-2s+1)/(k+l-2s+1) c_{i,l}`` for k >= s, 0 for k < s.
        dE_dT : (N_p,)
            ``sum_{k,l} alpha_k alpha_l T_i^(k+l-2s) c_{i,k}.c_{i,l}`` (the integrand at t = T_i).
        """
        T = self._check_T(T)
        c = self._check_c(coeffs, T)
        ch = c[:, self.s:, :]
        dc = np.zeros_like(c)
        dc[:, self.s:, :] = 2.0 * np.einsum("ikl,ild->ikd", self._hankel(T, 1), ch)
        dT = np.einsum("ikd,ikl,ild->i", ch, self._hankel(T, 0), ch)
        return dc, dT

    # ------------------------------------------------------------------ gradient

    def propagate_gradient(self, coeffs: np.ndarray, T: np.ndarray, dK_dc: np.ndarray,
                           dK_dT: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Gradient of ``K(c(q, T), T)`` with respect to ``(q, T)`` by one adjoint solve (docs/paper-002.md).

        ``G = M(T)^-T dK/dc``; ``dK/dq_i = G[waypoint row of q_i]``;
        ``dK/dT_i = dK/dT_i|_c - sum_{r in rows(i)} G[r] . (beta^(k_r+1)(T_i)^T c_i)``, where
        ``rows(i)`` are the 2s junction rows of piece i (s tail rows for the last piece) and
        ``k_r`` is the derivative order of row r.  Head rows do not depend on T.

        Parameters
        ----------
        coeffs : (N_p, 2s, 3)
            The solution of :meth:`solve` at ``T``.
        T : (N_p,)
            Durations, s.
        dK_dc : (N_p, 2s, 3)
            ``dK/dc`` (same layout as ``coeffs``).
        dK_dT : (N_p,)
            ``dK/dT`` at fixed ``c``.

        Returns
        -------
        dK_dq : (N_p-1, 3)
            Gradient with respect to the interior waypoints.
        dK_dT_total : (N_p,)
            Total derivative with respect to the durations.
        """
        T = self._check_T(T)
        c = self._check_c(coeffs, T)
        s, nc, npc = self.s, self.ncoef, T.shape[0]
        g = np.asarray(dK_dc, dtype=float)
        if g.shape != c.shape:
            raise ValueError(f"dK_dc must have shape {c.shape}, got {g.shape}")
        dT = np.array(dK_dT, dtype=float)
        if dT.shape != T.shape:
            raise ValueError(f"dK_dT must have shape {T.shape}, got {dT.shape}")
        # G = M^-T dK/dc; the head rows of G are not needed (head rows do not depend on T or q)
        G = np.zeros((nc * npc, 3))
        G[s:] = self._system(T).solve_adjoint_tail(g.reshape(-1, 3))

        B = _beta_all(T, nc, 2 * s)  # orders 0..2s (beta^(k_r+1) needs up to 2s-1+1)
        # dM/dT_i c_i for the junction rows: beta^(k+1)(T_i) . c_i, shape (Np-1, 2s, 3)
        orders, _ = junction_orders(s)
        dq = np.zeros((npc - 1, 3))
        if npc > 1:
            jr = s + nc * np.arange(npc - 1)[:, None] + np.arange(nc)[None, :]  # (Np-1, 2s) rows
            Gj = G[jr]                                                          # (Np-1, 2s, 3)
            D = np.einsum("ijn,ind->ijd", B[: npc - 1][:, orders + 1, :], c[: npc - 1])
            dT[: npc - 1] -= np.einsum("ijd,ijd->i", Gj, D)
            dq = Gj[:, s - 1, :].copy()
        # tail rows of the last piece: orders 0..s-1
        Gt = G[nc * npc - s:]
        Dt = B[npc - 1, 1 : s + 1, :] @ c[npc - 1]  # (s, 3)
        dT[npc - 1] -= float(np.sum(Gt * Dt))
        return dq, dT

    # ------------------------------------------------------------------ output

    def trajectory(self, coeffs: np.ndarray, T: np.ndarray, t0: float = 0.0) -> PiecewisePolynomial:
        """The trajectory as a :class:`PiecewisePolynomial` starting at ``t0`` (s).

        Breaks are ``t0 + [0, T_0, T_0 + T_1, ...]``; coefficients are re-laid out to
        ``(N_p, 3, 2s)``.  After the end the final state is held (zero derivatives).
        """
        T = self._check_T(T)
        c = self._check_c(coeffs, T)
        breaks = float(t0) + np.concatenate([[0.0], np.cumsum(T)])
        return PiecewisePolynomial(breaks, np.ascontiguousarray(np.transpose(c, (0, 2, 1))))


# --------------------------------------------------------------------------- time map (docs/paper-002.md)


def forward_T(tau: np.ndarray | float, T_min: float = 0.0) -> np.ndarray:
    """GCOPTER's C^2 diffeomorphism R -> (T_min, inf) (docs/paper-002.md, ``forwardT``).

    ``T = T_min + tau^2/2 + tau + 1`` for ``tau > 0`` and ``T_min + 1/(tau^2/2 - tau + 1)``
    for ``tau <= 0``.

    Parameters
    ----------
    tau : float or array
        Unconstrained variable (dimensionless, 1 unit = 1 s near tau = 0).
    T_min : float
        Optional lower bound on the duration (s), Assumption 3; GCOPTER uses 0.

    Returns
    -------
    ndarray, same shape as ``tau``
        Durations, s.
    """
    tau = np.asarray(tau, dtype=float)
    pos = tau > 0
    out = np.where(pos, 0.5 * tau * tau + tau + 1.0, 1.0 / (0.5 * tau * tau - tau + 1.0))
    return out + float(T_min)


def backward_T(T: np.ndarray | float, T_min: float = 0.0) -> np.ndarray:
    """Inverse of :func:`forward_T` (docs/paper-002.md, ``backwardT``).

    ``tau = sqrt(2 T' - 1) - 1`` for ``T' > 1`` and ``1 - sqrt(2/T' - 1)`` for ``T' <= 1``,
    with ``T' = T - T_min``.

    Raises
    ------
    ValueError
        If some ``T <= T_min``.
    """
    Tp = np.asarray(T, dtype=float) - float(T_min)
    if np.any(~(Tp > 0.0)):
        raise ValueError("backward_T needs T > T_min")
    big = Tp > 1.0
    out = np.empty_like(Tp)
    out[big] = np.sqrt(2.0 * Tp[big] - 1.0) - 1.0
    out[~big] = 1.0 - np.sqrt(2.0 / Tp[~big] - 1.0)
    return out


def grad_T(tau: np.ndarray | float) -> np.ndarray:
    """``dT/dtau`` of :func:`forward_T` (docs/paper-002.md, ``backwardGradT``; independent of T_min).

    ``tau + 1`` for ``tau > 0`` and ``(1 - tau)/(tau^2/2 - tau + 1)^2`` for ``tau <= 0``.
    """
    tau = np.asarray(tau, dtype=float)
    den = 0.5 * tau * tau - tau + 1.0
    return np.where(tau > 0, tau + 1.0, (1.0 - tau) / (den * den))


# --------------------------------------------------------------------------- penalty (docs/paper-002.md)


def smoothed_l1(x: np.ndarray | float, mu: float) -> tuple[np.ndarray, np.ndarray]:
    """GCOPTER's C^2 smoothed ``max(x, 0)`` (docs/paper-002.md, ``smoothedL1``).

    ``l(x) = 0`` (x < 0), ``(mu - x/2)(x/mu)^3`` (0 <= x <= mu), ``x - mu/2`` (x > mu);
    ``l'(x) = (x/mu)^2 (3(mu - x/2)/mu - x/(2mu))`` on [0, mu], 0 below and 1 above.

    Parameters
    ----------
    x : float or array
        Constraint violation (any unit; ``mu`` has the same unit).
    mu : float
        Smoothing width, > 0 (GCOPTER ``SmoothingEps = 1e-2``).

    Returns
    -------
    value, derivative : ndarray, same shape as ``x``
    """
    if not mu > 0:
        raise ValueError(f"mu must be > 0, got {mu!r}")
    x = np.asarray(x, dtype=float)
    r = x / mu
    mid_v = (mu - 0.5 * x) * r**3
    mid_d = r * r * (3.0 * (mu - 0.5 * x) / mu - 0.5 * r)
    val = np.where(x < 0, 0.0, np.where(x > mu, x - 0.5 * mu, mid_v))
    der = np.where(x < 0, 0.0, np.where(x > mu, 1.0, mid_d))
    return val, der
