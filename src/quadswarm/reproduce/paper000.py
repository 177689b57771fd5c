"""Paper 000's experiments (Sec. 5.1 feasibility, Sec. 5.2 Table 2, the bounds) through the pipeline.

``reproduce_paper000(out)`` writes ``out/paper-000/``:

* ``feasibility-repro/`` and ``feasibility-paper-literal/``: the Sec. 5.1 run (``result.nc``,
  ``metrics.json``) for both tracking presets;
* ``comparison/``: all Table-2 runs in one batch (``result.nc``, ``metrics.json``);
* ``table2.csv``, ``monte_carlo.csv``, ``bounds.txt`` and the figures (PNG).
"""

from __future__ import annotations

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

__all__ = ["reproduce_paper000", "sampled_table2"]


def _log(msg: str, quiet: bool) -> None:
    if not quiet:
        print(msg, flush=True)


SAMPLED_RATES_HZ = (1000.0, 250.0)


def sampled_table2(cmp_s, rates_hz=SAMPLED_RATES_HZ, dt: float = 0.001) -> list[dict]:
    """Table 2 (deterministic sets) with the sampled digital controller at each rate (dt = 1 ms).

    Returns rows ``{range, protocol, preset, control_rate_hz, convergence_time_s}``.
    """
    base = with_overrides(deterministic_only(cmp_s), {"simulation.record": ["position"],
                                                      "simulation.controller": "sampled", "simulation.dt": dt})
    out = []
    for rate in rates_hz:
        s = with_overrides(base, {"simulation.control_rate_hz": float(rate)})
        ds = pipeline.simulate(pipeline.build(s))
        m = pipeline.analyse(ds, s)["runs"]
        out += [{**r, "control_rate_hz": float(rate)} for r in table2_rows(m, primary_key(s.metrics.epsilons))]
    return out


def _sampled_text(rows: list[dict], sampled: list[dict]) -> list[str]:
    rates = sorted({r["control_rate_hz"] for r in sampled}, reverse=True)
    lines = ["### Sampled (digital) controller", "",
             "The same deterministic sets with `simulation.controller: sampled` (coordination and tracking once "
             "per tick, outputs held, dt = 1 ms; docs/architecture.md): a flight computer's discretisation of "
             "the paper's continuous-time controller. Settling time at 0.05 m (s).", "",
             "| range | protocol | preset | continuous | " + " | ".join(f"sampled {r:g} Hz" for r in rates) + " |",
             "|---|---|---|---|" + "---|" * len(rates)]
    for r in rows:
        cells = [_f(next((x["convergence_time_s"] for x in sampled if x["control_rate_hz"] == rate
                          and (x["range"], x["protocol"], x["preset"]) == (r["range"], r["protocol"], r["preset"])),
                         None)) for rate in rates]
        lines.append(f"| {r['range']} | {r['protocol']} | {r['preset']} | {_f(r['convergence_time_s'])} | "
                     + " | ".join(cells) + " |")
    return lines + [""]


def _study_text(study: dict, bounds) -> str:
    sp, ts = study["spread"], study["settling_s"]
    rig, pap = bounds[0], bounds[1]
    lines = ["Measured: virtual layer alone (protocol 8, constant-velocity leader, RK4 dt = 1 ms, settling "
             "threshold 1e-2), 120 initial states with log-uniform spread 1e-3..1e3 m:"]
    for lo, hi in ((1e-3, 1e-1), (1e-1, 1), (1, 10), (10, 100), (100, 1000)):
        k = (sp >= lo) & (sp < hi)
        if k.any():
            lines.append(f"  spread {lo:g}..{hi:g} m: n = {int(k.sum()):3d}, settling max {ts[k].max():6.2f} s, "
                         f"mean {ts[k].mean():6.2f} s")
    lines.append(f"  max over all draws {ts.max():.2f} s; (15) tight bound {rig.total_tight_s:.2f} s: "
                 f"{int((ts > rig.total_tight_s).sum())} draws exceed it; (15') {pap.total_lemma2_s:.2f} s: "
                 f"{int((ts > pap.total_lemma2_s).sum())} draws exceed it.")
    return "\n".join(lines)


def _f(v: float | None) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if math.isinf(v):
        return "> horizon" if v > 0 else "-inf"
    return f"{v:.2f}"


def reproduce_paper000(out: Path, *, draws: int | None = None, progress: bool = True,
                       quiet: bool = False) -> str:
    """Run the paper-000 experiments into ``out/paper-000`` and return the report section (Markdown).

    Parameters
    ----------
    out
        Output directory.
    draws
        Override the number of Monte-Carlo draws per range (default: the scenario's, 100).
    """
    t_start = time.perf_counter()
    root = out / "paper-000"
    root.mkdir(parents=True, exist_ok=True)
    feas_base = pipeline.load("paper-000-feasibility")
    feas: dict[str, tuple[Any, dict]] = {}
    for preset in ("repro", "paper-literal"):
        s = with_overrides(feas_base, {"position_law.preset": preset})
        _log(f"[paper-000] Sec. 5.1 feasibility run, preset {preset}", quiet)
        ds, summary = pipeline.run(s, root / f"feasibility-{preset}", progress=progress, figures=False)
        feas[preset] = (ds, summary["runs"][0])
    cmp_s = pipeline.load("paper-000-comparison")
    if draws is not None:
        cmp_s = with_draws(cmp_s, draws)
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
    _log("[paper-000] Table 2 with the sampled controller (1 kHz, 250 Hz)", quiet)
    sampled = sampled_table2(cmp_s)
    atomic_write(root / "table2_sampled.csv", lambda p: p.write_text(csv_text(
        sampled, ["range", "protocol", "preset", "control_rate_hz", "convergence_time_s"])))
    crit = criteria_comparison(rows, mc, metrics, preset="repro")
    crit_lit = criteria_comparison(rows, mc, (), preset="paper-literal")
    c4 = {p: criterion_feasibility(m) for p, (_, m) in feas.items()}
    ft = feas_base.coordination
    topo = topology_of(feas_base)
    bounds = [fixed_time_bounds(topo, ft.alpha1, ft.beta1, ft.alpha2, ft.beta2, ft.p, ft.q, form=f,
                                mapping=ft.mapping) for f in ("(15)", "(15')")]
    btxt = format_bounds(bounds)
    atomic_write(root / "bounds.txt", lambda p: p.write_text(btxt + "\n"))
    _log("[paper-000] virtual layer alone vs the Theorem 1-2 bounds (120 random spreads, 1e-3..1e3 m)", quiet)
    from ..coordination.components import consensus_row
    from ..sim.virtual_layer import bound_study
    study = bound_study(topo, consensus_row(feas_base.coordination)[:11],
                        np.asarray(feas_base.formation.offsets, float), draws=120)
    atomic_write(root / "virtual_layer_bounds.csv", lambda p: p.write_text(
        "spread_m,settling_s\n" + "".join(f"{a:.6g},{b:.4f}\n" for a, b in zip(study["spread"], study["settling_s"],
                                                                                strict=True))))
    btxt += "\n\n" + _study_text(study, bounds)
    from ..viz.formation import save_formation_figures
    figs = save_formation_figures(feas["repro"][0], ds_cmp, root, table=rows, metrics=metrics)
    elapsed = time.perf_counter() - t_start
    return _section000(rows, mc, crit, crit_lit, c4, feas, btxt, figs, root, out, n_runs, t_cmp, elapsed,
                       max((b.draws.count for b in cmp_s.batch or [] if b.draws is not None), default=0), sampled)


def _section000(rows, mc, crit, crit_lit, c4, feas, btxt, figs, root, out, n_runs, t_cmp, elapsed, draws,
                sampled) -> str:
    rel = root.relative_to(out)
    lines = ["## Paper 000: fixed-time hierarchical formation control", ""]
    lines += [f"All {n_runs} comparison runs (4 ranges x 3 protocols x 2 presets, deterministic sets, plus "
              f"{draws} Monte-Carlo draws per range and protocol for `repro`) were simulated in one batched "
              f"kernel call sequence in {t_cmp:.1f} s; the whole section took {elapsed:.1f} s.", ""]
    lines += ["### Table 2: convergence time of the real formation (s)", "",
              "Settling time of the adjacent-distance error at 0.05 m (spec 10.4), 15 s horizon; "
              "`> horizon` = not converged within 15 s. Paper values beside ours.", ""]
    presets = sorted({r["preset"] for r in rows}, key=lambda p: p != "repro")
    protos = sorted({r["protocol"] for r in rows}, key=lambda p: ["fixed-time", "finite-time", "linear"].index(p))
    cols = " | ".join(f"{p} `{pr}`" for pr in presets for p in protos)
    header = f"| range | {cols} | paper (34) | paper proposed |"
    lines += [header, "|" + "---|" * (2 + len(presets) * len(protos) + 1)]
    for rng in RANGES:
        cells = []
        for pr in presets:
            for p in protos:
                v = next((r["convergence_time_s"] for r in rows if r["range"] == rng and r["protocol"] == p
                          and r["preset"] == pr), None)
                cells.append(_f(v))
        fin, prop = PAPER_TABLE2[(rng, "finite-time")], PAPER_TABLE2[(rng, "fixed-time")]
        lines.append(f"| {rng} | " + " | ".join(cells) + f" | {'>15' if math.isinf(fin) else fin} | {prop} |")
    lines += ["", "### Monte-Carlo draws (`repro`)", "",
              "| protocol | range | draws | mean (s) | sd (s) | max (s) | not converged |",
              "|---|---|---|---|---|---|---|"]
    for m in mc:
        lines.append(f"| {m['protocol']} | {m['range']} | {m['draws']} | {_f(m['mean_s'])} | {_f(m['sd_s'])} | "
                     f"{_f(m['max_s'])} | {m['not_converged']} |")
    lines += ["", "### Acceptance criteria (spec 000 Sec. 11, with the Sec. 13.1 corrections)", "",
              "| preset | criterion | result | measured |", "|---|---|---|---|"]
    for pr, cs in (("repro", crit + [c4["repro"]]), ("paper-literal", crit_lit + [c4["paper-literal"]])):
        for c in cs:
            lines.append(f"| {pr} | {c['criterion']} | {'PASS' if c['passed'] else 'FAIL'} | {c['detail']} |")
    fm = feas["repro"][1]
    nan = float("nan")
    vc, fe = _f(fm.get("velocity_consensus_time_s")), _f(fm.get("formation_time_s@0.05"))
    lines += ["", "### Sec. 5.1 feasibility run (`repro`)", "",
              f"- virtual-velocity consensus (max error <= 0.05 m/s, settling): {vc} s"
              " (paper: within 2 s);",
              f"- adjacent-distance error <= 0.05 m from {_f(fm.get('convergence_time_s@0.05'))} s, <= 0.02 m from "
              f"{_f(fm.get('convergence_time_s@0.02'))} s (paper: formation within 3 s);",
              f"- formation error max_i |p_i - p_0 - r_i| settles below 0.05 m at {fe} s; "
              f"after 5 s it stays below {fm.get('max_formation_error_after_5s_m', float('nan')):.4f} m;",
              f"- peak actual tilt {fm.get('max_tilt_deg', nan):.1f} deg (the 70 deg limit acts on the commanded "
              f"angles); lowest follower height {fm.get('min_z_m', float('nan')):.3f} m (the model has no ground).", ""]
    lines += _sampled_text(rows, sampled)
    lines += ["### Settling-time bounds (Theorems 1-2)", "", "```", btxt, "```", ""]
    lines += ["### Figures", ""]
    for f in figs:
        lines.append(f"![{f.stem}]({f.relative_to(out)})")
    lines += ["", f"Data: `{rel}/comparison/result.nc`, `{rel}/table2.csv`, `{rel}/monte_carlo.csv`.", ""]
    lines += _DEVIATIONS_000
    lines += _findings000(rows, fm, mc)
    return "\n".join(lines)


def _findings000(rows, fm, mc) -> list[str]:
    """Data-driven statements about where the reproduction departs from the paper."""
    get = {(r["protocol"], r["preset"], r["range"]): r["convergence_time_s"] for r in rows}
    out = ["", "### Findings (computed from this run)", ""]
    ft = [get.get(("fixed-time", "repro", r), math.nan) for r in RANGES]
    out.append(f"- Fixed-time (`repro`) grows {ft[-1] / ft[0]:.1f}x from (0,2) to (10,20) "
               f"({_f(ft[0])} -> {_f(ft[-1])} s); the paper reports 2.53 -> 2.79 s. Bounded growth, not constancy.")
    fn = get.get(("finite-time", "repro", "(10,20)"), math.nan)
    out.append(f"- Finite-time (34) at (10,20): {_f(fn)} s where the paper reports > 15 s"
               + (" (ours converges inside the window; lowering k1 = k2 to 2 pushes it past 15 s, spec 13.1)."
                  if math.isfinite(fn) and fn < 15 else "."))
    inv = [r for r in RANGES if get.get(("fixed-time", "paper-literal", r), math.inf)
           >= get.get(("finite-time", "paper-literal", r), math.nan)]
    if inv:
        out.append(f"- With `paper-literal` gains (position PID 6, 5, 8) the fixed-time law is slower than (34) at "
                   f"{', '.join(inv)}: the slow outer loop, not the consensus layer, limits it.")
    lin = [get.get(("linear", "repro", r), math.nan) for r in RANGES]
    if all(math.isfinite(v) for v in lin) and max(lin) - min(lin) < 0.1:
        out.append(f"- The linear baseline settles at {_f(min(lin))}-{_f(max(lin))} s in every range: it converges "
                   "quickly but keeps a lag error while the leader accelerates, so the last acceleration switch "
                   "(t = 12 s) sets its settling time.")
    if "min_pairwise_distance_m" in fm:
        d = fm["min_pairwise_distance_m"]
        out.append(f"- Minimum distance between two followers in the Sec. 5.1 run: {d:.3f} m "
                   "(the method has no inter-agent collision avoidance; reported, not enforced).")
    return out


_DEVIATIONS_000 = [
    "### Deviations and reconstructions (paper 000)", "",
    "The extracted paper lost its equations; every law here is the reconstruction of "
    "`docs/paper-000.md` (spec 000), and the choices below are ours:", "",
    "- **Coordinating layer (8)** is a cascade of first-order fixed-time laws (velocity consensus, then "
    "position consensus driven by v-hat); exponents 1 -/+ p/q with p/q = 4/5 (the paper's values are lost); "
    "gain mapping M1 (alpha on the sub-linear power).",
    "- **Finite-time baseline (34)** is the classical double-integrator law with k1 = k2 = 3, gamma1 = 1/2 "
    "(reference [23] was unavailable).",
    "- **Tracking gains**: the `repro` preset uses position PID (49, 0, 14) with v-hat-dot feed-forward; the "
    "paper's Table-1 values (6, 5, 8) are the `paper-literal` preset, reported above whatever they give.",
    "- **Safeguards** not in the paper: tilt cone 70 deg on the commanded angles, U_z floor 0.1 g, position "
    "integrator clamp 0.5 m s.",
    "- **Convergence time** is a settling time (last exceedance of 0.05 m), on a 100 Hz sample grid.",
    "- **Bounds**: the paper-style bound (15') is not an upper bound for the leader-following case (the virtual "
    "layer alone exceeds it for spreads above ~10 m); the rigorous (15) holds in every test.",
    "- **Ground**: followers start at z = 0 and the model has no ground contact; they dip slightly below 0.",
]
