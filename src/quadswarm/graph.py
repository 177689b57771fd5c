"""Communication topology of a leader-follower swarm.

Node 0 is the (virtual) leader, nodes 1..N are followers.  The weighted adjacency
``A[i, j] = a_ij > 0`` means *agent i receives from agent j* (paper 002, Sec. 1.2;
for paper 000 the follower block is symmetric and ``a_i0 = b_i``).

Matrices (docs/paper-000.md, docs/paper-002.md):

* ``L_F``  Laplacian of the follower subgraph, ``D - A_FF``;
* ``B = diag(b_1..b_N)`` with ``b_i = a_i0`` the leader pinning weights;
* ``H = L_F + B`` (paper 000's "true communication matrix"; paper 002's ``L1``);
* ``L2 = -b`` (paper 002's leader column), so that ``-H^{-1} L2 = 1_N`` (Lemma 1 of 002).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from .errors import ConfigError
from .limits import check_dense_graph

__all__ = ["Topology", "MAX_WEIGHT"]

#: largest accepted edge weight a_ij: the certificates square sums of the Laplacian's entries, which
#: overflows near 1e154; weights far below that already make the loop stiffer than any step integrates
MAX_WEIGHT = 1e6


def _is_whole(v: object) -> bool:
    """A finite real number with an integer value (``3``, ``3.0``; not ``inf``, ``nan``, ``2.5``, ``"3"``)."""
    if isinstance(v, bool) or not isinstance(v, numbers.Real):
        return False
    return math.isfinite(v) and float(v).is_integer() if isinstance(v, float | np.floating) else True


@dataclass(frozen=True)
class Topology:
    """Weighted leader-follower digraph.

    Attributes
    ----------
    adjacency
        ``(N+1, N+1)`` array, ``adjacency[i, j] = a_ij >= 0`` (agent i receives from j).
        Row 0 is zero: the leader receives nothing.
    """

    adjacency: np.ndarray

    def __post_init__(self) -> None:
        a = np.asarray(self.adjacency, dtype=float)
        if a.ndim != 2 or a.shape[0] != a.shape[1] or a.shape[0] < 2:
            raise ConfigError("topology", "adjacency must be a square (N+1)x(N+1) matrix with N >= 1")
        if not np.all(np.isfinite(a)) or np.any(a < 0):
            raise ConfigError("topology.weights", "edge weights must be finite and > 0")
        if np.any(np.diag(a) != 0):
            raise ConfigError("topology.edges", "self-loops (i, i) are not allowed")
        if np.any(a[0] != 0):
            raise ConfigError("topology.edges", "the leader (node 0) cannot receive from anyone")
        a = a.copy()
        a.setflags(write=False)
        object.__setattr__(self, "adjacency", a)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_edges(
        cls,
        n_followers: int,
        edges: Iterable[Sequence[float]],
        leader_links: Iterable[Sequence[float]] = (),
        *,
        directed: bool = False,
    ) -> Topology:
        """Build a topology from edge lists.

        Parameters
        ----------
        n_followers
            Number of followers N (nodes 1..N).
        edges
            Follower edges ``(i, j)`` or ``(i, j, w)``.  Undirected (``a_ij = a_ji = w``)
            unless ``directed``, in which case ``(i, j)`` means *i receives from j*.
            An edge ``(i, 0)`` is a leader link.
        leader_links
            ``(i,)`` or ``(i, w)``: follower i receives from the leader with weight w.
        directed
            Interpret follower edges as directed.
        """
        if not _is_whole(n_followers) or n_followers < 1:
            raise ConfigError("topology.followers", f"must be an integer >= 1, got {n_followers!r}")
        n = int(n_followers)

        def node(v: object, name: str, k: int) -> int:
            if not _is_whole(v) or not 0 <= v <= n:
                raise ConfigError(f"topology.{name}[{k}]", f"node {v!r} is not an integer in 0..{n}")
            return int(v)

        def weight(v: object, name: str, k: int) -> float:
            try:
                w = float(v)
            except (TypeError, ValueError):
                raise ConfigError(f"topology.{name}[{k}]", f"weight must be a number, got {v!r}") from None
            if not math.isfinite(w) or w <= 0 or w > MAX_WEIGHT:
                raise ConfigError(f"topology.{name}[{k}]",
                                  f"weight must be finite, > 0 and <= {MAX_WEIGHT:g}, got {w}")
            return w

        def parse(e: Sequence[float], name: str, k: int) -> tuple[int, int, float]:
            e = list(e)
            if len(e) not in (2, 3):
                raise ConfigError(f"topology.{name}[{k}]", "must be [i, j] or [i, j, weight]")
            i, j = node(e[0], name, k), node(e[1], name, k)
            w = weight(e[2], name, k) if len(e) == 3 else 1.0
            if i == j:
                raise ConfigError(f"topology.{name}[{k}]", "self-loops are not allowed")
            return i, j, w

        # every entry is checked before the (N+1) x (N+1) matrix is allocated
        links = [parse(e, "edges", k) for k, e in enumerate(edges)]
        for k, e in enumerate(leader_links):
            e = list(e)
            if len(e) not in (1, 2):
                raise ConfigError(f"topology.leader_links[{k}]", "must be [i] or [i, weight]")
            i, _, w = parse([e[0], 0, *e[1:]], "leader_links", k)
            links.append((i, 0, w))
        check_dense_graph(n + 1)
        a = np.zeros((n + 1, n + 1))
        for i, j, w in links:
            if i == 0 or j == 0:
                a[j if i == 0 else i, 0] = w
                continue
            a[i, j] = w
            if not directed:
                a[j, i] = w
        return cls(a)

    # ------------------------------------------------------------------ basic views
    @property
    def n_followers(self) -> int:
        """Number of followers N."""
        return self.adjacency.shape[0] - 1

    @property
    def n_agents(self) -> int:
        """Number of agents including the leader, N + 1."""
        return self.adjacency.shape[0]

    @property
    def pinning(self) -> np.ndarray:
        """Leader weights ``b_i = a_i0``, shape ``(N,)``."""
        return self.adjacency[1:, 0].copy()

    @property
    def follower_adjacency(self) -> np.ndarray:
        """Follower block ``A_FF``, shape ``(N, N)``."""
        return self.adjacency[1:, 1:].copy()

    def laplacian(self) -> np.ndarray:
        """Full in-degree Laplacian ``L = D - A`` of all N+1 nodes (eq. 1 of paper 002)."""
        a = self.adjacency
        return np.diag(a.sum(axis=1)) - a

    def follower_laplacian(self, power: float = 1.0) -> np.ndarray:
        """Laplacian of the follower subgraph with weights ``a_ij**power``, ``(N, N)``."""
        a = self.follower_adjacency
        a = np.where(a > 0, a, 0.0) ** power * (a > 0)
        return np.diag(a.sum(axis=1)) - a

    def H(self, power: float = 1.0) -> np.ndarray:
        """Leader-extended Laplacian ``H^[gamma] = L(A^[gamma]) + diag(b^[gamma])``, ``(N, N)``.

        This is paper 000's ``H = L + B`` (docs/paper-000.md) and paper 002's ``L1`` (eq. 1).
        """
        b = self.pinning
        b = np.where(b > 0, b, 0.0) ** power * (b > 0)
        return self.follower_laplacian(power) + np.diag(b)

    def L2(self) -> np.ndarray:
        """Leader column of the Laplacian partition (paper 002 eq. 1), shape ``(N, 1)``."""
        return -self.pinning.reshape(-1, 1)

    # ------------------------------------------------------------------ properties
    def is_follower_graph_undirected(self) -> bool:
        """True when ``a_ij = a_ji`` for all followers i, j."""
        f = self.follower_adjacency
        return bool(np.array_equal(f, f.T))

    def unreachable_followers(self) -> list[int]:
        """Followers that no directed path from the leader reaches (edges j -> i with a_ij > 0)."""
        return unreachable_followers(self.adjacency)

    def validate(self, *, require_undirected: bool, field: str = "topology") -> None:
        """Refuse a topology the theorems do not cover.

        Raises
        ------
        ConfigError
            If some follower cannot be reached from the leader, or if ``require_undirected``
            and the follower block is not symmetric.
        """
        missing = self.unreachable_followers()
        if missing:
            raise ConfigError(
                f"{field}.edges",
                f"follower(s) {missing} cannot be reached from the leader (no directed spanning tree)",
            )
        if require_undirected and not self.is_follower_graph_undirected():
            raise ConfigError(
                f"{field}.directed",
                "the follower graph must be undirected (a_ij = a_ji) for the theorems to apply",
            )

    # ------------------------------------------------------------------ spectra
    def lambda_min_H(self, power: float = 1.0) -> float:
        """Smallest eigenvalue of the symmetric ``H^[power]`` (requires an undirected follower graph)."""
        h = self.H(power)
        if not np.allclose(h, h.T):
            raise ConfigError("topology.directed", "lambda_min(H) needs an undirected follower graph")
        return float(np.linalg.eigvalsh(h)[0])

    def lambda_max_H(self, power: float = 1.0) -> float:
        """Largest eigenvalue of the symmetric ``H^[power]``."""
        h = self.H(power)
        if not np.allclose(h, h.T):
            raise ConfigError("topology.directed", "lambda_max(H) needs an undirected follower graph")
        return float(np.linalg.eigvalsh(h)[-1])

    def lambda_2(self, power: float = 1.0) -> float:
        """Algebraic connectivity: second-smallest eigenvalue of the follower Laplacian."""
        lf = self.follower_laplacian(power)
        if not np.allclose(lf, lf.T):
            raise ConfigError("topology.directed", "lambda_2 needs an undirected follower graph")
        ev = np.linalg.eigvalsh(lf)
        return float(ev[1]) if ev.size > 1 else 0.0

    def n_edges_undirected(self) -> int:
        """Number of undirected follower edges |E|."""
        f = self.follower_adjacency
        return int(np.count_nonzero(np.triu(f + f.T > 0, 1)))

    # ------------------------------------------------------------------ kernel view
    def csr(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Neighbour lists in CSR form for the compiled kernel.

        Returns
        -------
        indptr : (N+2,) int64
            Agent i's neighbours are ``indices[indptr[i]:indptr[i+1]]``.
        indices : (nnz,) int64
            Neighbour ids j (0 = leader).
        weights : (nnz,) float64
            ``a_ij``.
        """
        got = self.__dict__.get("_csr")              # computed once per topology (a dense scan: 0.3 s at 10 001
        if got is None:                              # agents); the callers get copies
            a = self.adjacency
            rows, cols = np.nonzero(a > 0)           # row-major: each agent's neighbours ascending
            indptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=self.n_agents))])
            got = (indptr.astype(np.int64), cols.astype(np.int64),
                   np.ascontiguousarray(a[rows, cols], dtype=np.float64))
            self.__dict__["_csr"] = got              # frozen dataclass: a cache beside the fields, not a field
        return tuple(x.copy() for x in got)


def unreachable_followers(adjacency: np.ndarray) -> list[int]:
    """Followers (nodes 1..N) that no directed path from the leader (node 0) reaches in the ``(N+1, N+1)``
    weighted adjacency, along the edges ``j -> i`` with ``a_ij > 0``: a breadth-first search on its sparse
    transpose (scipy.sparse.csgraph), O(N^2) for the dense scan and O(edges) for the search."""
    from scipy.sparse import csr_matrix

    a = np.asarray(adjacency)
    return _unreachable(csr_matrix((a > 0).T))


def unreachable_followers_csr(indptr: np.ndarray, indices: np.ndarray) -> list[int]:
    """:func:`unreachable_followers` of the graph in CSR form (:meth:`Topology.csr`: agent ``i``'s neighbours
    ``j`` are ``indices[indptr[i]:indptr[i+1]]``), O(edges): no dense scan."""
    from scipy.sparse import csr_matrix

    n1 = indptr.size - 1
    a = csr_matrix((np.ones(indices.size, bool), indices, indptr), shape=(n1, n1))
    return _unreachable(a.T)


def _unreachable(edges_from_to) -> list[int]:
    """Nodes 1..N that a breadth-first search from node 0 along the sparse matrix's entries ``(j, i)`` misses."""
    from scipy.sparse.csgraph import breadth_first_order

    reached = np.zeros(edges_from_to.shape[0], bool)
    reached[breadth_first_order(edges_from_to, 0, directed=True, return_predecessors=False)] = True
    return [int(i) for i in np.flatnonzero(~reached[1:]) + 1]
