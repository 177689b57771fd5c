"""Property-based fuzzing of the loader and of short simulations (hypothesis).

Every built-in scenario is parsed to a dict and mutated at random by a generic walker (it knows
nothing of the schema, so it keeps working when the schema changes): a leaf replaced by inf, NaN,
-1, 0, 1e300, huge integers, wrong types, empty or long lists, long strings, None or nested
dicts; a number scaled by up to 1e+-300; a key deleted; an unknown key added; a value wrapped in
lists.  The YAML is written plainly or as UTF-16, Latin-1, with garbage bytes, truncated, or
with a deeply nested entry.

Properties:

* loading (and the CLI) either succeeds or raises :class:`~quadswarm.errors.ConfigError` --
  one line, exit 2 -- and nothing else;
* a loaded scenario, shortened to a few steps (duration; no Monte-Carlo draws; the MINCO
  scenario is not simulated: planning costs ~1 s), simulates without another exception and
  without numpy RuntimeWarnings, and every run marked ok holds only finite records within
  1e6 m; its metrics compute without an exception or warning.

Examples are derandomized (the same every run, the ``ci`` profile of ``conftest.py``);
``QUADSWARM_FUZZ_SCALE=10`` runs ten times as many.  2 050 examples in total.
"""

from __future__ import annotations

import copy
import math
import os
import warnings
from collections import Counter
from functools import cache
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from quadswarm import limits
from quadswarm.cli import main
from quadswarm.errors import ConfigError
from quadswarm.scenarios import build_run_set
from quadswarm.scenarios.batching import with_draws
from quadswarm.scenarios.loader import builtin_names, builtin_text, load_scenario, with_overrides
from quadswarm.sim.runner import POSITION_BOUND_M, simulate

SCALE = max(1, int(os.environ.get("QUADSWARM_FUZZ_SCALE", "1")))
FUZZ = settings(deadline=None, derandomize=True, database=None, print_blob=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                       HealthCheck.function_scoped_fixture])
_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


@cache
def base(name: str) -> dict:
    return yaml.safe_load(builtin_text(name))


# ----------------------------------------------------------------------------- the generic walker
def paths(node, prefix: tuple = ()) -> list[tuple]:
    """Every position in a parsed YAML tree (dict keys and list indices), depth first, root excluded."""
    out = [prefix] if prefix else []
    if isinstance(node, dict):
        for k, v in node.items():
            out += paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += paths(v, prefix + (i,))
    return out


def containers(node, prefix: tuple = ()) -> list[tuple]:
    """Positions of the dicts in the tree (the root included): where keys can be added."""
    out = [prefix] if isinstance(node, dict) else []
    if isinstance(node, dict):
        for k, v in node.items():
            out += containers(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += containers(v, prefix + (i,))
    return out


def at(tree, path: tuple):
    for k in path:
        tree = tree[k]
    return tree


SPECIAL = st.sampled_from([math.inf, -math.inf, math.nan, -1, 0, 1, -1.0, 0.0, 1e300, -1e300, 1e-300, 2**31,
                           2**63, -(2**63), 10**30, 10**400, True, False, None, "", "x", "inf", "nan", "1e999",
                           [], {}, [0], [[1, 2]], [[1, 2, 3]], [None], {"a": 1}, {"x": {"y": [1]}},
                           "x" * 100_000, list(range(1000))])
VALUES = st.one_of(SPECIAL, SPECIAL, st.integers(), st.floats(), st.text(max_size=12),
                   st.lists(st.floats(), max_size=4), st.lists(st.lists(st.integers(-3, 10), max_size=3), max_size=4),
                   st.dictionaries(st.text(max_size=4), st.integers(), max_size=2))
SCALES = st.sampled_from([1e-300, 1e-30, 1e-6, 1e-2, 0.5, -1.0, 2.0, 1e2, 1e6, 1e30, 1e300])


HOSTILE = ["replace", "replace", "scale", "scale", "delete", "add", "grow", "empty", "wrap"]


@st.composite
def mutated(draw, name: str) -> tuple[dict, list]:
    """A mutated copy of the built-in scenario ``name`` and the list of what was done.

    Half the examples are *plausible* (numbers scaled, the types kept: they mostly load and are
    simulated), half *hostile* (any operation: they are mostly refused at load).
    """
    d = copy.deepcopy(base(name))
    done = []
    plausible = draw(st.booleans())
    for _ in range(draw(st.integers(1, 2 if plausible else 3))):
        op = "scale" if plausible else draw(st.sampled_from(HOSTILE))
        if op == "add":
            where = draw(st.sampled_from(containers(d)))
            key = draw(st.sampled_from(["zz_unknown", "extra", "x" * 300]))
            at(d, where)[key] = copy.deepcopy(draw(VALUES))
            done.append((op, where))
            continue
        ps = paths(d)
        if plausible:
            ps = [q for q in ps if isinstance(at(d, q), int | float) and not isinstance(at(d, q), bool)]
        if not ps:
            break
        p = draw(st.sampled_from(ps))
        parent, key = at(d, p[:-1]), p[-1]
        v = parent[key]
        if op == "scale" and isinstance(v, int | float) and not isinstance(v, bool):
            parent[key] = v * draw(SCALES)
        elif op == "delete" and isinstance(parent, dict):
            del parent[key]
        elif op == "grow" and isinstance(v, list):
            parent[key] = v * draw(st.sampled_from([2, 30, 1000]))
        elif op == "empty":
            parent[key] = [] if not isinstance(v, dict) else {}
        elif op == "wrap":
            for _ in range(draw(st.integers(1, 4))):
                v = [v]
            parent[key] = v
        else:
            parent[key] = copy.deepcopy(draw(VALUES))
        done.append((op, p))
    return d, done


@st.composite
def file_bytes(draw, data: dict) -> bytes:
    """The YAML of ``data``, written plainly most of the time, sometimes broken on purpose."""
    text = yaml.dump(data, Dumper=_DUMPER, sort_keys=False)
    how = draw(st.sampled_from(["plain"] * 10 + ["utf16", "latin1", "garbage", "truncate", "deep"]))
    if how == "utf16":
        return text.encode("utf-16")
    if how == "latin1":
        return ("# caf\u00e9\n" + text).encode("latin-1")
    if how == "garbage":
        k = draw(st.integers(0, len(text)))
        return text[:k].encode() + draw(st.binary(min_size=1, max_size=12)) + text[k:].encode()
    if how == "truncate":
        return text[:draw(st.integers(0, len(text)))].encode()
    if how == "deep":
        n = draw(st.sampled_from([70, 1000, 20000]))
        return (text + "deep: " + "[" * n + "]" * n + "\n").encode()
    return text.encode()


# ----------------------------------------------------------------------------- the properties
OUTCOMES: Counter = Counter()


def _outcome(what: str) -> None:
    OUTCOMES[what] += 1
    event(what)


def _check_loaded(s) -> None:
    """Shorten the scenario to a few steps, simulate, check the ok runs and the metrics."""
    if getattr(s.leader, "kind", "") == "minco":
        _outcome("loaded (MINCO: not simulated)")
        return                                   # planning costs ~1 s: loader-level mutations only
    dt = s.simulation.dt
    over = {"simulation.duration": 3 * dt, "simulation.record_rate_hz": 1.0 / dt,
            "simulation.extend_to_plan_s": None}
    try:
        short = with_draws(with_overrides(s, over), 0)          # the deterministic runs only
        with warnings.catch_warnings():
            warnings.simplefilter("error", RuntimeWarning)
            batch = build_run_set(short)
            ds = simulate(batch)
            _metrics(short, ds)
    except ConfigError as e:
        assert "\n" not in str(e)
        _outcome("loaded, refused when shortened or simulated")
        return
    _outcome(f"simulated: {'all ok' if (ds.status.values == 0).all() else 'some runs diverged'}")
    for g in batch.groups:
        # a batch of several compositions: a run has the channels of its own composition (NaN in the others)
        own = [c[0] for c in g.composition.channels() if c[0] in ds.data_vars]
        for r in np.asarray(g.run_index, int):
            if int(ds.status.values[r]) != 0:
                continue
            for v in own:
                assert np.isfinite(ds[v].values[:, r]).all(), f"run {r} is ok but {v} is not finite"
            if "position" in ds:
                assert np.linalg.norm(ds.position.values[:, r], axis=-1).max() <= POSITION_BOUND_M


def _metrics(s, ds) -> None:
    from quadswarm.analysis.metrics import run_metrics
    from quadswarm.pipeline import metric_options
    run_metrics(ds, **metric_options(s))


@pytest.fixture(scope="module")
def fuzz_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


@pytest.fixture(autouse=True)
def _small_limits():
    # the shortened simulations are small; the limit on runs keeps building a mutated run set fast
    with limits.override(runs=20000):
        yield


# the comparison simulates 36 runs per example: fewer examples there; the MINCO ones only load;
# vehicle-profiles: its vehicle is a profile name, so more of its numbers are graph indices that non-integer
# scalings break: 14-21 % of its examples simulate (seen with 150 and 300), against the 15 % floor: a 10 % floor
# robustness: 180 runs per example on the methods-on-rigid-body compositions (fuzzed there): 20; those two
# simulate several compositions per example: 80 for methods-on-rigid-body (the suite's time)
EXAMPLES = {"paper-000-feasibility": 400, "paper-000-comparison": 150, "paper-002-open": 400,
            "paper-002-forest": 400, "vehicle-profiles": 300, "robustness": 20, "methods-on-rigid-body": 80}
SIMULATED_FLOOR = {"vehicle-profiles": 0.10}


@pytest.mark.parametrize("name", builtin_names())
def test_mutated_scenarios_load_or_refuse_cleanly_and_ok_runs_are_finite(name, fuzz_dir):
    @settings(FUZZ, max_examples=EXAMPLES.get(name, 150) * SCALE)
    @given(st.data())
    def check(data):
        d, _ = data.draw(mutated(name), label="mutation")
        raw = data.draw(file_bytes(d), label="file")
        p = fuzz_dir / f"{name}.yaml"
        p.write_bytes(raw)
        try:
            s = load_scenario(p)
        except ConfigError as e:
            assert "\n" not in str(e) and e.field
            _outcome("refused at load")
            return
        _check_loaded(s)

    OUTCOMES.clear()
    check()
    # the test exercises both sides: refusals, and (but for MINCO) simulations of accepted mutations
    n = sum(OUTCOMES.values())
    assert OUTCOMES["refused at load"] >= 0.2 * n, OUTCOMES
    simulated = sum(v for k, v in OUTCOMES.items() if k.startswith("simulated"))
    minco = getattr(load_scenario(name).leader, "kind", "") == "minco"
    # half the examples are plausible and about a third of those survive the extreme scalings: >= 15 %
    assert simulated >= SIMULATED_FLOOR.get(name, 0.15) * n or minco, OUTCOMES
    print(f"{name}: {dict(OUTCOMES)}")


def test_the_cli_exits_0_or_2_with_one_line(fuzz_dir, capsys):
    names = builtin_names()

    @settings(FUZZ, max_examples=250 * SCALE)
    @given(st.data())
    def check(data):
        name = data.draw(st.sampled_from(names), label="scenario")
        d, _ = data.draw(mutated(name), label="mutation")
        p = fuzz_dir / "cli.yaml"
        p.write_bytes(data.draw(file_bytes(d), label="file"))
        command = "gains" if name == "paper-002-open" else "bounds"   # never plans, writes nothing
        code = main([command, str(p)])
        err = capsys.readouterr().err
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert code in (0, 2), err
        if code == 2:
            assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in err, err

    check()


def test_the_walker_reaches_every_leaf_of_every_builtin():
    """The walker is generic: its leaves are exactly the YAML file's scalar values (counted by composing)."""
    for name in builtin_names():
        d = base(name)
        leaves = [p for p in paths(d) if not isinstance(at(d, p), dict | list)]
        values, stack = 0, [yaml.compose(builtin_text(name))]
        while stack:
            node = stack.pop()
            if isinstance(node, yaml.MappingNode):
                stack += [v for _, v in node.value]
            elif isinstance(node, yaml.SequenceNode):
                stack += node.value
            else:
                values += 1
        assert len(leaves) == values > 20
        assert () in containers(d)
