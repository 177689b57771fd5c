"""Compiled fixed-step RK4 engine over runs, agents and steps.

One call advances every run of a batch by many steps without returning to Python.
A *model* supplies two compiled functions and a tuple of parameter arrays, and gets its
own compiled integrator from :func:`make_integrator` (one per model, so each is cached
on disk independently and no function objects are passed through compiled signatures):

``rhs(t, x, dx, diag, held, mode, work, r, model)``
    Closed-loop right-hand side of run ``r``: reads the state ``x (N+1, S)``, writes
    ``dx (N+1, S)`` and the diagnostics ``diag (N+1, D)`` (commands, references).
    ``mode`` implements multi-rate control: 0 = controller evaluated at every RK4
    stage (continuous-time controller), 1 = compute the actuator command and latch it
    into ``held``, 2 = apply the latched command (zero-order hold between controller ticks);
    the sampled controller (:mod:`quadswarm.sim.sampled`): 3 = a tick (the controller's laws,
    their outputs and memory derivatives latched), 4 = the plant only, under the held values.
``post_step(t, x, work, r, model) -> (code, agent)``
    Called after every step: enforces algebraic constraints (e.g. a prescribed leader,
    re-orthonormalisation of R) and reports model-specific divergence (``code != 0``).

The engine adds the generic divergence check (any non-finite state -> ``DIVERGED_NONFINITE``),
records decimated samples of the chosen state and diagnostic channels, and stops a
diverged run while the others continue.
"""

from __future__ import annotations

import types

import numpy as np
from numba import prange

from .._jit import njit, njit_parallel
from .status import (  # noqa: F401
    DIVERGED_ATTITUDE,
    DIVERGED_BOUND,
    DIVERGED_NONFINITE,
    DIVERGED_POSITION,
    DIVERGED_RECORD_NONFINITE,
    RUNNING,
    STATUS_NAMES,
)


@njit
def _record(rec, k, r, x, diag, chan_idx):
    """Write the selected channels of state and diagnostics into ``rec[k, r]``."""
    n_state = x.shape[1]
    for i in range(x.shape[0]):
        for c in range(chan_idx.size):
            ci = chan_idx[c]
            if ci < n_state:
                rec[k, r, i, c] = x[i, ci]
            else:
                rec[k, r, i, c] = diag[i, ci - n_state]


@njit
def _all_finite(x) -> int:
    """Return -1 when every entry is finite, otherwise the first agent with a bad entry."""
    for i in range(x.shape[0]):
        for c in range(x.shape[1]):
            if not np.isfinite(x[i, c]):
                return i
    return -1


@njit
def control_modes(s, ctrl_every):
    """``(mode of stage 1, mode of stages 2-4)`` of step ``s`` (module docstring): ``(0, 0)`` continuous,
    ``(1, 2)`` on a controller tick (latch, then hold), ``(2, 2)`` between ticks."""
    if ctrl_every == 1:
        return 0, 0
    if s % ctrl_every == 0:
        return 1, 2
    return 2, 2


@njit
def final_mode(n_total, ctrl_every):
    """The mode of the evaluation that records the final state (continuous loop: latch when held)."""
    return 1 if ctrl_every > 1 else 0


@njit
def sampled_modes(s, ctrl_every):
    """The sampled controller's ``(mode of stage 1, mode of stages 2-4)`` (:mod:`quadswarm.sim.sampled`): ``(3, 4)``
    on a controller tick (the controller's laws, latched), ``(4, 4)`` between ticks (the plant under the held
    values)."""
    if s % ctrl_every == 0:
        return 3, 4
    return 4, 4


@njit
def sampled_final_mode(n_total, ctrl_every):
    """The sampled controller at the final state: a tick when the last step ends on one, else held."""
    return 3 if n_total % ctrl_every == 0 else 4


# placeholders: make_integrator() binds the model's compiled functions to these names
RHS = None
POST_STEP = None


def _integrate(model, x, held_all, n_diag, n_work, t0, dt, s0, s1, n_total,
              rec_every, ctrl_every, chan_idx, rec, status, status_time, status_agent):
    """Advance all runs from global step ``s0`` to ``s1`` with classical RK4.

    Parameters
    ----------
    model : tuple
        Parameter arrays passed through to the model functions.
    x : (R, N+1, S) float
        State, advanced in place.
    held_all : (R, N+1, H) float
        Latched actuator commands of the zero-order hold; persists across calls, so a
        simulation split into several calls is identical to one call.
    n_diag, n_work : int
        Sizes of the per-run diagnostics (per agent) and of the scratch vector.
    t0, dt : float
        Start time and step (s); step ``s`` starts at ``t0 + s dt``.
    s0, s1, n_total : int
        Global step range of this call and total number of steps of the simulation.
    rec_every, ctrl_every : int
        Record every ``rec_every`` steps; controller period in steps (1 = continuous).
    chan_idx : (C,) int
        Recorded channels: ``< S`` state columns, ``>= S`` diagnostics columns.
    rec : (n_rec, R, N+1, C) float
        Recording buffer (pre-filled with NaN).
    status, status_time, status_agent : (R,)
        Run status codes, time and agent of divergence (updated in place).
    """
    n_runs = x.shape[0]
    n_agents = x.shape[1]
    n_state = x.shape[2]
    for r in prange(n_runs):
        if status[r] != RUNNING:
            continue
        xr = x[r]
        k1 = np.zeros((n_agents, n_state))
        k2 = np.zeros((n_agents, n_state))
        k3 = np.zeros((n_agents, n_state))
        k4 = np.zeros((n_agents, n_state))
        xs = np.zeros((n_agents, n_state))
        diag = np.zeros((n_agents, n_diag))
        held = held_all[r]
        work = np.zeros(max(n_work, 1))
        h2 = 0.5 * dt
        for s in range(s0, s1):
            t = t0 + s * dt
            m1, m2 = control_modes(s, ctrl_every)
            RHS(t, xr, k1, diag, held, m1, work, r, model)
            if s % rec_every == 0:
                _record(rec, s // rec_every, r, xr, diag, chan_idx)
            for i in range(n_agents):
                for c in range(n_state):
                    xs[i, c] = xr[i, c] + h2 * k1[i, c]
            RHS(t + h2, xs, k2, diag, held, m2, work, r, model)
            for i in range(n_agents):
                for c in range(n_state):
                    xs[i, c] = xr[i, c] + h2 * k2[i, c]
            RHS(t + h2, xs, k3, diag, held, m2, work, r, model)
            for i in range(n_agents):
                for c in range(n_state):
                    xs[i, c] = xr[i, c] + dt * k3[i, c]
            RHS(t + dt, xs, k4, diag, held, m2, work, r, model)
            for i in range(n_agents):
                for c in range(n_state):
                    xr[i, c] += dt / 6.0 * (k1[i, c] + 2.0 * (k2[i, c] + k3[i, c]) + k4[i, c])
            code, agent = POST_STEP(t + dt, xr, work, r, model)
            bad = _all_finite(xr)
            if bad >= 0:
                code = DIVERGED_NONFINITE
                agent = bad
            if code != RUNNING:
                status[r] = code
                status_time[r] = t + dt
                status_agent[r] = agent
                break
        if status[r] == RUNNING and s1 == n_total and n_total % rec_every == 0:
            t = t0 + n_total * dt
            RHS(t, xr, k1, diag, held, final_mode(n_total, ctrl_every), work, r, model)
            _record(rec, n_total // rec_every, r, xr, diag, chan_idx)


def make_integrator(rhs, post_step, name: str, *, cache: bool = True, sampled: bool = False):
    """Compile the RK4 integrator of :func:`_integrate` for one model.

    Parameters
    ----------
    rhs, post_step
        The model's compiled functions (see module docstring).
    name
        Unique model name (the on-disk cache of the integrator is keyed by it).
    cache
        Cache the compiled integrator on disk (off for models with functions defined outside the
        package, whose changes the package-keyed cache directory cannot see).
    sampled
        The sampled controller's modes (:func:`sampled_modes`) instead of the continuous loop's
        (:func:`control_modes`).

    Returns
    -------
    Compiled function ``integrate(model, x, held, n_diag, n_work, t0, dt, s0, s1, n_total,
    rec_every, ctrl_every, chan_idx, rec, status, status_time, status_agent)``.
    """
    g = dict(_integrate.__globals__)
    g["RHS"] = rhs
    g["POST_STEP"] = post_step
    if sampled:
        g["control_modes"] = sampled_modes
        g["final_mode"] = sampled_final_mode
    fn = types.FunctionType(_integrate.__code__, g, f"integrate_{name}", _integrate.__defaults__)
    fn.__qualname__ = f"integrate_{name}"
    fn.__doc__ = _integrate.__doc__
    return njit_parallel(fn, cache=cache)
