"""``quadswarm gains SCENARIO --select``: the Algorithm 1 gains, their certificate and what they do.

The verdict on the selected gains must be the same as everywhere else (metrics.json, the
presets' certificates): condition (28) ``Psi_i(0) <= Omega1`` is checked with the scenario's
initial attitude errors.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from quadswarm.analysis.certificates import certify, fly_gains, initial_psi
from quadswarm.cli import main
from quadswarm.scenarios import build_run_set
from quadswarm.scenarios.loader import load_scenario


@pytest.fixture(scope="module")
def select_output():
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(["gains", "paper-002-open", "--select"])
    return code, buf.getvalue()


def _selection_section(out: str) -> str:
    k = out.index("Algorithm 1 gain selection")
    return out[k:]


def test_select_fails_28_when_the_initial_attitude_error_exceeds_omega1(select_output):
    code, out = select_output
    assert code == 0
    s = load_scenario("paper-002-open")
    psi0 = initial_psi(build_run_set(s).groups[0])
    om = s.certificates.Omega1
    assert psi0.max() > om                      # the premise: this start is outside the certified domain
    sec = _selection_section(out)
    (line,) = [ln for ln in sec.splitlines() if ln.strip().startswith("(28)")]
    assert "FAIL" in line.split()
    # the printed actual value is the worst follower's Psi(0)
    # columns: (28) Psi0<=Omega1 FAIL <= Omega1 actual margin ...; the actual is the worst Psi_i(0)
    assert float(line.split()[5]) == pytest.approx(psi0.max(), rel=1e-5)   # printed with 6 digits
    # the closing summary line says so too
    (summary,) = [ln for ln in out.splitlines() if ln.startswith("selected gains (Algorithm 1):")]
    assert "FAIL" in summary and "(28)" in summary
    verdict = [ln for ln in sec.splitlines() if ln.startswith("RESULT:")]
    assert verdict and all("FAIL" in v and "(28)" in v for v in verdict)
    assert "PASS - the selected" not in out


def test_select_verdict_agrees_with_the_presets_certificate():
    s = load_scenario("paper-002-open")
    cert = certify(s, select=True)
    sel_failed = {c["condition"] for c in cert["selected"]["check"]["failed"]}
    assert "(28) Psi0<=Omega1" in sel_failed and not cert["selected"]["ok"]
    for c in cert["runs"].values():
        assert "(28) Psi0<=Omega1" in {f["condition"] for f in c["theorem2"]["failed"]}


def test_select_prints_the_notes_and_a_correct_heading(select_output):
    _, out = select_output
    sec = _selection_section(out)
    notes = [ln for ln in sec.splitlines() if ln.strip().startswith("note:")]
    assert any("Certified domain of attraction" in n and "Omega1 = 1e-05" in n for n in notes)
    assert any("sufficient only and very conservative" in n for n in notes)
    assert "(Algorithm 1) gains" not in out
    for ln in out.splitlines():
        if ln.startswith("RESULT:"):
            assert len(re.findall(r"\bgains\b", ln)) <= 1, ln
            assert not re.search(r"\b(\w+) \1\b", ln), ln                # no doubled word
    assert re.search(r"^RESULT: FAIL - the selected gains do NOT satisfy Theorem 2", sec, re.M)


def test_selected_gains_are_the_certified_ones(select_output):
    """The other conditions still pass: only (28), which no gain choice changes here, fails."""
    s = load_scenario("paper-002-open")
    cert = certify(s, select=True)
    failed = [c["condition"] for c in cert["selected"]["check"]["failed"]]
    assert failed == ["(28) Psi0<=Omega1"]
    g = cert["selected"]["gains"]
    assert np.isfinite([g["kR"], g["kw"]]).all()


# ----------------------------------------------------------------------------- item: flying the gains
def _own_flight(s, gains: dict, duration: float = 5.0):
    """The scenario with ``gains`` as its only run, simulated here (not through fly_gains)."""
    from quadswarm.scenarios.loader import with_overrides
    from quadswarm.sim.runner import simulate

    s2 = with_overrides(s, {"batch": None, "position_law": {"law": "distributed-formation", "kp": gains["kp"],
                                                            "kv": gains["kv"]},
                            "attitude_law.kR": gains["kR"], "attitude_law.kw": gains["kw"],
                            "simulation.duration": duration,
                            "simulation.record_rate_hz": 1.0 / s.simulation.dt,
                            "simulation.record": ["rotor_command_raw", "attitude_error_psi"]})
    ds = simulate(build_run_set(s2))
    w = ds.rotor_command_raw.values[:, 0]                                   # (T, N+1, 4) rpm
    controlled = [i for i in range(w.shape[1]) if np.any(w[:, i] != 0.0)]
    w = w[:, controlled]
    sat = float(np.mean((w < s.actuation.rpm_min) | (w > s.actuation.rpm_max)))
    psi = ds.attitude_error_psi.values[:, 0]
    k = np.flatnonzero((psi > 1.0).any(axis=1))
    return sat, (float(ds.time.values[k[0]]) if k.size else None), float(np.nanmax(psi))


def test_select_states_saturation_and_the_flip_of_the_certified_gains(select_output):
    _, out = select_output
    s = load_scenario("paper-002-open")
    gains = certify(s, select=True)["selected"]["gains"]
    sat, flip_t, psi_max = _own_flight(s, gains)
    (line,) = [ln for ln in out.splitlines() if ln.startswith("the certified gains were simulated on the rotor model")]
    got_sat = float(re.search(r"saturated in ([\d.]+) % of the samples", line).group(1))
    got_flip = float(re.search(r"first flip \(Psi > 1[^)]*\) at t = ([\d.]+) s", line).group(1))
    got_psi = float(re.search(r"max attitude error Psi = ([\d.]+)", line).group(1))
    assert flip_t is not None and sat > 0.99            # the premise of the item: saturated, flips
    # tolerances: half a unit of the printed last digit
    assert got_sat == pytest.approx(100 * sat, abs=0.5e-4 if got_sat > 99.99 else 0.5e-2)
    assert got_flip == pytest.approx(flip_t, abs=0.5e-3)
    assert got_psi == pytest.approx(psi_max, abs=0.5e-3)
    assert "status ok" in line or "status diverged" in line


def test_report_subsection_lists_the_flight():
    from quadswarm.reproduce.paper002 import _flight_section

    s = load_scenario("paper-002-open")
    sel = certify(s, select=True)["selected"]
    f = fly_gains(s, sel["gains"], duration=2.0)
    text = "\n".join(_flight_section([f], sel))
    assert text.startswith("### Certified gains simulated on the rotor model")
    row = [ln for ln in text.splitlines() if ln.startswith(f"| {s.simulation.dt:g} |")]
    assert len(row) == 1 and f"{f['first_flip_time_s']:.3f} s" in row[0]
