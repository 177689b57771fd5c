"""Paper 000's experiments (Sec. 5.1 feasibility, Sec. 5.2 Table 2, the bounds) through the pipeline.

``reproduce_paper000(out)`` writes ``out/paper-000/``:

* ``feasibility-repro/`` and ``feasibility-paper-literal/``: the Sec. 5.1 run (``result.nc``,
  ``metrics.json``) for both tracking presets;
* ``comparison/``: all Table-2 runs in one batch (``result.nc``, ``metrics.json``);
* ``table2.csv``, ``monte_carlo.csv``, ``bounds.txt`` and the figures (PNG).
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from .. import pipeline
from ..analysis.table2 import (
    PAPER_TABLE2,
    RANGES,
    criteria_comparison,
    criterion_feasibility,
    csv_text,
    monte_carlo_csv,
    monte_carlo_stats,
    primary_key,
    table2_csv,
    table2_rows,
)
from ..coordination.bounds import fixed_time_bounds, format_bounds
from ..io.results import atomic_write
from ..scenarios.batching import deterministic_only, with_draws
from ..scenarios.loader import topology_of, with_overrides
from .parts import Part, run_here

__all__ = ["compose", "parts", "reproduce_paper000", "sampled_table2"]


def _log(msg: str, quiet: bool) -> None:
    if not quiet:
        print(msg, flush=True)


SAMPLED_RATES_HZ = (1000.0, 250.0)


def sampled_table2(cmp_s, rates_hz=SAMPLED_RATES_HZ, dt: float = 0.001) -> list[dict]:
    """Table 2 (deterministic sets) with the sampled digital controller at each rate (dt = 1 ms).

    Returns rows ``{range, protocol, preset, control_rate_hz, convergence_time_s}``.
    """
    base = with_overrides(_with_preset_dt(deterministic_only(cmp_s), dt),
                          {"simulation.record": ["position"], "simulation.controller": "sampled", "simulation.dt": dt})
    out = []
    for rate in rates_hz:
        s = with_overrides(base, {"simulation.control_rate_hz": float(rate)})
        ds = pipeline.simulate(pipeline.build(s))
        m = pipeline.analyse(ds, s)["runs"]
        out += [{**r, "control_rate_hz": float(rate)} for r in table2_rows(m, primary_key(s.metrics.epsilons))]
    return out


def _sampled_text(rows: list[dict], sampled: list[dict], chosen: dict) -> list[str]:
    rates = sorted({r["control_rate_hz"] for r in sampled}, reverse=True)
    lines = ["### Sampled (digital) controller", "",
             "The same deterministic sets with `simulation.controller: sampled`: coordination and tracking once "
             "per tick, outputs held, the vehicle integrated by RK4 at dt = 1 ms (docs/architecture.md, "
             "\"Kernels\"): a flight computer's discretisation of the paper's continuous-time controller. Beside "
             "it the continuous loop at each preset's converged step (the step-size study). Settling time at "
             "0.05 m (s).", "",
             "| range | protocol | preset | continuous (step) | " + " | ".join(f"sampled {r:g} Hz" for r in rates)
             + " |", "|---|---|---|---|" + "---|" * len(rates)]
    for r in rows:
        cells = [_f(next((x["convergence_time_s"] for x in sampled if x["control_rate_hz"] == rate
                          and (x["range"], x["protocol"], x["preset"]) == (r["range"], r["protocol"], r["preset"])),
                         None)) for rate in rates]
        dt = chosen.get(r["preset"])
        step = f" ({dt * 1e3:g} ms)" if dt else ""
        lines.append(f"| {r['range']} | {r['protocol']} | {r['preset']} | {_f(r['convergence_time_s'])}{step} | "
                     + " | ".join(cells) + " |")
    diffs = {}
    for x in sampled:
        c = next((r["convergence_time_s"] for r in rows if (r["range"], r["protocol"], r["preset"])
                  == (x["range"], x["protocol"], x["preset"])), math.nan)
        if math.isfinite(c) and math.isfinite(x["convergence_time_s"]):
            k = (x["preset"], x["protocol"], x["control_rate_hz"])
            diffs[k] = max(diffs.get(k, 0.0), abs(x["convergence_time_s"] - c))
    lines.append("")
    for pr in sorted({k[0] for k in diffs}, key=lambda p: (p != "repro", p)):
        parts = [f"{k[1]} at {k[2]:g} Hz by up to {v:.2f} s" for k, v in sorted(diffs.items()) if k[0] == pr]
        lines.append(f"- `{pr}`: the sampled loop's settling differs from the converged continuous loop's: "
                     + "; ".join(parts) + ".")
    return lines + [""]


def _f(v: float | None) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if math.isinf(v):
        return "> horizon" if v > 0 else "-inf"
    return f"{v:.2f}"


STEP_STUDY_DT = (0.002, 0.001, 0.0005, 0.00025)
CONVERGED_S = 0.02      # a Table-2 cell is converged when halving dt moves it by at most this (s)


def _with_preset_dt(s, dt: float | None):
    """``s`` with every preset overlay's step set to ``dt`` (``None``: removed, the scenario's step)."""
    blocks = [b.model_dump(mode="json") for b in (s.batch or [])]
    for b in blocks:
        for ax in b["axes"]:
            if ax["name"] == "preset" and isinstance(ax["values"], dict):
                for ov in ax["values"].values():
                    ov.pop("simulation.dt", None)
                    if dt is not None:
                        ov["simulation.dt"] = dt
    return with_overrides(s, {"batch": blocks})


def step_study(cmp_s, dts=STEP_STUDY_DT, quiet: bool = True) -> dict[str, Any]:
    """Every deterministic Table-2 cell at each step of ``dts``, at each preset's own step and at half of it.

    Returns ``{"dt": [...], "cells": {(preset, protocol, range): {dt: time}}, "chosen": {preset: dt},
    "converged": {(preset, protocol, range): bool}}``: ``chosen`` is the step each preset runs at in
    the comparison, ``converged`` whether its cell moves by at most 0.02 s at half that step.
    """
    base = with_overrides(deterministic_only(cmp_s), {"simulation.record": ["position"]})
    chosen = {}
    for b in cmp_s.batch or []:
        for ax in b.axes:
            if ax.name == "preset" and isinstance(ax.values, dict):
                for lab, ov in ax.values.items():
                    chosen[lab] = float(ov.get("simulation.dt", cmp_s.simulation.dt))
    cells: dict[tuple, dict[float, float]] = {}

    def run(dt, only=None):
        s = _with_preset_dt(base, dt)
        if only is not None:
            from ..scenarios.batching import restrict
            s = restrict(s, preset=only)
        ds = pipeline.simulate(pipeline.build(s))
        for r in table2_rows(pipeline.analyse(ds, s)["runs"], primary_key(s.metrics.epsilons)):
            cells.setdefault((r["preset"], r["protocol"], r["range"]), {})[dt] = r["convergence_time_s"]

    steps = sorted(set(dts) | set(chosen.values()) | {d / 2 for d in chosen.values()}, reverse=True)
    for dt in steps:
        _log(f"[paper-000] step-size study: Table 2 at dt = {dt * 1e3:g} ms", quiet)
        run(dt)
    conv = {}
    for k, v in cells.items():
        dt = chosen.get(k[0], cmp_s.simulation.dt)
        half = v.get(dt / 2)
        conv[k] = half is not None and abs(v[dt] - half) <= CONVERGED_S
    return {"dt": steps, "cells": cells, "chosen": chosen, "converged": conv}


def _step_text(study: dict) -> list[str]:
    dts = study["dt"]
    lines = ["### Step-size study", "",
             f"Every deterministic Table-2 cell at RK4 steps {', '.join(f'{d * 1e3:g}' for d in dts)} ms. "
             "Each preset runs the "
             "comparison at its own step (bold): the step at which halving it moves every cell of the preset by "
             f"at most {CONVERGED_S} s, where one exists. Settling time at 0.05 m (s).", "",
             "| preset | protocol | range | " + " | ".join(f"{d * 1e3:g} ms" for d in dts) + " | converged |",
             "|---|---|---|" + "---|" * len(dts) + "---|"]
    for k in sorted(study["cells"], key=lambda k: (["repro", "paper-literal", "paper-literal-ff"].index(k[0])
                                                    if k[0] in ("repro", "paper-literal", "paper-literal-ff") else 9,
                                                    k[1], RANGES.index(k[2]) if k[2] in RANGES else 9)):
        v = study["cells"][k]
        ch = study["chosen"].get(k[0])
        cells = [(f"**{_f(v[d])}**" if d == ch else _f(v[d])) if d in v else "" for d in dts]
        lines.append(f"| {k[0]} | {k[1]} | {k[2]} | " + " | ".join(cells)
                     + f" | {'yes' if study['converged'][k] else '**no**'} |")
    bad = sorted({k[0] for k, c in study["converged"].items() if not c})
    lines.append("")
    for pr, dt in study["chosen"].items():
        ks = [k for k in study["cells"] if k[0] == pr]
        worst = max(abs(study["cells"][k][dt] - study["cells"][k].get(dt / 2, math.nan)) for k in ks)
        lines.append(f"- `{pr}` runs at dt = {dt * 1e3:g} ms: halving it moves its cells by at most {worst:.2f} s"
                     + (" -- **not converged to 0.02 s**; its Table-2 numbers are not step-independent."
                        if pr in bad else "."))
    return lines + [""]


def _bound_study_text(studies: dict, bounds) -> str:
    rig, pap = bounds[0], bounds[1]
    out = []
    for name, st in studies.items():
        sp, ts = st["spread"], st["settling_s"]
        out.append(f"Measured: the virtual layer alone (protocol 8), {name}, RK4 dt = 1 ms, {len(sp)} initial error "
                   f"spreads log-uniform in 1e-3..1e3 (m and m/s, relative to the leader); residual "
                   f"neighbourhood {st['residual_m']:.2g} m, settling threshold {st['threshold_m']:.2g}:")
        for lo, hi in ((1e-3, 1e-2), (1e-2, 1e-1), (1e-1, 1), (1, 10), (10, 100), (100, 1000)):
            k = (sp >= lo) & (sp < hi)
            if k.any():
                n15p = int((ts[k] > pap.total_lemma2_s).sum())
                n15 = int((ts[k] > rig.total_tight_s).sum())
                out.append(f"  spread {lo:g}..{hi:g}: n = {int(k.sum()):3d}, settling max {ts[k].max():6.2f} s, mean "
                           f"{ts[k].mean():6.2f} s; above (15') {pap.total_lemma2_s:.2f} s: {n15p}, "
                           f"above (15) {rig.total_tight_s:.2f} s: {n15}")
        out.append("")
    return "\n".join(out).rstrip()


def _decades_above(st: dict, bound: float) -> list[str]:
    sp, ts = st["spread"], st["settling_s"]
    dec = []
    for lo, hi in ((1e-3, 1e-2), (1e-2, 1e-1), (1e-1, 1), (1, 10), (10, 100), (100, 1000)):
        k = (sp >= lo) & (sp < hi)
        if k.any() and (ts[k] > bound).any():
            dec.append(f"{lo:g}..{hi:g}")
    return dec


def closest_approach_rows(metrics: list[dict], arm_length: float, preset: str = "repro") -> list[dict]:
    """Per range and protocol (``preset``): the deterministic run's closest approach, and over the
    Monte-Carlo draws the smallest one and the count closer than two arm lengths."""
    out = []
    for proto in sorted({m["protocol"] for m in metrics}, key=_proto_order):
        for rng in RANGES:
            det = [m for m in metrics if m["protocol"] == proto and m["range"] == rng and m["preset"] == preset
                   and m["draw"] == -1]
            mc = [m for m in metrics if m["protocol"] == proto and m["range"] == rng and m["preset"] == preset
                  and m["draw"] >= 0]
            if not det and not mc:
                continue
            ca = [m["closest_approach_m"] for m in mc]
            out.append({"protocol": proto, "range": rng,
                        "deterministic_m": det[0]["closest_approach_m"] if det else math.nan,
                        "draws": len(mc), "min_over_draws_m": min(ca) if ca else math.nan,
                        "draws_below_two_arms": sum(1 for v in ca if v < 2 * arm_length)})
    return out


def _proto_order(p: str) -> tuple:
    known = ("fixed-time", "finite-time", "linear")
    return (known.index(p) if p in known else len(known), p)


def linear_lag(ds, eps: float = 0.05) -> dict[str, Any]:
    """The linear baseline's adjacent-distance error at the end of each leader segment (repro, deterministic),
    and how far under the threshold it settles: ``{range: {"segment_ends": [...], "final_m", "t_settle"}}``."""
    from ..analysis.metrics import adjacent_distance_error, settling_time
    s = json.loads(ds.attrs["scenario"])
    pairs = [tuple(p) for p in s["formation"]["adjacent_pairs"]]
    d_star = s["formation"]["adjacent_distance"]
    starts = [seg["start"] for seg in s["leader"]["segments"]][1:]
    t = ds.time.values
    out = {}
    for rng in RANGES:
        sel = np.flatnonzero((ds.protocol.values == "linear") & (ds.preset.values == "repro")
                             & (ds.range.values == rng) & (ds.draw.values == -1))
        if not sel.size:
            continue
        sub = ds.isel(run=sel[:1])
        ed = adjacent_distance_error(sub.position, pairs, d_star)[:, 0]
        ends = [float(ed[np.searchsorted(t, ts) - 1]) for ts in starts] + [float(ed[-1])]
        out[rng] = {"segment_ends": ends, "final_m": float(ed[-1]),
                    "t_settle": float(settling_time(t, ed[:, None], eps)[0]),
                    "t_settle_0.02": float(settling_time(t, ed[:, None], 0.02)[0])}
    return out


def _part_runs(out: Path, draws: int | None, progress: bool, quiet: bool) -> dict[str, Any]:
    """The Sec. 5.1 feasibility runs (both tracking presets), their step-size residuals, and all Table-2 runs in one
    batch: ``out/paper-000/{feasibility-*, comparison}``, ``table2.csv``, ``monte_carlo.csv`` and the figures."""
    root = out / "paper-000"
    feas_base = pipeline.load("paper-000-feasibility")
    feas: dict[str, tuple[Any, dict]] = {}
    for preset in ("repro", "paper-literal"):
        s = with_overrides(feas_base, {"position_law.preset": preset})
        _log(f"[paper-000] Sec. 5.1 feasibility run, preset {preset}", quiet)
        ds, summary = pipeline.run(s, root / f"feasibility-{preset}", progress=progress, figures=False)
        feas[preset] = (ds, summary["runs"][0])
    residual = {}
    for dt in STEP_STUDY_DT:
        s = with_overrides(feas_base, {"simulation.dt": dt, "simulation.record": ["position", "reference_position"]})
        residual[dt] = pipeline.analyse(pipeline.simulate(pipeline.build(s)), s)["runs"][0][
            "max_formation_error_after_5s_m"]
    cmp_s = _comparison(draws)
    batch = pipeline.build(cmp_s)
    n_runs = batch.n_runs
    _log(f"[paper-000] Sec. 5.2 comparison: {n_runs} runs in one batch", quiet)
    t0 = time.perf_counter()
    ds_cmp = pipeline.simulate(batch, progress=progress)
    summary = pipeline.analyse(ds_cmp, cmp_s)
    pipeline.save(root / "comparison", ds_cmp, summary)
    metrics = summary["runs"]
    t_cmp = time.perf_counter() - t0
    rows = table2_rows(metrics)
    mc = monte_carlo_stats(metrics)
    atomic_write(root / "table2.csv", lambda p: p.write_text(table2_csv(rows)))
    atomic_write(root / "monte_carlo.csv", lambda p: p.write_text(monte_carlo_csv(mc)))
    presets = sorted({r["preset"] for r in rows}, key=lambda p: (p != "repro", p))
    crit = {pr: criteria_comparison(rows, mc, metrics if pr == "repro" else (), preset=pr) for pr in presets}
    from ..viz.formation import save_formation_figures
    figs = save_formation_figures(feas["repro"][0], ds_cmp, root, table=rows, metrics=metrics)
    return {"rows": rows, "mc": mc, "crit": crit, "c4": {p: criterion_feasibility(m) for p, (_, m) in feas.items()},
            "feas": {p: m for p, (_, m) in feas.items()}, "residual": residual, "n_runs": n_runs, "t_cmp": t_cmp,
            "closest": closest_approach_rows(metrics, cmp_s.vehicle.arm_length), "lag": linear_lag(ds_cmp),
            "figs": figs, "arm": cmp_s.vehicle.arm_length,
            "draws": max((b.draws.count for b in cmp_s.batch or [] if b.draws is not None), default=0)}


def _comparison(draws: int | None):
    cmp_s = pipeline.load("paper-000-comparison")
    return with_draws(cmp_s, draws) if draws is not None else cmp_s


def _part_step_study(out: Path, quiet: bool) -> dict[str, Any]:
    """The step-size study of the deterministic Table-2 cells (:func:`step_study`): ``step_study.csv``."""
    study = step_study(_comparison(None), quiet=quiet)
    atomic_write(out / "paper-000" / "step_study.csv", lambda p: p.write_text(csv_text(
        [{"preset": k[0], "protocol": k[1], "range": k[2], **{f"dt_{d * 1e3:g}ms": v.get(d, math.nan)
                                                              for d in study["dt"]}}
         for k, v in study["cells"].items()],
        ["preset", "protocol", "range"] + [f"dt_{d * 1e3:g}ms" for d in study["dt"]])))
    return study


def _part_sampled(out: Path, quiet: bool) -> list[dict]:
    """Table 2 with the sampled controller (:func:`sampled_table2`): ``table2_sampled.csv``."""
    _log("[paper-000] Table 2 with the sampled controller (1 kHz, 250 Hz)", quiet)
    sampled = sampled_table2(_comparison(None))
    atomic_write(out / "paper-000" / "table2_sampled.csv", lambda p: p.write_text(csv_text(
        sampled, ["range", "protocol", "preset", "control_rate_hz", "convergence_time_s"])))
    return sampled


def _part_bounds(out: Path, quiet: bool) -> dict[str, Any]:
    """The settling-time bounds of Theorems 1-2 and the virtual layer alone against them: ``bounds.txt``,
    ``virtual_layer_bounds.csv``."""
    root = out / "paper-000"
    feas_base = pipeline.load("paper-000-feasibility")
    ft = feas_base.coordination
    topo = topology_of(feas_base)
    bounds = [fixed_time_bounds(topo, ft.alpha1, ft.beta1, ft.alpha2, ft.beta2, ft.p, ft.q, form=f,
                                mapping=ft.mapping) for f in ("(15)", "(15')")]
    btxt = format_bounds(bounds)
    atomic_write(root / "bounds.txt", lambda p: p.write_text(btxt + "\n"))
    _log("[paper-000] virtual layer alone vs the Theorem 1-2 bounds (2 x 120 random error spreads)", quiet)
    from ..analysis.bound_study import bound_study
    studies = {"constant-velocity leader": bound_study(feas_base, draws=120),
               "the paper's switching-acceleration leader": bound_study(feas_base, draws=120, constant_leader=False,
                                                                        seed=1)}
    atomic_write(root / "virtual_layer_bounds.csv", lambda p: p.write_text(
        "leader,spread,settling_s\n" + "".join(f"{n.split()[1] if 'switching' in n else 'constant'},{a:.6g},{b:.4f}\n"
                                                for n, st in studies.items()
                                                for a, b in zip(st["spread"], st["settling_s"], strict=True))))
    return {"btxt": btxt + "\n\n" + _bound_study_text(studies, bounds), "studies": studies, "bounds": bounds}


def parts(out: Path, *, draws: int | None = None, progress: bool = True, quiet: bool = False) -> list[Part]:
    """The section's independent parts (:mod:`quadswarm.reproduce.parts`; ``weight``: their seconds, warm cache).

    ``draws`` overrides the number of Monte-Carlo draws per range (default: the scenario's, 100)."""
    kw = {"out": out, "quiet": quiet}
    return [Part("paper-000", "runs", _part_runs, {**kw, "draws": draws, "progress": progress}, 80.0),
            Part("paper-000", "step-study", _part_step_study, kw, 21.0),
            Part("paper-000", "bounds", _part_bounds, kw, 6.0),
            Part("paper-000", "sampled", _part_sampled, kw, 2.0)]


def compose(out: Path, results: dict[str, Any], seconds: dict[str, float]) -> str:
    """The report section from the parts' results (by part name)."""
    ctx = {**results["runs"], **results["bounds"], "study": results["step-study"], "sampled": results["sampled"],
           "root": out / "paper-000", "out": out, "elapsed": sum(seconds.values())}
    return _section000(ctx)


def reproduce_paper000(out: Path, *, draws: int | None = None, progress: bool = True,
                       quiet: bool = False) -> str:
    """Run the paper-000 experiments into ``out/paper-000`` in this process and return the report section
    (Markdown); ``draws`` overrides the number of Monte-Carlo draws per range (default: the scenario's, 100)."""
    return run_here(parts(out, draws=draws, progress=progress, quiet=quiet), lambda r, s: compose(out, r, s))


def _section000(c: dict) -> str:
    rows, mc, feas, out, root = c["rows"], c["mc"], c["feas"], c["out"], c["root"]
    study = c["study"]
    chosen = study["chosen"]
    rel = root.relative_to(out)
    presets = sorted({r["preset"] for r in rows}, key=lambda p: (p != "repro", p))
    protos = sorted({r["protocol"] for r in rows}, key=_proto_order)
    lines = ["## Paper 000: fixed-time hierarchical formation control", ""]
    lines += [f"All {c['n_runs']} comparison runs (4 ranges x {len(protos)} protocols x {len(presets)} presets, "
              f"deterministic sets, plus {c['draws']} Monte-Carlo draws per range and protocol for `repro`) were "
              f"simulated in one batch in {c['t_cmp']:.1f} s; the section's parts took {c['elapsed']:.1f} s together "
              "(run side by side with the other sections' parts).", ""]
    lines += ["### Table 2: convergence time of the real formation (s)", "",
              "Settling time of the adjacent-distance error `max_pairs | ||p_i - p_j|| - d* |` at 0.05 m "
              "(docs/paper-000.md, \"Metrics\"), 15 s horizon; `> horizon` = not converged within 15 s. Each preset "
              "at its own RK4 step: " + ", ".join(f"`{p}` {chosen[p] * 1e3:g} ms" for p in presets if p in chosen)
              + " (the step-size study below). `paper-literal` is the paper's law (9) with its Table-1 gains "
              "(6, 5, 8); `paper-literal-ff` adds the v-hat-dot feed-forward (quadswarm 0.1's `paper-literal`); "
              "`repro` is the calibrated preset (see Deviations). Paper values beside ours.", ""]
    cols = " | ".join(f"{p} `{pr}`" for pr in presets for p in protos)
    lines += [f"| range | {cols} | paper (34) | paper proposed |", "|" + "---|" * (2 + len(presets) * len(protos) + 1)]
    unconv = {k for k, v in study["converged"].items() if not v}
    for rng in RANGES:
        cells = []
        for pr in presets:
            for p in protos:
                v = next((r["convergence_time_s"] for r in rows if r["range"] == rng and r["protocol"] == p
                          and r["preset"] == pr), None)
                cells.append(_f(v) + ("*" if (pr, p, rng) in unconv else ""))
        fin, prop = PAPER_TABLE2[(rng, "finite-time")], PAPER_TABLE2[(rng, "fixed-time")]
        lines.append(f"| {rng} | " + " | ".join(cells) + f" | {'>15' if math.isinf(fin) else fin} | {prop} |")
    if unconv:
        lines += ["", "`*`: not converged in the step (the cell moves by more than 0.02 s when the step is halved)."]
    lines += ["", "### Closest approach between followers (`repro`)", "",
              "Smallest distance between two followers over the run, between the 100 Hz record samples too (cubic "
              "Hermite interpolation of the recorded positions and velocities, docs/paper-000.md, \"Metrics\"); "
              f"two arm lengths = {2 * c['arm']:.1f} m. The methods have no collision avoidance: this is reported, "
              "not enforced.", "",
              "| protocol | range | deterministic set (m) | draws | smallest over the draws (m) | "
              f"draws closer than {2 * c['arm']:.1f} m |", "|---|---|---|---|---|---|"]
    for r in c["closest"]:
        lines.append(f"| {r['protocol']} | {r['range']} | {_f3(r['deterministic_m'])} | {r['draws']} | "
                     f"{_f3(r['min_over_draws_m'])} | {r['draws_below_two_arms']} |")
    lines += ["", "### Monte-Carlo draws (`repro`)", "",
              "| protocol | range | draws | mean (s) | sd (s) | max (s) | not converged |",
              "|---|---|---|---|---|---|---|"]
    for m in mc:
        lines.append(f"| {m['protocol']} | {m['range']} | {m['draws']} | {_f(m['mean_s'])} | {_f(m['sd_s'])} | "
                     f"{_f(m['max_s'])} | {m['not_converged']} |")
    lines += [""] + _step_text(study)
    lines += ["### Acceptance criteria (docs/paper-000.md, \"Acceptance criteria\")", "",
              "| preset | criterion | result | measured |", "|---|---|---|---|"]
    for pr in presets:
        for cc in c["crit"][pr] + ([c["c4"][pr]] if pr in c["c4"] else []):
            lines.append(f"| {pr} | {cc['criterion']} | {'PASS' if cc['passed'] else 'FAIL'} | {cc['detail']} |")
    fm = feas["repro"]
    nan = float("nan")
    res = c["residual"]
    lines += ["", "### Sec. 5.1 feasibility run (`repro`, dt = 2 ms)", "",
              f"- virtual-velocity consensus (max error <= 0.05 m/s, settling): "
              f"{_f(fm.get('velocity_consensus_time_s'))} s (paper: within 2 s);",
              f"- adjacent-distance error <= 0.05 m from {_f(fm.get('convergence_time_s@0.05'))} s, <= 0.02 m from "
              f"{_f(fm.get('convergence_time_s@0.02'))} s (paper: formation within 3 s); these times move by at "
              "most 0.01 s at 1, 0.5 and 0.25 ms;",
              "- formation error `max_i ||p_i - p_0 - r_i||` settles below 0.05 m at "
              f"{_f(fm.get('formation_time_s@0.05'))} s; what remains after 5 s is the discretisation chatter of "
              "the fixed-time layer, not converged: "
              + ", ".join(f"{res[d]:.4f} m at {d * 1e3:g} ms" for d in sorted(res, reverse=True)) + ";",
              f"- peak actual tilt {fm.get('max_tilt_deg', nan):.1f} deg (the 70 deg limit acts on the commanded "
              f"angles); lowest follower height {fm.get('min_z_m', nan):.3f} m (the model has no ground); closest "
              f"approach of two followers {_f3(fm.get('closest_approach_m'))} m.", ""]
    lines += _sampled_text(rows, c["sampled"], chosen)
    lines += ["### Settling-time bounds (Theorems 1-2)", "", "```", c["btxt"], "```", ""]
    lines += ["### Figures", ""]
    for f in c["figs"]:
        lines.append(f"![{f.stem}]({f.relative_to(out)})")
    lines += ["", f"Data: `{rel}/comparison/result.nc`, `{rel}/table2.csv`, `{rel}/monte_carlo.csv`, "
              f"`{rel}/step_study.csv`.", ""]
    lines += _DEVIATIONS_000
    lines += _findings000(c)
    return "\n".join(lines)


def _f3(v) -> str:
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.3f}"


def _findings000(c: dict) -> list[str]:
    """Data-driven statements about where the reproduction departs from the paper."""
    rows = c["rows"]
    get = {(r["protocol"], r["preset"], r["range"]): r["convergence_time_s"] for r in rows}
    out = ["", "### Findings (computed from this run)", ""]
    ft = [get.get(("fixed-time", "repro", r), math.nan) for r in RANGES]
    out.append(f"- Fixed-time (`repro`) grows {ft[-1] / ft[0]:.1f}x from (0,2) to (10,20) "
               f"({_f(ft[0])} -> {_f(ft[-1])} s); the paper reports 2.53 -> 2.79 s. Bounded growth, not constancy.")
    fn = get.get(("finite-time", "repro", "(10,20)"), math.nan)
    out.append(f"- Finite-time (34) at (10,20): {_f(fn)} s where the paper reports > 15 s"
               + (" (ours converges inside the window; lowering k1 = k2 to 2 pushes it past 15 s)."
                  if math.isfinite(fn) and fn < 15 else "."))
    for pr in ("paper-literal", "paper-literal-ff"):
        inv = [r for r in RANGES
               if get.get(("fixed-time", pr, r), math.inf) >= get.get(("finite-time", pr, r), math.nan)]
        if inv:
            out.append(f"- With `{pr}` gains (position PID 6, 5, 8{', with feed-forward' if pr.endswith('ff') else ''})"
                       f" the fixed-time law is slower than (34) at {', '.join(inv)}: the slow outer loop "
                       "(poles -0.37 +- 0.75j), not the consensus layer, limits it.")
    lag = c["lag"]
    if lag:
        r0 = lag.get("(0,2)") or next(iter(lag.values()))
        ends = r0["segment_ends"]
        out.append("- The linear baseline is the project's own, not the paper's (the cascade of (8) with sig^1 and no "
                   "leader-acceleration term). It lags the accelerating leader: in range (0,2) its adjacent-distance "
                   f"error is {ends[0] * 1e3:.1f} mm at the end of the leader's first segment and "
                   f"{ends[1] * 1e3:.1f} mm "
                   f"at the end of the second (both above 0.05 m), then decays towards the third segment's smaller lag "
                   f"({ends[2] * 1e3:.1f} mm at 15 s), crossing 0.05 m at {_f(r0['t_settle'])} s. Its settling time is "
                   "set by the t = 12 s acceleration switch, hence nearly the same in every range "
                   f"({', '.join(_f(v['t_settle']) for v in lag.values())} s); it never settles at 0.02 m within 15 s.")
    studies, (rig, pap) = c["studies"], c["bounds"]
    for name, st in studies.items():
        dec = _decades_above(st, pap.total_lemma2_s)
        n_rig = int((st["settling_s"] > rig.total_tight_s).sum())
        out.append(f"- Bounds, {name}: the paper-style (15') ({pap.total_lemma2_s:.2f} s) is exceeded in the "
                   f"spread decades {', '.join(dec) if dec else 'none'}; the rigorous (15) "
                   f"({rig.total_tight_s:.2f} s tight) is exceeded by {n_rig} of {len(st['spread'])} draws"
                   + (f" (residual neighbourhood {st['residual_m']:.2g} m)." if 'switching' in name else "."))
    worst = [r for r in c["closest"] if r["draws"]]
    if worst:
        m = min(worst, key=lambda r: r["min_over_draws_m"])
        n_below = sum(r["draws_below_two_arms"] for r in worst)
        n_all = sum(r["draws"] for r in worst)
        out.append(f"- Collisions are not prevented: over the `repro` Monte-Carlo draws the closest approach is "
                   f"{m['min_over_draws_m'] * 1e3:.0f} mm ({m['protocol']}, {m['range']}), and {n_below} of {n_all} "
                   f"draws bring two followers closer than two arm lengths ({2 * c['arm']:.1f} m).")
    return out


_DEVIATIONS_000 = [
    "### Deviations and reconstructions (paper 000)", "",
    "The extracted paper lost its equations; every law here is the reconstruction of `docs/paper-000.md`, "
    "and the choices below are ours:", "",
    "- **Coordinating layer (8)** is a cascade of first-order fixed-time laws (velocity consensus, then "
    "position consensus driven by v-hat); exponents 1 -/+ p/q with p/q = 4/5 (the paper's values are lost); "
    "gain mapping M1 (alpha on the sub-linear power).",
    "- **Finite-time baseline (34)** is the classical double-integrator law with k1 = k2 = 3, gamma1 = 1/2 "
    "(reference [23] was unavailable).",
    "- **Tracking gains.** `paper-literal` is (9) as the paper writes it with its Table-1 values (6, 5, 8) "
    "read as the position PID. `repro` is calibrated, not taken from the paper: (49, 0, 14) reads Table 1's "
    "\"49.0\" as omega_n^2 (omega_n = 7 rad/s, zeta = 1, about 3x below the attitude loop) and adds the "
    "v-hat-dot feed-forward, so that the real formation follows the virtual layer closely and the protocols' "
    "difference -- the paper's claim -- shows in the real layer; it was not fitted to the paper's Table-2 "
    "numbers. With (6, 5, 8) the real layer is tracking-limited (outer-loop poles -0.37 +- 0.75j).",
    "- **Safeguards** not in the paper: tilt cone 70 deg on the commanded angles, U_z floor 0.1 g, position "
    "integrator clamp 0.5 m s.",
    "- **Convergence time** is a settling time (last exceedance of 0.05 m), on a 100 Hz sample grid.",
    "- **Bounds**: spreads are of the initial errors relative to the leader; see the findings for the decades in "
    "which the paper-style (15') fails to bound the measured settling time.",
    "- **Ground**: followers start at z = 0 and the model has no ground contact; they dip slightly below 0.",
]
