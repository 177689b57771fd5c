"""benchmarks/throughput.py: each line is flushed as its case finishes (a piped run shows
progress), and ``--quick`` runs only the small cases, with the full run's keys.

The flushing and the choice of cases are checked in-process with the timing functions replaced
by fakes (deterministic, instant); one real quick case runs in a subprocess as a smoke test.
Timing numbers are never asserted (they depend on the machine).
"""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "throughput.py"
KEYS = {"scenario", "agents", "runs", "steps", "agent_steps_per_s", "seconds", "first_call_s", "threads",
        "controller", "composition", "backend", "compile_s"}


@pytest.fixture
def bench(monkeypatch):
    spec = importlib.util.spec_from_file_location("throughput_under_test", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    events: list = []

    def fake_runs(n):
        events.append(("case", n))
        return None, SimpleNamespace(n_agents=n + 1, n_runs=1)

    def fake_time(rs, steps, *a, **k):
        events.append(("time", rs.n_agents, steps))
        return 0.01, 0.02

    def fake_002(n, steps, with_ref, *a, **k):
        events.append(("time", n, steps))
        return {"scenario": "paper-002-formation", "agents": n, "runs": 1, "steps": steps, "agent_steps_per_s": 1.0,
                "seconds": 0.01, "first_call_s": 0.02}

    monkeypatch.setattr(mod, "_ring_runs", fake_runs)
    monkeypatch.setattr(mod, "_runs_for", lambda total, over=None: fake_runs(total - 1))
    monkeypatch.setattr(mod, "_rigid_runs", lambda n, over: (SimpleNamespace(simulation=SimpleNamespace(dt=0.001)),
                                                             fake_runs(n - 1)[1]))
    monkeypatch.setattr(mod, "_time_kernel", fake_time)
    monkeypatch.setattr(mod, "_time_002", fake_002)
    monkeypatch.setattr(mod, "_sampled", lambda rs: rs)
    monkeypatch.setattr(mod, "_with_network", lambda rs: rs)
    monkeypatch.setattr(mod, "simulate_reference", lambda *a, **k: events.append(("numpy",)))
    monkeypatch.setattr(mod, "view", lambda rs: rs)
    monkeypatch.setattr(mod, "_tags", lambda rs: {"composition": "fake", "backend": "fake"})

    class Out:
        def write(self, text):
            if text.strip():
                events.append(("write", text.strip()))

        def flush(self):
            events.append(("flush",))

    # pytest re-installs its capture at the start of the test's call phase: the test body installs this
    return mod, events, Out


def test_each_line_is_flushed_before_the_next_case_is_timed(bench, monkeypatch):
    mod, events, out = bench
    monkeypatch.setattr(sys, "stdout", out())
    monkeypatch.setattr(sys, "argv", ["throughput.py", "--json", "--cases", "paper-000-ring", "paper-002-formation"])
    mod.main()
    kinds = [e[0] for e in events]
    writes = [k for k, e in enumerate(kinds) if e == "write"]
    times = [k for k, e in enumerate(kinds) if e == "time"]
    assert writes and writes[0] < times[-1], "the lines were printed only after every case"
    for k in writes:                              # every line is flushed before anything else happens
        assert kinds[k + 1] == "flush", events[k:k + 3]
    rows = [json.loads(e[1]) for e in events if e[0] == "write"]
    assert len(rows) == 2 * 3 + 2 * 5             # ring, 3 sizes, and paper 002, 5 sizes: x 2 controllers each


def test_quick_runs_the_small_cases_only_with_fewer_steps(bench, monkeypatch):
    mod, events, out = bench
    monkeypatch.setattr(sys, "stdout", out())
    monkeypatch.setattr(sys, "argv", ["throughput.py", "--json"])
    mod.main()
    full = [e for e in events if e[0] == "time"]
    events.clear()
    monkeypatch.setattr(sys, "argv", ["throughput.py", "--json", "--quick"])
    mod.main()
    quick = [e for e in events if e[0] == "time"]
    assert 0 < len(quick) < len(full)
    assert max(e[1] for e in quick) <= 1001 < max(e[1] for e in full)     # no 10 000-agent case
    assert sum(e[2] * e[1] for e in quick) < sum(e[2] * e[1] for e in full) / 10


def test_a_quick_case_runs_and_has_the_full_keys():
    r = subprocess.run([sys.executable, str(SCRIPT), "--quick", "--json", "--cases", "paper-000-ring"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    rows = [json.loads(ln) for ln in r.stdout.splitlines() if ln.strip()]
    assert [x["controller"] for x in rows] == ["continuous", "sampled"]
    assert [x["backend"] for x in rows] == ["generated", "generated"]
    for x in rows:
        assert KEYS <= set(x) and x["scenario"] == "paper-000-ring" and x["agents"] == 101
        assert x["agent_steps_per_s"] > 0 and x["compile_s"] >= 0 and x["cache"] == "warm"
        assert x["composition"] == ("coordinate=fixed-time position=pid attitude=euler-pid actuate=ideal "
                                    "vehicle=euler-drag")


PEERS = Path(__file__).resolve().parents[1] / "benchmarks" / "peers.py"


def test_peers_runs_quadswarm_and_names_every_peer_it_skips():
    """Without the ``peers`` extra (as in CI) each peer is reported as skipped, never silently left out;
    quadswarm's row (the controller once per step, as the peers run theirs) has the keys and flew the task (error at
    the end well below the 0.37 m start).  (``--no-continuous``: the continuous row's kernel is one more cold
    compile; the rows' bookkeeping is the next test's.)"""
    r = subprocess.run([sys.executable, str(PEERS), "--agents", "3", "--steps", "1500", "--repeat", "1", "--json",
                        "--no-continuous"], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    rows = [json.loads(ln) for ln in r.stdout.splitlines() if ln.strip()]
    ours = [x for x in rows if x["peer"] == "quadswarm"]
    assert len(ours) == 1 and ours[0]["agents"] == 3 and ours[0]["steps"] == 1500
    assert {"peer", "agents", "steps", "vehicle_steps_per_s", "ratio"} <= set(ours[0]) and ours[0]["status_ok"]
    assert ours[0]["final_error_m"] < 0.05          # 3 s of SE(3) tracking from 0.37 m
    assert ours[0]["controller"] == "sampled" and ours[0]["ratio"] == 1.0
    assert not [x for x in rows if x["peer"] == "quadswarm-continuous"]
    for peer in ("crazyflow", "rotorpy"):
        mine = [x for x in rows if x["peer"] == peer]
        assert len(mine) >= 1
        if importlib.util.find_spec(peer) is None:
            assert mine == [{"peer": peer, "skipped": mine[0]["skipped"]}] and "pip install '.[peers]'" in mine[0][
                "skipped"]
        else:
            assert mine[0]["ratio"] > 0


def test_peers_rows_compare_the_same_work(monkeypatch, capsys):
    """Each size prints quadswarm's sampled row (ratio 1), then its continuous row (ratio = sampled / continuous),
    then each installed peer with ratio = quadswarm's sampled rate / the peer's; the rates here are fakes."""
    spec = importlib.util.spec_from_file_location("peers_bench", PEERS)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    rates = {"sampled": 8.0, "continuous": 2.0}

    def fake_ours(n, steps, repeat, controller="sampled"):
        peer = "quadswarm" if controller == "sampled" else "quadswarm-continuous"
        return {"peer": peer, "agents": n, "steps": steps, "vehicle_steps_per_s": rates[controller], "ratio": 1.0,
                "controller": controller}

    monkeypatch.setattr(mod, "quadswarm_case", fake_ours)
    monkeypatch.setattr(mod, "PEERS", {"crazyflow": lambda n, steps, repeat, worlds=False: {
        "peer": "crazyflow-worlds" if worlds else "crazyflow", "agents": n, "steps": steps,
        "vehicle_steps_per_s": 0.5}})
    monkeypatch.setattr(mod, "_installed", lambda peer: "")
    monkeypatch.setattr(sys, "argv", ["peers.py", "--agents", "2", "--peers", "crazyflow", "--json"])
    mod.main()
    rows = [json.loads(ln) for ln in capsys.readouterr().out.splitlines() if ln.strip()]
    assert [r["peer"] for r in rows] == ["quadswarm", "quadswarm-continuous", "crazyflow", "crazyflow-worlds"]
    assert [r["ratio"] for r in rows] == [1.0, 8.0 / 2.0, 8.0 / 0.5, 8.0 / 0.5]
