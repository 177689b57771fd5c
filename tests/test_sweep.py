"""Sweeps: chunked, resumable after an interruption, same result on every executor."""

import json

import numpy as np
import pytest

from quadswarm.cli import main
from quadswarm.scenarios.batching import restrict, with_draws
from quadswarm.scenarios.loader import load_scenario, with_overrides
from quadswarm.sweep import build_run_set, fingerprint, n_runs_of, run_sweep


def small_comparison(draws: int = 3, **over):
    s = restrict(with_draws(load_scenario("paper-000-comparison"), draws), preset=["repro"],
                 protocol=["fixed-time", "finite-time"], range=["(0,2)", "(3,5)"])
    return with_overrides(s, {"initial.special_sets": {}, "simulation.duration": 4.0,
                              "simulation.record": ["position", "virtual_velocity"], **over})


def test_a_selection_keeps_the_runs_and_their_labels():
    full = build_run_set(small_comparison()).groups[0]
    sub = build_run_set(small_comparison(), select=np.array([1, 5])).groups[0]
    assert sub.x0.shape[0] == 2
    np.testing.assert_array_equal(sub.x0, full.x0[[1, 5]])
    np.testing.assert_array_equal(sub.run_index, [1, 5])
    for k in ("protocol", "range", "draw"):
        assert list(sub.labels()[k]) == list(full.labels()[k][[1, 5]])


def test_interrupted_sweep_resumes_without_recomputing_finished_chunks(tmp_path):
    s = small_comparison()
    n = n_runs_of(s)  # 2 protocols x 2 ranges x (1 + 3 draws) = 16
    assert n == 16
    ref = run_sweep(s, tmp_path / "ref", chunk_runs=5)
    assert ref["chunks"] == 4 and len(ref["runs"]) == n
    # an interruption: stop after two chunks
    calls = []

    def stop_after_two(k, m):
        calls.append(k)
        if len(calls) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(s, tmp_path / "s", chunk_runs=5, on_chunk=stop_after_two)
    files = sorted((tmp_path / "s" / "chunks").glob("chunk_*.json"))
    assert len(files) == 2 and not list((tmp_path / "s" / "chunks").glob(".*.tmp"))
    res = run_sweep(s, tmp_path / "s", chunk_runs=5)
    assert sorted(res["reused"]) == sorted(calls) and len(res["computed"]) == 2
    key = "convergence_time_s@0.05"
    got = {m["run"]: m[key] for m in res["runs"]}
    want = {m["run"]: m[key] for m in ref["runs"]}
    assert got == want  # bit-identical: the same compiled batch code on the same inputs


def test_a_changed_scenario_does_not_reuse_stale_chunks(tmp_path):
    s = small_comparison()
    run_sweep(s, tmp_path, chunk_runs=8)
    s2 = small_comparison(**{"simulation.attitude_limit_deg": 100.0})
    assert fingerprint(s2) != fingerprint(s)
    res = run_sweep(s2, tmp_path, chunk_runs=8)
    assert res["reused"] == [] and len(res["computed"]) == 2


@pytest.mark.slow
def test_process_and_dask_executors_agree_with_local(tmp_path):
    s = small_comparison(draws=1)
    local = run_sweep(s, tmp_path / "l", chunk_runs=4)
    procs = run_sweep(s, tmp_path / "p", chunk_runs=4, executor="processes", workers=2)
    dask = run_sweep(s, tmp_path / "d", chunk_runs=4, executor="dask", workers=1)
    key = "convergence_time_s@0.05"
    for other in (procs, dask):
        assert {m["run"]: m[key] for m in other["runs"]} == {m["run"]: m[key] for m in local["runs"]}


def test_sweep_cli_writes_merged_metrics_and_table2(tmp_path, capsys):
    out = tmp_path / "cli"
    args = ["sweep", "paper-000-comparison", "--out", str(out), "--chunk-runs", "6", "--quiet",
            "--only", "preset=repro", "--only", "protocol=fixed-time", "--draws", "2",
            "--set", "simulation.duration=3.0"]
    assert main(args) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert len(m["runs"]) == 4 * 3 and (out / "table2.csv").is_file()
    assert main(args) == 0
    assert "0 computed now, 2 reused" in capsys.readouterr().out
    assert main(["sweep", "paper-000-comparison", "--out", str(out), "--chunk-runs", "0"]) == 2


def test_a_different_chunking_does_not_reuse_chunk_files(tmp_path):
    s = small_comparison()
    run_sweep(s, tmp_path, chunk_runs=8)
    res = run_sweep(s, tmp_path, chunk_runs=5)
    assert res["reused"] == [] and sorted(m["run"] for m in res["runs"]) == list(range(16))
