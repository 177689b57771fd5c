"""Load, validate and print scenario files.

``load_scenario`` accepts a built-in name (``quadswarm list``) or a path to a YAML file and
returns a validated scenario (:func:`quadswarm.scenarios.schema.scenario_model`).  Validation
covers the fields, their cross-constraints (one offset per follower, ...), the composition (a
law that needs a signal or a vehicle capability nothing provides is refused, naming the fields)
and every run of the batch.  Every failure is a :class:`~quadswarm.errors.ConfigError` whose
field is the dotted path of the bad entry.  Files written for quadswarm 0.1 (``paper: "000"`` /
``"002"``) are translated by :mod:`quadswarm.scenarios.legacy`.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from ..components import DISCRIMINATORS, SECTIONS, STAGES, components
from ..errors import ConfigError
from ..signals import SIGNALS
from .build import composition_of, expand_batch, range_label, topology_of
from .schema import scenario_model

__all__ = ["builtin_names", "builtin_text", "load_scenario", "parse_scenario", "scenario_to_yaml",
           "with_overrides", "parse_override", "range_label", "topology_of", "check_composition"]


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
    * every signal a stage reads must be written by the plan or an earlier stage;
    * the sampled controller exists for the paper-000 composition only (docs/architecture.md).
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
    have = set(PLAN_SIGNALS)
    for st in STAGES[1:]:
        c = comp.components[st]
        missing = [r for r in c.reads if r not in have]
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
        from ..sim.paper000_kernels import eligible
        why = eligible(comp, s)
        if why:
            raise ConfigError("simulation.controller", f"'sampled' is available for the paper-000 composition "
                              f"(consensus + pid + euler-pid + ideal + euler-drag, prescribed leader, constant "
                              f"formation) only: {why}")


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
    check_composition(s)


def parse_scenario(data: Any, *, source: str = "scenario"):
    """Validate a mapping (parsed YAML) into a scenario: fields, cross-constraints, composition, batch."""
    if not isinstance(data, dict):
        raise ConfigError("scenario", f"{source} must contain a YAML mapping at the top level")
    if "paper" in data:
        from .legacy import translate
        data = translate(data)
    try:
        s = scenario_model().model_validate(data)
    except ValidationError as e:
        raise _from_validation_error(e) from None
    _cross_check(s)
    if s.batch:
        expand_batch(s, lambda d, src: parse_scenario(d, source=src))   # every run of the batch is valid
    return s


def load_scenario(name_or_path: str | Path):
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


def scenario_to_yaml(s) -> str:
    """The fully resolved scenario as YAML (every default written out)."""
    return yaml.safe_dump(s.model_dump(mode="json"), sort_keys=False, default_flow_style=None)


def with_overrides(s, overrides: dict[str, Any]):
    """A copy of ``s`` with dotted-path overrides applied and re-validated.

    ``with_overrides(s, {"position_law.preset": "paper-literal", "simulation.duration": 5})``;
    a mapping value replaces the section it names (``{"coordination": {"protocol": "linear"}}``).
    """
    from .build import apply_overlay
    data = apply_overlay(s.model_dump(mode="json"), overrides, where="--set")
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
