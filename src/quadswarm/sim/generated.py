"""The generated backend: one lane-vectorised kernel per composition, composed from the components' lane laws.

Every component of the rigid-body family supplies its law as a branch-free function of scalars
(:class:`quadswarm.components.LaneLaw`); the reference engine (:mod:`quadswarm.sim.composed`) calls the
same functions on array rows.  For a composition whose components all have one, this module writes
the Python source of one kernel and compiles it with numba:

* **lanes** -- a group of ``m`` runs with identical parameters is ``n = m (N+1)`` lanes (one agent of one
  run each); a lane's state column ``c`` is element ``c * ROW + q`` of the flat array ``Z``, and so are
  its plan signals (``PL``), neighbour sums (``NB``), held commands and recorded signals (the row layout
  of :mod:`quadswarm.sim.lane_support`, ``ROW`` a compile-time constant: one alias check per pair of
  arrays).  Parameters are loop-invariant tuples of scalars.
* **one fused stage loop** (``derivs``, generated) -- for every lane: load its state row and plan rows,
  then call the laws in pipeline order, coordinate -> position -> attitude -> (hold) -> actuate ->
  vehicle, each law's outputs living in local variables that the next law reads, and store the stage
  derivative.  Nothing per lane goes through memory between stages, and the loop is branch-free, so
  LLVM keeps the lane's values in registers and vectorises across lanes.  It also stores the signals a
  result can record (the composition's bus channels), at every stage (:data:`ONE_COPY`: a second copy
  without those stores compiles ~20 s longer and runs up to 25 % faster).
* **neighbour pass** (``gather``, generated when a law couples agents) -- ``sum_j a_ij pair(lane i, lane j)``
  over the CSR graph into the rows ``NB``, before the stage loop (the pair terms read only state
  columns and plan signals, which every lane has before the loop); the neighbours' columns are copied
  to contiguous rows first, so that the pair terms vectorise.  Per lane and neighbour slot (the slot
  pass), or, for an exactly antisymmetric pair law on a batch, once per edge and run (the edge pass:
  :func:`quadswarm.sim.lane_support.edge_pass_applies`), with the same bits.
* **generic passes** -- plan rows once per distinct stage time, RK4 stage states and combination, the
  vehicle's post-step projection and check (``post_check``, generated), the run status.
* **the leader** -- tracked: its lane runs the leader laws (plan reference, ``leader_fn``) by select;
  prescribed: its stage derivative is zero and the components' ``prescribe`` laws set its state from
  the plan at every stage, as the reference does: one loop over the group's leader lanes when every hook
  has a lane form (``LaneLaw.prescribe``), else run by run through the hooks (:func:`_prescribe_source`).

The kernel has the signature of :func:`quadswarm.sim.engine.make_integrator`'s integrators, so the
runner calls it the same way.  Modes: continuous (controller at every RK4 stage), with the
zero-order hold of the commands between controller ticks (``control_rate_hz``), as the reference; and
the sampled controller (:mod:`quadswarm.sim.sampled`: ``control`` at a tick, ``plant_step`` -- a whole
RK4 step of the lane-local plant in one loop -- at every step, ``plant`` for the recorded signals).
Its source is written to the cache directory under a name derived from the composition's code hash
and the parameter widths, so numba caches the compiled kernel on disk.

Agreement with the reference is tested (``tests/sim/test_generated.py``): the arithmetic is the same
functions in the same order; the results differ only by FMA contraction (~1e-15 m).
"""

from __future__ import annotations

import importlib.util
import os
import sys
from pathlib import Path

from .._jit import FirstCallLocked, cache_dir
from ..components import N_WORK, STAGES
from ..signals import N_BUS, SIGNALS
from .compile_child import compile_in_subprocess
from .sampled import CONTROL_STAGES, lane_signals, memory

__all__ = ["eligible", "compiled_kernel", "source", "held_width"]

#: lanes per group (one thread each): ~1000-4000 lanes keep a group's rows within L2
MAX_LANES = 1024
_ORDER = ("coordinate", "position", "attitude", "actuate", "vehicle")
#: one copy of the fused loop, which stores the recordable signals at every stage (False: a second copy
#: without those stores runs the unrecorded stages).  Measured interleaved (2026-12-20, paper-002 loop):
#: one copy compiles in 65 s against 83 s (cold, the composition's whole kernel) and runs 0-25 % slower
#: (1000 agents 1.24-1.55 against 1.68-1.74 M agent-steps/s); compile time is what the test suite pays.
ONE_COPY = True
#: the compute loops run over the lanes rounded up to a multiple of this (one 512-bit vector of float64):
#: a group of a few agents then runs in the loops' vector bodies, not their scalar remainders (pad_lanes)
LANE_PAD = 8
#: the gather's edge pass (each edge of an antisymmetric pair law once, on batches:
#: :func:`quadswarm.sim.lane_support.edge_pass_applies`); $QUADSWARM_EDGE_PASS=0 turns it off (the slot pass,
#: the same bits: for measuring it)
EDGE_PASS = os.environ.get("QUADSWARM_EDGE_PASS", "1") != "0"
_HELD = ("command.thrust", "command.torque")
#: the stages whose laws see the measured vehicle state (quadswarm.sensors): the controller's
_MEASURED = ("position", "attitude")


def eligible(comp) -> bool:
    """Whether every stage component of ``comp`` has a lane law (the generated backend can run it)."""
    return all(comp.components[st].lane is not None for st in STAGES[1:])


def _ident(name: str) -> str:
    return name.replace(".", "_")


class _Body:
    """The source of the fused stage loop of one composition (the symbol table of the lane's values)."""

    def __init__(self, comp, tracked: bool, row: int):
        self.NL = row                             # row length (lanes): a compile-time constant
        self.comp = comp
        self.off = comp.offsets
        self.S = comp.n_state
        self.tracked = tracked
        self.sig: dict[str, list[str]] = {}      # signal -> variable names of its columns
        self.dstate: dict[int, str] = {}          # state column -> variable of its derivative
        self.lines: list[str] = []
        self.plan_used: set[int] = set()
        self.uses_fault = False
        self.tname = "t"                          # the variable of the evaluation's time

    # -- values of input names
    def _plan(self, name: str) -> list[str]:
        s = SIGNALS[name]
        cols = list(range(s.offset, s.offset + s.width))
        self.plan_used.update(cols)
        return [f"pl{b}" for b in cols]

    def value(self, name: str, stage: str) -> str:
        c = self.comp.components[stage]
        if name == "x":
            if stage in _MEASURED and self.comp.components["vehicle"].lane.measure is not None:
                nv = self.comp.components["vehicle"].n_state   # the laws see the measured vehicle state
                return "(" + ", ".join(f"mx{k}" if k < nv else f"x{k}" for k in range(self.S)) + ",)"
            return "(" + ", ".join(f"x{k}" for k in range(self.S)) + ",)"
        if name == "state":
            o = self.off[stage]
            return "(" + ", ".join(f"x{k}" for k in range(o, o + c.n_state)) + ",)"
        if name == "par":
            return f"P_{stage}"
        if name == "vpar":
            return "P_vehicle"
        if name == "t":
            return self.tname
        if name == "fault":
            from ..vehicles.motors import N_ROTOR_FAULT
            self.uses_fault = True
            return "(" + ", ".join(f"rf{k}" for k in range(N_ROTOR_FAULT)) + ",)"
        if name == "pair":
            return "(" + ", ".join(f"nb{k}" for k in range(c.lane.pair_width)) + ",)"
        s = SIGNALS[name]
        if name.startswith("plan."):
            v = self._plan(name)
        else:
            v = self.sig.get(name, ["0.0"] * s.width)   # a signal nobody writes reads as 0 (the bus starts at 0)
        return v[0] if s.width == 1 else "(" + ", ".join(v) + ",)"

    def _outputs(self, stage: str, res: str) -> list[tuple[str, str]]:
        """``(target variable, expression)`` of the law's outputs from its result tuple ``res``."""
        c = self.comp.components[stage]
        out, j = [], 0
        for name in c.lane.outputs:
            if name == "dstate":
                o = self.off[stage]
                for k in range(c.n_state):
                    out.append((f"d{o + k}", f"{res}[{j}]"))
                    j += 1
            else:
                base = _ident(name)
                for k in range(SIGNALS[name].width):
                    out.append((f"{base}_{k}", f"{res}[{j}]"))
                    j += 1
        return out

    def _bind(self, stage: str) -> None:
        c = self.comp.components[stage]
        for name in c.lane.outputs:
            if name == "dstate":
                o = self.off[stage]
                for k in range(c.n_state):
                    self.dstate[o + k] = f"d{o + k}"
            else:
                self.sig[name] = [f"{_ident(name)}_{k}" for k in range(SIGNALS[name].width)]

    def law(self, stage: str) -> None:
        c = self.comp.components[stage]
        args = ", ".join(self.value(n, stage) for n in c.lane.inputs)
        L = self.lines
        L.append(f"        # {stage}: {c.name} ({c.equations})")
        L.append(f"        r_{stage} = LAW_{stage}({args})")
        outs = self._outputs(stage, f"r_{stage}")
        leader = None
        if self.tracked and stage == "coordinate":
            # a tracked leader's reference is its plan (reference.* = plan.*), its own coordinate state frozen
            leader = {}
            for tgt, _ in outs:
                leader[tgt] = "0.0"
            for nm in ("position", "velocity", "acceleration", "jerk", "snap"):
                ref = f"reference_{nm}"
                for a in range(3):
                    leader[f"{ref}_{a}"] = self._plan(f"plan.{nm}")[a]
        elif self.tracked and stage == "position" and c.lane.leader_fn is not None:
            L.append(f"        l_{stage} = LEADER_{stage}({args})")
            leader = {tgt: expr.replace(f"r_{stage}", f"l_{stage}") for tgt, expr in outs}
        for tgt, expr in outs:
            if leader is not None:
                L.append(f"        {tgt} = select(lead, {leader[tgt]}, {expr})")
            else:
                L.append(f"        {tgt} = {expr}")
        self._bind(stage)

    def hold(self) -> None:
        """The zero-order hold of the commands (mode 1 latches them, mode 2 applies the latched ones)."""
        L = self.lines
        h = 0
        for name in _HELD:
            for v in self.sig.get(name, []):
                L.append(f"        hv = HELD[{h * self.NL} + q]")
                L.append(f"        HELD[{h * self.NL} + q] = select(mode == 1, {v}, hv)")
                L.append(f"        {v} = select(mode == 2, hv, {v})")
                h += 1

    def safety(self) -> None:
        """The CBF filter (quadswarm.safety_filter) on the position law's thrust vector, before the attitude law."""
        from ..safety_filter import SLOTS
        L = self.lines
        A = self.sig["command.thrust_vector"]
        px = ", ".join(f"px{k}" for k in range(SLOTS * 7))
        L.append("        # safety: CBF filter of the commanded acceleration (quadswarm.safety_filter)")
        L.append(f"        sf = SAFETY_FN(({', '.join(A)},), ({px},), P_vehicle[1], SAF)")
        self.sig["command.thrust_vector"] = [f"saf_a{k}" for k in range(3)]
        self.sig["command.acceleration"] = [f"saf_u{k}" for k in range(3)]
        for k in range(3):
            L.append(f"        saf_a{k} = sf[{k}]")
            L.append(f"        saf_u{k} = sf[{3 + k}]")

    def latch(self) -> None:
        """Sampled controller, at a tick: every signal the controller's laws wrote and the derivative of its
        memory (for a column that integrates another, the rest; quadswarm.sim.sampled) into ``HELD``."""
        L = self.lines
        h = 0
        for name, width in lane_signals(self.comp):
            for k in range(width):
                L.append(f"        HELD[{h * self.NL} + q] = {self.sig[name][k]}")
                h += 1
        cols, src = memory(self.comp)
        for c, j in zip(cols, src, strict=True):
            d = self.dstate.get(c, "0.0")
            L.append(f"        HELD[{h * self.NL} + q] = {d if j < 0 else f'{d} - x{j}'}")
            h += 1

    def unlatch(self) -> None:
        """Sampled controller, between ticks: the held signals and memory derivatives (see :meth:`latch`)."""
        self.unlatch_loads()
        self.memory_rates()

    def unlatch_loads(self) -> None:
        """The held signals (bound as this body's signals) and the held memory derivatives ``hd<c>``."""
        L = self.lines
        h = 0
        for name, width in lane_signals(self.comp):
            vs = []
            for _ in range(width):
                L.append(f"        hs{h} = HELD[{h * self.NL} + q]")
                vs.append(f"hs{h}")
                h += 1
            self.sig[name] = vs
        cols, _ = memory(self.comp)
        for c in cols:
            L.append(f"        hd{c} = HELD[{h * self.NL} + q]")
            h += 1

    def memory_rates(self) -> None:
        """The controller memory's derivatives at this evaluation's state from the held ones (:meth:`latch`)."""
        for c, j in zip(*memory(self.comp), strict=True):
            self.lines.append(f"        d{c} = hd{c}" + ("" if j < 0 else f" + x{j}"))
            self.dstate[c] = f"d{c}"

    def build_step(self) -> str:
        """The loop body of one whole RK4 step of the plant under the held values (the sampled controller; the plant
        reads no plan signal that changes within a step, :func:`quadswarm.sim.sampled.check`), the four stages in
        registers: the same expressions as ``stage_rows`` and ``rk4_rows``, without their round trips through
        memory."""
        pre = ["        lead = LEADF[q] > 0.5", "        live = LIVE[q] > 0.5"]
        pre += [f"        z{k} = Z[{k * self.NL} + q]" for k in range(self.S)]
        self.unlatch_loads()
        L = self.lines
        stage_x = (None, ("h2", 1), ("h2", 2), ("dt", 3))
        stage_t = ("t", "t_h2", "t_h2", "t_dt")
        L += ["        t_h2 = t + h2", "        t_dt = t + dt"]
        for st in range(4):
            for k in range(self.S):
                L.append(f"        x{k} = z{k}" if stage_x[st] is None
                         else f"        x{k} = z{k} + {stage_x[st][0]} * k{stage_x[st][1]}_{k}")
            self.tname = stage_t[st]
            self.memory_rates()
            self.law("actuate")
            self.law("vehicle")
            for k in range(self.S):
                d = self.dstate.get(k)
                L.append(f"        k{st + 1}_{k} = select(live, {d if d else 0.0}, 0.0)")
        for k in range(self.S):
            L.append(f"        Z[{k * self.NL} + q] = z{k} + dt / 6.0 * (k1_{k} + 2.0 * (k2_{k} + k3_{k}) + k4_{k})")
        pre += [f"        pl{b} = PL[{b * self.NL} + q]" for b in sorted(self.plan_used)]
        if self.uses_fault:
            from ..vehicles.motors import N_ROTOR_FAULT
            pre += [f"        rf{k} = RF[{k * self.NL} + q]" for k in range(N_ROTOR_FAULT)]
        return "\n".join(pre + L)

    def build(self, record: bool, part: str = "all") -> str:
        """The loop body: ``part`` "all" (every law, the continuous loop), "control" (a sampled controller's
        tick: the controller's laws, latched into HELD) or "plant" (actuate and vehicle under the held values)."""
        stages = {"all": _ORDER, "control": CONTROL_STAGES, "plant": ("actuate", "vehicle")}[part]
        pre = ["        lead = LEADF[q] > 0.5", "        live = LIVE[q] > 0.5"]
        pre += [f"        x{k} = XS[{k * self.NL} + q]" for k in range(self.S)]
        for st in stages:
            lane = self.comp.components[st].lane
            if "pair" in lane.inputs:
                pre += [f"        nb{k} = NB[{k * self.NL} + q]" for k in range(lane.pair_width)]
        veh = self.comp.components["vehicle"]
        if veh.lane.measure is not None and part != "plant":
            nv = veh.n_state
            pre += [f"        nz{k} = NZ[{k * self.NL} + q]" for k in range(9)]
            pre.append("        mm = MEASURE((" + ", ".join(f"x{k}" for k in range(nv)) + ",), ("
                       + ", ".join(f"nz{k}" for k in range(9)) + ",))")
            pre += [f"        mx{k} = mm[{k}]" for k in range(nv)]
        if self.comp.safety and part != "plant":
            from ..safety_filter import SLOTS
            pre += [f"        px{k} = PX[{k * self.NL} + q]" for k in range(SLOTS * 7)]
        if part == "plant":
            self.unlatch()
        for st in stages:
            self.law(st)
            if st == "position" and self.comp.safety:
                self.safety()
            if st == "attitude" and part == "all":
                self.hold()
        L = self.lines
        if part == "control":
            self.latch()
        else:
            for k in range(self.S):
                d = self.dstate.get(k)
                L.append(f"        K[{k * self.NL} + q] = select(live, {d if d else 0.0}, 0.0)")
        if record:
            # the signals a result can record (the composition's bus channels; the plan ones come from PL)
            cols = {c for _, kind, c0, w, _, _ in self.comp.channels() if kind == "bus" for c in range(c0, c0 + w)}
            for name, vs in self.sig.items():
                o = SIGNALS[name].offset
                for k, v in enumerate(vs):
                    if o + k in cols:
                        L.append(f"        DG[{(o + k) * self.NL} + q] = {v}")
        pre += [f"        pl{b} = PL[{b * self.NL} + q]" for b in sorted(self.plan_used)]
        if self.uses_fault:
            from ..vehicles.motors import N_ROTOR_FAULT
            pre += [f"        rf{k} = RF[{k * self.NL} + q]" for k in range(N_ROTOR_FAULT)]
        return "\n".join(pre + L)


def has_edge_pairs(comp) -> bool:
    """Whether the composition's coupled law may take the edge pass (declared antisymmetric, ``EDGE_PASS`` on)."""
    return EDGE_PASS and any(comp.components[st].lane.pair is not None
                             and comp.components[st].lane.pair_antisymmetric for st in _ORDER)


def _pair_inputs(comp, st: str) -> list[tuple[str, str, range]]:
    """Each input of the coupled law's pair term: ``(name, array "XS" | "PL", its rows)`` in argument order."""
    comp_st = comp.components[st]
    o0 = comp.offsets[st]
    out = []
    for name in comp_st.lane.pair_inputs:
        if name == "x":
            out.append((name, "XS", range(comp.n_state)))
        elif name == "pv":                       # the vehicle's position and velocity (state columns 0:6)
            out.append((name, "XS", range(6)))
        elif name == "state":
            out.append((name, "XS", range(o0, o0 + comp_st.n_state)))
        else:
            sg = SIGNALS[name]
            out.append((name, "PL", range(sg.offset, sg.offset + sg.width)))
    return out


def _pair_columns(comp) -> list[tuple[str, int]]:
    """The neighbour's columns the coupled law's pair term reads: ``("XS" | "PL", row)`` in argument order."""
    coupled = [st for st in _ORDER if comp.components[st].lane.pair is not None]
    if not coupled:
        return []
    return [(arr, k) for _, arr, rows in _pair_inputs(comp, coupled[0]) for k in rows]


def _gather_source(comp) -> str:
    """The neighbour pass (``sum_j a_ij pair(i, j)`` into the rows of ``NB``), or a no-op.

    Slot by slot (the CSR order of each lane's neighbours; ``NBR``/``NW`` rows: neighbour lane and weight,
    a lane with fewer neighbours has weight-0 slots pointing at itself, which add ``0 * d``), in two loops
    over lanes: the neighbour's columns the pair term reads are copied into the rows of ``GB`` (indirect
    loads, or contiguous blocks for the lanes of a slot whose neighbours are at a common offset:
    :func:`slot_offsets`, e.g. a chain or a ring of one run), then the pair terms are evaluated on contiguous
    rows (own rows and ``GB``), which LLVM vectorises (one loop with the indirect loads inside stays scalar,
    powers and all: measured 430-540 against ~60 ns per lane for the consensus terms).  The sums are the reference's,
    ``0 + a_i1 d_1 + a_i2 d_2 + ...`` in the same order.
    """
    coupled = [st for st in _ORDER if comp.components[st].lane.pair is not None]
    head = ("def gather(XS, PL, " + _GATHER_ARGS.replace("{pargs}", ", " + ", ".join(f"P_{s}" for s in _ORDER))
            + "):")
    if not coupled:
        return "@njit\n" + head + "\n    return\n"
    if len(coupled) > 1:
        raise ValueError("the generated backend supports one coupled (pair) law per composition")
    st = coupled[0]
    lane = comp.components[st].lane
    inputs = _pair_inputs(comp, st)
    ncols = _pair_columns(comp)

    def input_vals(tag: str, ref) -> tuple[list[str], list[str]]:
        """``tag<a> = ...`` for each input; ``ref(array, row, g)`` writes one element (``g`` counts the columns);
        a one-wide signal is a scalar, state inputs are always tuples."""
        lines, names, g = [], [], 0
        for a, (name, arr, rows) in enumerate(inputs):
            cols = [ref(arr, r, g + k) for k, r in enumerate(rows)]
            g += len(rows)
            scalar = len(rows) == 1 and name not in ("x", "pv", "state")
            lines.append(f"{tag}{a} = " + (cols[0] if scalar else "(" + ", ".join(cols) + ",)"))
            names.append(f"{tag}{a}")
        return lines, names

    own_l, own = input_vals("a", lambda arr, r, g: f"GA[{g} * ROW + q]")
    nbr_l, nbr = input_vals("b", lambda arr, r, g: f"GB[{g} * ROW + q]")
    W = lane.pair_width
    npi = len(ncols)
    ind = "                "
    # one copy of the pair loop (it inlines the pair law: a second copy doubled the gather's compile time);
    # its own columns come from GA: copied from the lane's rows, or with same-time from the held packets
    src = ["@njit", head,
           f'    """Neighbour sums of the {st} law ({comp.components[st].name}): NB rows = sum_j a_ij pair(i, j).',
           "",
           "    With ``net`` the neighbours' columns come from the received packets in ``NS`` (quadswarm.network),",
           "    the weights from ``WEFF``, and with ``same`` the own columns too (from the same send time).",
           "    With ``edge_mode`` (an antisymmetric pair law on a batch: :func:`edge_slots`) each edge is evaluated",
           "    once, into the rows of ``EV``, and every lane's sum is formed from them in its CSR order (the same",
           '    bits: ``pair(j, i) = -pair(i, j)`` exactly, and the negation is exact)."""',
           "    WS = WEFF if net else NW",
           "    OUT = EV if edge_mode else NB",
           "    if not (net and same) and not edge_mode:",
           "        for q in range(nl):"]
    src += ["            " + f"GA[{g} * ROW + q] = {arr}[{c} * ROW + q]" for g, (arr, c) in enumerate(ncols)]
    src += ["    for k in range(1 if edge_mode else max(n_slots, 1)):",
            "        cnt = nv",
            "        if edge_mode:",
            # agent-major lanes (lane i m + k: agent i of run k): an edge's endpoints are two blocks of m lanes,
            # copied as blocks (slices from 0: no index fix-ups) to the edge lanes e m .. e m + m - 1
            "            for e in range(n_edges):",
            "                ia = EDG_A[e] * m", "                ib = EDG_B[e] * m", "                u0 = e * m"]
    # one loop over the columns of each source array (a tuple of (GA/GB row, source row) pairs), not one copy
    # loop per column: 24 unrolled copy loops made the first compile of paper 000's composition ~14 s longer
    for arr in ("XS", "PL"):
        pairs = [(g, c) for g, (a, c) in enumerate(ncols) if a == arr]
        if not pairs:
            continue
        rows_g = "(" + ", ".join(str(g) for g, _ in pairs) + ",)"
        rows_c = "(" + ", ".join(str(c) for _, c in pairs) + ",)"
        src += [ind + f"for jg in range({len(pairs)}):",
                ind + f"    g = {rows_g}[jg]", ind + f"    c = {rows_c}[jg]",
                ind + "    dst = GA[g * ROW + u0:g * ROW + u0 + m]",
                ind + f"    src = {arr}[c * ROW + ia:c * ROW + ia + m]",
                ind + "    for u in range(m):", ind + "        dst[u] = src[u]",
                ind + "    dst = GB[g * ROW + u0:g * ROW + u0 + m]",
                ind + f"    src = {arr}[c * ROW + ib:c * ROW + ib + m]",
                ind + "    for u in range(m):", ind + "        dst[u] = src[u]"]
    src += ["            cnt = min(-(-(n_edges * m) // LANE_PAD) * LANE_PAD, ROW)",
            "        elif net:",
            "            for q in range(nl):"]
    src += [ind + f"GB[{g} * ROW + q] = NS[(rx0 + k * {npi} + {g}) * ROW + q]" for g in range(npi)]
    src += ["            if same:", "                for q in range(nl):"]
    src += [ind + "    " + f"GA[{g} * ROW + q] = NS[(rxo0 + k * {npi} + {g}) * ROW + q]" for g in range(npi)]
    # a slot whose lanes' neighbours are mostly at a common offset d (a chain, a ring: slot_offsets): the
    # columns of lanes lo..hi-1 copied from lanes lo+d..hi+d-1 as contiguous blocks (slices from 0: no index
    # fix-ups), then the exceptions one by one; otherwise one indirect load per lane and column
    src += ["        elif n_slots > 0 and SNEX[k] >= 0:",
            "            d = SOFF[k]", "            lo = max(0, -d)", "            hi = min(nl, nl - d)",
            "            if hi > lo:"]
    for g, (arr, c) in enumerate(ncols):
        src += [ind + f"dst = GB[{g} * ROW + lo:{g} * ROW + hi]",
                ind + f"src = {arr}[{c} * ROW + lo + d:{c} * ROW + hi + d]",
                ind + "for u in range(hi - lo):", ind + "    dst[u] = src[u]"]
    src += ["            for e in range(SNEX[k]):", "                q = SEXC[k * ROW + e]",
            "                j = NBR[k * ROW + q]"]
    src += ["                " + f"GB[{g} * ROW + q] = {arr}[{c} * ROW + j]" for g, (arr, c) in enumerate(ncols)]
    src += ["        else:", "            for q in range(nl):",
            ind + "j = NBR[k * ROW + q] if n_slots > 0 else q"]
    src += [ind + f"GB[{g} * ROW + q] = {arr}[{c} * ROW + j]" for g, (arr, c) in enumerate(ncols)]
    # the pair loop runs over the padded lane count nv (pad_lanes), in its vector body, not its scalar remainder
    # (one run of 5 agents, 6 lanes: the gather 47.7 -> 36.1 % of the kernel's profile).  The padding lanes
    # read zeros or an earlier group's columns, and only their own (not live) derivatives read their sums.
    # One copy of the loop for the slots and the edges (it inlines the pair law: a second copy doubled the
    # gather's compile time); an edge's term is 0 + 1 * d = d (a -0 becomes +0, which adds the same to a sum).
    # the conditions of the pair loop (k > 0, edge_mode, n_slots > 0) are loop-invariant: conditional expressions,
    # not selects, so that LLVM unswitches the loop and its loads of OUT and WS go where they are not needed (with
    # selects the 101-agent ring ran 8-16 % slower, interleaved runs; docs/architecture.md)
    src += ["        for q in range(cnt):",
            "            w = 1.0 if edge_mode else (WS[k * ROW + q] if n_slots > 0 else 0.0)"]
    src += ["            " + x for x in own_l + nbr_l]
    src += ["            " + f"dd = PAIR({', '.join(own + nbr)}, P_{st})"]
    src += ["            " + f"OUT[{c} * ROW + q] = (OUT[{c} * ROW + q] if k > 0 else 0.0) + w * dd[{c}]"
            for c in range(W)]
    # the edge pass's sums: agent by agent and slot by slot in CSR order, the slot pass's expression with
    # d = +/- the edge's term (ES_S), so the same bits; a lane without neighbours gets 0 (as 0 + 0 pair(i, i))
    src += ["    if edge_mode:",
            "        for i in range(n1):",
            "            q0 = i * m",
            "            if DEG[i] == 0:",
            f"                for c in range({W}):",
            "                    dst = NB[c * ROW + q0:c * ROW + q0 + m]",
            "                    for u in range(m):",
            "                        dst[u] = 0.0",
            "            for sl in range(DEG[i]):",
            "                e = ES_E[sl * n1 + i]",
            "                sgn = ES_S[sl * n1 + i]",
            "                w = ES_W[sl * n1 + i]",
            "                b0 = e * m",
            f"                for c in range({W}):",
            "                    dst = NB[c * ROW + q0:c * ROW + q0 + m]",
            "                    src = EV[c * ROW + b0:c * ROW + b0 + m]",
            "                    for u in range(m):",
            "                        dst[u] = (dst[u] if sl > 0 else 0.0) + w * (sgn * src[u])"]
    return "\n".join(src) + "\n"


_PRESCRIBE_PER_RUN = '''
@njit
def prescribe(t, XS, PL, runs, m, n1, n, S, x1, bus1, wk, pc, pu, pv, lay, LEADBUS, status, rec{pargs}):
    """The leader of every run of the group from its plan (the components' prescribe hooks, per run); with
    ``rec``, its bus row (the hooks' signals, e.g. a flat wrench) into ``LEADBUS`` for the recording.

    The one-row bus is not cleared between runs: the hooks read plan signals only and write the same
    columns every call (as the reference's per-run bus, which persists across stages)."""
    if not (PRESCRIBED or HAS_COORD_PRESCRIBE):
        return
    for k in range(m):
        r = runs[k]
        if status[r] != RUNNING:
            continue
        q = k                         # the leader's lanes are the first m (agent-major)
        for c in range(S):
            x1[0, c] = XS[c * ROW + q]
        for b in range(N_PLAN):
            bus1[0, b] = PL[b * ROW + q]
        if PRESCRIBED:
            VEH_PRESCRIBE(0, t, x1, bus1, pv[r], 0, pv[r], wk)
        COORD_PRESCRIBE(0, t, x1, bus1, pc[r], lay[0], pv[r], wk)
        if PRESCRIBED:
            ACT_PRESCRIBE(0, t, x1, bus1, pu[r], lay[3], pv[r], wk)
        for c in range(S):
            XS[c * ROW + q] = x1[0, c]
        if rec:
            for b in range(N_BUS):
                LEADBUS[k * N_BUS + b] = bus1[0, b]
'''

#: the prescribe hooks in the order the reference calls them (quadswarm.sim.composed): vehicle, coordinate, actuate
_PRESCRIBE_ORDER = ("vehicle", "coordinate", "actuate")


def _prescribe_hooks(comp) -> list[str]:
    """The stages whose prescribe hook runs for the leader: the vehicle's and the actuator's for a prescribed
    leader, the coordinating layer's whenever it has one."""
    c = comp.components
    prescribed = comp.leader_mode == "prescribed"
    return [st for st in _PRESCRIBE_ORDER if c[st].prescribe is not None and (prescribed or st == "coordinate")]


def _prescribe_source(comp) -> str:
    """The prescribed leaders' pass: one vectorised loop over the group's leader lanes (``0 .. m-1``) when every
    hook that runs has a lane form (``LaneLaw.prescribe``), else the hooks run by run on a copied row."""
    c = comp.components
    hooks = _prescribe_hooks(comp)
    if not all(c[st].lane.prescribe is not None for st in hooks):
        return _PRESCRIBE_PER_RUN
    head = "def prescribe(t, XS, PL, runs, m, n1, n, S, x1, bus1, wk, pc, pu, pv, lay, LEADBUS, status, rec{pargs}):"
    L = ["@njit", head,
         '    """The leader of every run of the group from its plan: the components\' prescribe laws in lane form',
         "    (vehicle, coordinate, actuate), over the leader lanes 0 .. m-1 (agent-major); a run that has stopped",
         "    keeps its values.  With ``rec``, the leader's bus row (plan signals and the laws' signals) into",
         '    ``LEADBUS`` for the recording (the per-run hooks\' bus row, which starts at zero)."""']
    if not hooks and comp.leader_mode != "prescribed":
        return "\n".join(L + ["    return"]) + "\n"       # a tracked leader without a consensus layer
    L += ["    for k in range(m):", "        ok = status[runs[k]] == RUNNING"]
    local: dict[str, list[str]] = {}          # signal -> the local names of its values
    for st in hooks:
        lane = c[st].lane
        o0 = comp.offsets[st]
        ns = c[st].n_state
        args = []
        for name in lane.prescribe_inputs:
            if name == "state":
                args.append("(" + ", ".join(f"XS[{o0 + j} * ROW + k]" for j in range(ns)) + ",)")
            elif name in ("par", "vpar"):
                args.append(f"P_{st}" if name == "par" else "P_vehicle")
            elif name == "t":
                args.append("t")
            elif name in local:
                v = local[name]
                args.append(v[0] if len(v) == 1 else "(" + ", ".join(v) + ",)")
            elif name.startswith("plan."):
                sg = SIGNALS[name]
                cols = [f"PL[{sg.offset + j} * ROW + k]" for j in range(sg.width)]
                args.append(cols[0] if sg.width == 1 else "(" + ", ".join(cols) + ",)")
            else:
                raise ValueError(f"component {c[st].name!r}: prescribe input {name!r} is not a plan signal, "
                                 "'state', 'par', 'vpar', 't' or an earlier prescribe law's output")
        L.append(f"        y_{st} = PRESCRIBE_{st}({', '.join(args)})")
        j = 0
        for name in lane.prescribe_outputs:
            if name == "state":
                for q in range(ns):
                    cell = f"XS[{o0 + q} * ROW + k]"
                    L.append(f"        {cell} = select(ok, y_{st}[{j + q}], {cell})")
                j += ns
            else:
                w = SIGNALS[name].width
                local[name] = [f"y_{st}[{j + q}]" for q in range(w)]
                j += w
    L += ["        if rec:", "            for b in range(N_PLAN):",
          "                LEADBUS[k * N_BUS + b] = select(ok, PL[b * ROW + k], LEADBUS[k * N_BUS + b])"]
    for name, vals in local.items():
        off = SIGNALS[name].offset
        for q, v in enumerate(vals):
            cell = f"LEADBUS[k * N_BUS + {off + q}]"
            L.append(f"            {cell} = select(ok, {v}, {cell})")
    return "\n".join(L) + "\n"


def _post_source(comp, row: int) -> str:
    """The vehicle's post-step projection and check, and the finiteness of every state column."""
    veh = comp.components["vehicle"]
    lane = veh.lane
    S = comp.n_state
    nv = veh.n_state
    L = ["@njit", "def post_check(Z, n, P_vehicle, LIM, LIVE, CHECKED, FLAG):",
         '    """After a step: the vehicle post law (in place on live lanes), its check and the finiteness;'
         ' FLAG = check code, or -1 non-finite.  Returns 1 when a checked live lane failed."""',
         "    bad = 0", "    for q in range(n):", "        live = LIVE[q] > 0.5"]
    L += [f"        x{k} = Z[{k * row} + q]" for k in range(S)]
    state = "(" + ", ".join(f"x{k}" for k in range(nv)) + ",)"
    if lane.post is not None:
        args = ", ".join(state if a == "state" else "P_vehicle" for a in lane.post_inputs)
        L.append(f"        y = POST({args})")
        for k in range(nv):
            L.append(f"        x{k} = select(live, y[{k}], x{k})")
            L.append(f"        Z[{k * row} + q] = x{k}")
    new_state = "(" + ", ".join(f"x{k}" for k in range(nv)) + ",)"
    L.append(f"        code = CHECK({new_state}, P_vehicle, LIM)" if lane.check is not None else "        code = 0.0")
    tot = " + ".join(f"x{k}" for k in range(S))
    L += [f"        tot = {tot}",
          "        finite = abs(tot) <= 1.7976931348623157e308",
          "        f = select(finite, code, -1.0)",
          "        FLAG[q] = f",
          "        hit = (f != 0.0) & live & (CHECKED[q] > 0.5)",
          "        bad = max(bad, select(hit, 1, 0))",
          "    return bad"]
    return "\n".join(L) + "\n"


_DRIVER = '''
@njit_nogil
def integrate(model, x, held_all, n_diag, n_work, t0, dt, s0, s1, n_total, rec_every, ctrl_every, chan_idx, rec,
              status, status_time, status_agent):
    """Advance every run of the model's groups from global step s0 to s1 (the engine's integrator contract,
    quadswarm.sim.engine); the groups one after another (threads run disjoint groups: runner.run_groups)."""
    (lead_b, lead_c, h_b, h_c, yaw, indptr, indices, weights, pc, pp, pa, pu, pv, lay, lim, gptr, gruns, HT,
     NET, seeds, ns_all, pcol_arr, pcol_row, TB, tseeds, gust_all, PH_STEP, PH_W, PH_DROP, SR, sseeds, bias_all,
     saf_row, PH_ROT) = model
    SAF = (saf_row[0], saf_row[1], saf_row[2], saf_row[3])
    noisy = SR[S_ON_SENSOR] > 0.5
    turb = TB[T_ON_TURB] > 0.5
    net = NET[NT_ON] > 0.5
    same = NET[NT_SAME] > 0.5
    # with same-time packets both sides of every pair term are the packets of the step's start: the neighbour
    # sums are those of stage 1 at every RK4 stage (gathered once per step)
    fixed_pairs = net and same
    W_NS = ns_all.shape[2]
    n1 = x.shape[1]
    S = x.shape[2]
    n_groups = gptr.size - 1
    for g in range(n_groups):
        runs = gruns[gptr[g]:gptr[g + 1]]
        m = runs.size
        alive = 0
        for k in range(m):
            alive += 1 if status[runs[k]] == RUNNING else 0
        if alive == 0:
            continue
        nl = m * n1
        n = ROW
        r0 = runs[0]
{params}
        Z = np.empty(S * n)
        XS = np.empty(S * n)
        K1 = np.empty(S * n)
        K2 = np.empty(S * n)
        K3 = np.empty(S * n)
        K4 = np.empty(S * n)
        PL = np.zeros(N_PLAN * n)
        NB = np.zeros(max(N_PAIR, 1) * n)
        GB = np.zeros(max(N_PAIR_IN, 1) * n)   # zeros: the padding lanes' pair terms are finite
        HELD = np.empty(N_HELD * n)
        DG = np.zeros(N_BUS * n)
        LEADF = np.zeros(n)
        LIVE = np.ones(n)
        CHECKED = np.ones(n)
        FLAG = np.zeros(n)
        LEADBUS = np.zeros(m * N_BUS)
        lead = np.empty((5, 3))
        hbuf = np.empty((15, n1))
        h_static = offsets_static(HT)         # a constant formation: its offsets' rows once (plan_lanes)
        if h_static:
            offsets_eval(h_b, HT, 0.0, hbuf)
        x1 = np.zeros((1, S))
        bus1 = np.zeros((1, N_BUS))
        wk = np.zeros(N_WORK)
        n_slots = max_degree(indptr, n1)    # an int64 at every call site (a literal 0 would compile gather twice)
        NBR = np.zeros(max(n_slots, 1) * n, dtype=np.int64)
        NW = np.zeros(max(n_slots, 1) * n)
        SOFF = np.zeros(max(n_slots, 1), dtype=np.int64)      # each slot's common neighbour offset (one run)
        SNEX = np.zeros(max(n_slots, 1), dtype=np.int64)      # its exceptions' count, -1: no common offset
        SEXC = np.zeros(max(n_slots, 1) * n, dtype=np.int64)  # the lanes that are exceptions
        ph = 0                        # the graph's phase at s0 (quadswarm.faults), its weights in the slots
        for p in range(PH_STEP.size):
            if PH_STEP[p] <= s0:
                ph = p
        neighbour_slots(indptr, indices, PH_W[ph], m, n1, n, NBR, NW)
        slot_offsets(NBR, n_slots, nl, SOFF, SNEX, SEXC)
        nnz = max(indptr[n1], 1)
        EDG_A = np.zeros(nnz, dtype=np.int64)        # the edge pass's tables (edge_slots)
        EDG_B = np.zeros(nnz, dtype=np.int64)
        ES_E = np.zeros(max(n_slots, 1) * n1, dtype=np.int64)
        ES_S = np.zeros(max(n_slots, 1) * n1)
        ES_W = np.zeros(max(n_slots, 1) * n1)
        DEG = np.zeros(n1, dtype=np.int64)
        n_edges = edge_slots(indptr, indices, PH_W[ph], n1, EDG_A, EDG_B, ES_E, ES_S, ES_W, DEG)
        # each edge evaluated once (lane_support.edge_pass_applies), otherwise every lane and neighbour slot
        edge_mode = edge_pass_applies(EDGE_PAIRS, net, m, n_slots, n_edges, n)
        EV = np.zeros((N_PAIR if edge_mode else 1) * n)
        # the packet buffers: only the group's lanes are read (network_init / pack fill them), so not zeroed --
        # with a 200 ms delay they are ~3000 rows of ROW lanes (memset: 10 % of the delayed runs' samples, perf)
        NS = np.empty(W_NS * n)
        WEFF = np.zeros(max(n_slots, 1) * n)
        GA = np.zeros(max(N_PAIR_IN, 1) * n)   # zeros: the padding lanes' pair terms are finite
        rx0 = 0
        rxo0 = 0
        AG = np.zeros(n, dtype=np.int64)
        SEED = np.zeros(n, dtype=np.int64)
        PX = np.zeros((SLOTS * 7 if SAFETY else 1) * n)     # the nearest agents (quadswarm.safety_filter)
        NZ = np.zeros(9 * n)          # measurement errors of the step (quadswarm.sensors), 0: perfect sensors
        BIAS = np.zeros(9 * n)
        SSEED = np.zeros(n, dtype=np.int64)
        if noisy:
            pack(BIAS, bias_all, runs, m, n1, n, 9)
            network_lanes(runs, sseeds, m, n1, AG, SSEED)
        GS = np.zeros(6 * n)
        WIND0 = np.zeros(3 * n)
        TSEED = np.zeros(n, dtype=np.int64)
        if turb:
            pack(GS, gust_all, runs, m, n1, n, 6)
            network_lanes(runs, tseeds, m, n1, AG, TSEED)
        if net:
            pack(NS, ns_all, runs, m, n1, n, W_NS)
            rx0, rxo0 = net_offsets(NET, n_slots, N_PAIR_IN)
            network_lanes(runs, seeds, m, n1, AG, SEED)
        pack(Z, x, runs, m, n1, n, S)
        plan_static(yaw, runs, m, n1, n, PL)
        if turb:                      # the constant wind, to which each step's gust is added
            for a in range(3):
                for q in range(nl):
                    WIND0[a * n + q] = PL[(PLAN_WIND + a) * n + q]
        pack(HELD, held_all, runs, m, n1, n, N_HELD)
        for k in range(m):                # lane i m + k: agent i of the group's k-th run (agent-major)
            LEADF[k] = 1.0
            if PRESCRIBED:
                LIVE[k] = 0.0
                CHECKED[k] = 0.0
            if status[runs[k]] != RUNNING:
                for i in range(n1):
                    LIVE[i * m + k] = 0.0
        drop_lanes(PH_DROP[ph], m, n1, LIVE, CHECKED)
        RF = np.zeros(N_ROTOR_FAULT * n)   # the rotor faults of the phase (quadswarm.faults), per lane
        fault_lanes(PH_ROT[ph], m, n1, n, RF)
        nv = pad_lanes(Z, PL, HELD, LIVE, CHECKED, nl)
        t_plan = np.nan
        h2 = 0.5 * dt
        no_rec = s1 < s0        # False, typed bool: a literal False / True would compile prescribe twice more
{steps}        unpack(Z, x, runs, m, n1, n, S)
        unpack(HELD, held_all, runs, m, n1, n, N_HELD)
        if net:
            unpack(NS, ns_all, runs, m, n1, n, W_NS)
        if turb:
            unpack(GS, gust_all, runs, m, n1, n, 6)
        if noisy:
            unpack(BIAS, bias_all, runs, m, n1, n, 9)


'''

#: the neighbour pass's arguments after the state and plan rows (``gather(Z, PL{gargs})`` in the templates)
_GATHER_ARGS = ("NB, GB, NBR, NW, n_slots, nl, nv, SOFF, SNEX, SEXC, NS, WEFF, GA, net, same, rx0, rxo0, "
                "edge_mode, EDG_A, EDG_B, n_edges, ES_E, ES_S, ES_W, DEG, EV, m, n1{pargs}")

_STEPS_CONTINUOUS = '''
        for s in range(s0, s1):
            t = t0 + s * dt
            m1, m2 = control_modes(s, ctrl_every)
            recording = s % rec_every == 0
{start}            # stage 1
            gather(Z, PL{gargs})
            if SAFETY:
                proximity(Z, PX, nl, n1, n, SAF)
            if recording:
                derivs_rec(t, Z, K1, PL, NB, HELD, DG, LEADF, LIVE, NZ, PX, SAF, RF, m1, nv{pargs})
                leader_signals(DG, LEADBUS, m, n1, n)
                record_group(rec, s // rec_every, Z, PL, DG, runs, m, n1, n, S, chan_idx, status)
            else:
                derivs(t, Z, K1, PL, NB, HELD, DG, LEADF, LIVE, NZ, PX, SAF, RF, m1, nv{pargs})
            # stages 2-4
            stage_rows(XS, Z, K1, h2, nv)
            if not (t + h2) == t_plan:
                plan_lanes(t + h2, lead_b, lead_c, h_b, HT, runs, m, n1, n, PL, lead, hbuf, h_static)
                t_plan = t + h2
            prescribe(t + h2, XS, PL, runs, m, n1, n, S, x1, bus1, wk, pc, pu, pv, lay, LEADBUS, status, no_rec{pargs})
            if not fixed_pairs:
                gather(XS, PL{gargs})
            if SAFETY:
                proximity(XS, PX, nl, n1, n, SAF)
            derivs(t + h2, XS, K2, PL, NB, HELD, DG, LEADF, LIVE, NZ, PX, SAF, RF, m2, nv{pargs})
            stage_rows(XS, Z, K2, h2, nv)
            prescribe(t + h2, XS, PL, runs, m, n1, n, S, x1, bus1, wk, pc, pu, pv, lay, LEADBUS, status, no_rec{pargs})
            if not fixed_pairs:
                gather(XS, PL{gargs})
            if SAFETY:
                proximity(XS, PX, nl, n1, n, SAF)
            derivs(t + h2, XS, K3, PL, NB, HELD, DG, LEADF, LIVE, NZ, PX, SAF, RF, m2, nv{pargs})
            stage_rows(XS, Z, K3, dt, nv)
            if not (t + dt) == t_plan:
                plan_lanes(t + dt, lead_b, lead_c, h_b, HT, runs, m, n1, n, PL, lead, hbuf, h_static)
                t_plan = t + dt
            prescribe(t + dt, XS, PL, runs, m, n1, n, S, x1, bus1, wk, pc, pu, pv, lay, LEADBUS, status, no_rec{pargs})
            if not fixed_pairs:
                gather(XS, PL{gargs})
            if SAFETY:
                proximity(XS, PX, nl, n1, n, SAF)
            derivs(t + dt, XS, K4, PL, NB, HELD, DG, LEADF, LIVE, NZ, PX, SAF, RF, m2, nv{pargs})
            rk4_rows(Z, K1, K2, K3, K4, dt, nv)
{end}            gather(Z, PL{gargs})
            if SAFETY:
                proximity(Z, PX, nl, n1, n, SAF)
            derivs_rec(t, Z, K1, PL, NB, HELD, DG, LEADF, LIVE, NZ, PX, SAF, RF, 1 if ctrl_every > 1 else 0, nv{pargs})
            leader_signals(DG, LEADBUS, m, n1, n)
            record_group(rec, n_total // rec_every, Z, PL, DG, runs, m, n1, n, S, chan_idx, status)
'''

_STEPS_SAMPLED = '''
        # the sampled controller with a lane-local plant: the whole RK4 step of the plant in one loop (plant_step)
        for s in range(s0, s1):
            t = t0 + s * dt
            tick = s % ctrl_every == 0
            recording = s % rec_every == 0
{start}            if tick:
{tick}            if recording:                # the recorded signals of the step's start (plant_step stores none)
                plant(t, Z, K1, PL, HELD, DG, LEADF, LIVE, RF, nv{pargs})
                leader_signals(DG, LEADBUS, m, n1, n)
                record_group(rec, s // rec_every, Z, PL, DG, runs, m, n1, n, S, chan_idx, status)
            plant_step(t, dt, Z, PL, HELD, LEADF, LIVE, RF, nv{pargs})
{end}            if n_total % ctrl_every == 0:         # a tick at the end: what the controller computes there
{tick}            plant(t, Z, K1, PL, HELD, DG, LEADF, LIVE, RF, nv{pargs})
            leader_signals(DG, LEADBUS, m, n1, n)
            record_group(rec, n_total // rec_every, Z, PL, DG, runs, m, n1, n, S, chan_idx, status)
'''

_TICK = '''
                gather(Z, PL{gargs})
                if SAFETY:
                    proximity(Z, PX, nl, n1, n, SAF)
                control(t, Z, PL, NB, HELD, LEADF, LIVE, NZ, PX, SAF, RF, nv{pargs})
'''

_STEP_START = '''
            if ph + 1 < PH_STEP.size and s == PH_STEP[ph + 1]:
                ph += 1
                neighbour_slots(indptr, indices, PH_W[ph], m, n1, n, NBR, NW)
                slot_offsets(NBR, n_slots, nl, SOFF, SNEX, SEXC)
                edge_slots(indptr, indices, PH_W[ph], n1, EDG_A, EDG_B, ES_E, ES_S, ES_W, DEG)
                drop_lanes(PH_DROP[ph], m, n1, LIVE, CHECKED)
                fault_lanes(PH_ROT[ph], m, n1, n, RF)
            if not t == t_plan:
                plan_lanes(t, lead_b, lead_c, h_b, HT, runs, m, n1, n, PL, lead, hbuf, h_static)
                t_plan = t
            if noisy:
                if s == 0:
                    noise_init(BIAS, nl, n, AG, SSEED, SR)
                noise_step(s, NZ, BIAS, nl, n, AG, SSEED, SR)
            if turb:
                if s == 0:
                    turbulence_init(GS, nl, n, AG, TSEED, TB)
                turbulence_step(s, PL, GS, nl, n, AG, TSEED, TB, WIND0, PLAN_WIND)
            prescribe(t, Z, PL, runs, m, n1, n, S, x1, bus1, wk, pc, pu, pv, lay, LEADBUS, status, recording{pargs})
            if net:
                if s == 0:
                    network_init(Z, PL, NS, NBR, n_slots, nl, n, pcol_arr, pcol_row, NET)
                network_step(s, Z, PL, NS, NBR, NW, WEFF, n_slots, nl, n, AG, SEED, pcol_arr, pcol_row, NET)
'''

# the prescribed leaders are set from their plans at the start of every step (and before each RK4 stage), so the
# step ends without setting them: a call here was overwritten at the next step's start (and in the sampled loop
# it read the plan rows of the step's start)
_STEP_END = '''
            bad = post_check(Z, nl, P_vehicle, LIM, LIVE, CHECKED, FLAG)
            if bad:
                alive = run_status(FLAG, LIVE, CHECKED, runs, m, n1, t + dt, status, status_time, status_agent)
                if alive == 0:
                    break
        if s1 == n_total and n_total % rec_every == 0:
            t = t0 + n_total * dt
            if not t == t_plan:
                plan_lanes(t, lead_b, lead_c, h_b, HT, runs, m, n1, n, PL, lead, hbuf, h_static)
            prescribe(t, Z, PL, runs, m, n1, n, S, x1, bus1, wk, pc, pu, pv, lay, LEADBUS, status, not no_rec{pargs})
'''

_HELPERS = '''

@njit
def max_degree(indptr, n1):
    """The largest number of neighbours of an agent (the neighbour slots per lane), an int64."""
    d = indptr[1] - indptr[0]
    for i in range(1, n1):
        d = max(d, indptr[i + 1] - indptr[i])
    return d


@njit
def pad_lanes(Z, PL, HELD, LIVE, CHECKED, nl):
    """The lane count ``nv`` of the compute loops: ``nl`` rounded up to a multiple of ``LANE_PAD`` (within the row).

    The derivative and RK4 loops run over ``nv`` lanes, so that a small group (a few agents) runs in the
    loops' vector bodies instead of their scalar remainders; the padding lanes hold copies of lane 0's state,
    plan and held rows (finite values: no slow or exceptional arithmetic) and are not live (their derivative
    is 0) nor checked, recorded or sent; the gather's pair loop runs over them too, but no real lane reads
    them.  The real lanes' values are the same bits either way."""
    nv = min(-(-nl // LANE_PAD) * LANE_PAD, ROW)
    for q in range(nl, nv):
        for c in range(N_STATE):
            Z[c * ROW + q] = Z[c * ROW]
        for c in range(N_PLAN):
            PL[c * ROW + q] = PL[c * ROW]
        for c in range(N_HELD):
            HELD[c * ROW + q] = HELD[c * ROW]
        LIVE[q] = 0.0
        CHECKED[q] = 0.0
    return nv


@njit
def stage_rows(XS, Z, K, a, nl):
    """``XS = Z + a K`` (an RK4 stage state) on the first ``nl`` lanes (the reference engine's expression).

    Row by row, the lanes innermost: the lane loop vectorises (lane-outer with the rows inside, LLVM unrolled
    the row loop partially and kept it scalar: paper 000's ``rk4_rows`` was 11 % of the continuous step)."""
    for c in range(N_STATE):
        for q in range(nl):
            XS[c * ROW + q] = Z[c * ROW + q] + a * K[c * ROW + q]


@njit
def rk4_rows(Z, K1, K2, K3, K4, dt, nl):
    """``Z += dt/6 (K1 + 2 (K2 + K3) + K4)`` (the classical RK4 update, the reference engine's expression)."""
    for c in range(N_STATE):          # row by row, the lanes innermost (see stage_rows)
        for q in range(nl):
            o = c * ROW + q
            Z[o] += dt / 6.0 * (K1[o] + 2.0 * (K2[o] + K3[o]) + K4[o])

@njit
def neighbour_slots(indptr, indices, weights, m, n1, n, NBR, NW):
    """Slot ``k`` of lane ``q``: its ``k``-th CSR neighbour's lane and weight, or itself with weight 0."""
    for i in range(n1):
        for k in range(m):
            q = i * m + k
            deg = indptr[i + 1] - indptr[i]
            for sl in range(NBR.size // n):
                if sl < deg:
                    NBR[sl * n + q] = indices[indptr[i] + sl] * m + k
                    NW[sl * n + q] = weights[indptr[i] + sl]
                else:
                    NBR[sl * n + q] = q
                    NW[sl * n + q] = 0.0


@njit
def slot_offsets(NBR, n_slots, nl, SOFF, SNEX, SEXC):
    """For each neighbour slot, the offset ``d`` of the middle lane's neighbour (``NBR = q + d``) and the lanes
    whose neighbour is not at ``q + d`` (``SEXC``, ``SNEX`` of them; ``SNEX = -1`` when more than a quarter
    are): in a chain or a ring of one run most lanes' neighbour in a slot is at a common offset, so the gather
    copies their columns as contiguous blocks and patches the few exceptions (the same values as the
    indirect loads per lane, which LLVM turns into vector gathers with index fix-ups)."""
    for k in range(n_slots):
        d = NBR[k * ROW + nl // 2] - nl // 2
        cnt = 0
        for q in range(nl):
            if NBR[k * ROW + q] != q + d:
                SEXC[k * ROW + cnt] = q
                cnt += 1
        SOFF[k] = d
        SNEX[k] = cnt if 4 * cnt <= nl else -1


@njit
def drop_lanes(dropped, m, n1, LIVE, CHECKED):
    """The lanes of agents that have dropped out (``dropped (N+1,)`` 1.0) stop: not integrated, not checked."""
    for i in range(n1):
        for k in range(m):
            if dropped[i] > 0.5:
                LIVE[i * m + k] = 0.0
                CHECKED[i * m + k] = 0.0


@njit
def fault_lanes(faults, m, n1, n, RF):
    """Each lane's rotor-fault values from the phase's ``faults (N+1, N_ROTOR_FAULT)`` into the rows ``RF``."""
    for i in range(n1):
        for k in range(m):
            for c in range(N_ROTOR_FAULT):
                RF[c * ROW + i * m + k] = faults[i, c]


@njit
def leader_signals(DG, LEADBUS, m, n1, n):
    """A prescribed leader's recorded signals: its plan and flat wrench, the rest zero (as the reference's bus)."""
    if not PRESCRIBED:
        return
    for k in range(m):
        q = k
        for b in range(N_BUS):
            DG[b * ROW + q] = LEADBUS[k * N_BUS + b]


@njit
def run_status(FLAG, LIVE, CHECKED, runs, m, n1, t, status, status_time, status_agent):
    """The status of the runs with a failed lane (the reference's order: the first agent that fails the
    vehicle check, unless some agent is non-finite: then the first such); their lanes stop.  Returns the
    number of runs still running."""
    alive = 0
    for k in range(m):
        r = runs[k]
        if status[r] != RUNNING:
            continue
        code = RUNNING
        agent = -1
        nonfinite = -1
        for i in range(n1):
            q = i * m + k
            f = FLAG[q]
            if f == -1.0 and nonfinite < 0:
                nonfinite = i
            elif f > 0.0 and CHECKED[q] > 0.5 and agent < 0:
                code = int(f)
                agent = i
        if nonfinite >= 0:
            code = DIVERGED_NONFINITE
            agent = nonfinite
        if code != RUNNING:
            status[r] = code
            status_time[r] = t
            status_agent[r] = agent
            for i in range(n1):
                LIVE[i * m + k] = 0.0
        else:
            alive += 1
    return alive
'''


def held_width(comp, sampled: bool) -> int:
    """Held floats per lane: the commands of the zero-order hold (continuous), or what the sampled controller
    holds between ticks (:mod:`quadswarm.sim.sampled`)."""
    if not sampled:
        return len(_HELD) + 3                     # thrust and the three torques
    return sum(w for _, w in lane_signals(comp)) + len(memory(comp)[0])


def source(comp, widths: dict[str, int], n_limits: int, row: int, sampled: bool = False) -> str:
    """The Python source of the generated kernel of ``comp`` (``widths``: parameter-row length of every stage;
    ``row``: the row length in lanes, :func:`quadswarm.sim.lane_support.row_length`; ``sampled``: the sampled
    controller, else the continuous-time loop)."""
    tracked = comp.leader_mode != "prescribed"
    edge_pairs = has_edge_pairs(comp)
    head = ['"""Generated by quadswarm.sim.generated for the composition ' +
            " ".join(f"{st}={comp.components[st].name}" for st in _ORDER) +
            f' (leader {comp.leader_mode}).  Do not edit: regenerated from the components."""',
            "import numpy as np",
            "from quadswarm._jit import njit, njit_borrowed, njit_nogil",
            "from quadswarm._vmath import select",
            "from quadswarm.sim.lane_support import N_PLAN, edge_pass_applies, edge_slots, offsets_eval,"
            " offsets_static, pack, plan_lanes, plan_static, record_group, unpack",
            "from quadswarm.sim.engine import control_modes",
            "from quadswarm.network import NT_ON, NT_SAME, net_offsets, network_init, network_lanes, network_step",
            "from quadswarm.wind import T_ON as T_ON_TURB, turbulence_init, turbulence_step",
            "from quadswarm.sensors import S_ON as S_ON_SENSOR, noise_init, noise_step",
            "from quadswarm.safety_filter import SLOTS, proximity",
            "from quadswarm.signals import PLAN_WIND",
            "from quadswarm.vehicles.motors import N_ROTOR_FAULT",
            "from quadswarm.sim.status import DIVERGED_NONFINITE, RUNNING", "",
            f"N_BUS = {N_BUS}", f"N_WORK = {N_WORK}", f"N_HELD = {held_width(comp, sampled)}", f"ROW = {row}",
            f"LANE_PAD = {LANE_PAD}",
            f"N_STATE = {comp.n_state}",
            f"N_PAIR = {max([comp.components[st].lane.pair_width for st in _ORDER] + [0])}",
            f"N_PAIR_IN = {len(_pair_columns(comp))}",
            f"EDGE_PAIRS = {edge_pairs}",
            f"PRESCRIBED = {not tracked}",
            f"HAS_COORD_PRESCRIBE = {comp.components['coordinate'].prescribe is not None}",
            f"SAFETY = {bool(comp.safety)}", ""]
    pnames = [f"P_{st}" for st in _ORDER]
    body = []
    if sampled:
        sig_c = "t, XS, PL, NB, HELD, LEADF, LIVE, NZ, PX, SAF, RF, n, " + ", ".join(pnames)
        sig_p = "t, XS, K, PL, HELD, DG, LEADF, LIVE, RF, n, " + ", ".join(pnames)
        body += ["@njit", f"def control({sig_c}):",
                 '    """A controller tick of every lane: the controller\'s laws, latched into HELD."""',
                 "    for q in range(n):", _Body(comp, tracked, row).build(False, "control"), "",
                 "@njit", f"def plant({sig_p}):",
                 '    """The plant under the held values at the step\'s start: the recordable signals into DG."""',
                 "    for q in range(n):", _Body(comp, tracked, row).build(True, "plant"), "",
                 "@njit", "def plant_step(t, dt, Z, PL, HELD, LEADF, LIVE, RF, n, " + ", ".join(pnames) + "):",
                 '    """One RK4 step of the plant under the held values, in place (the stages in registers)."""',
                 "    h2 = 0.5 * dt",
                 "    for q in range(n):", _Body(comp, tracked, row).build_step(), ""]
    sig = "t, XS, K, PL, NB, HELD, DG, LEADF, LIVE, NZ, PX, SAF, RF, mode, n, " + ", ".join(pnames)
    copies = () if sampled else (True,) if ONE_COPY else (False, True)
    for rec in copies:
        b = _Body(comp, tracked, row)
        name = "derivs_rec" if rec else "derivs"
        body += ["@njit", f"def {name}({sig}):",
                 '    """One RK4 stage of every lane: the laws in pipeline order'
                 + (", and the recordable signals into DG" if rec else "") + '."""',
                 "    for q in range(n):", b.build(rec), ""]
    if ONE_COPY and not sampled:
        body += ["derivs = derivs_rec", ""]
    par_lines = []
    arrays = {"coordinate": "pc", "position": "pp", "attitude": "pa", "actuate": "pu", "vehicle": "pv"}
    for st in _ORDER:
        w = widths[st]
        par_lines.append(f"        P_{st} = (" + ", ".join(f"{arrays[st]}[r0, {k}]" for k in range(w)) + ",)")
    par_lines.append("        LIM = (" + ", ".join(f"lim[r0, {k}]" for k in range(n_limits)) + ",)")
    steps = (_STEPS_SAMPLED if sampled else _STEPS_CONTINUOUS).lstrip("\n")
    steps = steps.replace("{start}", _STEP_START.lstrip("\n")).replace("{end}", _STEP_END.lstrip("\n"))
    steps = steps.replace("{tick}", _TICK.lstrip("\n"))
    driver = (_DRIVER.replace("{steps}", steps) + _HELPERS).replace("{params}", "\n".join(par_lines))
    driver = driver.replace("{gargs}", ", " + _GATHER_ARGS).replace("{pargs}", ", " + ", ".join(pnames))
    src = ("\n".join(head + body) + "\n\n" + _gather_source(comp) + "\n\n" + _post_source(comp, row) + "\n\n"
           + _prescribe_source(comp).replace("{pargs}", ", " + ", ".join(pnames)) + driver)
    for fn in _BORROWED:
        src = src.replace(f"@njit\ndef {fn}(", f"@njit_borrowed\ndef {fn}(")
    return src


#: the generated loops that allocate nothing: compiled without reference counting (:func:`quadswarm._jit.njit_borrowed`)
_BORROWED = ("derivs_rec", "derivs", "control", "plant", "plant_step", "gather", "post_check", "prescribe",
             "stage_rows", "rk4_rows", "pad_lanes", "leader_signals")


_KERNELS: dict[str, object] = {}


def _globals(comp) -> dict:
    from .composed import _noop_hook
    c = comp.components
    g = {f"LAW_{st}": c[st].lane.fn for st in _ORDER}
    g.update({f"LEADER_{st}": (c[st].lane.leader_fn or c[st].lane.fn) for st in _ORDER})
    pair = [c[st].lane.pair for st in _ORDER if c[st].lane.pair is not None]
    g["PAIR"] = pair[0] if pair else None
    g["POST"] = c["vehicle"].lane.post
    g["CHECK"] = c["vehicle"].lane.check
    g["MEASURE"] = c["vehicle"].lane.measure
    from ..safety_filter import cbf_filter_t
    g["SAFETY_FN"] = cbf_filter_t if comp.safety else None
    g["VEH_PRESCRIBE"] = c["vehicle"].prescribe or _noop_hook
    g["COORD_PRESCRIBE"] = c["coordinate"].prescribe or _noop_hook
    g["ACT_PRESCRIBE"] = c["actuate"].prescribe or _noop_hook
    g.update({f"PRESCRIBE_{st}": c[st].lane.prescribe for st in _PRESCRIBE_ORDER if c[st].lane.prescribe is not None})
    return g


def compiled_kernel(comp, widths: dict[str, int], n_limits: int, row: int, sampled: bool = False):
    """The compiled integrator of ``comp`` (cached per process, and on disk when every component is the package's);
    ``sampled``: the sampled controller's kernel (:mod:`quadswarm.sim.sampled`), else the continuous loop's."""
    from .composed import _in_package
    key = (comp.key + "_" + "_".join(str(widths[st]) for st in _ORDER) + f"_{n_limits}_{row}"
           + ("_sampled" if sampled else "") + ("" if EDGE_PASS else "_slots"))
    if key in _KERNELS:
        return _KERNELS[key]
    g = _globals(comp)
    in_package = all(f is None or _in_package(f) for f in g.values())
    src = source(comp, widths, n_limits, row, sampled)
    name = f"quadswarm_generated_{key}"
    if in_package:
        d = Path(cache_dir()) / "generated"
        d.mkdir(parents=True, exist_ok=True)
        path = d / f"{name}.py"
        if not path.exists() or path.read_text() != src:
            tmp = path.with_suffix(f".{os.getpid()}.tmp")
            tmp.write_text(src)
            tmp.replace(path)             # atomic: a concurrent process sees the old file or the new one
        mod = _module_from_file(name, path, g)
    else:                                  # components from elsewhere: compiled in this process only
        import types
        mod = types.ModuleType(name)
        mod.__dict__.update(g)
        src = src.replace("@njit_nogil", "@njit_nogil_nocache").replace("@njit\n", "@njit(cache=False)\n")
        from .._jit import njit_nogil
        mod.__dict__["njit_nogil_nocache"] = lambda f: njit_nogil(f, cache=False)
        exec(compile(src, f"<{name}>", "exec"), mod.__dict__)
    # the first call compiles (or loads another process's compilation) under a lock: one compile per machine;
    # the compilation runs in a subprocess, which writes the disk cache; this process loads it (FirstCallLocked)
    # ($QUADSWARM_COMPILE_IN_PROCESS=1: compiled here, for profilers that name the code this process compiled)
    here = os.environ.get("QUADSWARM_COMPILE_IN_PROCESS") == "1"
    _KERNELS[key] = (FirstCallLocked(mod.integrate, name,
                                     None if here else lambda sig: compile_in_subprocess(name, path, g, sig))
                     if in_package else mod.integrate)
    return _KERNELS[key]


def _module_from_file(name: str, path: Path, g: dict):
    """Execute the generated source file ``path`` as module ``name`` with the laws ``g`` bound (a fresh module:
    fresh dispatchers, which load their code from the disk cache when it holds it)."""
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    mod.__dict__.update(g)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod
