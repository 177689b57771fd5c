"""Command line: listing, showing, bad input (exit 2, one line, the field named), run, plot."""

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from quadswarm.cli import main
from quadswarm.scenarios.loader import builtin_text


def base():
    return yaml.safe_load(builtin_text("paper-000-feasibility"))


def write(tmp_path: Path, data) -> Path:
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


def test_list_and_show(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    assert "paper-000-feasibility" in out and "paper-000-comparison" in out
    assert "paper reproduction:" in out and "methods-on-rigid-body" in out
    assert out.index("paper reproduction:") < out.index("paper-000-feasibility")
    assert "tuning spaces (quadswarm tune SCENARIO --space NAME):" in out
    tuning = out[out.index("tuning spaces"):]
    assert "paper-000-headline" in tuning and "of paper-000-comparison" in tuning and "paper-002-gains" in tuning
    assert main(["show", "paper-000-feasibility"]) == 0
    shown = yaml.safe_load(capsys.readouterr().out)
    assert shown["coordination"]["p"] == 4


def _mutate(path, value):
    def f(d):
        node = d
        for k in path[:-1]:
            node = node[k]
        if value is KeyError:
            del node[path[-1]]
        else:
            node[path[-1]] = value
        return d
    return f


BAD = [
    (_mutate(["coordination", "protocol"], "super-time"), "coordination.protocol"),
    (_mutate(["coordination", "p"], 3), "coordination.p"),
    (_mutate(["coordination", "p"], 6), "coordination"),   # p >= q
    (_mutate(["coordination", "q"], 6), "coordination.q"),
    (_mutate(["coordination", "alpha1"], float("nan")), "coordination.alpha1"),
    (_mutate(["attitude_law"], {"law": "se3"}), "attitude_law.law"),           # se3 needs the rigid body
    (_mutate(["actuation", "model"], "rotors"), "actuation.model"),          # rotors need a body wrench
    (_mutate(["vehicle", "mass"], -1.0), "vehicle.mass"),
    (_mutate(["topology", "edges"], [[1, 2], [2, 3]]), "topology.edges"),              # 4 unreachable
    (_mutate(["topology", "followers"], KeyError), "topology.followers"),              # missing field
    (_mutate(["initial"], KeyError), "initial"),
    (_mutate(["vehicle", "masss"], 2.0), "vehicle.masss"),                             # typo
    (_mutate(["formation", "offsets"], [[0, 0, 0]]), "formation.offsets"),
    (_mutate(["simulation", "dt"], 0.0), "simulation.dt"),
    (_mutate(["topology", "directed"], True), "topology.directed"),  # ring edges read as one-way
]


@pytest.mark.parametrize("mutate,field", BAD)
def test_bad_scenarios_exit_2_naming_the_field(tmp_path, capsys, mutate, field):
    p = write(tmp_path, mutate(base()))
    out_dir = tmp_path / "out"
    code = main(["run", str(p), "--out", str(out_dir), "--quiet", "--no-figures",
                 "--set", "simulation.duration=0.1"])
    err = capsys.readouterr().err
    assert code == 2
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"error: {field}"), err
    assert "Traceback" not in err
    assert not (out_dir / "result.nc").exists()


def test_directed_asymmetric_graph_refused(tmp_path, capsys):
    d = base()
    d["topology"]["directed"] = True
    d["topology"]["edges"] = [[2, 1], [3, 2], [4, 3]]  # directed chain 0 -> 1 -> 2 -> 3 -> 4
    code = main(["bounds", str(write(tmp_path, d))])
    assert code == 2 and "topology.directed" in capsys.readouterr().err
    d["topology"]["require_undirected"] = False
    assert main(["run", str(write(tmp_path, d)), "--out", str(tmp_path / "o"), "--quiet", "--no-figures",
                 "--set", "simulation.duration=0.2"]) == 0


def test_bad_yaml_and_unknown_builtin(tmp_path, capsys):
    p = tmp_path / "x.yaml"
    p.write_text("name: [unclosed\n")
    assert main(["run", str(p), "--out", str(tmp_path)]) == 2
    assert "not valid YAML" in capsys.readouterr().err
    assert main(["show", "nope"]) == 2
    assert "no built-in scenario" in capsys.readouterr().err


def test_bounds_prints_both_forms(capsys):
    assert main(["bounds", "paper-000-feasibility"]) == 0
    out = capsys.readouterr().out
    assert "(15)" in out and "(15')" in out and "61.44" in out


def test_run_writes_result_and_metrics_then_plot_rereads_it(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "paper-000-feasibility", "--out", str(out), "--quiet", "--set", "simulation.duration=1.0"]) == 0
    assert (out / "result.nc").stat().st_size > 0 and (out / "metrics.json").is_file()
    assert not list(out.glob(".*.tmp"))
    assert main(["plot", str(out / "result.nc"), "--out", str(tmp_path / "figs")]) == 0
    assert list((tmp_path / "figs").glob("*.png"))


def test_console_script_exit_code_without_traceback(tmp_path):
    d = base()
    d["coordination"]["p"] = 5
    p = write(tmp_path, d)
    r = subprocess.run([sys.executable, "-m", "quadswarm.cli", "run", str(p), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "coordination.p" in r.stderr


@pytest.mark.parametrize("override,field", [
    ("simulation.record_rate_hz=0.5", "simulation.record_rate_hz"),      # period 2 s > duration 1 s
    ("simulation.control_rate_hz=0.5", "simulation.control_rate_hz"),
    ("topology.leader_links=[[]]", "topology.leader_links[0]"),
    ("metrics.epsilons=[]", "metrics.epsilons"),
    ("simulation.record=[positions]", "simulation.record[0]"),
])
def test_more_bad_input_exits_2(tmp_path, capsys, override, field):
    code = main(["run", "paper-000-feasibility", "--out", str(tmp_path / "o"), "--quiet", "--no-figures",
                 "--set", "simulation.duration=1.0", "--set", override])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith(f"error: {field}"), err
    assert not (tmp_path / "o" / "result.nc").exists()


def test_comparison_with_another_primary_epsilon(tmp_path):
    out = tmp_path / "c"
    assert main(["run", "paper-000-comparison", "--out", str(out), "--quiet", "--no-figures",
                 "--only", "preset=repro", "--only", "protocol=fixed-time", "--draws", "0",
                 "--set", "simulation.duration=2.0",
                 "--set", "metrics.epsilons=[0.1]"]) == 0
    import json
    m = json.loads((out / "metrics.json").read_text())
    assert len(m["table2"]) == 4 and (out / "result.nc").is_file()
