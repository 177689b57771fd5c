"""The composed closed loop: one compiled right-hand side per composition of stage components.

For a :class:`~quadswarm.scenarios.build.Composition` this module binds the components' lane
functions into the named slots of one template (:func:`_rhs`, :func:`_post_step`) and compiles
it with the RK4 engine (:func:`quadswarm.sim.engine.make_integrator`).  Every RK4 stage runs,
per run::

    PLAN        p0*(t) and h_i*(t) (piecewise polynomials, derivatives 0..4) -> plan.* signals
    leader      prescribed: its state from the plan (VEH_PRESCRIBE, COORD_PRESCRIBE, ACT_PRESCRIBE)
    for agent i (a tracked leader: reference = plan, POSITION_LEADER):
        COORDINATE  reference.*  (+ d/dt of its state)
        POSITION    command.thrust_vector, command.acceleration
        ATTITUDE    command.thrust, command.torque        (held between ticks when control_rate_hz is set)
        ACTUATE     actuator.thrust, actuator.torque      (+ d/dt of e.g. rotor speeds)
        VEHICLE     d/dt of the vehicle state

and after every step ``POST`` (constraints such as re-orthonormalising R), the prescribed
leader and ``CHECK`` (a run status).  The signals live in the per-run bus ``sg (N+1, N_BUS)``
(:mod:`quadswarm.signals`), which is also the engine's diagnostics array, so every signal a
component exposes can be recorded.  Slots are module globals that the template reads; a copy of
the template's code is bound to each composition's functions under a name derived from the
composition's code hash (:attr:`Composition.key`), so every composition has its own on-disk
cache entry and a component's source change recompiles it.

This is the reference backend: any composition, one run per thread, the stage functions as
written (branches allowed), continuous or sampled controller (:mod:`quadswarm.sim.sampled`).  A
composition whose components all have lane laws also runs on the generated kernel
(:mod:`quadswarm.sim.generated`); tests check that they agree.
"""

from __future__ import annotations

import math
import types

import numpy as np

from .._jit import FirstCallLocked, njit
from ..components import N_WORK
from ..coordination.components import plan_reference_lane
from ..planning.polynomial import pp_eval
from ..signals import (
    CMD_THRUST,
    CMD_TORQUE,
    N_BUS,
    PLAN_LEAD_ACC,
    PLAN_LEAD_VEL,
    PLAN_OFF,
    PLAN_OFF_ACC,
    PLAN_OFF_VEL,
    PLAN_POS,
    PLAN_WIND,
    PLAN_YAW,
    PLAN_YAW_TRIG,
)
from .engine import make_integrator
from .status import RUNNING

__all__ = ["compiled_model", "N_HELD", "work_size", "yaw_rows", "plan_row"]

N_HELD = 4          # thrust + 3 torques (the zero-order hold of the commands)
W_LEAD = 0          # work: leader plan (5, 3)
W_H = 15            # work: one agent's formation plan (5, 3)
W_WK = 30           # work: the stage functions' scratch (N_WORK)
W_BUS1 = W_WK + N_WORK  # work: a one-row bus for the leader in POST
W_PLAN_T = W_BUS1 + N_BUS   # work: the time of the plan rows in the bus, and whether they are set (1.0)
N_WORK_TOTAL = W_PLAN_T + 2


def work_size(n_agents: int) -> int:
    """Scratch floats per run."""
    return N_WORK_TOTAL


def yaw_rows(yaw: np.ndarray, wind: np.ndarray | None = None) -> np.ndarray:
    """``yaw (..., 3)`` (psi rad, psi' rad/s, psi'' rad/s^2) -> the static plan rows ``(..., 8)`` that
    :func:`plan_row` reads: psi, its two derivatives, ``cos psi, sin psi`` (``math.cos``/``math.sin``: the libm
    the compiled laws would call) and the constant wind ``wind (..., 3)`` (m/s; default 0)."""
    yaw = np.asarray(yaw, dtype=float)
    trig = np.array([[math.cos(v), math.sin(v)] for v in yaw[..., 0].ravel()]).reshape(yaw.shape[:-1] + (2,))
    w = np.zeros(yaw.shape[:-1] + (3,)) if wind is None else np.broadcast_to(np.asarray(wind, float),
                                                                                yaw.shape[:-1] + (3,))
    return np.ascontiguousarray(np.concatenate([yaw, trig, w], axis=-1))


@njit
def _noop_hook(i, t, x, sg, par, s0, vp, wk):
    return


@njit
def _noop_post(i, x, par):
    return


@njit
def _noop_check(i, x, par, lim):
    return RUNNING


@njit
def plan_row(t, row, i, lead, h_b, h_c, yaw_r, h):
    """Write agent ``i``'s plan signals into the bus row ``row`` (``lead (5, 3)`` already evaluated;
    ``yaw_r (N+1, 8)``: psi, its two derivatives, cos psi, sin psi, the constant wind)."""
    pp_eval(h_b, h_c[i], t, 4, h)
    for d in range(5):
        for k in range(3):
            row[PLAN_POS + 3 * d + k] = lead[d, k] + h[d, k]
    for k in range(3):
        row[PLAN_OFF + k] = h[0, k]
        row[PLAN_OFF_VEL + k] = h[1, k]
        row[PLAN_OFF_ACC + k] = h[2, k]
        row[PLAN_YAW + k] = yaw_r[i, k]
        row[PLAN_LEAD_VEL + k] = lead[1, k]
        row[PLAN_LEAD_ACC + k] = lead[2, k]
    row[PLAN_YAW_TRIG] = yaw_r[i, 3]
    row[PLAN_YAW_TRIG + 1] = yaw_r[i, 4]
    for k in range(3):
        row[PLAN_WIND + k] = yaw_r[i, 5 + k]


# slots, bound per composition (see module docstring)
COORDINATE = None
COORD_PRESCRIBE = None
POSITION = None
POSITION_LEADER = None
ATTITUDE = None
ACTUATE = None
ACT_PRESCRIBE = None
VEHICLE = None
VEH_PRESCRIBE = None
VEH_POST = None
VEH_CHECK = None
LEADER_PRESCRIBED = True
# the sampled controller's held bus columns, memory columns and the columns they integrate (_sampled_columns)
HS_COLS = np.zeros(0, dtype=np.int64)
MEM_COLS = np.zeros(0, dtype=np.int64)
MEM_SRC = np.zeros(0, dtype=np.int64)


def _rhs(t, x, dx, sg, held, mode, work, r, model):
    """Closed-loop right-hand side of run ``r`` (see :mod:`quadswarm.sim.engine` and the module docstring).

    ``model = (lead_breaks, lead_coeffs, h_breaks, h_coeffs (N+1, K, 3, D+1), yaw (R, N+1, 5), indptr, indices,
    weights, coordinate (R, Pc), position (R, Pp), attitude (R, Pa), actuate (R, Pu), vehicle (R, Pv),
    state offsets (4,) int, limits (R, L))``; ``yaw`` holds psi, its two derivatives, cos psi and sin psi.

    The plan rows depend on ``t`` only and no component writes a ``plan.*`` signal (:func:`register
    <quadswarm.components.register>` refuses one that declares it): they are evaluated once per
    distinct stage time (the two middle RK4 stages share theirs), which gives the same bits.
    """
    lead_b, lead_c, h_b, h_c, yaw, indptr, indices, weights, pc, pp, pa, pu, pv, lay, lim = model
    lead = work[W_LEAD:W_LEAD + 15].reshape((5, 3))
    h = work[W_H:W_H + 15].reshape((5, 3))
    wk = work[W_WK:W_WK + N_WORK]
    n = x.shape[0]
    if work[W_PLAN_T + 1] == 0.0 or work[W_PLAN_T] != t:
        pp_eval(lead_b, lead_c, t, 4, lead)
        yr = yaw[r]
        for i in range(n):
            plan_row(t, sg[i], i, lead, h_b, h_c, yr, h)
        work[W_PLAN_T] = t
        work[W_PLAN_T + 1] = 1.0
    cpar, ppar, apar, upar, vpar = pc[r], pp[r], pa[r], pu[r], pv[r]
    sc, sp, sa, su = lay[0], lay[1], lay[2], lay[3]
    first = 0
    if LEADER_PRESCRIBED:
        VEH_PRESCRIBE(0, t, x, sg, vpar, 0, vpar, wk)
        COORD_PRESCRIBE(0, t, x, sg, cpar, sc, vpar, wk)
        ACT_PRESCRIBE(0, t, x, sg, upar, su, vpar, wk)
        for c in range(x.shape[1]):
            dx[0, c] = 0.0
        first = 1
    for i in range(first, n):
        if mode == 4:       # the sampled controller between ticks: its held outputs and memory derivatives
            _unlatch(i, x, dx, sg, held, HS_COLS, MEM_COLS, MEM_SRC)
        else:
            if i == 0:   # a tracked leader: its reference is its plan, its law the single-agent one
                for c in range(x.shape[1]):
                    dx[0, c] = 0.0
                plan_reference_lane(0, t, x, dx, sg, cpar, sc, indptr, indices, weights, vpar, wk)
                COORD_PRESCRIBE(0, t, x, sg, cpar, sc, vpar, wk)
                POSITION_LEADER(0, t, x, dx, sg, ppar, sp, indptr, indices, weights, vpar, wk)
            else:
                COORDINATE(i, t, x, dx, sg, cpar, sc, indptr, indices, weights, vpar, wk)
                POSITION(i, t, x, dx, sg, ppar, sp, indptr, indices, weights, vpar, wk)
            ATTITUDE(i, t, x, dx, sg, apar, sa, indptr, indices, weights, vpar, wk)
        if mode == 3:
            _latch(i, x, dx, sg, held, HS_COLS, MEM_COLS, MEM_SRC)
        si = sg[i]
        if mode == 1:
            held[i, 0] = si[CMD_THRUST]
            for k in range(3):
                held[i, 1 + k] = si[CMD_TORQUE + k]
        elif mode == 2:
            si[CMD_THRUST] = held[i, 0]
            for k in range(3):
                si[CMD_TORQUE + k] = held[i, 1 + k]
        ACTUATE(i, t, x, dx, sg, upar, su, indptr, indices, weights, vpar, wk)
        VEHICLE(i, t, x, dx, sg, vpar, 0, indptr, indices, weights, vpar, wk)


@njit
def _latch(i, x, dx, sg, held, hs_cols, mem_cols, mem_src):
    """The sampled controller's tick (:mod:`quadswarm.sim.sampled`): agent ``i``'s controller signals (bus columns
    ``hs_cols``) and memory derivatives (state columns ``mem_cols``; for a column that integrates column
    ``mem_src >= 0``, the rest) into ``held``."""
    o = hs_cols.size
    for k in range(o):
        held[i, k] = sg[i, hs_cols[k]]
    for k in range(mem_cols.size):
        j = mem_src[k]
        d = dx[i, mem_cols[k]]
        held[i, o + k] = d - x[i, j] if j >= 0 else d


@njit
def _unlatch(i, x, dx, sg, held, hs_cols, mem_cols, mem_src):
    """Between ticks: the held signals into the bus, the memory derivatives (:func:`_latch`) into ``dx``."""
    o = hs_cols.size
    for k in range(o):
        sg[i, hs_cols[k]] = held[i, k]
    for k in range(mem_cols.size):
        j = mem_src[k]
        h = held[i, o + k]
        dx[i, mem_cols[k]] = h + x[i, j] if j >= 0 else h


def _post_step(t, x, work, r, model):
    """After a step: the vehicle's constraints, the prescribed leader, the run status."""
    lead_b, lead_c, h_b, h_c, yaw, indptr, indices, weights, pc, pp, pa, pu, pv, lay, lim = model
    vpar = pv[r]
    n = x.shape[0]
    for i in range(n):
        VEH_POST(i, x, vpar)
    first = 0
    if LEADER_PRESCRIBED:
        lead = work[W_LEAD:W_LEAD + 15].reshape((5, 3))
        h = work[W_H:W_H + 15].reshape((5, 3))
        wk = work[W_WK:W_WK + N_WORK]
        bus = work[W_BUS1:W_BUS1 + N_BUS].reshape((1, N_BUS))
        pp_eval(lead_b, lead_c, t, 4, lead)
        plan_row(t, bus[0], 0, lead, h_b, h_c, yaw[r], h)
        VEH_PRESCRIBE(0, t, x, bus, vpar, 0, vpar, wk)
        COORD_PRESCRIBE(0, t, x, bus, pc[r], lay[0], vpar, wk)
        ACT_PRESCRIBE(0, t, x, bus, pu[r], lay[3], vpar, wk)
        first = 1
    limr = lim[r]
    for i in range(first, n):
        code = VEH_CHECK(i, x, vpar, limr)
        if code != RUNNING:
            return code, i
    return RUNNING, -1


def _bind(fn, g: dict, name: str, cache: bool):
    f = types.FunctionType(fn.__code__, g, name, fn.__defaults__)
    f.__qualname__ = name
    f.__doc__ = fn.__doc__
    return njit(f, cache=cache)


def _in_package(f) -> bool:
    return (getattr(getattr(f, "py_func", f), "__module__", None) or "").startswith("quadswarm.")


_KERNELS: dict[str, object] = {}


def _sampled_columns(comp) -> dict:
    """The sampled controller's columns of ``comp`` (:mod:`quadswarm.sim.sampled`), bound as the slots' constants."""
    from .sampled import bus_columns, memory
    cols, src = memory(comp)
    return {"HS_COLS": np.array(bus_columns(comp), dtype=np.int64), "MEM_COLS": np.array(cols, dtype=np.int64),
            "MEM_SRC": np.array(src, dtype=np.int64)}


def held_width(comp, sampled: bool) -> int:
    """Held floats per agent: the commands (continuous loop) or the sampled controller's signals and memory."""
    if not sampled:
        return N_HELD
    from .sampled import bus_columns, memory
    return len(bus_columns(comp)) + len(memory(comp)[0])


def _compiled(key: str, comp, sampled: bool = False):
    c = comp.components
    g = dict(_rhs.__globals__)
    g.update(COORDINATE=c["coordinate"].fn, COORD_PRESCRIBE=c["coordinate"].prescribe or _noop_hook,
             POSITION=c["position"].fn, POSITION_LEADER=c["position"].leader_fn or c["position"].fn,
             ATTITUDE=c["attitude"].fn, ACTUATE=c["actuate"].fn, ACT_PRESCRIBE=c["actuate"].prescribe or _noop_hook,
             VEHICLE=c["vehicle"].fn, VEH_PRESCRIBE=c["vehicle"].prescribe or _noop_hook,
             VEH_POST=c["vehicle"].post or _noop_post, VEH_CHECK=c["vehicle"].check or _noop_check,
             LEADER_PRESCRIBED=comp.leader_mode == "prescribed")
    # cached on disk only when every bound function is the package's own (the cache directory is keyed
    # by the package's sources; a component defined elsewhere is recompiled in every process instead)
    cache = all(_in_package(g[k]) for k in ("COORDINATE", "COORD_PRESCRIBE", "POSITION", "POSITION_LEADER",
                                             "ATTITUDE", "ACTUATE", "ACT_PRESCRIBE", "VEHICLE", "VEH_PRESCRIBE",
                                             "VEH_POST", "VEH_CHECK"))
    if sampled:
        g.update(_sampled_columns(comp))
        key = key + "_sampled"
    rhs = _bind(_rhs, g, f"rhs_{key}", cache)
    post = _bind(_post_step, g, f"post_step_{key}", cache)
    integrate = make_integrator(rhs, post, f"composed_{key}", cache=cache, sampled=sampled)
    # the first call compiles (or loads another process's compilation) under a lock: one compile per machine
    return FirstCallLocked(integrate, f"composed_{key}") if cache else integrate


def compiled_model(comp, sampled: bool = False):
    """The compiled RK4 integrator of composition ``comp`` (cached per process and on disk); ``sampled``: with the
    sampled controller (:mod:`quadswarm.sim.sampled`)."""
    key = comp.key + ("_sampled" if sampled else "")
    if key not in _KERNELS:
        _KERNELS[key] = _compiled(comp.key, comp, sampled)
    return _KERNELS[key]
