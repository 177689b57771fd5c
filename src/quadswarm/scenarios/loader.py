"""Load, validate and print scenario files.

``load_scenario`` accepts a built-in name (``quadswarm list``) or a path to a YAML file and
returns a validated :class:`~quadswarm.scenarios.models.Scenario`.  Every failure is a
:class:`~quadswarm.errors.ConfigError` whose field is the dotted path of the bad entry.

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
from ..errors import ConfigError
from ..graph import Topology
from .models import Scenario

__all__ = ["builtin_names", "builtin_text", "load_scenario", "parse_scenario", "scenario_to_yaml",
           "with_overrides", "parse_override",
           "range_label", "topology_of", "MAX_FILE_BYTES", "MAX_DEPTH", "MAX_VALUES", "MAX_DURATION_S"]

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
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def _from_validation_error(e: ValidationError) -> ConfigError:
    err = e.errors()[0]
    loc = tuple(p for p in err["loc"] if not (isinstance(p, str) and p.startswith(("function-", "literal[", "list[",
                                                                                      "tuple[", "union["))))
    msg = err["msg"]
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, "):]
    if err["type"] == "missing":
        msg = "required field is missing"
    elif err["type"] == "extra_forbidden":
        msg = "unknown field"
    elif err["type"] == "literal_error":
        msg = msg.replace("Input should be", "must be one of")
    return ConfigError(_loc(loc) or "scenario", msg)


def range_label(a: float, b: float) -> str:
    """Label of an initial range as written in Table 2: ``(0,2)``, ``(10,20)``."""
    def f(v: float) -> str:
        return str(int(v)) if float(v).is_integer() else repr(float(v))
    return f"({f(a)},{f(b)})"


def topology_of(s: Scenario) -> Topology:
    """The scenario's :class:`~quadswarm.graph.Topology` (validated)."""
    t = s.topology
    try:
        topo = Topology.from_edges(t.followers, t.edges, t.leader_links, directed=t.directed)
    except ConfigError:
        raise
    topo.validate(require_undirected=t.require_undirected)
    return topo


def _check_record(s) -> None:
    rec = s.simulation.record
    if rec != "all" and not rec:
        raise ConfigError("simulation.record", "needs at least one channel (or 'all')")


def _cross_check(s: Scenario) -> None:
    n = s.topology.followers
    topology_of(s)
    if len(s.formation.offsets) != n:
        raise ConfigError("formation.offsets", f"needs one offset per follower ({n}), got {len(s.formation.offsets)}")
    for k, (i, j) in enumerate(s.formation.adjacent_pairs):
        if not (1 <= i <= n and 1 <= j <= n) or i == j:
            raise ConfigError(f"formation.adjacent_pairs[{k}]", f"must be two distinct followers in 1..{n}")
    if s.formation.adjacent_pairs and s.formation.adjacent_distance is None:
        raise ConfigError("formation.adjacent_distance", "required when adjacent_pairs are given")
    if len(s.initial.positions) != n:
        raise ConfigError("initial.positions", f"needs one position per follower ({n}), got {len(s.initial.positions)}")
    if s.initial.velocities is not None and len(s.initial.velocities) != n:
        raise ConfigError("initial.velocities", f"needs one velocity per follower ({n})")
    if s.simulation.duration < s.simulation.dt:
        raise ConfigError("simulation.duration", "must be at least one step dt")
    _check_record(s)
    c = s.comparison
    if c is not None:
        if len(c.unit_offsets) != n:
            raise ConfigError("comparison.unit_offsets", f"needs one (u_x, u_y) per follower ({n})")
        labels = {range_label(a, b) for a, b in c.ranges}
        for key, pts in c.special_sets.items():
            if key not in labels:
                raise ConfigError(f"comparison.special_sets.{key}", f"is not one of the ranges {sorted(labels)}")
            if len(pts) != n:
                raise ConfigError(f"comparison.special_sets.{key}", f"needs one (x, y) per follower ({n})")
        for p in c.monte_carlo.presets:
            if p not in c.presets:
                raise ConfigError("comparison.monte_carlo.presets", f"preset {p!r} is not in comparison.presets")


def _cross_check_002(s) -> None:
    n = s.topology.followers
    topology_of(s)
    if len(s.formation.offsets) != n:
        raise ConfigError("formation.offsets", f"needs one h_i* per follower ({n}), got {len(s.formation.offsets)}")
    tr = s.formation.transition
    if tr is not None and len(tr.to) != n:
        raise ConfigError("formation.transition.to", f"needs one h_i* per follower ({n})")
    if len(s.initial.positions) != n + 1:
        raise ConfigError("initial.positions", f"needs the leader and every follower ({n + 1}), "
                          f"got {len(s.initial.positions)}")
    if s.simulation.duration < s.simulation.dt:
        raise ConfigError("simulation.duration", "must be at least one step dt")
    _check_record(s)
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
    elif ld.duration < s.simulation.dt:
        raise ConfigError("leader.duration", f"{ld.duration:g} s is shorter than one step dt = {s.simulation.dt:g} s")
    tr = s.formation.transition
    if tr is not None:
        if tr.end - tr.start < s.simulation.dt:
            raise ConfigError("formation.transition.end", f"the transition lasts {tr.end - tr.start:.3g} s, less "
                              f"than one step dt = {s.simulation.dt:g} s")
        if tr.end > MAX_DURATION_S:
            raise ConfigError("formation.transition.end", f"{tr.end:g} s is after the longest simulation "
                              f"({MAX_DURATION_S:g} s)")
    if s.vehicle.motors and s.vehicle.motor_time_constant < s.simulation.dt:
        raise ConfigError("vehicle.motor_time_constant", f"{s.vehicle.motor_time_constant:g} s is shorter than the "
                          f"step dt = {s.simulation.dt:g} s (explicit RK4 on the motor lag needs dt < 2.78 tau)")


def parse_scenario(data: Any, *, source: str = "scenario", allow_large: bool = False,
                   runs_in_memory: int | None = None):
    """Validate a mapping (parsed YAML) into a scenario model (chosen by its ``paper`` field).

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
    from .models002 import Scenario002

    if data is None:
        raise ConfigError("scenario", f"{source} is empty (expected a YAML mapping of the scenario's fields)")
    if not isinstance(data, dict):
        raise ConfigError("scenario", f"{source} must contain a YAML mapping at the top level, "
                          f"not a {type(data).__name__}")
    paper = data.get("paper", "000")
    paper = paper if isinstance(paper, str) else str(paper) if isinstance(paper, int | float) else repr(paper)
    if paper not in ("000", "002"):
        raise ConfigError("paper", f"must be one of '000', '002', got {paper!r}")
    model = Scenario002 if paper == "002" else Scenario
    try:
        s = model.model_validate(data)
    except ValidationError as e:
        raise _from_validation_error(e) from None
    except RecursionError:
        raise ConfigError("scenario", f"{source} is nested too deeply") from None
    limits.check(s, allow_large=allow_large, runs_in_memory=runs_in_memory)
    if paper == "002":
        _cross_check_002(s)
    else:
        _cross_check(s)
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


def load_scenario(name_or_path: str | Path, *, allow_large: bool = False,
                  runs_in_memory: int | None = None) -> Scenario:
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


def scenario_to_yaml(s: Scenario) -> str:
    """The fully resolved scenario as YAML (every default written out)."""
    return yaml.safe_dump(s.model_dump(mode="json"), sort_keys=False, default_flow_style=None)


def with_overrides(s: Scenario, overrides: dict[str, Any], *, allow_large: bool = False,
                   runs_in_memory: int | None = None) -> Scenario:
    """A copy of ``s`` with dotted-path overrides applied and re-validated.

    ``with_overrides(s, {"tracking.preset": "paper-literal", "simulation.duration": 5})``;
    ``allow_large`` and ``runs_in_memory`` as in :func:`parse_scenario`.
    """
    data = s.model_dump(mode="json")
    for path, value in overrides.items():
        node = data
        parts = path.split(".")
        for p in parts[:-1]:
            if not isinstance(node, dict):
                raise ConfigError(path, "is not a field of a mapping")
            if node.get(p) is None:
                node[p] = {}
            node = node[p]
        if not isinstance(node, dict):
            raise ConfigError(path, "is not a field of a mapping")
        node[parts[-1]] = value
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
