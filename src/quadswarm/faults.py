"""Faults and topology changes in flight: scheduled graph switches and agents that drop out.

The communication graph of a run is piecewise constant in time (docs/robustness.md):

* ``topology.switches`` -- from ``at_s`` on, the follower edges and leader links are the ones given;
* ``faults.dropouts`` -- at ``at_s`` follower ``agent`` leaves the formation: its lane stops (its state
  is frozen where it is: it neither moves, nor sends, nor receives, and is no longer checked), every link
  to or from it is cut, and with ``faults.rewire: auto`` its neighbours take over its links: every two of
  its follower neighbours are linked (weight the larger of their weights to it) and, if it heard the
  leader, each of its neighbours that did not hears the leader (weight its own leader weight); with
  ``none`` nothing replaces them.  The formation metrics leave a dropped agent out from its drop on
  (it stays in the distance metrics: a hovering obstacle).

Each interval of constant graph is a *phase*.  The kernel runs on the union of the phases' links (its
neighbour slots) and switches each phase's weights in at the phase's first step.  The theorems' graph
condition (every active follower reachable from the leader) is checked for every phase; a phase that
fails it is reported as lost connectivity (the result's ``connectivity`` attribute and the metric
``disconnected_s``), not refused.  Only the generated backend runs more than one phase, or rotor faults.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Annotated, Literal

import numpy as np
from pydantic import Field

from .config import FiniteFloat, NonNegFloat, Strict
from .errors import ConfigError
from .graph import Topology, unreachable_followers, unreachable_followers_csr
from .vehicles.motors import DRIVEN, FREE, HOLD, NO_FAULT

__all__ = ["TopologySwitch", "Dropout", "RotorFault", "FaultsConfig", "Phases", "phases_of"]


class TopologySwitch(Strict):
    """The graph from ``at_s`` on: follower ``edges`` and ``leader_links`` (as in ``topology``)."""

    at_s: Annotated[float, Field(gt=0, allow_inf_nan=False)]
    edges: list[list[FiniteFloat]] = []
    leader_links: list[list[FiniteFloat]] = []


class Dropout(Strict):
    """Follower ``agent`` (1..N) leaves the formation at ``at_s``."""

    agent: Annotated[int, Field(ge=1)]
    at_s: NonNegFloat


class RotorFault(Strict):
    """Rotor ``rotor`` of agent ``agent`` from ``at_s`` on: its ``efficiency``, ``stuck`` (module docstring)."""

    agent: Annotated[int, Field(ge=0)]
    rotor: Annotated[int, Field(ge=0, le=3)]
    at_s: NonNegFloat
    efficiency: Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)] = 1.0
    stuck: bool = False
    stuck_rpm: NonNegFloat | None = None


class FaultsConfig(Strict):
    """Agents that drop out in flight, how their neighbours re-wire, rotor faults (module docstring)."""

    dropouts: list[Dropout] = []
    rewire: Literal["auto", "none"] = "auto"
    rotors: list[RotorFault] = []


@dataclass(frozen=True)
class Phases:
    """The piecewise-constant graph of a run set."""

    steps: np.ndarray       # (P,) int64: first step of each phase (0 first)
    indptr: np.ndarray      # (N+2,) int64: the union graph's CSR rows
    indices: np.ndarray     # (nnz,) int64
    weights: np.ndarray     # (P, nnz) float: each phase's weights on the union's links (0: link down)
    dropped: np.ndarray     # (P, N+1) float: 1.0 where an agent has dropped out in that phase
    info: list[dict]        # per phase: start_s, end_s, dropped, unreachable, rotor_faults
    rotor: np.ndarray       # (P, N+1, N_ROTOR_FAULT) float: each agent's rotor-fault values in that phase

    @property
    def n(self) -> int:
        return int(self.steps.size)

    @property
    def rotor_faults(self) -> bool:
        """Whether some phase has a rotor fault."""
        return bool(np.any(self.rotor != np.asarray(NO_FAULT)))

    def connectivity_json(self) -> str:
        return json.dumps(self.info)

    def disconnected_s(self) -> float:
        """Total time (s) of the phases in which some active follower cannot be reached from the leader."""
        return float(sum(p["end_s"] - p["start_s"] for p in self.info if p["unreachable"]))


def _rewired(a: np.ndarray, d: int) -> np.ndarray:
    """``a`` (N+1, N+1) with agent ``d``'s links replaced among its neighbours (module docstring)."""
    a = a.copy()
    nb = [j for j in range(1, a.shape[0]) if j != d and (a[j, d] > 0 or a[d, j] > 0)]
    for j in nb:
        for k in nb:
            if j != k and a[j, k] == 0.0:
                a[j, k] = max(a[j, d], a[k, d], a[d, j], a[d, k])
    if a[d, 0] > 0:
        for j in nb:
            if a[j, 0] == 0.0:
                a[j, 0] = a[d, 0]
    return a


def phases_of(s, dt: float, duration: float, topology: Topology | None = None) -> Phases:
    """The phases of scenario ``s`` (its topology, ``topology.switches`` and ``faults``), on steps of ``dt``;
    ``topology`` the scenario's topology when already built (``topology.edges`` and ``leader_links``)."""
    t = s.topology
    n1 = t.followers + 1
    faults = s.faults
    events: dict[int, list] = {}
    for k, sw in enumerate(t.switches):
        events.setdefault(int(round(sw.at_s / dt)), []).append(("switch", k))
    for k, dr in enumerate(faults.dropouts if faults is not None else []):
        if dr.agent > t.followers:
            raise ConfigError(f"faults.dropouts[{k}].agent", f"must be a follower 1..{t.followers}, got {dr.agent}")
        events.setdefault(int(round(dr.at_s / dt)), []).append(("drop", k))
    rotor_faults = faults.rotors if faults is not None else []
    if rotor_faults:
        check_rotor_faults(s, rotor_faults)
    for k, rf in enumerate(rotor_faults):
        events.setdefault(int(round(rf.at_s / dt)), []).append(("rotor", k))
    n_steps = int(round(duration / dt))
    base = (topology if topology is not None
            else Topology.from_edges(t.followers, t.edges, t.leader_links, directed=t.directed)).adjacency
    graphs = []
    for k, sw in enumerate(t.switches):
        try:
            graphs.append(Topology.from_edges(t.followers, sw.edges, sw.leader_links, directed=t.directed).adjacency)
        except ConfigError as e:
            raise ConfigError(f"topology.switches[{k}].{e.field.split('.', 1)[-1]}", e.message) from None
    starts = [0] + sorted(k for k in events if 0 < k < n_steps)
    if len(starts) == 1 and 0 not in events and topology is not None:
        return _one_phase(topology, n1, n_steps * dt)
    mats, drops, info, rotors = [], [], [], []
    current = base
    dropped = np.zeros(n1)
    rotor = np.tile(np.asarray(NO_FAULT, float), (n1, 1))
    for p, k0 in enumerate(starts):
        for kind, idx in sorted(events.get(k0, []), key=lambda e: e[0] != "switch"):
            if kind == "switch":
                current = graphs[idx]
            elif kind == "drop":
                dropped[faults.dropouts[idx].agent] = 1.0
            else:
                rf = rotor_faults[idx]
                rotor[rf.agent, rf.rotor] = rf.efficiency
                rotor[rf.agent, 4 + rf.rotor] = (HOLD if rf.stuck_rpm is None else DRIVEN) if rf.stuck else FREE
                rotor[rf.agent, 8 + rf.rotor] = (rf.stuck_rpm or 0.0) if rf.stuck else 0.0
        a = current.copy() if dropped.any() else current
        for d in np.flatnonzero(dropped):
            if faults.rewire == "auto":
                a = _rewired(a, int(d))
            a[int(d), :] = 0.0
            a[:, int(d)] = 0.0
        mats.append(a)
        drops.append(dropped.copy())
        rotors.append(rotor.copy())
        reach = unreachable_followers(a)
        end = starts[p + 1] if p + 1 < len(starts) else n_steps
        info.append({"start_s": k0 * dt, "end_s": end * dt,
                     "dropped": [int(d) for d in np.flatnonzero(dropped)],
                     "unreachable": [i for i in reach if dropped[i] == 0.0],
                     "rotor_faults": [[i, r, float(rotor[i, r]), ("free", "stuck", "stuck")[int(rotor[i, 4 + r])]]
                                      for i in range(n1) for r in range(4)
                                      if rotor[i, r] != 1.0 or rotor[i, 4 + r] != FREE]})
    union = np.zeros((n1, n1), bool)
    for a in mats:
        union |= a > 0
    # row-major order: each agent's neighbours ascending (the CSR order the kernels sum in)
    rows, cols = np.nonzero(union)
    indptr = np.concatenate([[0], np.cumsum(union.sum(axis=1))])
    indices = cols
    w = np.array([a[rows, cols] for a in mats], float)
    if w.ndim == 1:
        w = w.reshape(len(mats), 0)
    return Phases(steps=np.asarray(starts, np.int64), indptr=np.asarray(indptr, np.int64),
                  indices=np.asarray(indices, np.int64), weights=np.ascontiguousarray(w),
                  dropped=np.asarray(drops, float), info=info, rotor=np.ascontiguousarray(np.asarray(rotors, float)))


def _one_phase(topology: Topology, n1: int, end_s: float) -> Phases:
    """The phases of a run without switches, drop-outs or rotor faults: the topology's own CSR (:meth:`Topology.csr`,
    the order and weights of :func:`phases_of`'s general path) and a search of its edges, without the general
    path's scans of dense ``(N+1)^2`` matrices (0.7 s of every ``simulate`` call at 10 001 agents, cProfile)."""
    indptr, indices, weights = topology.csr()
    reach = unreachable_followers_csr(indptr, indices)
    info = [{"start_s": 0.0, "end_s": end_s, "dropped": [], "unreachable": reach, "rotor_faults": []}]
    return Phases(steps=np.zeros(1, np.int64), indptr=indptr, indices=indices, weights=weights.reshape(1, -1).copy(),
                  dropped=np.zeros((1, n1)), info=info,
                  rotor=np.ascontiguousarray(np.tile(np.asarray(NO_FAULT, float), (1, n1, 1))))


def check_rotor_faults(s, faults) -> None:
    """Rotor faults need the rotor actuator, a simulated agent, a reachable stuck speed and one fault per rotor
    and step (ConfigError naming the field).  A fault at or after the run's end has no effect (as a drop-out's:
    a shortened run keeps its scenario valid)."""
    if s.actuation.model != "rotors":
        raise ConfigError("faults.rotors", "rotor faults need the rotor actuator (actuation.model: rotors), "
                          f"got actuation.model: {s.actuation.model}")
    for k, rf in enumerate(faults):
        if rf.agent > s.topology.followers:
            raise ConfigError(f"faults.rotors[{k}].agent", f"must be 0..{s.topology.followers}, got {rf.agent}")
        if rf.agent == 0 and s.leader.mode == "prescribed":
            raise ConfigError(f"faults.rotors[{k}].agent", "the leader is prescribed (leader.mode: prescribed): "
                              "it has no rotors to fail; use a follower or leader.mode: tracked")
        if rf.stuck_rpm is not None and rf.stuck_rpm > s.actuation.rpm_max:
            raise ConfigError(f"faults.rotors[{k}].stuck_rpm",
                              f"must be <= actuation.rpm_max = {s.actuation.rpm_max:g}, got {rf.stuck_rpm:g}")
        if rf.stuck_rpm is not None and not rf.stuck:
            raise ConfigError(f"faults.rotors[{k}].stuck_rpm", "is the speed of a stuck rotor: set stuck: true")
    seen: dict[tuple[int, int, int], int] = {}
    for k, rf in enumerate(faults):
        key = (rf.agent, rf.rotor, int(round(rf.at_s / s.simulation.dt)))
        if key in seen:
            raise ConfigError(f"faults.rotors[{k}]", f"agent {rf.agent}'s rotor {rf.rotor} already has a fault at "
                              f"that step (faults.rotors[{seen[key]}]): give one fault per rotor and time")
        seen[key] = k


def drop_times(s) -> np.ndarray:
    """``(N+1,)`` drop time of every agent (s; inf: never)."""
    out = np.full(s.topology.followers + 1, math.inf)
    if s.faults is not None:
        for d in s.faults.dropouts:
            out[d.agent] = min(out[d.agent], d.at_s)
    return out
