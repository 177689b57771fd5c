"""Paper 000's coordinating layer alone against the settling-time bounds of its Theorems 1-2, on the fast backend.

The virtual layer of a scenario (its topology, coordination protocol and formation) runs as a composition of
the pipeline: each follower is a point mass (:mod:`quadswarm.vehicles.point_mass`) tracking its virtual state
(``se3-tracking``), with no attitude or actuation stage.  The layers are hierarchical -- the coordinating law
reads only the virtual states and the plan -- so the virtual states evolve exactly as without vehicles, and the
study runs all its draws in one batch on the generated kernel.  ``tests/analysis/test_bound_study.py`` checks it
against the per-run reference integration of the virtual layer alone
(:func:`quadswarm.sim.virtual_layer.simulate_virtual`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..scenarios.build import build_run_set, composition_of
from ..scenarios.loader import with_overrides
from ..sim.runner import simulate
from .metrics import settling_time

__all__ = ["virtual_layer_scenario", "simulate_errors", "bound_study", "virtual_errors"]

#: gains of the point masses' tracking law (1/s^2, 1/s): they follow their virtual states; no result depends on them
TRACKING = {"law": "se3-tracking", "kp": 4.0, "kv": 3.0}
#: the theorems' setting: a leader at constant velocity (m/s), ``a_0 = 0``
CONSTANT_LEADER = {"kind": "piecewise-constant-acceleration", "mode": "prescribed", "position": [0.0, 0.0, 0.0],
                   "velocity": [0.5, 0.5, 0.0], "segments": [{"start": 0.0, "acceleration": [0.0, 0.0, 0.0]}]}


def virtual_layer_scenario(scenario, *, dt: float = 1e-3, duration: float = 25.0, record_every: int = 10,
                           constant_leader: bool = True):
    """``scenario``'s coordinating layer on point masses: one run, recording the virtual states every
    ``record_every`` steps of ``dt`` (s) for ``duration`` (s); ``constant_leader``: the leader at
    :data:`CONSTANT_LEADER`, else the scenario's own.  No divergence limit applies (the draws start up to
    thousands of metres off: the runs must not stop), and the batch axes are dropped."""
    over = {"vehicle": {"model": "point-mass", "arm_length": float(scenario.vehicle.arm_length)},
            "position_law": TRACKING, "attitude_law": {"law": "none"}, "actuation": {"model": "none"},
            "batch": None, "network": None, "sensors": None, "wind": None, "faults": None, "safety": None,
            "simulation.dt": dt, "simulation.duration": duration, "simulation.controller": "continuous",
            "simulation.control_rate_hz": None, "simulation.record_rate_hz": 1.0 / (record_every * dt),
            "simulation.record": ["virtual_position", "virtual_velocity"], "simulation.record_dtype": "float64",
            "simulation.position_bound_m": 1e12, "simulation.divergence.formation_error_m": None,
            "simulation.backend": "auto"}
    if constant_leader:
        over["leader"] = CONSTANT_LEADER
    return with_overrides(scenario, over)


def simulate_errors(scenario, e: np.ndarray, w: np.ndarray, *, dt: float = 1e-3, duration: float = 25.0,
                    record_every: int = 10, constant_leader: bool = True):
    """``scenario``'s virtual layer (:func:`virtual_layer_scenario`) from initial errors ``e, w (R, N, 3)`` (m, m/s):
    follower ``i`` of run ``r`` starts at ``p_hat_i = p_0(0) + r_i + e[r, i]``, ``v_hat_i = v_0(0) + w[r, i]``,
    its point mass on its virtual state.  All runs in one batch.

    Returns ``t (T,) s``, ``rec (T, R, N+1, 6)`` the virtual states ``[p_hat, v_hat]`` (agent 0: the leader) and
    ``status (R,)`` run status codes."""
    names = [b.name for b in composition_of(scenario).components["coordinate"].state]
    if names != ["virtual_position", "virtual_velocity"]:
        raise ValueError(f"coordination.protocol: {scenario.coordination.protocol!r} has no virtual states; the study "
                         "needs a consensus layer (fixed-time, finite-time or linear)")
    if scenario.formation.transition is not None:
        raise ValueError("formation.transition: the study measures the errors against constant offsets; "
                         "use a scenario without a formation change")
    n = scenario.topology.followers
    e, w = np.asarray(e, float), np.asarray(w, float)
    if e.ndim != 3 or e.shape[1:] != (n, 3) or w.shape != e.shape or e.shape[0] < 1:
        raise ValueError(f"e and w must both be (runs, {n}, 3), runs >= 1; got {e.shape} and {w.shape}")
    if not (np.isfinite(e).all() and np.isfinite(w).all()):
        raise ValueError("e and w must be finite")
    n_runs = e.shape[0]
    s = virtual_layer_scenario(scenario, dt=dt, duration=duration, record_every=record_every,
                               constant_leader=constant_leader)
    rs = build_run_set(s).groups[0].subset(np.zeros(n_runs, dtype=np.int64))
    c0 = rs.composition.offsets["coordinate"]
    off = np.asarray(scenario.formation.offsets, float)
    lead = rs.x0[0, 0, 0:6]                                     # the leader's position and velocity at t = 0
    p, v = lead[0:3] + off + e, lead[3:6] + w
    for a, val in ((c0, p), (c0 + 3, v), (0, p), (3, v)):
        rs.x0[:, 1:, a:a + 3] = val
    ds = simulate(rs)
    rec = np.concatenate([ds.virtual_position.values, ds.virtual_velocity.values], axis=-1)
    return ds.time.values, rec, ds.status.values.copy()


def bound_study(scenario, *, draws: int = 120, spread_range: tuple[float, float] = (1e-3, 1e3), seed: int = 0,
                dt: float = 1e-3, duration: float = 25.0, threshold: float = 1e-2,
                constant_leader: bool = True) -> dict[str, Any]:
    """Settling times of ``scenario``'s virtual layer from random initial *errors* of log-uniform spread.

    Draw ``k`` starts every follower at ``p_hat_i = p_0(0) + r_i + e_i``, ``v_hat_i = v_0(0) + w_i`` with
    ``e_i, w_i`` uniform in ``[-s_k, s_k]^3`` and ``s_k`` log-uniform in ``spread_range`` (m, m/s): the spread
    is the size of the initial error, as the theorems count it; a run 0 starts exactly on the leader
    (:func:`simulate_errors`).  With the constant-velocity leader (the theorems' setting) the layer
    converges exactly; with the scenario's accelerating leader (``constant_leader=False``, paper 000's
    (30)-(32)) it converges to a residual neighbourhood (protocol (8) has no leader-acceleration term):
    ``residual_m`` is the largest error of run 0 after 5 s (after half the run if it is shorter than 10 s), and
    settling is counted against ``max(threshold, 2 residual)``.  ``dt = 1 ms`` and ``threshold = 1e-2`` sit above
    the RK4 chatter floor of the fixed-time law (~5e-4 at 1 ms).  Settling (docs/paper-000.md): the time after
    which ``max(max_i ||p_hat_i - r_i - p_0||_inf, max_i ||v_hat_i - v_0||_inf)`` stays below the threshold.

    Returns ``{"spread": (draws,), "settling_s": (draws,) s, "residual_m": float, "threshold_m": float,
    "status": (draws + 1,) run status codes}``.
    """
    rng = np.random.default_rng(seed)
    lo, hi = np.log10(spread_range[0]), np.log10(spread_range[1])
    spread = 10.0 ** rng.uniform(lo, hi, draws)
    n = scenario.topology.followers
    e = rng.uniform(-1, 1, (draws, n, 3)) * spread[:, None, None]
    w = rng.uniform(-1, 1, (draws, n, 3)) * spread[:, None, None]
    zero = np.zeros((1, n, 3))
    t, rec, status = simulate_errors(scenario, np.concatenate([zero, e]), np.concatenate([zero, w]), dt=dt,
                                     duration=duration, constant_leader=constant_leader)
    err = virtual_errors(rec, np.asarray(scenario.formation.offsets, float))        # (T, R)
    residual = float(np.max(err[t >= min(5.0, 0.5 * duration), 0]))
    thr = max(threshold, 2.0 * residual)
    return {"spread": spread, "settling_s": settling_time(t, err[:, 1:], thr), "residual_m": residual,
            "threshold_m": thr, "status": status}


def virtual_errors(rec: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """``(T, R)``: ``max(max_i ||p_hat_i - r_i - p_0||_inf, max_i ||v_hat_i - v_0||_inf)`` of a recording
    ``rec (T, R, N+1, 6)`` (:func:`simulate_errors`) with offsets ``r_i (N, 3)`` (m)."""
    return np.maximum(np.abs(rec[:, :, 1:, 0:3] - offsets - rec[:, :, :1, 0:3]).max(axis=(2, 3)),
                      np.abs(rec[:, :, 1:, 3:6] - rec[:, :, :1, 3:6]).max(axis=(2, 3)))
