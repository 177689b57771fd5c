"""``quadswarm gains SCENARIO --select``: the Algorithm 1 gains, their certificate and what they do.

The verdict on the selected gains must be the same as everywhere else (metrics.json, the
presets' certificates): condition (28) ``Psi_i(0) <= Omega1`` is checked with the scenario's
initial attitude errors.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from quadswarm.cli import main
from quadswarm.reproduce002 import _initial_psi, certify
from quadswarm.scenarios.builder002 import build_runs_002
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
    psi0 = _initial_psi(build_runs_002(s))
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
    for c in cert["presets"].values():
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
