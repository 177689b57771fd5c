"""The outputs of a tuning run: trials table, best setting (scenario and ``--set`` overlay), Pareto plot,
re-simulation of the best setting and the baselines, and a short report section.

Files written in ``OUT`` (each atomically: whole or not at all):

* ``trials.csv``: one row per finished trial (parameters, objectives, constraints, feasibility, runs,
  seconds, runs per second, error);
* ``best.yaml``: the evaluated scenario with the best setting as ``patches`` (``quadswarm run best.yaml``);
* ``best-set.txt``: the same setting as one ``--set patches=...`` argument: applied to the scenario as
  searched (the space's ``set``, ``only`` and ``draws`` applied) it gives ``best.yaml``;
* ``pareto.png`` (two or more objectives: the first two, the feasible front marked) or ``history.png``;
* ``verify.json``: the best setting and the baselines simulated again from ``best.yaml`` read back,
  with ``verify_draws`` Monte-Carlo draws (more than the search used);
* ``tune.json`` (summary) and ``report.md``.
"""

from __future__ import annotations

import csv
import io
import math
import shlex
from pathlib import Path
from typing import Any

import yaml

from ..io.results import atomic_write, write_json
from .space import Space
from .study import TuneResult, baseline_patches, evaluate, halved_step_runs, patches_of, tuned

__all__ = ["feasible", "pareto_front", "best_trial", "trials_csv", "write_outputs", "verify"]


def feasible(t) -> bool:
    """A complete trial whose constraints all hold."""
    c = t.user_attrs.get("constraints") or []
    return t.values is not None and all(v <= 0 for v in c)


def _signed(t, directions: list[str]) -> list[float]:
    return [v if d == "minimize" else -v for v, d in zip(t.values, directions, strict=True)]


def pareto_front(trials: list, directions: list[str]) -> list:
    """The feasible trials no other feasible trial dominates (all objectives at least as good, one better)."""
    cand = [t for t in trials if feasible(t)]
    sv = [_signed(t, directions) for t in cand]
    front = []
    for i, t in enumerate(cand):
        dominated = any(all(b <= a for a, b in zip(sv[i], sv[j], strict=True)) and sv[j] != sv[i]
                        for j in range(len(cand)) if j != i)
        if not dominated:
            front.append(t)
    return front


def best_trial(trials: list, directions: list[str]):
    """The feasible trial best in the first objective among the Pareto front (the only one, for one
    objective); ties go to the earlier trial.  ``None`` when no trial is feasible."""
    front = pareto_front(trials, directions)
    if not front:
        return None
    return min(front, key=lambda t: (_signed(t, directions), t.number))


def _params(space: Space, t) -> dict[str, Any]:
    return {p.label: t.params[p.label] for p in space.parameters}


def trials_csv(space: Space, res: TuneResult) -> str:
    """The trials table (CSV text), one row per finished trial in the order they finished."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    pcols = [p.label for p in space.parameters]
    ocols = [o.label for o in space.objectives]
    ccols = [c.label for c in space.constraints]
    rcols = [m.label for m in space.report]
    w.writerow(["trial", *pcols, *ocols, *ccols, *rcols, "feasible", "runs", "diverged", "seconds", "runs_per_s",
                "error"])
    for k, t in enumerate(res.trials):
        vals = t.values if t.values is not None else t.user_attrs.get("values") or [None] * len(ocols)
        cons = t.user_attrs.get("constraints") or [None] * len(ccols)
        rep = t.user_attrs.get("report") or [None] * len(rcols)
        w.writerow([k, *[t.params.get(c) for c in pcols], *[_num(v) for v in vals], *[_num(v) for v in cons],
                    *[_num(v) for v in rep], feasible(t), t.user_attrs.get("runs"), t.user_attrs.get("diverged"),
                    _num(t.user_attrs.get("seconds")), _num(t.user_attrs.get("runs_per_s")),
                    t.user_attrs.get("error", "")])
    return buf.getvalue()


def _num(v) -> str:
    if v is None:
        return ""
    v = float(v)
    return repr(v) if math.isfinite(v) else ("inf" if v > 0 else "-inf" if v < 0 else "nan")


def _set_argument(patches: list[dict]) -> str:
    text = yaml.safe_dump(patches, default_flow_style=True, sort_keys=False, width=10**6).strip()
    return f"patches={text}"


def verify(space: Space, best_yaml: Path | None, base, draws: int | None, allow_large: bool = False) -> dict[str, Any]:
    """Simulate the best setting again from ``best_yaml`` (read back from disk; ``None``: no feasible
    setting was found) and the baselines.

    With ``draws``, every Monte-Carlo block gets that many fresh draws, seeded after the ones the search
    used.  The best setting is also simulated at half the step (``step_check``: its values and their
    changes, ``inf`` where a value stops being finite).

    Returns ``{"draws", "set" (the fields ``verify_set`` changed), "settings": {"best" | baseline: the
    trial record of :func:`~quadswarm.tuning.study.evaluate`}, "step_check"}``."""
    from .. import limits
    from ..scenarios.loader import load_scenario, with_overrides
    has_draws = any(b.draws for b in base.batch or [])

    def more(sc):
        if space.verify_set:
            sc = with_overrides(sc, dict(space.verify_set), allow_large=True)   # the draws below may shrink it
        if draws is not None and any(b.draws for b in sc.batch or []):
            # fresh draws: seeds after the ones the search used (draw d of a block has seed `seed + d`)
            blocks = [b.model_dump(mode="json") for b in sc.batch]
            for b in blocks:
                if b.get("draws"):
                    b["draws"]["seed"] += b["draws"]["count"]
                    b["draws"]["count"] = int(draws)
            sc = with_overrides(sc, {"batch": blocks}, allow_large=True)
        limits.check(sc, allow_large=allow_large)
        return sc
    rows = {"best": more(load_scenario(best_yaml, allow_large=True))} if best_yaml is not None else {}
    for lab, v in space.baselines.items():
        rows[lab] = more(tuned(base, baseline_patches(v), allow_large) if v else base)
    settings = {lab: evaluate(sc, space) for lab, sc in rows.items()}
    out: dict[str, Any] = {"draws": draws if has_draws else None, "set": sorted(space.verify_set),
                           "settings": settings}
    if "best" in rows:
        # the step check: the best setting at half the step, value by value
        half = evaluate(rows["best"], space, runs=halved_step_runs(rows["best"]))
        a = [*settings["best"]["values"], *settings["best"]["report"]]
        b = [*half["values"], *half["report"]]
        changes = [float(y - x) if math.isfinite(x) and math.isfinite(y) else (0.0 if x == y else math.inf)
                   for x, y in zip(a, b, strict=True)]
        out["step_check"] = {"values": half["values"], "constraints": half["constraints"], "report": half["report"],
                             "changes": changes}
    return out


def _plot(space: Space, res: TuneResult, best, path: Path) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    comp = [t for t in res.trials if t.values is not None]
    fig, ax = plt.subplots(figsize=(6.0, 4.5), layout="constrained")
    if len(space.objectives) >= 2:
        front = {t.number for t in pareto_front(res.trials, res.directions)}
        for fe, mk, lab in ((False, "x", "infeasible"), (True, "o", "feasible")):
            pts = [t for t in comp if feasible(t) == fe and t.number not in front]
            ax.scatter([t.values[0] for t in pts], [t.values[1] for t in pts], marker=mk, s=18, alpha=0.6,
                       label=lab)
        fr = sorted((t for t in comp if t.number in front), key=lambda t: t.values[0])
        ax.plot([t.values[0] for t in fr], [t.values[1] for t in fr], "o-", color="C3", label="Pareto front")
        if best is not None:
            ax.scatter([best.values[0]], [best.values[1]], marker="*", s=200, color="k", zorder=5, label="best")
        ax.set_xlabel(space.objectives[0].label)
        ax.set_ylabel(space.objectives[1].label)
    else:
        ks = list(range(len(res.trials)))
        vals = [t.values[0] if t.values is not None else math.nan for t in res.trials]
        ok = [feasible(t) for t in res.trials]
        ax.scatter([k for k, f in zip(ks, ok, strict=True) if f], [v for v, f in zip(vals, ok, strict=True) if f],
                   s=18, label="feasible")
        ax.scatter([k for k, f in zip(ks, ok, strict=True) if not f],
                   [v for v, f in zip(vals, ok, strict=True) if not f], marker="x", s=18, label="infeasible")
        sign = 1.0 if res.directions[0] == "minimize" else -1.0
        run, best_so_far = math.inf, []
        for v, f in zip(vals, ok, strict=True):
            if f and math.isfinite(v):
                run = min(run, sign * v)
            best_so_far.append(sign * run if math.isfinite(run) else math.nan)
        ax.step(ks, best_so_far, where="post", color="C3", label="best feasible so far")
        ax.set_xlabel("trial")
        ax.set_ylabel(space.objectives[0].label)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    atomic_write(path, lambda p: fig.savefig(p, format="png", dpi=120))
    plt.close(fig)
    return path


def _fmt(v) -> str:
    if v is None:
        return "-"
    v = float(v)
    if not math.isfinite(v):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
    return f"{v:.4g}"


def write_outputs(space: Space, res: TuneResult, out: str | Path, *, scenario_name: str,
                  verify_draws: int | None = None) -> dict[str, Any]:
    """Write the files of a tuning run (module docstring) and return the summary (``tune.json``)."""
    from ..scenarios.loader import scenario_to_yaml
    out = Path(out)
    atomic_write(out / "trials.csv", lambda p: p.write_text(trials_csv(space, res)))
    best = best_trial(res.trials, res.directions)
    thr = [t.user_attrs["runs_per_s"] for t in res.trials if t.user_attrs.get("runs_per_s")]
    summary: dict[str, Any] = {
        "scenario": scenario_name, "fingerprint": res.fingerprint, "trials": len(res.trials),
        "computed_now": res.computed, "resumed": res.resumed, "interrupted": res.interrupted,
        "feasible_trials": sum(feasible(t) for t in res.trials),
        "objectives": [o.label for o in space.objectives], "directions": res.directions,
        "constraints": [c.label for c in space.constraints], "report": [m.label for m in space.report],
        "sampler": space.sampler.model_dump(),
        "runs_per_trial": next((t.user_attrs["runs"] for t in res.trials if t.user_attrs.get("runs")), None),
        "median_runs_per_s": sorted(thr)[len(thr) // 2] if thr else None,
        "pareto_front": [{"trial": res.trials.index(t), "values": list(t.values)}
                         for t in pareto_front(res.trials, res.directions)],
        "best": None}
    evaluated = [t for t in res.trials if t.user_attrs.get("constraints") is not None]
    summary["constraint_record"] = [
        {"constraint": c.label, "held": sum(t.user_attrs["constraints"][i] <= 0 for t in evaluated),
         "best": min((t.user_attrs["constraints"][i] for t in evaluated), default=None)}
        for i, c in enumerate(space.constraints)]
    if evaluated and space.constraints:
        near = min(evaluated, key=lambda t: (max(t.user_attrs["constraints"]), t.number))
        summary["closest"] = {"trial": res.trials.index(near), "violation": max(near.user_attrs["constraints"]),
                              "params": _params(space, near), "constraints": near.user_attrs["constraints"],
                              "values": list(near.values) if near.values is not None else None}
    files = [out / "trials.csv"]
    if best is not None:
        params = _params(space, best)
        patches = patches_of(space, params)
        best_s = tuned(res.scenario, patches, allow_large=True)   # the setting of a trial that ran
        header = (f"# quadswarm tune: the best setting found for {scenario_name} (trial {res.trials.index(best)} of "
                  f"{len(res.trials)}), as patches of the scenario searched.\n")
        atomic_write(out / "best.yaml", lambda p: p.write_text(header + scenario_to_yaml(best_s)))
        arg = _set_argument([p.model_dump(mode="json") for p in (res.scenario.patches or [])] + patches)
        atomic_write(out / "best-set.txt", lambda p: p.write_text(arg + "\n"))
        summary["best"] = {"trial": res.trials.index(best), "params": params, "values": list(best.values),
                           "constraints": best.user_attrs.get("constraints"),
                           "report": best.user_attrs.get("report") or [], "patches": patches,
                           "set_argument": arg}
        files += [out / "best.yaml", out / "best-set.txt"]
    if (best is not None and (verify_draws is not None or space.verify_set)) or space.baselines:
        summary["verify"] = verify(space, out / "best.yaml" if best is not None else None, res.scenario,
                                   verify_draws, res.allow_large)
        write_json(summary["verify"], out / "verify.json")
        files.append(out / "verify.json")
    name = "pareto.png" if len(space.objectives) >= 2 else "history.png"
    if res.trials and any(t.values is not None for t in res.trials):
        files.append(_plot(space, res, best, out / name))
    write_json(summary, out / "tune.json")
    text = report_section(space, summary, name)
    atomic_write(out / "report.md", lambda p: p.write_text(text))
    files += [out / "tune.json", out / "report.md"]
    summary["files"] = [str(f) for f in files]
    return summary


def report_section(space: Space, summary: dict[str, Any], figure: str, level: int = 2) -> str:
    """A markdown section: the search, the best setting, and the re-simulation against the baselines."""
    h = "#" * level
    lines = [f"{h} Tuning {summary['scenario']}", ""]
    if space.description:
        lines += [" ".join(space.description.split()), ""]
    objs = "; ".join(f"{d} {o}" for o, d in zip(summary["objectives"], summary["directions"], strict=True))
    lines += [f"- {summary['trials']} trials ({summary['feasible_trials']} feasible), sampler "
              f"{summary['sampler']['name']} (seed {summary['sampler']['seed']}); {summary['runs_per_trial']} runs per "
              f"trial, median {_fmt(summary['median_runs_per_s'])} runs/s.",
              f"- Objectives: {objs}.",
              f"- Constraints: {'; '.join(summary['constraints']) or 'none'}.", ""]
    best = summary.get("best")
    if best is None:
        lines += ["**No feasible trial**: no setting found satisfies every constraint.", ""]
    else:
        lines += [f"Best setting (trial {best['trial']}):", "", "| parameter | value |", "|---|---|"]
        lines += [f"| `{k}` | {v} |" for k, v in best["params"].items()]
        lines += ["", f"Use it: `quadswarm run best.yaml`, or on the scenario as searched (the space's `set`, "
                  f"`only`, `draws` applied) `--set {shlex.quote(best['set_argument'])}`.", ""]
    ver = summary.get("verify")
    if ver:
        cols = [*summary["objectives"], *summary["constraints"], *summary["report"]]
        changed = f"; changed for it: {', '.join(ver['set'])}" if ver.get("set") else ""
        what = "The best setting re-simulated from `best.yaml`, and the baselines" if best is not None else \
            "The baselines"
        lines += [f"{what} (draws per block: {ver['draws'] or 'as searched'}{changed}):", "",
                  "| setting | runs | diverged | " + " | ".join(cols) + " | feasible |",
                  "|---|---|---|" + "---|" * len(cols) + "---|"]
        if best is not None:
            lines.append(f"| search (trial {best['trial']}) | {summary['runs_per_trial']} | - | "
                         + " | ".join(_fmt(v) for v in [*best["values"], *(best["constraints"] or []),
                                                         *best["report"]]) + " | yes |")
        for lab, r in ver["settings"].items():
            lines.append(f"| {lab} | {r['runs']} | {r['diverged']} | "
                         + " | ".join(_fmt(v) for v in [*r["values"], *r["constraints"], *r["report"]])
                         + f" | {'yes' if r['feasible'] else 'no'} |")
        sc = ver.get("step_check")
        if sc is not None:
            lines.append("| best, half the step | " + f"{ver['settings']['best']['runs']} | - | "
                         + " | ".join(_fmt(v) for v in [*sc["values"], *sc["constraints"], *sc["report"]]) + " | "
                         + ("yes" if all(c <= 0 for c in sc["constraints"]) else "no") + " |")
        lines += ["", "Constraint columns: the value minus its bound (<= 0 holds)"
                  + ("; the last columns are reported, not optimised." if summary["report"] else ".")]
        if sc is not None:
            names = [*summary["objectives"], *summary["report"]]
            lines += ["Step check, the change at half the step: " + "; ".join(
                f"{n} {_fmt(c)}" for n, c in zip(names, sc["changes"], strict=True))
                + " (settling times are read on the 100 Hz record samples: 0.01 s is one sample)."]
        lines.append("")
    if summary.get("constraints") and summary.get("closest"):
        lines += ["How often each constraint held (value minus bound, <= 0 holds; best: the lowest any trial reached):",
                  "", "| constraint | trials where it held | best value |", "|---|---|---|"]
        for c in summary["constraint_record"]:
            lines.append(f"| {c['constraint']} | {c['held']} of {summary['trials']} | {_fmt(c['best'])} |")
        lines.append("")
        if best is None:
            lines += [f"Closest to feasible: trial {summary['closest']['trial']}, its largest violation "
                      f"{_fmt(summary['closest']['violation'])}.", ""]
    lines += [f"![{figure}]({figure})", ""]
    return "\n".join(lines)

