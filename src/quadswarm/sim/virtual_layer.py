"""The coordinating layer alone: virtual agents of paper 000 without vehicles.

Per-agent state (``S = 6``): virtual position ``p_hat`` (m) and velocity ``v_hat`` (m/s).
Agent 0 carries the prescribed leader.  Composed from the per-agent reference law
:func:`~quadswarm.coordination.protocols.coordinate_agent` and integrated run by run by the reference
engine (:mod:`quadswarm.sim.engine`): the tests' oracle for the settling times of (7)/(8)/(34) against the
bounds of Theorems 1-2.  The report's bound study runs the same layer on the fast backend, as a composition
with point masses (:mod:`quadswarm.analysis.bound_study`), and is tested against this.
"""

from __future__ import annotations

import numpy as np

from .._jit import njit
from ..coordination.protocols import coordinate_agent
from ..graph import Topology
from ..planning.polynomial import PiecewisePolynomial, pp_eval
from . import engine
from .engine import make_integrator

N_STATE = 6
N_DIAG = 1
N_WORK = 16


@njit
def rhs(t, x, dx, diag, held, mode, work, r, model):
    """Virtual-layer right-hand side: ``model = (breaks, coeffs, indptr, indices, weights, offsets, coord)``."""
    breaks, coeffs, indptr, indices, weights, offsets, coord = model
    lead = work[0:9].reshape((3, 3))
    pp_eval(breaks, coeffs, t, 2, lead)
    co = work[9:15]
    phat = x[:, 0:3]
    vhat = x[:, 3:6]
    for c in range(6):
        dx[0, c] = 0.0
    for i in range(1, x.shape[0]):
        coordinate_agent(i, phat, vhat, offsets[r], lead[0], lead[1], lead[2], indptr, indices, weights,
                         coord[r], co)
        for c in range(6):
            dx[i, c] = co[c]


@njit
def post_step(t, x, work, r, model):
    """Write the prescribed leader into row 0."""
    lead = work[0:9].reshape((3, 3))
    pp_eval(model[0], model[1], t, 2, lead)
    for k in range(3):
        x[0, k] = lead[0, k]
        x[0, 3 + k] = lead[1, k]
    return engine.RUNNING, -1


def simulate_virtual(topology: Topology, leader: PiecewisePolynomial, coord_rows: np.ndarray,
                     p0: np.ndarray, v0: np.ndarray, offsets: np.ndarray, *, dt: float, duration: float,
                     record_every: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Integrate the virtual layer for a batch of runs (RK4).

    Parameters
    ----------
    topology
        Communication graph.
    leader
        Leader trajectory.
    coord_rows : (R, N_COORD)
        Coordination parameter rows (see :mod:`quadswarm.coordination.protocols`).
    p0, v0 : (R, N, 3)
        Initial virtual positions (m) and velocities (m/s) of the followers.
    offsets : (N, 3) or (R, N, 3)
        Formation offsets ``r_i`` (m).
    dt, duration : float
        Step and horizon (s).
    record_every : int
        Record every this many steps.

    Returns
    -------
    t : (T,) s
    x : (T, R, N+1, 6) recorded ``[p_hat, v_hat]`` (agent 0 = leader)
    status : (R,) engine status codes
    """
    n_runs, n = p0.shape[0], p0.shape[1]
    n_total = int(round(duration / dt))
    n_total -= n_total % record_every
    x = np.zeros((n_runs, n + 1, N_STATE))
    lead0 = leader(0.0, order=1)
    x[:, 0, 0:3] = lead0[0]
    x[:, 0, 3:6] = lead0[1]
    x[:, 1:, 0:3] = p0
    x[:, 1:, 3:6] = v0
    off = np.zeros((n_runs, n + 1, 3))
    off[:, 1:] = offsets
    indptr, indices, weights = topology.csr()
    model = (leader.breaks, leader.coeffs, indptr, indices, weights, off, np.ascontiguousarray(coord_rows, float))
    n_rec = n_total // record_every + 1
    rec = np.full((n_rec, n_runs, n + 1, N_STATE), np.nan)
    status = np.zeros(n_runs, dtype=np.int64)
    st_t = np.full(n_runs, np.nan)
    st_a = np.full(n_runs, -1, dtype=np.int64)
    integrate(model, x, np.zeros((n_runs, n + 1, 1)), N_DIAG, N_WORK, 0.0, dt, 0, n_total, n_total, record_every, 1,
                     np.arange(N_STATE, dtype=np.int64), rec, status, st_t, st_a)
    return np.arange(n_rec) * record_every * dt, rec, status


#: compiled RK4 integrator of this model (see :func:`quadswarm.sim.engine.make_integrator`)
integrate = make_integrator(rhs, post_step, "virtual_layer")


def settling_times(t: np.ndarray, rec: np.ndarray, offsets: np.ndarray, threshold: float) -> np.ndarray:
    """Time after which both layers' errors stay below ``threshold`` (docs/paper-000.md settling rule).

    Parameters
    ----------
    t : (T,) s
    rec : (T, R, N+1, 6)
        Recording of :func:`simulate_virtual`.
    offsets : (N, 3) m
        Formation offsets ``r_i``.
    threshold : float
        On ``max_i ||p_hat_i - r_i - p_0||_inf`` (m) and ``max_i ||v_hat_i - v_0||_inf`` (m/s).

    Returns
    -------
    (R,) settling time, s (``inf`` if not settled by the end): the one settling rule,
    :func:`quadswarm.analysis.metrics.settling_time`.
    """
    from ..analysis.metrics import settling_time
    eps = np.abs(rec[:, :, 1:, 0:3] - offsets - rec[:, :, :1, 0:3]).max(axis=(2, 3))
    ev = np.abs(rec[:, :, 1:, 3:6] - rec[:, :, :1, 3:6]).max(axis=(2, 3))
    return settling_time(t, np.maximum(eps, ev), threshold)
