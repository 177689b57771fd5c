"""The tuning studies (``quadswarm reproduce tune``; not in the default run: minutes of searching).

1. ``paper-000-headline``: is there a setting, within Table 1's ranges, for which paper 000's real
   formation settles in the same time from every initial range, the fixed-time protocol still faster
   than the finite-time one in every range?
2. ``paper-002-gains``: paper 002's gains on the rotor model, fastest formation without saturation or
   near-collisions, beside the ``paper`` and ``hummingbird`` presets.

Each study is a built-in space (:mod:`quadswarm.tuning.studies`) searched with ``quadswarm tune``'s code
into ``out/tune/<study>``; the journal there makes an interrupted run resume.  The best setting is then
simulated again from its ``best.yaml``, with more Monte-Carlo draws than the search used, and those are
the numbers the report quotes.
"""

from __future__ import annotations

import time
from pathlib import Path

from ..scenarios.loader import load_scenario
from ..tuning.results import report_section, write_outputs
from ..tuning.space import load_space
from ..tuning.studies import BUILTIN_SPACES
from ..tuning.study import run_tuning
from .parts import Part, compose_whole

__all__ = ["STUDIES", "reproduce_tuning"]

STUDIES = ("paper-000-headline", "paper-002-gains")


def _log(msg: str, quiet: bool) -> None:
    if not quiet:
        print(msg, flush=True)


def _headline_finding(summary: dict, trials: list, censor_s: float) -> list[str]:
    """Paper 000's claim (spread <= 15 %, fixed-time faster in every range) against the search's numbers;
    ``trials`` the finished trials (objectives: spread, worst settling time), ``censor_s`` the value of a
    time that never settled."""
    from ..tuning.results import feasible
    done = [t for t in trials if t.values is not None]
    flat = [t for t in done if t.values[0] <= 0.15]
    never = [t for t in flat if t.values[1] >= censor_s]
    late = sorted(t.values[1] for t in flat if t.values[1] < censor_s)
    lines = [f"Of the {len(done)} evaluated trials, {len(flat)} have a spread of at most 15 %: {len(never)} of them "
             f"never settle in any range (every time censored at {censor_s:g} s, so their spread is 0), "
             f"{len(late)} settle"
             + (f" at {late[0]:.2f}-{late[-1]:.2f} s (worst run)" if late else "")
             + f"; {sum(feasible(t) for t in flat)} of them satisfy the constraints.", ""]
    best, ver = summary.get("best"), summary.get("verify") or {}
    if best is None:
        c = summary.get("closest") or {}
        return lines + [
                f"**Finding: no setting searched satisfies every constraint.** The closest (trial {c.get('trial')}) "
                f"misses by {c.get('violation', float('nan')):.3g} (its constraint values: "
                f"{', '.join(f'{v:.3g}' for v in c.get('constraints') or [])}).", ""]
    b = ver.get("settings", {}).get("best", {})
    spread = b.get("values", best["values"])[0]
    ok = spread <= 0.15 and b.get("feasible", True)
    verdict = ("the paper's flatness (spread <= 15 %) is reached" if ok
               else "the paper's flatness (spread <= 15 %) is **not** reached")
    return lines + [f"**Finding:** the best feasible setting found has a settling-time spread of {100 * spread:.1f} % "
            f"across the four ranges (re-simulated with {ver.get('draws')} fresh draws per range and protocol): "
            f"{verdict}; its worst fixed-time settling time is {b.get('values', best['values'])[1]:.2f} s.", ""]


def reproduce_tuning(out: Path, *, progress: bool = True, quiet: bool = False, studies: tuple[str, ...] = STUDIES,
                     trials: int | None = None) -> str:
    """Run (or resume) the studies into ``out/tune`` and return the report section (Markdown).

    ``studies`` (default both) and ``trials`` (default each space's) make a shorter run for tests."""
    root = Path(out) / "tune"
    lines = ["## Tuning: the papers' parameters searched", "",
             "`quadswarm tune` (docs/tuning.md) searches scenario fields with Optuna; every trial simulates its "
             "whole batch (Monte-Carlo draws and ranges) in one kernel call. The best setting is simulated again "
             "from its `best.yaml` file (with more draws where the scenario has draws), beside the baselines; the "
             "tables quote those re-simulations.", ""]
    for name in studies:
        t0 = time.perf_counter()
        scenario = BUILTIN_SPACES[name]
        space = load_space(name)
        n_trials = trials if trials is not None else space.trials
        _log(f"[tune] {name}: {n_trials} trials of {scenario}", quiet)

        def show(k: int, n: int, rec: dict, name=name) -> None:
            if not quiet and (k + 1) % 10 == 0:
                print(f"[tune] {name}: trial {k + 1}/{n}", flush=True)
        res = run_tuning(load_scenario(scenario), space, root / name, trials=n_trials, on_trial=show)
        summary = write_outputs(space, res, root / name, scenario_name=scenario, verify_draws=space.verify_draws)
        fig = "pareto.png" if len(space.objectives) >= 2 else "history.png"
        section = report_section(space, summary, f"tune/{name}/{fig}", level=3)
        lines += [section.replace(f"### Tuning {scenario}", f"### {name} (scenario {scenario})", 1)]
        if name == "paper-000-headline":
            lines += _headline_finding(summary, res.trials, 2.0 * float(res.scenario.simulation.duration))
        lines += [f"Study time {time.perf_counter() - t0:.1f} s ({res.computed} trials computed now, "
                  f"{res.resumed} resumed). Files: `tune/{name}/` (trials.csv, best.yaml, verify.json).", ""]
    return "\n".join(lines)


def parts(out: Path, *, draws: int | None = None, progress: bool = True, quiet: bool = False) -> list[Part]:
    """The section is one part (:mod:`quadswarm.reproduce.parts`; ``weight``: its seconds, warm cache)."""
    return [Part("tune", "all", reproduce_tuning, {"out": out, "progress": progress, "quiet": quiet}, 600.0)]


compose = compose_whole
