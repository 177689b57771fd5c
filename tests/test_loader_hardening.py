"""Hostile scenario files: every one is a one-line ``error: field: message`` and exit 2.

Found by a fuzzer: non-finite numbers in integer fields, deep nesting, sizes that cannot fit in
memory, files that are not UTF-8 or not text, empty files, lists and scalars at the top level,
duplicate keys, huge integers and strings, YAML alias bombs.  Sizes are refused before anything
is allocated (quadswarm.limits).
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml

from quadswarm.cli import main
from quadswarm.scenarios.loader import builtin_text


def base(name: str = "paper-000-feasibility") -> dict:
    return yaml.safe_load(builtin_text(name))


def write_yaml(tmp_path: Path, data) -> Path:
    p = tmp_path / "s.yaml"
    p.write_text(yaml.dump(data, Dumper=getattr(yaml, "CSafeDumper", yaml.SafeDumper)))  # libyaml: long strings
    return p


def expect_exit_2(capsys, argv: list[str], field: str) -> str:
    code = main(argv)
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2, err
    assert len(lines) == 1, err
    assert lines[0].startswith(f"error: {field}"), err
    assert "Traceback" not in err and len(lines[0]) < 1000
    return lines[0]


def run_argv(p: Path, tmp_path: Path) -> list[str]:
    return ["run", str(p), "--out", str(tmp_path / "out"), "--quiet", "--no-figures"]


def mutated(name: str, path: tuple, value):
    d = base(name)
    node = d
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value
    return d


INTEGER_FIELD_CASES = [
    (("topology", "edges"), [[1, math.inf], [2, 3], [3, 4], [4, 1]], "topology.edges[0]"),
    (("topology", "edges"), [[1, 2], [math.nan, 3], [3, 4], [4, 1]], "topology.edges[1]"),
    (("topology", "edges"), [[1, 2], [2, 3], [3, 4], [4, -math.inf]], "topology.edges[3]"),
    (("topology", "leader_links"), [[math.inf, 1.0]], "topology.leader_links[0]"),
    (("topology", "leader_links"), [[1, math.nan]], "topology.leader_links[0]"),
]


@pytest.mark.parametrize("path,value,field", INTEGER_FIELD_CASES)
def test_non_finite_numbers_in_integer_fields(tmp_path, capsys, path, value, field):
    p = write_yaml(tmp_path, mutated("paper-000-feasibility", path, value))
    expect_exit_2(capsys, run_argv(p, tmp_path), field)
    assert not (tmp_path / "out" / "result.nc").exists()


def test_deeply_nested_yaml(tmp_path, capsys):
    p = tmp_path / "deep.yaml"
    p.write_text("name: deep\nvehicle: " + "[" * 100_000 + "]" * 100_000 + "\n")
    expect_exit_2(capsys, run_argv(p, tmp_path), "scenario")
    p.write_text("name: deep\nvehicle:\n" + "".join("  " * k + f"k{k}:\n" for k in range(1, 3000)))
    expect_exit_2(capsys, run_argv(p, tmp_path), "scenario")


@pytest.mark.parametrize("followers", [10**12, 10**7, 2**62])
def test_huge_follower_counts_are_refused_before_allocation(tmp_path, capsys, followers):
    d = mutated("paper-000-feasibility", ("topology", "followers"), followers)
    p = write_yaml(tmp_path, d)
    for cmd in (run_argv(p, tmp_path), ["bounds", str(p)]):
        expect_exit_2(capsys, cmd, "topology.followers")


def test_huge_paper002_follower_count(tmp_path, capsys):
    p = write_yaml(tmp_path, mutated("paper-002-open", ("topology", "followers"), 10**9))
    expect_exit_2(capsys, ["gains", str(p)], "topology.followers")


@pytest.mark.parametrize("path,value,field", [
    (("simulation", "dt"), 1e-300, "simulation.dt"),                         # 3.6e303 steps
    (("simulation", "dt"), 1e-10, "simulation.dt"),                          # 2e11 steps x 5 agents
    (("batch", 1, "draws", "count"), 10**6, "batch[1].draws.count"),         # 1.2e7 runs
    (("batch", 1, "axes", 2), {"name": "range", "field": "initial.range",
                               "values": [[0, k + 1] for k in range(20000)]}, "batch[1].axes[2].values"),
])
def test_work_and_run_counts_beyond_the_limits(tmp_path, capsys, path, value, field):
    name = "paper-000-comparison" if path[0] == "batch" else "paper-000-feasibility"
    d = mutated(name, path, value)
    expect_exit_2(capsys, run_argv(write_yaml(tmp_path, d), tmp_path), field)


def test_a_channel_named_like_a_batch_axis_is_refused_before_simulating(tmp_path, capsys):
    """robustness.yaml has a batch axis "wind" (its label is a coordinate of the result) and the rigid body records
    a channel "wind": with record: all the two would share a name.  One line naming the field, exit 2."""
    d = base("robustness")
    d["simulation"].update({"duration": 0.01, "record": "all"})
    line = expect_exit_2(capsys, run_argv(write_yaml(tmp_path, d), tmp_path), "simulation.record")
    assert "'wind'" in line and "batch axis" in line
    d["simulation"]["record"] = ["position", "wind"]
    expect_exit_2(capsys, run_argv(write_yaml(tmp_path, d), tmp_path), "simulation.record")


def test_records_beyond_memory_name_the_record_rate(tmp_path, capsys):
    d = base("paper-000-comparison")
    d["simulation"].update({"duration": 3600.0, "dt": 0.001, "record_rate_hz": 1000.0, "record": "all"})
    line = expect_exit_2(capsys, run_argv(write_yaml(tmp_path, d), tmp_path), "simulation.record_rate_hz")
    # ~7.6 TB: beyond the available memory of any test machine, so refused even with --allow-large
    assert "GB" in line and "available memory" in line


def test_not_utf8_binary_and_empty_files(tmp_path, capsys):
    p = tmp_path / "s.yaml"
    p.write_bytes(builtin_text("paper-000-feasibility").encode("utf-16"))
    assert "not UTF-8" in expect_exit_2(capsys, run_argv(p, tmp_path), "scenario")
    p.write_bytes("name: caf\u00e9\n".encode("latin-1"))
    expect_exit_2(capsys, run_argv(p, tmp_path), "scenario")
    p.write_bytes(bytes(range(256)) * 8)
    expect_exit_2(capsys, run_argv(p, tmp_path), "scenario")
    p.write_bytes(b"\x00\x01\x02name: x\n")
    expect_exit_2(capsys, run_argv(p, tmp_path), "scenario")
    p.write_bytes(b"")
    assert "empty" in expect_exit_2(capsys, run_argv(p, tmp_path), "scenario")
    p.write_text("# only a comment\n")
    expect_exit_2(capsys, run_argv(p, tmp_path), "scenario")


@pytest.mark.parametrize("text", ["- 1\n- 2\n", "42\n", "just a string\n", "null\n", "[]\n", "!!binary aGVsbG8=\n"])
def test_top_level_that_is_not_a_mapping(tmp_path, capsys, text):
    p = tmp_path / "s.yaml"
    p.write_text(text)
    expect_exit_2(capsys, run_argv(p, tmp_path), "scenario")


def test_duplicate_keys(tmp_path, capsys):
    text = builtin_text("paper-000-feasibility").replace("  mass: 2.0", "  mass: 2.0\n  mass: 3.0", 1)
    assert text.count("mass:") == 2
    p = tmp_path / "s.yaml"
    p.write_text(text)
    line = expect_exit_2(capsys, run_argv(p, tmp_path), "vehicle.mass")
    assert "duplicate" in line


def test_very_long_strings_and_huge_integers(tmp_path, capsys):
    d = base()
    d["coordination"]["protocol"] = "x" * 2_000_000
    expect_exit_2(capsys, run_argv(write_yaml(tmp_path, d), tmp_path), "coordination.protocol")
    d = base()
    d["vehicle"]["m" * 1_000_000] = 1.0
    expect_exit_2(capsys, run_argv(write_yaml(tmp_path, d), tmp_path), "vehicle.mmmm")
    p = tmp_path / "s.yaml"
    text = builtin_text("paper-000-feasibility")
    assert text.count("\n  p: 4\n") == 1
    p.write_text(text.replace("\n  p: 4\n", "\n  p: " + "4" * 6000 + "\n", 1))   # beyond Python's 4300 digits
    expect_exit_2(capsys, run_argv(p, tmp_path), "scenario")
    p.write_text(text.replace("\n  p: 4\n", "\n  p: " + "3" * 3000 + "\n", 1))   # an odd p of 3000 digits
    expect_exit_2(capsys, run_argv(p, tmp_path), "coordination.p")


def test_alias_bomb_and_recursive_alias(tmp_path, capsys):
    lines = ["a0: &a0 [1, 2, 3, 4, 5, 6, 7, 8, 9]"]
    for k in range(1, 9):
        prev = f"*a{k - 1}"
        lines.append(f"a{k}: &a{k} [{', '.join([prev] * 9)}]")
    p = tmp_path / "bomb.yaml"
    p.write_text("\n".join(lines) + "\nname: bomb\n")
    assert "values" in expect_exit_2(capsys, run_argv(p, tmp_path), "a")
    p.write_text("name: x\nloop: &l [*l]\n")
    assert "refers to itself" in expect_exit_2(capsys, run_argv(p, tmp_path), "loop")


def test_oversized_file(tmp_path, capsys):
    p = tmp_path / "big.yaml"
    p.write_text(builtin_text("paper-000-feasibility") + "#" * (17 * 2**20) + "\n")
    assert "MiB" in expect_exit_2(capsys, run_argv(p, tmp_path), "scenario")


def test_bad_override_values(tmp_path, capsys):
    expect_exit_2(capsys, ["run", "paper-000-feasibility", "--out", str(tmp_path / "o"), "--quiet",
                           "--set", "topology.edges=[[1, .inf], [2, 3]]"], "topology.edges[0]")
    expect_exit_2(capsys, ["run", "paper-000-feasibility", "--out", str(tmp_path / "o"), "--quiet",
                           "--set", "topology.followers=" + "[" * 1000], "topology.followers")


# ----------------------------------------------------------------------------- the limits themselves
def test_allow_large_lets_a_large_but_possible_run_set_through():
    from quadswarm import limits
    from quadswarm.errors import ConfigError
    from quadswarm.scenarios.loader import load_scenario

    need = limits.estimate(load_scenario("paper-000-comparison")).total_bytes
    with limits.override(memory_bytes=need / 2):
        with pytest.raises(ConfigError) as e:
            load_scenario("paper-000-comparison")
        # the paper's own sizes: any of the fields that set them may be named
        assert e.value.field.startswith("batch[") or e.value.field in ("simulation.record_rate_hz",
                                                                       "simulation.duration")
        load_scenario("paper-000-comparison", allow_large=True)
    with limits.override(agent_steps=1e3):
        with pytest.raises(ConfigError):
            load_scenario("paper-000-feasibility")


def test_allow_large_flag_on_the_cli(capsys):
    from quadswarm import limits

    with limits.override(agent_steps=10.0):                  # feasibility: 5 agents x 10 000 steps
        expect_exit_2(capsys, ["bounds", "paper-000-feasibility"], "simulation.duration")
        assert main(["bounds", "paper-000-feasibility", "--allow-large"]) == 0


@pytest.mark.parametrize("name,record", [("paper-000-feasibility", ["position", "thrust"]),
                                         ("paper-002-open", ["position", "rotation", "rotor_speed"])])
def test_the_estimate_matches_a_simulated_recording(name, record):
    """Records: samples x runs x agents x channels x dtype size, counted from a real result; the
    state: the composition's columns plus the signal bus."""
    from quadswarm import limits
    from quadswarm.scenarios import build_run_set
    from quadswarm.scenarios.loader import load_scenario, with_overrides
    from quadswarm.signals import N_BUS
    from quadswarm.sim.runner import simulate

    s = with_overrides(load_scenario(name), {"simulation.duration": 0.1, "simulation.record": record,
                                             "simulation.extend_to_plan_s": None})
    batch = build_run_set(s)
    ds = simulate(batch)
    e = limits.estimate(s)
    channels = sum(int(ds[v].size // (ds.sizes["time"] * ds.sizes["run"] * ds.sizes["agent"])) for v in record)
    assert e.runs == ds.sizes["run"] and e.samples == ds.sizes["time"] and e.channels == channels
    assert e.record_bytes == 2 * ds.sizes["time"] * ds.sizes["run"] * ds.sizes["agent"] * channels * 8
    assert e.graph_bytes == 3 * ds.sizes["agent"] ** 2 * 8
    assert e.state_bytes == 3 * ds.sizes["run"] * ds.sizes["agent"] * (batch.groups[0].composition.n_state + N_BUS) * 8
    assert e.agent_steps == ds.sizes["run"] * ds.sizes["agent"] * round(0.1 / s.simulation.dt)


def test_count_runs_is_the_batch_size_without_building_it():
    from quadswarm import limits
    from quadswarm.scenarios.loader import load_scenario
    from quadswarm.sweep import n_runs_of

    for name, expected in (("paper-000-comparison", 3 * 3 * 4 + 3 * 4 * 100), ("methods-on-rigid-body", 4),
                           ("paper-000-feasibility", 1)):
        s = load_scenario(name)
        assert limits.count_runs(s)[0] == n_runs_of(s) == expected


def test_graph_refuses_a_dense_matrix_that_cannot_fit_before_allocating():
    from quadswarm.errors import ConfigError
    from quadswarm.graph import Topology

    with pytest.raises(ConfigError) as e:
        Topology.from_edges(10**8, [[1, 2]], [[1]])
    assert e.value.field == "topology.followers"


@pytest.mark.parametrize("path,value,field", [
    (("leader", "corridor", "progress"), 0.001, "leader.corridor.progress"),       # 30 m / 1 mm: 3e4 pieces
    (("leader", "planner", "piece_length"), 0.01, "leader.planner.piece_length"),  # 3e3 pieces
])
def test_a_minco_plan_of_too_many_pieces_is_refused_before_planning(tmp_path, capsys, path, value, field):
    """A 1 mm corridor step asked the planner for ~3e4 pieces: it ran for minutes (the independent fuzzer's
    hang).  The limit counts pieces from the start-goal distance, before the corridor is searched."""
    from quadswarm import limits
    from quadswarm.scenarios.loader import load_scenario

    d = mutated("paper-002-forest", path, value)
    line = expect_exit_2(capsys, ["gains", str(write_yaml(tmp_path, d))], field)
    assert f"limit of {limits.MAX_PLAN_PIECES}" in line and "raise it" in line
    load_scenario(write_yaml(tmp_path, d), allow_large=True)          # possible: only slow
    load_scenario("paper-002-forest")                                   # the paper's plan: 22 pieces


def test_a_leader_segment_start_whose_plan_overflows_is_refused(tmp_path, capsys):
    """start = 1.7e308 s passed 'finite and >= 0' and the plan's break states overflowed (RuntimeWarning printed
    to the user; found by the independent fuzzer): refused at load, naming the segment."""
    d = base()
    d["leader"]["segments"] = [{"start": 0.0, "acceleration": [0.1, 0, 0]},
                               {"start": 1.7e308, "acceleration": [-0.1, 0.1, 0]}]
    line = expect_exit_2(capsys, run_argv(write_yaml(tmp_path, d), tmp_path), "leader.segments[1].start")
    assert "1000000000" in line


@pytest.mark.parametrize("key", ["width_range", "inflation_range", "x_range", "y_range"])
def test_an_inverted_obstacle_range_is_refused_under_its_own_name(tmp_path, capsys, key):
    """[0.7, 0.5] was refused as 'obstacles.count: high - low < 0' (numpy's message under another field)."""
    d = base("paper-002-forest")
    lo, hi = d["obstacles"].get(key, [0.5, 0.7])
    d["obstacles"][key] = [hi, lo]
    expect_exit_2(capsys, ["bounds", str(write_yaml(tmp_path, d))], f"obstacles.{key}")


@pytest.mark.parametrize("name", ["paper-000-feasibility", "paper-002-open"])
def test_a_denormal_step_is_refused_not_an_overflow(tmp_path, capsys, name):
    """dt = 5e-324 made record_rate * dt underflow to 0 and round(1 / 0.0 -> inf) raised OverflowError inside the
    size estimate (found by the independent fuzzer); now the step count (inf) is refused."""
    d = base(name)
    d["simulation"]["dt"] = 5e-324
    line = expect_exit_2(capsys, run_argv(write_yaml(tmp_path, d), tmp_path), "simulation.dt")
    assert "2^53" in line


def test_a_follower_count_beyond_the_float_range_is_refused(tmp_path, capsys):
    """A 400-digit integer passed 'int >= 1' and float() of it raised OverflowError in the size estimate."""
    argv = ["run", "distributed-law-piecewise-leader", "--out", str(tmp_path / "o"), "--quiet", "--no-figures",
            "--set", "topology.followers=" + "9" * 400]
    expect_exit_2(capsys, argv, "topology.followers")
