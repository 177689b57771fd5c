"""``simulate(progress=True)`` says "compiling (first run only)..." while numba compiles.

A cold path is forced cheaply: the composed kernel's generator (``sim.composed.compiled_model``)
returns a fresh, uncached integrator (a do-nothing function with the integrator's arguments),
which numba compiles on its first call;
on the second call it is compiled already and nothing is said.  Without progress nothing is
printed either way.
"""

from __future__ import annotations

import numba
import pytest

from quadswarm.scenarios import build_run_set
from quadswarm.scenarios.loader import load_scenario, with_overrides
from quadswarm.sim import composed, runner

MESSAGE = "compiling (first run only)..."


def _noop_integrator():
    def integrate(model, x, held, n_diag, n_work, t0, dt, s0, s1, n_total, rec_every, ctrl_every, chan_idx, rec,
                  status, status_time, status_agent):
        status[0] = status[0]

    return numba.njit(cache=False)(integrate)


@pytest.fixture
def cold_runs(monkeypatch):
    s = with_overrides(load_scenario("paper-000-feasibility"), {"simulation.duration": 0.02,
                                                               "simulation.record": ["position"]})
    batch = build_run_set(s)
    fresh = _noop_integrator()
    monkeypatch.setattr(composed, "compiled_model", lambda comp, sampled=False: fresh)
    return lambda: batch


def test_the_message_appears_while_compiling_and_only_then(cold_runs, capsys):
    runs = cold_runs()
    runner.simulate(runs, progress=True, kernel="composed")
    err = capsys.readouterr().err
    assert MESSAGE in err
    assert err.count(MESSAGE) == 1
    runner.simulate(runs, progress=True, kernel="composed")          # compiled now: silent
    assert MESSAGE not in capsys.readouterr().err


def test_no_message_without_progress(cold_runs, capsys):
    runner.simulate(cold_runs(), progress=False, kernel="composed")
    captured = capsys.readouterr()
    assert MESSAGE not in captured.err and MESSAGE not in captured.out


def test_the_bar_clock_restarts_after_compiling_before_the_first_step():
    """The bar's rate must count steps, not compile seconds: its clock restarts if no step was done."""
    from quadswarm.sim.compile_notice import _Listener

    class Bar:
        n, resets, written = 0, 0, []

        def reset(self):
            self.resets += 1

    bar = Bar()
    lis = _Listener(bar)
    lis._write = lambda text: bar.written.append(text)
    lis.on_start(None)
    lis.on_start(None)          # a callee compiled inside: nested
    lis.on_end(None)
    assert bar.resets == 0      # still compiling the outer function
    lis.on_end(None)
    assert bar.resets == 1 and bar.written == [MESSAGE] and lis.seconds >= 0.0
    bar.n = 5                   # steps done: a later compile must not wipe them
    lis.on_start(None)
    lis.on_end(None)
    assert bar.resets == 1 and bar.written == [MESSAGE]
