"""The final check after the kernel: an "ok" run holds no NaN and flies within 1e6 m.

The kernels check the state at every step; a diagnostic channel can still be NaN and a state
can be finite but absurd.  ``sim.runner.check_recording`` marks such runs with their own status
codes (``diverged: non-finite record``, ``diverged: position beyond bound``), time and agent.
"""

from __future__ import annotations

import numpy as np
import pytest

from quadswarm.scenarios import build_run_set
from quadswarm.scenarios.loader import load_scenario, with_overrides
from quadswarm.sim import engine
from quadswarm.sim.runner import POSITION_BOUND_M, check_recording, simulate

LAYOUT = [("position", 0, 3), ("thrust", 30, 1)]          # recorded columns 0-2 and 3


def test_check_recording_marks_nan_and_far_runs_with_time_and_agent():
    rec = np.zeros((10, 4, 3, 4))
    rec[3, 1, 2, 3] = np.nan                               # run 1: NaN thrust at sample 3, agent 2
    rec[4:, 2] = np.nan                                    # run 2: diverged in the kernel, left alone
    rec[5, 3, 1, 0] = 2 * POSITION_BOUND_M                 # run 3: 2e6 m at sample 5, agent 1
    rec[7, 3, 0, 3] = np.inf                               # ... and later non-finite: the first event counts
    status = np.array([0, 0, engine.DIVERGED_ATTITUDE, 0])
    st = np.array([np.nan, np.nan, 0.4, np.nan])
    sa = np.array([-1, -1, 1, -1])
    marked = check_recording(rec, LAYOUT, 0.1, status, st, sa, block=4)   # blocks cross the events
    assert marked.tolist() == [False, True, False, True]
    assert status.tolist() == [0, engine.DIVERGED_RECORD_NONFINITE, engine.DIVERGED_ATTITUDE,
                               engine.DIVERGED_POSITION]
    assert st[1] == pytest.approx(0.3) and sa[1] == 2
    assert st[3] == pytest.approx(0.5) and sa[3] == 1
    assert st[2] == 0.4 and sa[2] == 1
    assert engine.STATUS_NAMES[engine.DIVERGED_RECORD_NONFINITE] == "diverged: non-finite record"
    assert engine.STATUS_NAMES[engine.DIVERGED_POSITION] == "diverged: position beyond bound"


def test_without_a_position_channel_only_non_finite_values_count():
    rec = np.full((3, 1, 2, 1), 1e300)
    status, st, sa = np.zeros(1, int), np.full(1, np.nan), np.full(1, -1)
    assert not check_recording(rec, [("thrust", 30, 1)], 0.01, status, st, sa).any()


def _ok_runs_are_clean(ds) -> None:
    for r in range(ds.sizes["run"]):
        if int(ds.status.values[r]) == 0:
            for v in ds.data_vars:
                if "time" in ds[v].dims:
                    assert np.isfinite(ds[v].values[:, r]).all(), (r, v)
            assert np.linalg.norm(ds.position.values[:, r], axis=-1).max() <= POSITION_BOUND_M


def test_a_paper002_run_with_nan_diagnostics_is_not_ok():
    # a formation vector of 1e300 m: the states stay finite, the attitude-error diagnostics are NaN
    s = load_scenario("paper-002-open")
    offs = [list(o) for o in s.formation.offsets]
    offs[1][1] = 1e300
    s = with_overrides(s, {"formation.offsets": offs, "simulation.duration": 0.05, "batch": None})
    ds = simulate(build_run_set(s))
    assert np.isfinite(ds.position.values).all()
    assert int(ds.status.values[0]) == engine.DIVERGED_RECORD_NONFINITE
    assert int(ds.status_agent.values[0]) == 1
    _ok_runs_are_clean(ds)


def test_a_paper000_run_beyond_1e6_m_is_not_ok():
    # the whole formation 2000 km from the origin, with the kernel's own state bound raised beyond it: a
    # finite, well-behaved flight the kernel calls ok, which the final check marks
    s = load_scenario("paper-000-feasibility")
    far = 2 * POSITION_BOUND_M
    pos = [[p[0] + far, p[1], p[2]] for p in s.initial.positions]
    s = with_overrides(s, {"initial.positions": pos, "leader.position": [far, 0.0, 0.0],
                           "simulation.duration": 0.05, "simulation.position_bound_m": 10 * far})
    ds = simulate(build_run_set(s))
    assert int(ds.status.values[0]) == engine.DIVERGED_POSITION
    assert float(ds.status_time.values[0]) == 0.0 and int(ds.status_agent.values[0]) == 0   # the leader first
    assert np.isfinite(ds.position.values).all()
    _ok_runs_are_clean(ds)


def test_a_paper000_run_beyond_the_state_bound_stops_in_the_kernel():
    # the same flight under the default state bound (simulation.position_bound_m, 1e4 m): the kernel's own
    # check stops it at the first step (every agent is beyond it; which one is reported first is the kernel's
    # scan order)
    s = load_scenario("paper-000-feasibility")
    far = 2 * POSITION_BOUND_M
    pos = [[p[0] + far, p[1], p[2]] for p in s.initial.positions]
    s = with_overrides(s, {"initial.positions": pos, "leader.position": [far, 0.0, 0.0],
                           "simulation.duration": 0.05})
    assert far > s.simulation.position_bound_m
    ds = simulate(build_run_set(s))
    assert int(ds.status.values[0]) == engine.DIVERGED_BOUND
    assert 0 <= int(ds.status_agent.values[0]) < ds.sizes["agent"]
    assert float(ds.status_time.values[0]) <= s.simulation.dt
