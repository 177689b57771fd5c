"""Load, validate and print scenario files.

``load_scenario`` accepts a built-in name (``quadswarm list``) or a path to a YAML file and
returns a validated scenario (:func:`quadswarm.scenarios.schema.scenario_model`).  Validation
covers the fields, their cross-constraints (one offset per follower, ...), the composition (a
law that needs a signal or a vehicle capability nothing provides is refused, naming the fields)
and every run of the batch.  Every failure is a :class:`~quadswarm.errors.ConfigError` whose
field is the dotted path of the bad entry.  Files written for quadswarm 0.1 (``paper: "000"`` /
``"002"``) are translated by :mod:`quadswarm.scenarios.legacy`.

Files are read defensively: at most ``MAX_FILE_BYTES``, UTF-8 only, YAML nested at most
``MAX_DEPTH`` levels (checked on the parser's events, before anything recursive runs), at most
``MAX_VALUES`` values once aliases are expanded, no duplicate keys.  The run set's size is
checked against :mod:`quadswarm.limits` before the topology (or anything else) is built.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from pydantic import ValidationError

from .. import limits
from ..components import DISCRIMINATORS, SECTIONS, STAGES, components
from ..errors import ConfigError
from ..signals import SIGNALS, ZERO_WHEN_UNWRITTEN
from .build import composition_of, expand_batch, range_label, topology_of
from .schema import scenario_model

__all__ = ["builtin_names", "builtin_text", "load_scenario", "parse_scenario", "scenario_to_yaml",
           "with_overrides", "parse_override", "range_label", "topology_of", "check_composition",
           "load_yaml", "MAX_FILE_BYTES", "MAX_DEPTH", "MAX_VALUES", "MAX_DURATION_S"]

#: the longest simulation the models accept (``simulation.duration <= 3600`` s)
MAX_DURATION_S = 3600.0
#: largest scenario file read, bytes
MAX_FILE_BYTES = 16 * 2**20
#: deepest nesting of mappings and lists in a scenario file
MAX_DEPTH = 64
#: most values (scalars, lists, mappings) a scenario file may expand to, aliases counted each time
MAX_VALUES = 10**6


def _builtin_dir():
    return resources.files("quadswarm.scenarios") / "builtin"


def builtin_names() -> list[str]:
    """Names of the built-in scenarios, sorted."""
    return sorted(p.name[:-5] for p in _builtin_dir().iterdir() if p.name.endswith(".yaml"))


def builtin_text(name: str) -> str:
    """YAML text of a built-in scenario (for ``quadswarm show``)."""
    f = _builtin_dir() / f"{name}.yaml"
    if not f.is_file():
        raise ConfigError("scenario", f"no built-in scenario named {name!r}; choose one of {builtin_names()}")
    return f.read_text()


def _loc(loc: tuple[Any, ...]) -> str:
    out = ""
    parts = list(loc)
    section_stage = {v: k for k, v in SECTIONS.items()}
    for n, part in enumerate(parts):
        if isinstance(part, int):
            out += f"[{part}]"
            continue
        # a union member's tag (coordination -> fixed-time -> alpha1): not a field of the file
        if n > 0 and isinstance(parts[n - 1], str) and parts[n - 1] in section_stage and n == 1:
            if part in components(section_stage[parts[n - 1]]):
                continue
        out += ("." if out else "") + str(part)
    return out


def _from_validation_error(e: ValidationError) -> ConfigError:
    err = e.errors()[0]
    loc = tuple(p for p in err["loc"] if not (isinstance(p, str) and p.startswith(("function-", "literal[", "list[",
                                                                                      "tuple[", "union[", "dict["))))
    msg = err["msg"]
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, "):]
    if err["type"] == "missing":
        msg = "required field is missing"
    elif err["type"] == "extra_forbidden":
        msg = "unknown field"
    elif err["type"] == "literal_error":
        msg = msg.replace("Input should be", "must be one of")
    elif err["type"] == "union_tag_invalid":
        ctx = err.get("ctx", {})
        disc = str(ctx.get("discriminator", "")).strip("'")
        loc = (*loc, disc)
        msg = f"must be one of {ctx.get('expected_tags', '')}, got {ctx.get('tag')!r}"
    elif err["type"] == "union_tag_not_found":
        disc = str(err.get("ctx", {}).get("discriminator", "")).strip("'")
        loc = (*loc, disc)
        msg = "required field is missing (it names the component)"
    return ConfigError(_loc(loc) or "scenario", msg)


#: signals the plan stage writes
PLAN_SIGNALS = frozenset(n for n in SIGNALS if n.startswith("plan."))


def check_composition(s) -> None:
    """Refuse a composition whose components cannot work together (ConfigError naming the fields).

    * every stage's ``requires`` must be among the vehicle's ``provides``;
    * every signal a stage reads must be written by the plan or an earlier stage (or read as 0 unwritten,
      :data:`quadswarm.signals.ZERO_WHEN_UNWRITTEN`);
    * under the sampled controller the plant reads no plan signal that changes within a step
      (:func:`quadswarm.sim.sampled.check`).
    """
    comp = composition_of(s)
    veh = comp.components["vehicle"]
    for st in ("coordinate", "position", "attitude", "actuate"):
        c = comp.components[st]
        missing = [r for r in c.requires if r not in veh.provides]
        if missing:
            raise ConfigError(f"{SECTIONS[st]}.{DISCRIMINATORS[st]}",
                              f"{c.name!r} needs a vehicle with {', '.join(missing)}; vehicle.model "
                              f"{veh.name!r} provides {', '.join(veh.provides) or 'none'}")
    drag = getattr(s.actuation, "rotor_drag", None)
    if drag is not None and any(v != 0.0 for v in drag.model_dump().values()) and "actuator.force" not in veh.reads:
        raise ConfigError("actuation.rotor_drag", f"vehicle.model {veh.name!r} does not read actuator.force (the "
                          "rotors' drag force): its H-force would be lost; use a vehicle that reads it "
                          "(rigid-body) or set the coefficients to 0")
    have = set(PLAN_SIGNALS)
    for st in STAGES[1:]:
        c = comp.components[st]
        missing = [r for r in c.reads if r not in have and r not in ZERO_WHEN_UNWRITTEN]
        if missing:
            raise ConfigError(f"{SECTIONS[st]}.{DISCRIMINATORS[st]}",
                              f"{c.name!r} reads {', '.join(missing)}, which no earlier stage writes")
        have.update(c.writes)
    rec = s.simulation.record
    if rec != "all":
        names = [c[0] for c in comp.channels()]
        for k, n in enumerate(rec):
            if n not in names:
                raise ConfigError(f"simulation.record[{k}]", f"{n!r} is not a channel of this composition; "
                                  f"available: {', '.join(names)}")
        if not rec:
            raise ConfigError("simulation.record", "needs at least one channel (or 'all')")
    if s.simulation.controller == "sampled":
        from ..sim.sampled import check
        check(comp)


def _cross_check(s) -> None:
    n = s.topology.followers
    topology_of(s)
    f = s.formation
    if len(f.offsets) != n:
        raise ConfigError("formation.offsets", f"needs one offset per follower ({n}), got {len(f.offsets)}")
    if f.transition is not None and len(f.transition.to) != n:
        raise ConfigError("formation.transition.to", f"needs one h_i* per follower ({n})")
    for k, (i, j) in enumerate(f.adjacent_pairs):
        if not (1 <= i <= n and 1 <= j <= n) or i == j:
            raise ConfigError(f"formation.adjacent_pairs[{k}]", f"must be two distinct followers in 1..{n}")
    if f.adjacent_pairs and f.adjacent_distance is None:
        raise ConfigError("formation.adjacent_distance", "required when adjacent_pairs are given")
    ini = s.initial
    if ini.positions is not None and len(ini.positions) != n:
        raise ConfigError("initial.positions", f"needs one position per follower ({n}), got {len(ini.positions)}")
    if ini.velocities is not None and len(ini.velocities) != n:
        raise ConfigError("initial.velocities", f"needs one velocity per follower ({n})")
    if ini.unit_offsets is not None and len(ini.unit_offsets) != n:
        raise ConfigError("initial.unit_offsets", f"needs one (u_x, u_y) per follower ({n})")
    for key, pts in ini.special_sets.items():
        if len(pts) != n:
            raise ConfigError(f"initial.special_sets.{key}", f"needs one (x, y) per follower ({n})")
    sim = s.simulation
    if sim.duration < sim.dt:
        raise ConfigError("simulation.duration", "must be at least one step dt")
    tau = getattr(s.actuation, "motor_time_constant", None)
    if tau is not None and tau < sim.dt:
        raise ConfigError("actuation.motor_time_constant", f"{tau:g} s is shorter than the step dt = {sim.dt:g} s "
                          "(explicit RK4 on the motor lag needs dt < 2.78 tau)")
    _check_plan_times(s)
    check_composition(s)
    if s.faults is not None and s.faults.rotors:
        from ..faults import check_rotor_faults
        check_rotor_faults(s, s.faults.rotors)


def _check_plan_times(s) -> None:
    """Plan and transition times that no simulation can hold (a step dt, the 3600 s limit)."""
    dt = s.simulation.dt
    ld = s.leader
    if ld.kind == "minco":
        dist = float(np.linalg.norm(np.subtract(ld.goal, ld.start)))
        for field, speed, what in (
                ("leader.planner.v_max", ld.planner.v_max, "the plan"),
                ("leader.planner.initial_speed", ld.planner.initial_speed * ld.planner.v_max,
                 "the planner's initial guess (initial_speed x v_max)")):
            if dist / speed > MAX_DURATION_S:
                raise ConfigError(field, f"{what} needs at least {dist / speed:.3g} s for the {dist:.3g} m from "
                                  f"start to goal at {speed:.3g} m/s, longer than the longest simulation "
                                  f"({MAX_DURATION_S:g} s)")
    elif getattr(ld, "duration", None) is not None and ld.duration < dt:
        raise ConfigError("leader.duration", f"{ld.duration:g} s is shorter than one step dt = {dt:g} s")
    tr = s.formation.transition
    if tr is not None:
        if tr.end - tr.start < dt:
            raise ConfigError("formation.transition.end", f"the transition lasts {tr.end - tr.start:.3g} s, less "
                              f"than one step dt = {dt:g} s")
        if tr.end > MAX_DURATION_S:
            raise ConfigError("formation.transition.end", f"{tr.end:g} s is after the longest simulation "
                              f"({MAX_DURATION_S:g} s)")


def parse_scenario(data: Any, *, source: str = "scenario", allow_large: bool = False,
                   runs_in_memory: int | None = None):
    """Validate a mapping (parsed YAML) into a scenario: fields, size, cross-constraints, composition, batch.

    Parameters
    ----------
    data
        The parsed YAML.
    source
        Name of the input in messages.
    allow_large, runs_in_memory
        Passed to :func:`quadswarm.limits.check`, which runs after the field validation and before
        the cross-checks build the topology.
    """
    if data is None:
        raise ConfigError("scenario", f"{source} is empty (expected a YAML mapping of the scenario's fields)")
    if not isinstance(data, dict):
        raise ConfigError("scenario", f"{source} must contain a YAML mapping at the top level, "
                          f"not a {type(data).__name__}")
    if "paper" in data:
        from .legacy import translate
        data = translate(data)
    from ..vehicles.profiles import expand_profile
    data = expand_profile(data)
    try:
        s = scenario_model().model_validate(data)
    except ValidationError as e:
        raise _from_validation_error(e) from None
    except RecursionError:
        raise ConfigError("scenario", f"{source} is nested too deeply") from None
    limits.check(s, allow_large=allow_large, runs_in_memory=runs_in_memory)
    _cross_check(s)
    if s.batch or s.patches:
        # every run of the batch is valid (each run's own size checked as well), patched
        expand_batch(s, lambda d, src: parse_scenario(d, source=src, allow_large=allow_large))
    return s


def _read_text(p: Path) -> str:
    """The file's text: refused when too large, unreadable or not UTF-8."""
    try:
        size = p.stat().st_size
    except OSError as e:
        raise ConfigError("scenario", f"cannot read {p}: {e.strerror or type(e).__name__}") from None
    if size > MAX_FILE_BYTES:
        raise ConfigError("scenario", f"{p} is {size / 2**20:.1f} MiB; scenario files are limited to "
                          f"{MAX_FILE_BYTES // 2**20} MiB")
    try:
        raw = p.read_bytes()
    except OSError as e:
        raise ConfigError("scenario", f"cannot read {p}: {e.strerror or type(e).__name__}") from None
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ConfigError("scenario", f"{p} is not UTF-8 text (byte 0x{raw[e.start]:02x} at offset {e.start}); "
                          "scenario files are YAML in UTF-8") from None


def _yaml_error(e: Exception, source: str) -> ConfigError:
    mark = getattr(e, "problem_mark", None)
    where = f" at line {mark.line + 1}" if mark is not None else ""
    problem = getattr(e, "problem", None)
    return ConfigError("scenario", f"{source} is not valid YAML{where}" + (f" ({problem})" if problem else ""))


def _check_nodes(root: yaml.Node, source: str) -> None:
    """Duplicate keys, recursive aliases and the expanded size of a composed YAML document."""
    sizes: dict[int, int] = {}
    active: set[int] = set()

    def walk(node: yaml.Node, path: str) -> int:
        if id(node) in sizes:
            return sizes[id(node)]
        if id(node) in active:
            raise ConfigError(path or "scenario", f"{source}: a YAML alias refers to itself (line "
                              f"{node.start_mark.line + 1})")
        active.add(id(node))
        n = 1
        if isinstance(node, yaml.MappingNode):
            seen: dict[str, int] = {}
            for k, v in node.value:
                key = str(k.value) if isinstance(k, yaml.ScalarNode) else f"<{k.tag}>"
                sub = f"{path}.{key}" if path else key
                if isinstance(k, yaml.ScalarNode) and key in seen and key != "<<":
                    raise ConfigError(sub, f"duplicate key (lines {seen[key]} and {k.start_mark.line + 1})")
                seen[key] = k.start_mark.line + 1
                n += walk(v, sub)
        elif isinstance(node, yaml.SequenceNode):
            for i, v in enumerate(node.value):
                n += walk(v, f"{path}[{i}]")
        active.discard(id(node))
        sizes[id(node)] = n
        if n > MAX_VALUES:
            raise ConfigError(path or "scenario", f"{source} expands to more than {MAX_VALUES:g} values "
                              "(YAML aliases?)")
        return n

    walk(root, "")


#: libyaml's safe loader when PyYAML has it (100x faster on long scalars), else the Python one
_SafeLoader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def load_yaml(text: str, source: str = "scenario") -> Any:
    """Parse scenario YAML defensively (module docstring); every failure is a ConfigError."""
    try:
        depth = 0
        for ev in yaml.parse(text, Loader=_SafeLoader):
            if isinstance(ev, yaml.MappingStartEvent | yaml.SequenceStartEvent):
                depth += 1
                if depth > MAX_DEPTH:
                    raise ConfigError("scenario", f"{source} is nested more than {MAX_DEPTH} levels deep "
                                      f"(line {ev.start_mark.line + 1})")
            elif isinstance(ev, yaml.MappingEndEvent | yaml.SequenceEndEvent):
                depth -= 1
        loader = _SafeLoader(text)
        try:
            node = loader.get_single_node()
            if node is None:
                return None
            _check_nodes(node, source)
            return loader.construct_document(node)
        finally:
            loader.dispose()
    except yaml.YAMLError as e:
        raise _yaml_error(e, source) from None
    except (ValueError, OverflowError) as e:        # e.g. an integer of more than 4300 digits
        if isinstance(e, ConfigError):
            raise
        raise ConfigError("scenario", f"{source}: a value cannot be read ({type(e).__name__}: "
                          f"{str(e)[:120]})") from None
    except RecursionError:
        raise ConfigError("scenario", f"{source} is nested too deeply") from None


def load_scenario(name_or_path: str | Path, *, allow_large: bool = False, runs_in_memory: int | None = None):
    """Load a built-in scenario by name or a user YAML file by path.

    ``allow_large`` and ``runs_in_memory`` are passed to :func:`quadswarm.limits.check`.

    Raises
    ------
    ConfigError
        Unknown name, unreadable, oversized or non-UTF-8 file, malformed or too deeply nested YAML,
        duplicate keys, any invalid field, a run set beyond the limits.
    """
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.exists():
        if not p.is_file():
            raise ConfigError("scenario", f"file not found: {p}")
        text = _read_text(p)
        source = str(p)
    else:
        text = builtin_text(str(name_or_path))
        source = str(name_or_path)
    data = load_yaml(text, source)
    return parse_scenario(data, source=source, allow_large=allow_large, runs_in_memory=runs_in_memory)


def scenario_to_yaml(s) -> str:
    """The fully resolved scenario as YAML (every default written out)."""
    return yaml.safe_dump(s.model_dump(mode="json"), sort_keys=False, default_flow_style=None)


def with_overrides(s, overrides: dict[str, Any], *, allow_large: bool = False, runs_in_memory: int | None = None):
    """A copy of ``s`` with dotted-path overrides applied and re-validated.

    ``with_overrides(s, {"position_law.preset": "paper-literal", "simulation.duration": 5})``;
    a mapping value replaces the section it names (``{"coordination": {"protocol": "linear"}}``);
    ``allow_large`` and ``runs_in_memory`` as in :func:`parse_scenario`.
    """
    from .build import apply_overlay
    data = apply_overlay(s.model_dump(mode="json"), overrides, where="--set")
    return parse_scenario(data, source="overrides", allow_large=allow_large, runs_in_memory=runs_in_memory)


def parse_override(text: str) -> tuple[str, Any]:
    """Parse a CLI ``key=value`` override; the value is read as YAML (``5``, ``true``, ``[1, 2]``)."""
    if "=" not in text:
        raise ConfigError("--set", f"expected key=value, got {text!r}")
    key, raw = text.split("=", 1)
    key = key.strip()
    try:
        value = load_yaml(raw, source=f"--set {key}")
    except ConfigError as e:
        raise ConfigError(key, f"value is not valid: {e.message}") from None
    return key, value
