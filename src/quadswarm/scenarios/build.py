"""Build: a validated scenario -> the runs of one batch, grouped by composition.

1. **Expand the batch** (:func:`expand_batch`): every block of ``batch`` is the product of its axes
   (first axis outermost), each combination overlaid on the base scenario and validated once;
   Monte-Carlo ``draws`` repeat a combination with seeds ``seed + d`` (innermost).  Without a
   ``batch`` the scenario is one run.  Then the scenario's ``patches`` overlay the runs whose labels
   match their ``where`` (a tuned setting: :mod:`quadswarm.tuning`).
2. **Group** (:func:`build_run_set`): runs that share a compiled kernel (the components' code),
   the graph, the plans and the integration settings form one :class:`RunSet`; a batch may hold
   several groups (e.g. four coordination methods on one vehicle), simulated one after the other
   and put back in batch order.
3. **Rows**: per run, each stage component's parameter row (its ``row`` builder), the initial
   state ``x0 (N+1, S)`` (columns allocated by :class:`Composition`) and the divergence limits.

Arrays have leading axes ``(runs, agents, ...)``; agent 0 is the leader.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..components import SECTIONS, STAGES, Component, component_hash, lookup
from ..errors import ConfigError
from ..graph import Topology
from ..planning.components import LeaderPlan, formation_plan
from ..planning.polynomial import PiecewisePolynomial
from ..vehicles.models import L_ATTITUDE, L_POSITION, N_LIMITS

__all__ = ["RunSpec", "Composition", "RunSet", "Batch", "BuildContext", "expand_batch", "labels_match",
           "labels_summary", "composition_of", "build_run_set", "apply_overlay", "range_label", "topology_of"]

#: stage order of the state columns
STATE_ORDER = ("vehicle", "coordinate", "position", "attitude", "actuate")
#: record channels the engine exposes from the plan signals (every composition)
PLAN_CHANNELS = {"reference_position": "plan.position", "reference_velocity": "plan.velocity",
                 "formation_reference": "plan.offset", "leader_velocity": "plan.leader_velocity",
                 "wind": "plan.wind"}


def range_label(a: float, b: float) -> str:
    """Label of an initial range as written in Table 2: ``(0,2)``, ``(10,20)``."""
    def f(v: float) -> str:
        return str(int(v)) if float(v).is_integer() else repr(float(v))
    return f"({f(a)},{f(b)})"


def topology_of(s) -> Topology:
    """The scenario's :class:`~quadswarm.graph.Topology` (validated)."""
    t = s.topology
    topo = Topology.from_edges(t.followers, t.edges, t.leader_links, directed=t.directed)
    topo.validate(require_undirected=t.require_undirected)
    return topo


# ----------------------------------------------------------------------------- batch expansion
@dataclass(frozen=True)
class RunSpec:
    """One run of a batch: its validated scenario (without ``batch``), labels and draw."""

    scenario: Any
    labels: dict[str, str]
    draw: int = -1          # Monte-Carlo draw index, -1 for a deterministic run
    seed: int | None = None  # seed of the draw


def apply_overlay(data: dict, overlay: dict[str, Any], *, where: str = "batch") -> dict:
    """``data`` (a scenario mapping) with the dotted-path values of ``overlay`` set (in place).

    A mapping value replaces the whole subtree it names.  Setting a stage section's discriminator
    (``coordination.protocol``, ``vehicle.model`` ...) to another component starts that section from
    the new component's defaults (the old component's fields would not fit it).  Setting
    ``vehicle.profile`` (or a ``vehicle`` mapping naming one) writes the profile's values first
    (:func:`quadswarm.vehicles.profiles.profile_overlay`); the overlay's other keys override them.
    """
    from ..components import DISCRIMINATORS, SECTIONS
    disc_of = {SECTIONS[st]: DISCRIMINATORS[st] for st in SECTIONS}
    from ..vehicles.profiles import profile_overlay
    # a profile first: the overlay's other keys override its values, whatever their order
    items = sorted(overlay.items(), key=lambda kv: str(kv[0]) != "vehicle.profile")
    for path, value in items:
        parts = str(path).split(".")
        if parts == ["vehicle", "profile"] and value is not None:
            profile_overlay(data, value, f"{where}: vehicle.profile")
            continue
        if parts == ["vehicle"] and isinstance(value, dict) and value.get("profile") is not None:
            # a new vehicle section naming a profile: the profile's values (the rotor block's too), then its fields
            data["vehicle"] = {"model": value.get("model", "rigid-body")}
            profile_overlay(data, value["profile"], f"{where}: vehicle.profile")
            data["vehicle"].update(copy.deepcopy(value))
            continue
        if (len(parts) == 2 and disc_of.get(parts[0]) == parts[1] and isinstance(data.get(parts[0]), dict)
                and data[parts[0]].get(parts[1]) != value):
            data[parts[0]] = {parts[1]: copy.deepcopy(value)}
            continue
        node = data
        for p in parts[:-1]:
            if not isinstance(node, dict):
                raise ConfigError(where, f"{path!r} is not a field of a mapping")
            if node.get(p) is None:
                node[p] = {}
            node = node[p]
        if not isinstance(node, dict):
            raise ConfigError(where, f"{path!r} is not a field of a mapping")
        node[parts[-1]] = copy.deepcopy(value)
    return data


def _value_label(v: Any) -> str:
    if isinstance(v, list | tuple) and len(v) == 2 and all(isinstance(x, int | float) for x in v):
        return range_label(float(v[0]), float(v[1]))
    return str(v)


def _axis_items(ax) -> list[tuple[str, dict[str, Any]]]:
    """``(label, overlay)`` of every value of a batch axis."""
    if isinstance(ax.values, dict):
        items = list(ax.values.items())
        if ax.field is None:
            return [(str(k), dict(v)) for k, v in items]
        return [(str(k), {ax.field: v}) for k, v in items]
    labels = ax.labels or [_value_label(v) for v in ax.values]
    return [(lab, {ax.field: v}) for lab, v in zip(labels, ax.values, strict=True)]


def default_labels(r) -> dict[str, str]:
    """Labels every run carries: ``protocol``, ``preset`` (a preset-bearing position law's), ``range``."""
    rng = r.initial.range
    return {"protocol": str(r.coordination.protocol), "preset": str(getattr(r.position_law, "preset", "")),
            "range": range_label(*rng) if rng is not None else ""}


MAX_RUNS = 10_000_000


def labels_match(where: dict[str, Any], labels: dict[str, Any]) -> bool:
    """Whether ``labels`` (a run's, or a metrics row) has, for every key of ``where``, the value it names
    or one of the values it lists (compared as text: ``draw: 3`` matches the label ``3``)."""
    for k, want in where.items():
        allowed = [str(w) for w in want] if isinstance(want, list) else [str(want)]
        if k not in labels or str(labels[k]) not in allowed:
            return False
    return True


def labels_summary(labels: list[dict[str, Any]]) -> str:
    """``"preset: ['repro']; protocol: ['finite-time', 'fixed-time']; ..."``: every label the runs carry and
    its values (labels no run sets are left out), for a message about a selection that matches nothing."""
    seen: dict[str, set[str]] = {}
    for lab in labels:
        for k, v in lab.items():
            seen.setdefault(k, set()).add(str(v))
    return "; ".join(f"{k}: {sorted(v)}" for k, v in sorted(seen.items()) if v != {""})


def _patched(s, runs: list[RunSpec], parse) -> list[RunSpec]:
    """``runs`` with the scenario's ``patches`` applied to the runs whose labels match (in order)."""
    if not s.patches:
        return runs
    hits = [0] * len(s.patches)
    cache: dict[str, Any] = {}
    out = []
    for spec in runs:
        chosen = [k for k, pa in enumerate(s.patches) if labels_match(pa.where, spec.labels)]
        if not chosen:
            out.append(spec)
            continue
        for k in chosen:
            hits[k] += 1
        key = f"{id(spec.scenario)}:{chosen}"
        if key not in cache:
            data = spec.scenario.model_dump(mode="json")
            for k in chosen:
                data = apply_overlay(data, dict(s.patches[k].set), where=f"patches[{k}]")
            try:
                cache[key] = parse(data, f"patches{chosen}")
            except ConfigError as e:
                raise ConfigError(f"patches{chosen}: {e.field}", e.message) from None
        # a patch that changes what a default label names (the protocol, preset or range) relabels the run
        before, after = default_labels(spec.scenario), default_labels(cache[key])
        labels = {**spec.labels, **{k: v for k, v in after.items() if v != before[k]}}
        out.append(RunSpec(cache[key], labels, spec.draw, spec.seed))
    for k, n in enumerate(hits):
        if n == 0:
            raise ConfigError(f"patches[{k}].where",
                              f"matches no run (the runs' labels: {labels_summary([r.labels for r in runs])})")
    return out


def expand_batch(s, parse) -> list[RunSpec]:
    """The runs of scenario ``s`` (module docstring); ``parse(data, source)`` validates a mapping.

    The scenario's ``patches`` are applied last, to the runs whose labels match."""
    base = s.model_dump(mode="json")
    base["batch"] = None
    base["patches"] = None
    if not s.batch:
        plain = s if s.batch is None and s.patches is None else parse(base, "scenario")
        return _patched(s, [RunSpec(plain, default_labels(s))], parse)
    cache: dict[str, Any] = {}
    runs: list[RunSpec] = []
    for b, block in enumerate(s.batch):
        axes = [_axis_items(ax) for ax in block.axes]
        n_comb = math.prod(len(a) for a in axes) if axes else 1
        n_draws = block.draws.count if block.draws is not None else 0
        if n_comb * max(n_draws, 1) + len(runs) > MAX_RUNS:
            raise ConfigError(f"batch[{b}]", f"more than {MAX_RUNS} runs")
        idx = [0] * len(axes)
        for _ in range(n_comb):
            chosen = [axes[a][idx[a]] for a in range(len(axes))]
            overlay: dict[str, Any] = dict(block.set)
            for _, ov in chosen:
                overlay.update(ov)
            key = json.dumps(overlay, sort_keys=True, default=str)
            if key not in cache:
                data = apply_overlay(copy.deepcopy(base), overlay, where=f"batch[{b}]")
                try:
                    cache[key] = parse(data, f"batch[{b}]")
                except ConfigError as e:
                    lab = ", ".join(f"{ax.name}={lab}" for ax, (lab, _) in zip(block.axes, chosen, strict=True))
                    raise ConfigError(f"batch[{b}] ({lab}): {e.field}", e.message) from None
            r = cache[key]
            labels = default_labels(r)
            labels.update({ax.name: lab for ax, (lab, _) in zip(block.axes, chosen, strict=True)})
            if block.draws is None:
                runs.append(RunSpec(r, labels))
            else:
                if r.initial.range is None:
                    raise ConfigError(f"batch[{b}].draws", "Monte-Carlo draws need an initial range (initial.range)")
                for d in range(n_draws):
                    runs.append(RunSpec(r, labels, d, block.draws.seed + d))
            for a in range(len(axes) - 1, -1, -1):   # odometer: last axis fastest
                idx[a] += 1
                if idx[a] < len(axes[a]):
                    break
                idx[a] = 0
    if not runs:
        raise ConfigError("batch", "the batch has no runs (every block has 0 draws or no values)")
    return _patched(s, runs, parse)


# ----------------------------------------------------------------------------- compositions
@dataclass(frozen=True)
class Composition:
    """The components of a closed loop, one per stage, and the state columns they own."""

    components: dict[str, Component]
    leader_mode: str
    safety: bool = False           # the CBF safety filter compiled in (quadswarm.safety_filter)

    @property
    def offsets(self) -> dict[str, int]:
        """First state column of every stage's component (vehicle first)."""
        out, c = {}, 0
        for st in STATE_ORDER:
            out[st] = c
            c += self.components[st].n_state
        return out

    @property
    def n_state(self) -> int:
        return sum(self.components[st].n_state for st in STATE_ORDER)

    @property
    def key(self) -> str:
        """Identity of the compiled code of this composition (components' code and the leader mode)."""
        h = hashlib.sha256(self.leader_mode.encode() + (b"+safety" if self.safety else b""))
        for st in STAGES[1:]:
            h.update(component_hash(self.components[st]).encode())
        return h.hexdigest()[:16]

    @property
    def names(self) -> dict[str, str]:
        return {st: c.name for st, c in self.components.items()}

    def channels(self) -> list[tuple[str, str, int, int, str, tuple[str, ...]]]:
        """``(name, "state" | "bus", first column, width, unit, component labels)`` of every record channel."""
        from ..signals import SIGNALS
        out = []
        off = self.offsets
        for st in STATE_ORDER:
            c = self.components[st]
            col = off[st]
            for b in c.state:
                out.append((b.name, "state", col, b.width, c.channel_units.get(b.name, b.unit),
                            c.axis_labels.get(b.name, ())))
                col += b.width
        seen = {o[0] for o in out}
        exposed = [(n, sname, None) for n, sname in PLAN_CHANNELS.items()]
        for st in ("coordinate", "position", "attitude", "actuate", "vehicle"):
            c = self.components[st]
            exposed += [(n, sname, c) for n, sname in c.channels.items()]
        for n, sname, c in exposed:
            if n in seen:
                continue
            seen.add(n)
            sig = SIGNALS[sname]
            unit = c.channel_units.get(n, sig.unit) if c is not None else sig.unit
            labels = c.axis_labels.get(n, ()) if c is not None else ()
            out.append((n, "bus", sig.offset, sig.width, unit, labels))
        return out


def composition_of(s) -> Composition:
    """The :class:`Composition` of a (per-run) scenario."""
    comps = {}
    for st in STAGES:
        section = getattr(s, SECTIONS[st])
        comps[st] = lookup(st, getattr(section, _disc(st)))
    return Composition(comps, s.leader.mode, safety=getattr(s, "safety", None) is not None)


def _disc(stage: str) -> str:
    from ..components import DISCRIMINATORS
    return DISCRIMINATORS[stage]


# ----------------------------------------------------------------------------- run sets
@dataclass
class BuildContext:
    """What a component's ``row``/``init`` builders see: the run's scenario and its state columns."""

    scenario: Any
    offsets: dict[str, int]
    topology: Topology | None = None


@dataclass(frozen=True)
class RunSet:
    """Everything one batched simulation of one composition needs, with per-run labels.

    Arrays have leading axes ``(runs, agents, ...)``; agent 0 is the leader.
    """

    scenario: Any                  # the scenario as given (with its batch), for the result's metadata
    composition: Composition
    topology: Topology
    plan: LeaderPlan
    h_breaks: np.ndarray           # (K+1,) formation-plan breaks, s
    h_coeffs: np.ndarray           # (N+1, K, 3, 6) formation plans h_i*(t), m (row 0 zero)
    yaw: np.ndarray                # (R, N+1, 3) yaw reference psi, psi', psi'' (rad, rad/s, rad/s^2)
    x0: np.ndarray                 # (R, N+1, S) initial states
    params: dict[str, np.ndarray]  # stage -> (R, P) parameter rows
    limits: np.ndarray             # (R, N_LIMITS) divergence limits (rad, m)
    labels_: dict[str, np.ndarray]  # label -> (R,) str; "draw" -> (R,) int
    runs: tuple[RunSpec, ...]      # the runs' specs (per-run scenarios)
    run_index: np.ndarray          # (R,) position of each run in the whole batch
    simulation: Any                # the group's simulation settings (shared)
    network: Any = None            # the group's network section (shared but for the seed), quadswarm.network
    network_seeds: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))   # (R,) per-run seeds
    wind_config: Any = None        # the group's wind section (turbulence shared but for the seed), quadswarm.wind
    wind: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))                  # (R, 3) constant wind, m/s
    turbulence_seeds: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))  # (R,)
    sensors: Any = None            # the group's sensors section (shared but for the seed), quadswarm.sensors
    sensor_seeds: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))      # (R,)

    #: array fields with one entry per run (see :meth:`subset`)
    PER_RUN = ("yaw", "x0", "limits", "run_index", "network_seeds", "wind", "turbulence_seeds", "sensor_seeds")

    @property
    def sensor_row(self) -> np.ndarray:
        """The sensors of the group (:func:`quadswarm.sensors.sensor_row`; off for perfect sensors)."""
        from ..sensors import sensor_row
        return sensor_row(self.sensors)

    @property
    def phases(self):
        """The piecewise-constant graph of the group (:func:`quadswarm.faults.phases_of`)."""
        from ..faults import phases_of
        r0 = self.runs[0].scenario
        return phases_of(r0, self.simulation.dt, self.simulation.duration, self.topology)

    @property
    def turbulence_row(self) -> np.ndarray:
        """The Dryden filters of the group (:func:`quadswarm.wind.turbulence_row`; off without turbulence)."""
        from ..wind import turbulence_row
        return turbulence_row(self.wind_config, self.simulation.dt)

    @property
    def network_row(self) -> np.ndarray:
        """The network row of the group (:func:`quadswarm.network.network_row`; off without a network)."""
        from ..network import network_row
        return network_row(self.network, self.simulation.dt)

    @property
    def n_runs(self) -> int:
        return self.x0.shape[0]

    @property
    def n_agents(self) -> int:
        return self.x0.shape[1]

    @property
    def leader(self) -> PiecewisePolynomial:
        """The leader reference ``p0*(t)``."""
        return self.plan.trajectory

    def labels(self) -> dict[str, np.ndarray]:
        """Per-run coordinates of the result."""
        return dict(self.labels_)

    def subset(self, idx) -> RunSet:
        """The run set of the runs ``idx`` (positions in this run set) only."""
        from dataclasses import replace
        idx = np.atleast_1d(np.asarray(idx, dtype=np.int64))
        return replace(self, **{k: getattr(self, k)[idx].copy() for k in self.PER_RUN},
                       params={k: v[idx].copy() for k, v in self.params.items()},
                       labels_={k: v[idx].copy() for k, v in self.labels_.items()},
                       runs=tuple(self.runs[int(i)] for i in idx))

    def formation(self, i: int) -> PiecewisePolynomial:
        """Formation reference ``h_i*(t)`` of agent ``i``."""
        return PiecewisePolynomial(self.h_breaks, self.h_coeffs[i])


@dataclass(frozen=True)
class Batch:
    """A scenario's runs, grouped by composition (:func:`build_run_set`)."""

    scenario: Any
    groups: tuple[RunSet, ...]
    runs: tuple[RunSpec, ...] = field(default=())

    @property
    def n_runs(self) -> int:
        return sum(g.n_runs for g in self.groups)

    @property
    def n_agents(self) -> int:
        return self.groups[0].n_agents


def _plan_key(r) -> str:
    d = {"leader": r.leader.model_dump(mode="json"),
         "obstacles": r.obstacles.model_dump(mode="json") if r.obstacles is not None else None}
    if r.leader.kind == "minco":
        d["vehicle"] = [r.vehicle.mass, r.vehicle.g]
    return json.dumps(d, sort_keys=True)


def _group_key(r, comp: Composition) -> str:
    sim = r.simulation.model_dump(mode="json")
    return json.dumps({"comp": comp.key, "names": {st: c.key for st, c in comp.components.items()},
                       "topology": r.topology.model_dump(mode="json"),
                       "formation": {k: v for k, v in r.formation.model_dump(mode="json").items()
                                     if k in ("offsets", "transition")},
                       "plan": _plan_key(r), "simulation": sim,
                       "network": (None if r.network is None else r.network.model_dump(mode="json", exclude={"seed"})),
                       "faults": None if r.faults is None else r.faults.model_dump(mode="json"),
                       "sensors": None if r.sensors is None else r.sensors.model_dump(mode="json", exclude={"seed"}),
                       "safety": None if r.safety is None else r.safety.model_dump(mode="json"),
                       # turbulence: its filters depend on the mean wind (airspeed); a constant wind alone is per run
                       "wind": (None if r.wind is None or r.wind.turbulence is None
                                else r.wind.model_dump(mode="json", exclude={"turbulence": {"seed"}}))},
                      sort_keys=True)


def _extended(r, plan: LeaderPlan):
    """The run's scenario with its duration extended to a planned leader's duration (``extend_to_plan_s``)."""
    ext = r.simulation.extend_to_plan_s
    if plan.result is None or ext is None:
        return r
    total = plan.result.total_duration
    if total + ext <= r.simulation.duration:
        return r
    from .loader import MAX_DURATION_S
    if total + ext > MAX_DURATION_S:
        raise ConfigError("simulation.extend_to_plan_s",
                          f"the plan lasts {total:.4g} s: the simulation extended to it would exceed "
                          f"{MAX_DURATION_S:g} s (set extend_to_plan_s: null or a faster leader)")
    return r.model_copy(update={"simulation": r.simulation.model_copy(
        update={"duration": float(np.ceil(total + ext))})})


def _initial_positions(r, spec: RunSpec, n: int) -> np.ndarray:
    ini = r.initial
    if ini.range is None:
        return np.asarray(ini.positions, float)
    a, b = ini.range
    z = np.full((n, 1), ini.z0)
    if spec.seed is not None:
        xy = np.random.default_rng(spec.seed).uniform(a, b, (n, 2))
    else:
        lab = range_label(a, b)
        xy = (np.asarray(ini.special_sets[lab], float) if lab in ini.special_sets
              else a + (b - a) * np.asarray(ini.unit_offsets, float))
    return np.hstack([xy, z])


def _initial_state(r, spec: RunSpec, comp: Composition, plan: LeaderPlan, ctx: BuildContext) -> np.ndarray:
    n = r.topology.followers
    x = np.zeros((n + 1, comp.n_state))
    d = plan.trajectory(0.0, order=1)
    x[0, 0:3] = d[0] if r.initial.leader_position is None else r.initial.leader_position
    x[0, 3:6] = d[1]
    x[1:, 0:3] = _initial_positions(r, spec, n)
    if r.initial.velocities is not None:
        x[1:, 3:6] = np.asarray(r.initial.velocities, float)
    for st in ("vehicle", "coordinate", "position", "attitude", "actuate"):
        c = comp.components[st]
        if c.init is not None:
            c.init(getattr(r, SECTIONS[st]), ctx, x)
    return x


def _group(runs: list[tuple[int, RunSpec]], comp: Composition, plan: LeaderPlan, scenario,
           label_names: list[str]) -> RunSet:
    r0 = runs[0][1].scenario
    topo = topology_of(r0)
    hb, hc = formation_plan(r0)
    n1 = r0.topology.followers + 1
    params: dict[str, list[np.ndarray]] = {st: [] for st in STATE_ORDER}
    x0, yaw, lim = [], [], []
    off = comp.offsets
    for _, spec in runs:
        r = spec.scenario
        ctx = BuildContext(r, off, topo)
        for st in STATE_ORDER:
            c = comp.components[st]
            row = np.asarray(c.row(getattr(r, SECTIONS[st]), ctx), float).ravel()
            params[st].append(row if row.size else np.zeros(1))
        x0.append(_initial_state(r, spec, comp, plan, ctx))
        y = np.zeros((n1, 3))
        y[:, 0] = r.formation.yaw
        yaw.append(y)
        lv = np.zeros(N_LIMITS)
        lv[L_ATTITUDE] = math.radians(r.simulation.attitude_limit_deg)
        lv[L_POSITION] = r.simulation.position_bound_m
        lim.append(lv)
    rows = {}
    for st, lst in params.items():
        widths = {a.size for a in lst}
        if len(widths) != 1:
            raise ConfigError(SECTIONS[st], "runs of one composition must have parameter rows of one size")
        rows[st] = np.stack(lst)
    labels = {k: np.array([sp.labels.get(k, "") for _, sp in runs]) for k in label_names}
    labels["draw"] = np.array([sp.draw for _, sp in runs], dtype=np.int64)
    seeds = np.array([_network_seed(sp) for _, sp in runs], dtype=np.int64)
    wind = np.array([(0.0, 0.0, 0.0) if sp.scenario.wind is None else sp.scenario.wind.velocity for _, sp in runs],
                    dtype=float).reshape(len(runs), 3)
    tseeds = np.array([_turbulence_seed(sp) for _, sp in runs], dtype=np.int64)
    sseeds = np.array([_section_seed(sp, "sensors", 0x94D049BB133111EB) for _, sp in runs], dtype=np.int64)
    return RunSet(network=r0.network, network_seeds=seeds, wind_config=r0.wind, wind=wind, turbulence_seeds=tseeds,
                  sensors=r0.sensors, sensor_seeds=sseeds,
                  scenario=scenario, composition=comp, topology=topo, plan=plan, h_breaks=hb, h_coeffs=hc,
                  yaw=np.stack(yaw), x0=np.stack(x0), params=rows, limits=np.stack(lim), labels_=labels,
                  runs=tuple(sp for _, sp in runs), run_index=np.array([k for k, _ in runs], dtype=np.int64),
                  simulation=r0.simulation)


def _network_seed(spec: RunSpec) -> int:
    """A run's network seed: the section's, mixed with the run's draw seed (Monte-Carlo draws differ)."""
    return _section_seed(spec, "network", 0x9E3779B97F4A7C15)


def _section_seed(spec: RunSpec, section: str, mult: int) -> int:
    """A run's seed of a section with a ``seed`` field, mixed with the run's draw seed."""
    sec = getattr(spec.scenario, section)
    if sec is None:
        return 0
    draw = 0 if spec.seed is None else int(spec.seed) + 1
    return int((sec.seed * mult + draw) % (2**62))


def _turbulence_seed(spec: RunSpec) -> int:
    """A run's turbulence seed: the section's, mixed with the run's draw seed."""
    w = spec.scenario.wind
    if w is None or w.turbulence is None:
        return 0
    draw = 0 if spec.seed is None else int(spec.seed) + 1
    return int((w.turbulence.seed * 0xBF58476D1CE4E5B9 + draw) % (2**62))


def record_period(sim) -> float:
    """Recording period (s) of a run's ``simulation`` block: :func:`quadswarm.sim.runner.record_every` steps."""
    from ..sim.runner import record_every
    return record_every(sim.dt, sim.record_rate_hz) * sim.dt


def build_run_set(s, *, runs: list[RunSpec] | None = None, select: np.ndarray | None = None) -> Batch:
    """The :class:`Batch` of scenario ``s`` (module docstring).

    Parameters
    ----------
    s
        A validated scenario.
    runs
        Its expanded runs (default: :func:`expand_batch`).
    select
        Indices of the runs to build (a sweep's chunk); default all.
    """
    from .loader import parse_scenario
    specs = runs if runs is not None else expand_batch(s, lambda d, src: parse_scenario(d, source=src))
    chosen = range(len(specs)) if select is None else [int(k) for k in select]
    plans: dict[str, LeaderPlan] = {}
    groups: dict[str, list[tuple[int, RunSpec]]] = {}
    comps: dict[str, Composition] = {}
    n_agents = None
    for k in chosen:
        spec = specs[k]
        r = spec.scenario
        pk = _plan_key(r)
        if pk not in plans:
            c = lookup("plan", r.leader.kind)
            plans[pk] = c.plan(r.leader, BuildContext(r, {}))
        r = _extended(r, plans[pk])
        spec = RunSpec(r, spec.labels, spec.draw, spec.seed)
        if n_agents is None:
            n_agents = r.topology.followers
            period0 = record_period(r.simulation)
        elif r.topology.followers != n_agents:
            raise ConfigError("batch", "every run of a batch needs the same number of followers")
        elif not math.isclose(record_period(r.simulation), period0, rel_tol=1e-9):
            raise ConfigError("simulation.record_rate_hz",
                              f"every run of a batch is recorded on one time grid: run {k} every "
                              f"{record_period(r.simulation):g} s, the first run every {period0:g} s")
        comp = composition_of(r)
        gk = _group_key(r, comp) + pk
        comps.setdefault(gk, comp)
        groups.setdefault(gk, []).append((k, spec))
    label_names = sorted({k for spec in specs for k in spec.labels})
    out = tuple(_group(g, comps[gk], plans[_plan_key(g[0][1].scenario)], s, label_names)
                for gk, g in groups.items())
    return Batch(scenario=s, groups=out, runs=tuple(specs))
