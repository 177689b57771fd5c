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
        "controller"}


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
    monkeypatch.setattr(mod, "_runs_for", lambda total: fake_runs(total - 1))
    monkeypatch.setattr(mod, "_time_kernel", fake_time)
    monkeypatch.setattr(mod, "_time_002", fake_002)
    monkeypatch.setattr(mod, "_sampled", lambda rs: rs)
    monkeypatch.setattr(mod, "simulate_reference", lambda *a, **k: events.append(("numpy",)))
    monkeypatch.setattr(mod, "view", lambda rs: rs)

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
    assert len(rows) == 2 * 3 + 5                 # ring: 3 sizes x 2 controllers; paper 002: 5 sizes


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
    for x in rows:
        assert KEYS <= set(x) and x["scenario"] == "paper-000-ring" and x["agents"] == 101
        assert x["agent_steps_per_s"] > 0
