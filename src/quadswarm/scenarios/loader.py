"""Load, validate and print scenario files.

``load_scenario`` accepts a built-in name (``quadswarm list``) or a path to a YAML file and
returns a validated :class:`~quadswarm.scenarios.models.Scenario`.  Every failure is a
:class:`~quadswarm.errors.ConfigError` whose field is the dotted path of the bad entry.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from ..errors import ConfigError
from ..graph import Topology
from .models import Scenario

__all__ = ["builtin_names", "builtin_text", "load_scenario", "parse_scenario", "scenario_to_yaml",
           "with_overrides", "parse_override",
           "range_label", "topology_of"]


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
    if s.vehicle.motors and s.vehicle.motor_time_constant < s.simulation.dt:
        raise ConfigError("vehicle.motor_time_constant", f"{s.vehicle.motor_time_constant:g} s is shorter than the "
                          f"step dt = {s.simulation.dt:g} s (explicit RK4 on the motor lag needs dt < 2.78 tau)")


def parse_scenario(data: Any, *, source: str = "scenario"):
    """Validate a mapping (parsed YAML) into a scenario model (chosen by its ``paper`` field)."""
    from .models002 import Scenario002

    if not isinstance(data, dict):
        raise ConfigError("scenario", f"{source} must contain a YAML mapping at the top level")
    paper = str(data.get("paper", "000"))
    if paper not in ("000", "002"):
        raise ConfigError("paper", f"must be one of '000', '002', got {paper!r}")
    model = Scenario002 if paper == "002" else Scenario
    try:
        s = model.model_validate(data)
    except ValidationError as e:
        raise _from_validation_error(e) from None
    if paper == "002":
        _cross_check_002(s)
    else:
        _cross_check(s)
    return s


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a built-in scenario by name or a user YAML file by path.

    Raises
    ------
    ConfigError
        Unknown name, unreadable file, malformed YAML or any invalid field.
    """
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.exists():
        if not p.is_file():
            raise ConfigError("scenario", f"file not found: {p}")
        text = p.read_text()
        source = str(p)
    else:
        text = builtin_text(str(name_or_path))
        source = str(name_or_path)
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise ConfigError("scenario", f"{source} is not valid YAML{where}") from None
    return parse_scenario(data, source=source)


def scenario_to_yaml(s: Scenario) -> str:
    """The fully resolved scenario as YAML (every default written out)."""
    return yaml.safe_dump(s.model_dump(mode="json"), sort_keys=False, default_flow_style=None)


def with_overrides(s: Scenario, overrides: dict[str, Any]) -> Scenario:
    """A copy of ``s`` with dotted-path overrides applied and re-validated.

    ``with_overrides(s, {"tracking.preset": "paper-literal", "simulation.duration": 5})``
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
    return parse_scenario(data, source="overrides")


def parse_override(text: str) -> tuple[str, Any]:
    """Parse a CLI ``key=value`` override; the value is read as YAML (``5``, ``true``, ``[1, 2]``)."""
    if "=" not in text:
        raise ConfigError("--set", f"expected key=value, got {text!r}")
    key, raw = text.split("=", 1)
    try:
        value = yaml.safe_load(raw)
    except yaml.YAMLError:
        raise ConfigError(key, f"value {raw!r} is not valid YAML") from None
    return key.strip(), value
