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
    from quadswarm.tuning.study import patches_of, prepare, tuned
    space = load_space(name)
    base = prepare(load_scenario(BUILTIN_SPACES[name]), space)
    # a setting in the middle of every range is accepted by every run it names
    mid = {p.label: (p.choice_labels()[0] if p.choices else (p.low + p.high) / 2) for p in space.parameters}
    tuned(base, patches_of(space, mid))
    assert space.verify_draws is None or space.verify_draws > (space.draws or 0)


def test_the_section_quotes_the_re_simulated_numbers(tmp_path):
    text = reproduce_tuning(tmp_path, quiet=True, studies=("paper-002-gains",), trials=3)
    summary = json.loads((tmp_path / "tune" / "paper-002-gains" / "tune.json").read_text())
    assert summary["trials"] == 3
    assert "### paper-002-gains (scenario paper-002-open)" in text
    assert "How often each constraint held" in text
    if summary["best"] is not None:
        ver = json.loads((tmp_path / "tune" / "paper-002-gains" / "verify.json").read_text())["settings"]
        assert f"| hummingbird | {ver['hummingbird']['runs']} |" in text
    else:
        assert "No feasible trial" in text
    # run again: the study resumes from its journal, nothing is computed
    again = reproduce_tuning(tmp_path, quiet=True, studies=("paper-002-gains",), trials=3)
    assert "(0 trials computed now, 3 resumed)" in again


def test_an_unknown_section_is_a_config_error(tmp_path, capsys):
    assert main(["reproduce", "tuning", "--out", str(tmp_path)]) == 2
    assert "'tune'" in capsys.readouterr().err
