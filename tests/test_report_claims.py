"""What the report says is what the numbers say: the paper-000 section's building blocks, on small runs.

Each check recomputes the quantity the report's sentence is generated from, on the same run."""

import math
import re
from pathlib import Path

import numpy as np
import pytest

import quadswarm as qs
from quadswarm.control.pid import TRACKING_PRESETS
from quadswarm.reproduce.paper000 import CONVERGED_S, closest_approach_rows, linear_lag, step_study
from quadswarm.scenarios.batching import restrict, with_draws

ROOT = Path(__file__).parents[1]


def test_paper_literal_is_the_papers_law_and_the_feedforward_variant_is_named():
    """Eq. (9) has no v-hat-dot feed-forward: `paper-literal` is (6, 5, 8) without it; the variant with it is
    `paper-literal-ff`; they differ only in that term."""
    lit, ff = TRACKING_PRESETS["paper-literal"], TRACKING_PRESETS["paper-literal-ff"]
    assert (lit.kp, lit.ki, lit.kd, lit.feedforward) == (6.0, 5.0, 8.0, False)
    assert ff.feedforward is True and (ff.kp, ff.ki, ff.kd) == (lit.kp, lit.ki, lit.kd)


@pytest.fixture(scope="module")
def small_study():
    s = restrict(qs.load("paper-000-comparison"), protocol=["fixed-time"], range=["(3,5)"],
                 preset=["repro", "paper-literal"])
    return step_study(s, dts=(0.002, 0.001))


def test_each_preset_runs_at_a_converged_step(small_study):
    """The comparison's per-preset steps are converged: halving the step moves the cell by <= 0.02 s."""
    st = small_study
    for (preset, proto, rng), cells in st["cells"].items():
        dt = st["chosen"][preset]
        assert dt / 2 in cells, (preset, sorted(cells))
        assert abs(cells[dt] - cells[dt / 2]) <= CONVERGED_S, (preset, cells)
        assert st["converged"][(preset, proto, rng)]


def test_the_default_step_was_not_converged_for_repro(small_study):
    """The finding behind the per-preset steps: at 2 ms the repro fixed-time (3,5) cell is 0.02 s off its
    converged value (1.65 against 1.67 s at 0.5 ms and below)."""
    cells = small_study["cells"][("repro", "fixed-time", "(3,5)")]
    assert abs(cells[0.002] - cells[0.0005]) >= 0.015


@pytest.fixture(scope="module")
def linear_run():
    s = restrict(with_draws(qs.load("paper-000-comparison"), 0), preset=["repro"], protocol=["linear"],
                 range=["(0,2)"])
    s = qs.load(s, {"simulation.record": ["position", "velocity"]})
    ds = qs.simulate(qs.build(s))
    return s, ds, qs.analyse(ds, s)["runs"]


def test_the_linear_baselines_settling_is_its_lag_after_the_last_switch(linear_run):
    s, ds, runs = linear_run
    lag = linear_lag(ds)["(0,2)"]
    ends = lag["segment_ends"]
    assert ends[0] > 0.05 and ends[1] > 0.05 > ends[2]                # the lag of each leader segment
    assert lag["t_settle"] == runs[0]["convergence_time_s@0.05"]      # the reported Table-2 number
    assert lag["t_settle"] > 12.0 and math.isinf(lag["t_settle_0.02"])


def test_closest_approach_rows_count_the_draws_below_two_arm_lengths():
    ms = [{"protocol": "fixed-time", "range": "(0,2)", "preset": "repro", "draw": d, "closest_approach_m": v}
          for d, v in enumerate([0.5, 0.39, 0.01, 0.41])]
    ms.append({"protocol": "fixed-time", "range": "(0,2)", "preset": "repro", "draw": -1, "closest_approach_m": 0.3})
    (row,) = closest_approach_rows(ms, arm_length=0.2)
    assert row["draws"] == 4 and row["draws_below_two_arms"] == 2
    assert row["min_over_draws_m"] == 0.01 and row["deterministic_m"] == 0.3


def test_metrics_json_has_the_closest_approach_between_samples(linear_run):
    _, _, runs = linear_run
    m = runs[0]
    assert m["closest_approach_between_samples"] is True
    assert m["closest_approach_m"] <= m["min_pairwise_distance_m"] + 1e-12
    assert isinstance(m["closer_than_two_arm_lengths"], bool)


def test_docs_and_report_code_cite_the_docs_not_the_spec():
    """Users have docs/, not the project's spec: no 'spec 10.4' / 'spec 000 Sec.' references left."""
    pat = re.compile(r"\bspec(?: 00[02])?(?: Sec\.?| §)? ?\d")
    for p in list((ROOT / "docs").glob("*.md")) + [ROOT / "README.md"] + list((ROOT / "src").rglob("*.py")):
        for k, line in enumerate(p.read_text().splitlines(), 1):
            assert not pat.search(line), f"{p.relative_to(ROOT)}:{k}: {line.strip()}"
    assert "spec/" not in (ROOT / "docs" / "paper-000.md").read_text()
    assert "spec/" not in (ROOT / "docs" / "paper-002.md").read_text()
    # the definitions the report relies on are in the docs
    doc = (ROOT / "docs" / "paper-000.md").read_text()
    for heading in ("## Metrics", "## Acceptance criteria", "## Step size", "## Bound study"):
        assert heading in doc
    assert "## Metrics" in (ROOT / "docs" / "paper-002.md").read_text()


def test_bound_study_decades_statement_matches_the_draws():
    from quadswarm.reproduce.paper000 import _decades_above
    st = {"spread": np.array([5e-3, 0.5, 3.0, 30.0]), "settling_s": np.array([0.0, 0.4, 3.5, 8.0])}
    assert _decades_above(st, 2.95) == ["1..10", "10..100"]
