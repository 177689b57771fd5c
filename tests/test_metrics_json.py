"""metrics.json: "not converged" (inf) and "undefined" (NaN) are different standard-JSON values.

The encoding (docs/architecture.md, "Results"): +inf -> the string ``"inf"``, -inf -> ``"-inf"``,
NaN -> ``null``; the package's reader :func:`quadswarm.io.jsonfmt.read_json` turns the strings back
into floats.
"""

from __future__ import annotations

import json
import math

import pytest

from quadswarm.analysis.table2 import monte_carlo_stats, table2_rows
from quadswarm.cli import main
from quadswarm.io.jsonfmt import as_float, read_json
from quadswarm.io.results import write_json


def _strict_loads(text: str):
    """Parse as standard JSON: Python's NaN / Infinity extensions are refused."""
    def refuse(name):
        raise ValueError(f"non-standard JSON constant {name}")
    return json.loads(text, parse_constant=refuse)


def test_inf_and_nan_are_written_differently_and_read_back(tmp_path):
    p = write_json({"t": math.inf, "u": -math.inf, "e": math.nan, "x": 1.5, "n": None, "s": "ok",
                    "l": [math.inf, 2]}, tmp_path / "m.json")
    raw = _strict_loads(p.read_text())
    assert raw["t"] == "inf" and raw["u"] == "-inf" and raw["e"] is None
    assert raw["t"] != raw["e"]
    back = read_json(p)
    assert back["t"] == math.inf and back["u"] == -math.inf and back["l"] == [math.inf, 2]
    assert back["e"] is None and back["n"] is None and back["x"] == 1.5 and back["s"] == "ok"
    assert math.isnan(as_float(back["e"])) and as_float("inf") == math.inf and as_float(raw["t"]) == math.inf


def test_a_run_that_does_not_converge_and_a_nan_metric_differ_in_metrics_json(tmp_path):
    # run 0: 0.3 s is too short to converge (inf); the attitude limit of 1 deg makes it diverge,
    # so its final formation error is NaN (no finite sample at the end)
    out = tmp_path / "o"
    assert main(["run", "paper-000-feasibility", "--out", str(out), "--quiet", "--no-figures",
                 "--set", "simulation.duration=0.3", "--set", "simulation.attitude_limit_deg=1"]) in (0, 1)
    raw = _strict_loads((out / "metrics.json").read_text())["runs"][0]
    assert raw["status"] != 0
    assert raw["convergence_time_s@0.05"] == "inf"
    assert raw["final_formation_error_m"] is None
    back = read_json(out / "metrics.json")["runs"][0]
    assert back["convergence_time_s@0.05"] == math.inf
    assert back["final_formation_error_m"] is None


def test_table2_readers_understand_the_file_encoding():
    # rows as read from metrics.json by a plain json.loads: "inf" strings, null
    runs = [{"run": 0, "protocol": "fixed-time", "preset": "repro", "range": "(0,2)", "draw": -1, "status": 0,
             "convergence_time_s@0.05": "inf"},
            {"run": 1, "protocol": "fixed-time", "preset": "repro", "range": "(0,2)", "draw": 0, "status": 0,
             "convergence_time_s@0.05": "inf"},
            {"run": 2, "protocol": "fixed-time", "preset": "repro", "range": "(0,2)", "draw": 1, "status": 0,
             "convergence_time_s@0.05": 1.5}]
    (row,) = table2_rows(runs)
    assert row["convergence_time_s"] == math.inf
    (mc,) = monte_carlo_stats(runs)
    assert mc["not_converged"] == 1 and mc["mean_s"] == math.inf and mc["mean_converged_s"] == pytest.approx(1.5)
