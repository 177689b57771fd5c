"""`quadswarm tune` end to end: same seed same trials, resume after an interruption (SIGKILL too),
outputs read back (the best setting re-simulated from its file gives the search's numbers)."""

import csv
import json
import os
import signal
import subprocess
import sys
import time

import pytest
import yaml

from quadswarm.cli import main
from quadswarm.errors import ConfigError
from quadswarm.scenarios.loader import load_scenario, parse_override, with_overrides
from quadswarm.tuning.space import parse_space
from quadswarm.tuning.study import JOURNAL, prepare, run_tuning

T = "convergence_time_s@0.05"
SPACE = {
    "only": {"preset": ["repro"], "protocol": ["fixed-time", "finite-time"], "range": ["(0,2)", "(5,10)"]},
    "draws": 0,
    "set": {"simulation.duration": 4.0, "simulation.record": ["position"]},
    "parameters": [
        {"field": "coordination.alpha1", "low": 0.5, "high": 5.0, "where": {"protocol": "fixed-time"}},
        {"fields": ["coordination.p", "coordination.q"], "choices": [[2, 3], [4, 5], [4, 7]],
         "where": {"protocol": "fixed-time"}},
        {"field": "position_law.kp", "low": 25.0, "high": 64.0},
    ],
    "objectives": [{"metric": T, "stat": "spread", "over": "range", "where": {"protocol": "fixed-time"}},
                   {"metric": T, "stat": "max", "where": {"protocol": "fixed-time"}}],
    "constraints": [{"metric": "diverged", "stat": "count", "max": 0},
                    {"metric": T, "stat": "median", "over": "range", "where": {"protocol": "fixed-time"},
                     "less_than": {"protocol": "finite-time"}}],
    "sampler": {"name": "tpe", "seed": 3, "startup_trials": 2},
    "trials": 5,
}


def space(**over):
    return parse_space({**SPACE, **over})


def scenario():
    return load_scenario("paper-000-comparison")


def table(res):
    """What identifies a trial: its parameters and its objective and constraint values."""
    return [(t.params, t.values, t.user_attrs.get("constraints")) for t in res.trials]


def test_the_same_seed_gives_the_same_trials_and_another_seed_others(tmp_path):
    a = run_tuning(scenario(), space(), tmp_path / "a")
    b = run_tuning(scenario(), space(), tmp_path / "b")
    assert len(a.trials) == 5 and a.computed == 5
    assert table(a) == table(b)   # bit-identical simulations, the sampler seeded per trial
    c = run_tuning(scenario(), space(sampler={"name": "tpe", "seed": 4, "startup_trials": 2}), tmp_path / "c")
    assert [t.params for t in c.trials] != [t.params for t in a.trials]
    assert len({json.dumps(t.params, sort_keys=True) for t in a.trials}) == 5


@pytest.mark.parametrize("sampler", ["cmaes", "nsga2", "random"])
def test_every_sampler_gives_the_same_trials_for_the_same_seed(tmp_path, sampler):
    over = {"sampler": {"name": sampler, "seed": 1, "startup_trials": 1}, "trials": 4}
    if sampler == "cmaes":   # one objective, no constraints, continuous parameters
        over |= {"objectives": SPACE["objectives"][1:], "constraints": [],
                 "parameters": [SPACE["parameters"][0], SPACE["parameters"][2]]}
    a = run_tuning(scenario(), space(**over), tmp_path / "a")
    b = run_tuning(scenario(), space(**over), tmp_path / "b")
    assert len(a.trials) == 4 and table(a) == table(b)


def test_an_interrupted_run_continues_from_its_stored_trials(tmp_path):
    ref = run_tuning(scenario(), space(), tmp_path / "ref")
    seen = []

    def stop_after_three(k, n, rec):
        seen.append(k)
        if len(seen) == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_tuning(scenario(), space(), tmp_path / "s", on_trial=stop_after_three)
    again = run_tuning(scenario(), space(), tmp_path / "s")
    assert again.resumed == 3 and again.computed == 2 and again.interrupted == 0
    assert table(again) == table(ref)
    # asking for more trials later extends the same study
    more = run_tuning(scenario(), space(), tmp_path / "s", trials=6)
    assert more.resumed == 5 and more.computed == 1 and table(more)[:5] == table(ref)


def test_a_trial_left_running_is_evaluated_again_with_its_parameters(tmp_path):
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    from quadswarm.tuning.study import STUDY_NAME
    ref = run_tuning(scenario(), space(trials=2), tmp_path / "ref")
    out = tmp_path / "s"
    run_tuning(scenario(), space(trials=1), out)
    # a process that died in the middle of a trial: asked, never told (parameters unlike the sampler's)
    st = optuna.load_study(study_name=STUDY_NAME, storage=JournalStorage(JournalFileBackend(str(out / JOURNAL))))
    dists = {k: v for k, v in ref.trials[0].distributions.items()}
    st.enqueue_trial({"coordination.alpha1": 1.25, "p/q": "[4,5]", "position_law.kp": 30.0})
    left = st.ask(dists)
    res = run_tuning(scenario(), space(trials=2), out)
    assert res.interrupted == 1 and res.resumed == 1 and res.computed == 1
    again = res.trials[1]
    assert again.params == left.params and again.user_attrs["resumed_from"] == left.number
    assert table(res)[0] == table(ref)[0]


def test_a_mistake_in_the_space_stops_the_run_with_its_name(tmp_path):
    with pytest.raises(ConfigError, match="parameters\\[0\\].where: matches no run"):
        run_tuning(scenario(), space(parameters=[{**SPACE["parameters"][0], "where": {"protocol": "linear"}}]),
                   tmp_path / "w")
    assert not (tmp_path / "w" / JOURNAL).exists() or _finished_and_running(tmp_path / "w" / JOURNAL) == (0, 0)
    bad = space(objectives=[{"metric": "settling_time", "stat": "max"}])
    with pytest.raises(ConfigError, match="'settling_time' is not a metric"):
        run_tuning(scenario(), bad, tmp_path / "m")
    # the trial it was measuring is not counted as finished
    assert _finished_and_running(tmp_path / "m" / JOURNAL) == (0, 0)
    with pytest.raises(ConfigError, match="baselines.x"):
        run_tuning(scenario(), space(baselines={"x": {"coordination.alpha1": -1.0}}), tmp_path / "b")


def test_ctrl_c_during_a_simulation_leaves_the_trial_to_be_evaluated_again(tmp_path, monkeypatch):
    import quadswarm.tuning.study as study
    ref = run_tuning(scenario(), space(trials=3), tmp_path / "ref")
    real, calls = study.evaluate, []

    def interrupted_second(*a, **k):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*a, **k)
    monkeypatch.setattr(study, "evaluate", interrupted_second)
    with pytest.raises(KeyboardInterrupt):
        run_tuning(scenario(), space(trials=3), tmp_path / "s")
    monkeypatch.setattr(study, "evaluate", real)
    res = run_tuning(scenario(), space(trials=3), tmp_path / "s")
    assert res.resumed == 1 and res.interrupted == 1 and res.computed == 2
    assert res.trials[1].user_attrs["resumed_from"] == 1
    assert table(res) == table(ref)


def test_a_search_beyond_the_size_limits_is_refused_unless_allowed(tmp_path):
    huge = space(draws=1000000)
    with pytest.raises(ConfigError, match="more than the available memory"):
        run_tuning(scenario(), huge, tmp_path / "h")
    # a setting beyond them is a rejected trial, not a crash
    sp = space(parameters=[{"field": "simulation.duration", "low": 3500.0, "high": 3600.0},
                           {"field": "simulation.record_rate_hz", "low": 1900.0, "high": 2000.0}], trials=1,
               set={"simulation.duration": 4.0, "simulation.record": "all"})   # ~0.4 TB of records
    res = run_tuning(scenario(), sp, tmp_path / "d")
    assert "pass --allow-large" in res.trials[0].user_attrs["error"]


def test_a_directory_of_another_search_is_refused(tmp_path):
    run_tuning(scenario(), space(trials=1), tmp_path)
    with pytest.raises(ConfigError, match="another scenario or space"):
        run_tuning(scenario(), space(trials=1, sampler={"name": "random", "seed": 0}), tmp_path)


def _trials(journal) -> list:
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend
    optuna.logging.set_verbosity(optuna.logging.ERROR)
    try:
        st = optuna.load_study(study_name="quadswarm-tune",
                               storage=JournalStorage(JournalFileBackend(str(journal))))
    except (KeyError, ValueError):
        return []
    return st.get_trials(deepcopy=False)


def _finished_and_running(journal):
    states = [t.state.name for t in _trials(journal)] if journal.exists() else []
    return states.count("COMPLETE"), states.count("RUNNING")


def _running_params(journal):
    """(number, parameters) of the one running trial, or (None, {}) (the journal is read while it is written)."""
    r = [t for t in _trials(journal) if t.state.name == "RUNNING"]
    return (r[0].number, dict(r[0].params)) if len(r) == 1 else (None, {})


@pytest.mark.slow
def test_a_run_killed_by_sigkill_resumes_without_losing_or_rerunning_a_trial(tmp_path):
    sp = tmp_path / "space.yaml"
    sp.write_text(yaml.safe_dump({**SPACE, "trials": 6}))
    ref = tmp_path / "ref"
    assert main(["tune", "paper-000-comparison", "--space", str(sp), "--out", str(ref), "--quiet"]) == 0
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "quadswarm.cli", "tune", "paper-000-comparison", "--space", str(sp),
           "--out", str(out), "--quiet"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    t0 = time.monotonic()
    try:
        while True:   # kill it while a trial is being simulated (its parameters stored), after two trials
            done, running = _finished_and_running(out / JOURNAL)
            if done >= 2 and running == 1 and len(_running_params(out / JOURNAL)[1]) == len(SPACE["parameters"]):
                break
            assert proc.poll() is None, "the run finished before it could be killed"
            assert time.monotonic() - t0 < 300
            time.sleep(0.01)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL
    stored, _ = _finished_and_running(out / JOURNAL)
    killed = _running_params(out / JOURNAL)
    r = subprocess.run(cmd[:-1], capture_output=True, text=True, env={**os.environ})
    assert r.returncode == 0, r.stderr
    assert f"resumed: {stored} stored trial(s) kept, 1 interrupted trial(s) evaluated again" in r.stdout
    assert f"({6 - stored} computed now" in r.stdout
    number, params = killed
    assert number is not None
    resumed = [t for t in _trials(out / JOURNAL) if t.user_attrs.get("resumed_from") == number]
    assert len(resumed) == 1 and resumed[0].params == params and resumed[0].state.name == "COMPLETE"
    got = list(csv.DictReader((out / "trials.csv").open()))
    want = list(csv.DictReader((ref / "trials.csv").open()))
    timing = ("seconds", "runs_per_s")
    assert [{k: v for k, v in row.items() if k not in timing} for row in got] == \
        [{k: v for k, v in row.items() if k not in timing} for row in want]


def test_the_command_writes_a_best_setting_that_reproduces_the_search(tmp_path, capsys):
    sp = tmp_path / "space.yaml"
    sp.write_text(yaml.safe_dump({**SPACE, "trials": 4, "baselines": {"paper": {}}}))
    out = tmp_path / "o"
    assert main(["tune", "paper-000-comparison", "--space", str(sp), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "trial 4/4:" in printed and f"use it: quadswarm run {out / 'best.yaml'}" in printed
    summary = json.loads((out / "tune.json").read_text())
    rows = list(csv.DictReader((out / "trials.csv").open()))
    assert len(rows) == summary["trials"] == 4
    best = summary["best"]
    assert best is not None
    row = rows[best["trial"]]
    assert float(row["coordination.alpha1"]) == best["params"]["coordination.alpha1"]
    # the best setting re-simulated from best.yaml (read back from disk): the search's numbers, bit for bit
    ver = json.loads((out / "verify.json").read_text())["settings"]
    assert ver["best"]["values"] == best["values"] and ver["best"]["constraints"] == best["constraints"]
    assert ver["paper"]["runs"] == ver["best"]["runs"] == 4
    step = json.loads((out / "verify.json").read_text())["step_check"]
    assert len(step["values"]) == len(step["changes"]) == 2
    # best-set.txt is the --set argument that turns the searched scenario into best.yaml
    key, value = parse_override((out / "best-set.txt").read_text().strip())
    searched = prepare(scenario(), space())
    from_set = with_overrides(searched, {key: value})
    from_file = load_scenario(out / "best.yaml")
    assert from_set.model_dump() == from_file.model_dump()
    assert (out / "pareto.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "| best | 4 | 0 |" in (out / "report.md").read_text()


def test_the_step_check_halves_every_runs_step_and_keeps_a_digital_controllers_rate():
    from quadswarm.scenarios.build import expand_batch
    from quadswarm.scenarios.loader import parse_scenario
    from quadswarm.tuning.study import halved_step_runs
    s = prepare(load_scenario("paper-000-comparison"), space())
    s = with_overrides(s, {"patches": [{"where": {"protocol": "finite-time"},
                                        "set": {"simulation.controller": "sampled", "simulation.dt": 0.001}}]})
    before = expand_batch(s, lambda d, src: parse_scenario(d, source=src))
    after = halved_step_runs(s)
    assert [r.labels for r in after] == [r.labels for r in before]
    for a, b in zip(after, before, strict=True):
        assert a.scenario.simulation.dt == b.scenario.simulation.dt / 2
        if b.scenario.simulation.controller == "sampled":
            assert a.scenario.simulation.control_rate_hz == 1000.0   # the digital controller's rate is kept
        else:
            assert a.scenario.simulation.control_rate_hz is None
        da, db = a.scenario.model_dump(), b.scenario.model_dump()
        for d in (da, db):
            d["simulation"].pop("dt"), d["simulation"].pop("control_rate_hz")
        assert da == db


@pytest.mark.parametrize("args, words", [
    (["--trials", "0"], "trials"),
    (["--space", "nope.yaml"], "--space: file not found"),
    (["--objective", "median"], "--objective"),
    (["--sampler", "cmaes"], "cmaes takes one objective"),
])
def test_bad_tune_input_is_a_one_line_error(tmp_path, capsys, args, words):
    sp = tmp_path / "space.yaml"
    sp.write_text(yaml.safe_dump(SPACE))
    argv = ["tune", "paper-000-comparison", "--space", str(sp), "--out", str(tmp_path / "o"), *args]
    if "--space" in args:
        argv = ["tune", "paper-000-comparison", "--out", str(tmp_path / "o"), *args]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and words in err and err.count("\n") == 1


def test_a_space_file_with_nan_or_bad_bytes_is_refused(tmp_path, capsys):
    sp = tmp_path / "space.yaml"
    sp.write_text(yaml.safe_dump(SPACE).replace("high: 5.0", "high: .nan"))
    assert main(["tune", "paper-000-comparison", "--space", str(sp), "--out", str(tmp_path / "o")]) == 2
    assert "error:" in capsys.readouterr().err
    sp.write_bytes(b"parameters: \xff\xfe\n")
    assert main(["tune", "paper-000-comparison", "--space", str(sp), "--out", str(tmp_path / "o")]) == 2
    assert "UTF-8" in capsys.readouterr().err


def test_a_second_tuning_process_on_the_same_directory_is_refused(tmp_path):
    import fcntl
    out = tmp_path / "o"
    out.mkdir()
    with open(out / ".tune.lock", "w") as f:
        fcntl.flock(f, fcntl.LOCK_EX)       # another process holds the directory
        with pytest.raises(ConfigError, match="used by another running `quadswarm tune`"):
            run_tuning(scenario(), space(trials=1), out)
    assert not (out / JOURNAL).exists()


def test_without_optuna_the_command_says_what_to_install(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "optuna", None)     # import optuna raises ImportError
    sp = tmp_path / "space.yaml"
    sp.write_text(yaml.safe_dump(SPACE))
    assert main(["tune", "paper-000-comparison", "--space", str(sp), "--out", str(tmp_path / "o")]) == 2
    assert "pip install 'quadswarm[tune]'" in capsys.readouterr().err
