"""Paper 002's experiments: the obstacle-free flight and the flight through the forest, the certificates.

``reproduce_paper002(out)`` runs ``paper-002-open`` and ``paper-002-forest`` through the pipeline
(:mod:`quadswarm.pipeline`) into ``out/paper-002/`` and returns the report section (Markdown).
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

from .. import pipeline
from ..analysis.certificates import certificate_text, certify, fly_gains, percent
from ..io.results import atomic_write
from .parts import Part, compose_whole

__all__ = ["reproduce_paper002"]


def run_002(s, out: Path, *, progress: bool = False):
    """Simulate a scenario of the paper-002 composition into ``out/``; returns ``(ds, summary, certificates)``."""
    batch = pipeline.build(s)
    ds = pipeline.simulate(batch, progress=progress)
    summary = pipeline.analyse(ds, s, batch=batch)
    pipeline.save(out, ds, summary)
    cert = certify(s, batch)
    return ds, summary, cert


def _by_preset(summary: dict) -> dict[str, dict]:
    out = {}
    plan = summary.get("plan") or {}
    for m in summary["runs"]:
        m = dict(m)
        if plan:
            m.update({"plan_duration_s": plan.get("duration_s"), "planning_time_s": plan.get("planning_time_s"),
                      "plan_compile_time_s": plan.get("compile_time_s"), "plan_converged": plan.get("converged"),
                      "plan_iterations": plan.get("iterations")})
        out[m.get("preset") or f"run{m['run']}"] = m
    return out


def _f(v) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if isinstance(v, int) and not isinstance(v, bool):       # a count
        return str(v)
    if isinstance(v, float) and math.isinf(v):
        return "never" if v > 0 else "-inf"
    return f"{v:.3g}" if abs(v) < 1e-2 else f"{v:.3f}"


def reproduce_paper002(out: Path, *, progress: bool = True, quiet: bool = False) -> str:
    """Run the paper-002 experiments into ``out/paper-002`` and return the report section (Markdown).

    ``paper-002-open`` (straight reference, no obstacles) and ``paper-002-forest`` (MINCO
    through the random forest, the paper's Sec. 5 experiment), both presets each.
    """
    t0 = time.perf_counter()
    root = out / "paper-002"
    parts = []
    for name, sub in (("paper-002-open", "open"), ("paper-002-forest", "forest")):
        s = pipeline.load(name)
        if not quiet:
            print(f"[paper-002] {name}", flush=True)
        ds, summary, cert = run_002(s, root / sub, progress=progress)
        figs = pipeline.present(ds, root, prefix=f"{sub}_")
        parts.append((name, ds, summary, cert, figs))
    ctext = certificate_text(parts[0][3])
    atomic_write(root / "certificates.txt", lambda p: p.write_text(ctext + "\n"))
    # what the Algorithm 1 gains do on the vehicle of paper-002-open (Theorem 2 ignores the rotor limits)
    s_open = pipeline.load("paper-002-open")
    if not quiet:
        print("[paper-002] Algorithm 1 gains simulated on the rotor model (5 s)", flush=True)
    sel = certify(s_open, select=True)["selected"]
    flights = [fly_gains(s_open, sel["gains"]), fly_gains(s_open, sel["gains"], dt=1e-4)]
    return _section002(parts, ctext, out, time.perf_counter() - t0, flights=flights, selected=sel)


def _metric_table(pm: dict, rows: list[tuple[str, str]]) -> list[str]:
    names = list(pm)
    out = ["| metric | " + " | ".join(f"`{n}`" for n in names) + " |", "|---|" + "---|" * len(names)]
    for label, key in rows:
        if any(key in pm[n] for n in names):
            out.append(f"| {label} | " + " | ".join(_f(pm[n].get(key)) for n in names) + " |")
    return out


_ROWS = [("final formation error (m)", "final_formation_error_m"),
         ("max formation error (m)", "max_formation_error_m"),
         ("mean formation error over 30-35 s (m)", "mean_formation_error_30_35_m"),
         ("formation settles below 0.05 m at (s)", "formation_time_s@0.05"),
         ("minimum pairwise distance (m)", "min_pairwise_distance_m"),
         ("closest approach, between samples too (m)", "closest_approach_m"),
         ("colliding pairs (closer than two vehicle radii, r = arm length)", "colliding_pairs"),
         ("motor saturation fraction (whole run)", "motor_saturation_fraction"),
         ("motor saturation fraction after 3 s", "motor_saturation_fraction_after_3s"),
         ("max attitude error Psi", "max_attitude_error_psi"),
         ("leader goal error at the end (m)", "leader_goal_error_m"),
         ("plan duration (s)", "plan_duration_s"),
         ("planning time (s)", "planning_time_s"),
         ("planner compile time (s, cold cache only)", "plan_compile_time_s"),
         ("min leader clearance to the inflated obstacles (m)", "min_leader_clearance_inflated_m"),
         ("min follower clearance to the obstacles (m)", "min_follower_clearance_m")]


def _checks_forest(pm: dict) -> list[str]:
    """Spec 002 checks 16-18 on the forest run, stated per preset (measured, pass or fail)."""
    out = []
    for name, m in pm.items():
        c16 = (m.get("mean_formation_error_30_35_m") or 1e9) <= 0.3
        c17 = (m.get("leader_goal_error_m") or 1e9) <= 0.3
        c18 = (m.get("min_leader_clearance_inflated_m", -1e9) >= -0.3 and m.get("min_follower_clearance_m", -1) >= 0.25)
        ok = {True: "PASS", False: "FAIL"}
        out.append(f"- `{name}`: check 16 (mean formation error 30-35 s <= 0.3 m) {ok[c16]} "
                   f"({_f(m.get('mean_formation_error_30_35_m'))} m); check 17 (goal within 0.3 m) "
                   f"{ok[c17]} ({_f(m.get('leader_goal_error_m'))} m); check 18 (leader >= r_inf - 0.3, "
                   f"followers >= 0.25 m from obstacles) {ok[c18]} "
                   f"({_f(m.get('min_leader_clearance_inflated_m'))} / {_f(m.get('min_follower_clearance_m'))} m).")
    return out


def _flight_section(flights: list[dict], selected: dict) -> list[str]:
    """Report subsection "Certified gains simulated on the rotor model" (:func:`fly_gains` results)."""
    g = selected["gains"]
    lines = ["### Certified gains simulated on the rotor model", "",
             f"Algorithm 1 (Theorem 2) selects kp = {g['kp']:.4g}, kv = {g['kv']:.4g}, kR = {g['kR']:.4g} N m, "
             f"kw = {g['kw']:.4g} N m s for `paper-002-open` (Omega1 = {g['Omega1']:.3g}; Theorem 2 "
             f"{'holds' if selected['ok'] else 'fails'} for this start"
             + ("" if selected["ok"] else ": " + ", ".join(c["condition"] for c in selected["check"]["failed"]))
             + "). Theorem 2 ignores the rotor limits; the scenario simulated with these gains (one run, no batch):",
             "", "| dt (s) | run (s) | rotor saturation | max Psi | first flip (Psi > 1) | max distance from the "
             "reference (m) | status |", "|---|---|---|---|---|---|---|"]
    for f in flights:
        flip = (f"{f['first_flip_time_s']:.3f} s (agent {f['first_flip_agent']})"
                if math.isfinite(f["first_flip_time_s"]) else "none")
        lines.append(f"| {f['dt_s']:g} | {f['duration_s']:g} | {percent(f['motor_saturation_fraction'])} % | "
                     f"{f['max_attitude_error_psi']:.3f} (agent {f['max_attitude_error_agent']}) | {flip} | "
                     f"{f['max_position_error_m']:.3g} | {f['status_name']} |")
    sat = max(f["motor_saturation_fraction"] for f in flights)
    verdict = ("With the rotor commands saturated the vehicles cannot follow their references (the distance "
               "column): the certified gains are not flyable on this vehicle." if sat > 0.5 else
               "The rotor commands stay mostly within their limits.")
    lines += ["", "Agent 0 is the (tracked) leader. Psi = 1/2 tr(I - R*^T R) between the commanded and the actual "
              "attitude: Psi > 1 is an error beyond 90 deg. " + verdict, ""]
    return lines


def _section002(parts, ctext, out: Path, elapsed: float, *, flights: list[dict] | None = None,
                selected: dict | None = None) -> str:
    lines = ["## Paper 002: differential-flatness distributed formation control", "",
             f"Leader + 3 followers, triangle formation (circumradius 1 m), RK4 at 1 kHz, rotor model on, both gain "
             f"presets in one batch per scenario ({elapsed:.1f} s for the section).", ""]
    for name, ds, summary, _cert, figs in parts:
        pm = _by_preset(summary)
        if name == "paper-002-open":
            lines += ["### Obstacle-free flight (`paper-002-open`)", "",
                      "Straight rest-to-rest minimum-jerk leader reference (-15, 0, 1) -> (15, 0, 1) m in 30 s, "
                      "35 s.", ""]
        else:
            plan = json.loads(ds.attrs.get("plan", "{}"))
            conv = "converged" if plan.get("converged") else "NOT converged"
            lines += ["### Through the forest (`paper-002-forest`, the paper's Sec. 5 experiment)", "",
                      f"100 seeded cylinders, corridor inflated by r_inf = 1.75 m; the MINCO plan has "
                      f"{plan.get('pieces')} pieces, lasts {plan.get('duration_s', float('nan')):.2f} s, took "
                      f"{plan.get('iterations')} L-BFGS iterations ({conv}: "
                      f"{plan.get('message')}).", ""]
        lines += _metric_table(pm, _ROWS)
        if name != "paper-002-open":
            lines += ["", *_checks_forest(pm)]
        lines += ["", "Figures:", ""] + [f"![{f.stem}]({f.relative_to(out)})" for f in figs] + [""]
    cert = parts[0][3]
    lines += ["### Certificates (Theorem 1-2, Algorithm 1)", ""]
    for pname, c in cert["runs"].items():
        failed = c["theorem2"]["failed"]
        if failed:
            desc = "; ".join(f"{f['condition']} needs {f['required']:.4g}, has {f['actual']:.4g}" for f in failed)
            lines.append(f"- **`{pname}` gains do NOT satisfy Theorem 2**: {desc}.")
        else:
            lines.append(f"- `{pname}` gains satisfy Theorem 2.")
        lines.append(f"  Theorem 1 (attitude) {'holds' if c['theorem1']['ok'] else 'fails'}; "
                     f"b-window (0, {c['theorem1']['b_upper']:.4g}).")
    lines += ["", "The paper states its gains were selected by Algorithm 1; with the reconstructed inertia they "
              "are not: Theorem 2 is a sufficient condition that is extremely conservative here (it asks for "
              "k_omega of order 1e8). The simulations converge anyway.", "", "```", ctext, "```", ""]
    if flights and selected is not None:
        lines += _flight_section(flights, selected)
    lines += ["### Deviations and reconstructions (paper 002)", "",
              "- Equations (1), (2), (9), (12), (26), (35), (39), (40) and (53) are lost in the extraction; the "
              "reconstructions of `docs/paper-002.md` are used: Z-X-Y attitude, x_C construction, exact "
              "yaw rate (Mellinger's approximation is an option), topology 'every follower hears the leader + chain "
              "1-2-3', J = diag(2.64e-3, 2.64e-3, 4.96e-3) kg m^2.",
              "- The leader runs the single-agent tracking law (the paper does not give one); `leader.mode: "
              "prescribed` makes it follow its plan exactly, as the proof assumes.",
              "- `hummingbird` (k_omega = 0.07) is the ZJU so3_control gain set, three of whose four gains coincide "
              "with the paper's; the printed 0.7 may be a typo. Both are reported.",
              "- The map, goal, obstacle sizes, inflation and v_max are not in the paper: the Swarm-Playground-like "
              "forest of `docs/paper-002.md` is used. The corridor is A*-equivalent grid search (scipy Dijkstra) + "
              "line-of-sight shortcut + separating half-spaces instead of RRT* + FIRI; waypoints are free variables; "
              "the body-rate penalty is the yaw-free tilt rate. One global plan with the full map (no receding "
              "horizon).",
              "- The obstacle-free reference is a rest-to-rest quintic: its jerk jumps at the end (t = 30 s), so the "
              "flatness feed-forward jumps there (Assumption 2 asks for C^4); the MINCO plan is C^4 inside and "
              "rest-to-rest at its ends.", ""]
    return "\n".join(lines)


def parts(out: Path, *, draws: int | None = None, progress: bool = True, quiet: bool = False) -> list[Part]:
    """The section is one part (:mod:`quadswarm.reproduce.parts`; ``weight``: its seconds, warm cache)."""
    return [Part("paper-002", "all", reproduce_paper002, {"out": out, "progress": progress, "quiet": quiet}, 12.0)]


compose = compose_whole
