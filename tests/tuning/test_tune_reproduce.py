"""`quadswarm reproduce tune`: the built-in studies into a report section with the re-simulated numbers."""

import json

import pytest

from quadswarm.cli import main
from quadswarm.reproduce import ON_REQUEST, SECTIONS
from quadswarm.reproduce.tuning import reproduce_tuning
from quadswarm.scenarios.loader import load_scenario
from quadswarm.tuning.space import load_space
from quadswarm.tuning.studies import BUILTIN_SPACES


def test_the_tuning_studies_run_only_when_named():
    assert "tune" not in SECTIONS and "tune" in ON_REQUEST


@pytest.mark.parametrize("name", sorted(BUILTIN_SPACES))
def test_the_built_in_spaces_fit_their_scenarios(name):
    from quadswarm.scenarios.batching import deterministic_only
    from quadswarm.scenarios.loader import with_overrides
    from quadswarm.tuning.study import check_space, evaluate, patches_of, prepare, tuned
    space = load_space(name)
    base = prepare(load_scenario(BUILTIN_SPACES[name]), space)
    check_space(base, space)          # labels, baselines, the re-simulation's overrides
    # a setting in the middle of every range is accepted by every run it names
    mid = {p.label: (p.choice_labels()[0] if p.choices else (p.low + p.high) / 2) for p in space.parameters}
    s = tuned(base, patches_of(space, mid))
    assert space.verify_draws is None or space.verify_draws > (space.draws or 0)
    # every metric the space names is one its runs have (a short flight: the names, not the values)
    short = with_overrides(deterministic_only(s) if any(b.draws for b in s.batch or []) else s,
                           {"simulation.duration": 0.2})
    rec = evaluate(short, space)
    assert len(rec["values"]) == len(space.objectives) and len(rec["report"]) == len(space.report)


def test_the_section_quotes_the_re_simulated_numbers(tmp_path):
    text = reproduce_tuning(tmp_path, quiet=True, studies=("paper-002-gains",), trials=3)
    summary = json.loads((tmp_path / "tune" / "paper-002-gains" / "tune.json").read_text())
    assert summary["trials"] == 3
    assert "### paper-002-gains (scenario paper-002-open)" in text
    assert "How often each constraint held" in text
    # the baselines are re-simulated whether or not a feasible setting was found
    ver = json.loads((tmp_path / "tune" / "paper-002-gains" / "verify.json").read_text())["settings"]
    assert ver["hummingbird"]["runs"] == 6      # the re-simulation's own batch: six starts
    assert f"| hummingbird | 6 | {ver['hummingbird']['diverged']} |" in text
    assert ("No feasible trial" in text) == (summary["best"] is None)
    # run again: the study resumes from its journal, nothing is computed
    again = reproduce_tuning(tmp_path, quiet=True, studies=("paper-002-gains",), trials=3)
    assert "(0 trials computed now, 3 resumed)" in again


def test_an_unknown_section_is_a_config_error(tmp_path, capsys):
    assert main(["reproduce", "tuning", "--out", str(tmp_path)]) == 2
    assert "'tune'" in capsys.readouterr().err


@pytest.mark.parametrize("name", sorted(BUILTIN_SPACES))
def test_show_prints_a_built_in_space_that_parses_back(name, capsys, tmp_path):
    from quadswarm.tuning.space import parse_space
    assert main(["show", name]) == 0
    text = capsys.readouterr().out
    p = tmp_path / "copy.yaml"
    p.write_text(text)
    assert load_space(str(p)) == load_space(name) == parse_space(__import__("yaml").safe_load(text))


def test_show_of_an_unknown_name_lists_both_kinds(capsys):
    assert main(["show", "paper-000-headlines"]) == 2
    err = capsys.readouterr().err
    assert "tuning spaces: paper-000-headline" in err and "paper-000-comparison" in err
