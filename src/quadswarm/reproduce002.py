"""Paper 002 workflows: run a scenario into result + metrics + figures, certify gains, report section."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__
from .analysis.metrics002 import preset_metrics
from .control.gains import check_theorem1, check_theorem2, format_certificate, select_gains
from .errors import ConfigError
from .io.results import atomic_write, write_json, write_result
from .scenarios.builder002 import RunSet002, build_runs_002
from .scenarios.loader import load_scenario
from .scenarios.models002 import Scenario002
from .sim.runner import simulate

__all__ = ["run_scenario_002", "certify", "fly_gains", "flight_text", "reproduce_paper002"]


def _inertia(s: Scenario002) -> np.ndarray:
    j = np.asarray(s.vehicle.inertia, float)
    return np.diag(j) if j.shape == (3,) else j


def certify(s: Scenario002, rs: RunSet002 | None = None, *, select: bool = False) -> dict[str, Any]:
    """Theorem 1-2 certificates for every gain preset of a scenario (spec 002 Sec. 7).

    Returns ``{"D": (N,), "Omega1": float, "presets": {name: {"theorem1": ..., "theorem2": ...}},
    "selected": select_gains result (if ``select``)}``.
    """
    rs = rs or build_runs_002(s)
    n = s.topology.followers
    jl = [_inertia(s)] * n
    d = np.full(n, s.certificates.D) if s.certificates.D is not None else rs.thrust_bound()
    om = s.certificates.Omega1
    out: dict[str, Any] = {"D": d, "Omega1": om, "presets": {}}
    # initial attitude errors: R_i(0) = level vs the R_i* the controller commands at t = 0
    for r, name in enumerate(s.controller.run_presets):
        g = s.controller.presets[name]
        t1 = check_theorem1(g.kR, g.kw, jl)
        t2 = check_theorem2(rs.topology, jl, d, om, g.kp, g.kv, g.kR, g.kw, v_sign=s.certificates.v_sign,
                            Psi0=_initial_psi(rs, r))
        out["presets"][name] = {"theorem1": t1, "theorem2": t2}
    if select:
        # Algorithm 1 keeps kp, kv of the first preset; R_i*(0) depends on kp, kv only, so the
        # initial attitude errors of the selected gains are those of run 0: (28) is checked with them
        g0 = s.controller.presets[s.controller.run_presets[0]]
        out["selected"] = select_gains(rs.topology, jl, d, Omega1=om, kp=g0.kp, kv=g0.kv,
                                       v_sign=s.certificates.v_sign, Psi0=_initial_psi(rs, 0))
    return out


#: preset name under which :func:`fly_gains` adds the gains to the scenario
CERTIFIED_PRESET = "certified"


def fly_gains(s: Scenario002, gains: dict[str, float], *, duration: float = 5.0, dt: float | None = None,
              preset: str = CERTIFIED_PRESET) -> dict[str, Any]:
    """Simulate a scenario with given gains on its own vehicle and rotor model (a short run).

    Theorem 2 ignores the rotor limits; this measures what the gains do on the scenario's
    vehicle: the gains are added as preset ``preset`` (``with_overrides``), the only run, for
    ``min(duration, simulation.duration)`` seconds (no extension to a plan), recorded at every
    step up to 1 kHz.

    Parameters
    ----------
    s
        A paper-002 scenario.
    gains
        ``kp`` (1/s^2), ``kv`` (1/s), ``kR`` (N m), ``kw`` (N m s); other keys are ignored.
    duration
        Simulated time, s.
    dt
        Integration step, s (default: the scenario's ``simulation.dt``).
    preset
        Name of the added preset.

    Returns
    -------
    dict
        ``preset``, ``gains``, ``duration_s``, ``dt_s``, ``motors`` (rotor model on),
        ``motor_saturation_fraction`` (raw rotor commands outside ``[rpm_min, rpm_max]``, fraction of
        the samples of every controlled agent), ``max_attitude_error_psi`` and its ``..._agent``
        (dimensionless, ``Psi = 1/2 tr(I - R*^T R)``, 0..2), ``first_flip_time_s`` (s, the first
        sample with ``Psi > 1``, i.e. an attitude error beyond 90 deg; ``inf`` if none) and
        ``first_flip_agent`` (-1 if none), ``max_position_error_m`` (m, ``|p_i - p_i^ref|``),
        ``status`` (code), ``status_name`` and ``status_time_s``.
    """
    from .analysis.metrics002 import motor_saturation_fraction
    from .scenarios.loader import with_overrides
    from .sim.engine import STATUS_NAMES
    dt = s.simulation.dt if dt is None else float(dt)
    t_end = min(float(duration), s.simulation.duration)
    rate = min(1000.0, 1.0 / dt)
    g = {k: float(gains[k]) for k in ("kp", "kv", "kR", "kw")}
    s2 = with_overrides(s, {"simulation.dt": dt, f"controller.presets.{preset}": g,
                            "controller.run_presets": [preset], "simulation.duration": t_end,
                            "simulation.extend_to_plan_s": None, "simulation.record_rate_hz": rate,
                            "simulation.record": ["position", "reference_position", "attitude_error_psi",
                                                  "rotor_command_raw"]})
    ds = simulate(build_runs_002(s2))
    t = ds.time.values
    psi = ds.attitude_error_psi.values[:, 0]                       # (T, N+1)
    with np.errstate(invalid="ignore"):
        flips = np.argwhere(psi > 1.0)                             # NaN (after a divergence) is not a flip
    if flips.size:
        k = int(flips[:, 0].min())
        flip_t, flip_agent = float(t[k]), int(flips[flips[:, 0] == k][0, 1])
    else:
        flip_t, flip_agent = math.inf, -1
    finite = np.where(np.isfinite(psi), psi, -1.0)
    agent = int(np.argmax(finite.max(axis=0)))
    perr = np.linalg.norm(ds.position.values[:, 0] - ds.reference_position.values[:, 0], axis=-1)
    code = int(ds.status.values[0])
    return {"preset": preset, "gains": g,
            "duration_s": t_end, "dt_s": dt, "motors": bool(s.vehicle.motors),
            "motor_saturation_fraction": float(motor_saturation_fraction(ds, s.vehicle.rpm_min, s.vehicle.rpm_max)[0]),
            "max_attitude_error_psi": float(finite.max()), "max_attitude_error_agent": agent,
            "first_flip_time_s": flip_t, "first_flip_agent": flip_agent,
            "max_position_error_m": float(np.nanmax(perr)) if np.isfinite(perr).any() else math.nan,
            "status": code, "status_name": STATUS_NAMES.get(code, str(code)),
            "status_time_s": float(ds.status_time.values[0])}


def _percent(x: float) -> str:
    """``100 x`` with 2 decimals, more where that would round a fraction below 1 up to 100.00."""
    p = f"{100.0 * x:.2f}"
    return f"{100.0 * x:.4f}" if p == "100.00" and x < 1.0 else p


def flight_text(f: dict[str, Any]) -> str:
    """One paragraph on :func:`fly_gains`' result: saturation, attitude error, first flip, status."""
    def who(a: int) -> str:
        return "the leader" if a == 0 else f"follower {a}"
    model = "the rotor model" if f["motors"] else "the vehicle model (rotor model off)"
    flip = (f"the first flip (Psi > 1, attitude error beyond 90 deg) at t = {f['first_flip_time_s']:.3f} s "
            f"({who(f['first_flip_agent'])})" if math.isfinite(f["first_flip_time_s"])
            else f"no flip (Psi > 1) within {f['duration_s']:g} s")
    status = f["status_name"] + ("" if f["status"] == 0 else f" at t = {f['status_time_s']:.3f} s")
    return (f"the certified gains were simulated on {model}: {f['duration_s']:g} s at dt = {f['dt_s']:g} s "
            f"(kR = {f['gains']['kR']:.4g}, kw = {f['gains']['kw']:.4g}): rotor commands saturated in "
            f"{_percent(f['motor_saturation_fraction'])} % of the samples, max attitude error Psi = "
            f"{f['max_attitude_error_psi']:.3f} ({who(f['max_attitude_error_agent'])}), {flip}, max distance from "
            f"the reference {f['max_position_error_m']:.3g} m, status {status}.")


def _initial_psi(rs: RunSet002, run: int = 0, gains: np.ndarray | None = None) -> np.ndarray:
    """``Psi(R_i(0), R_i*(0))`` of the followers (dimensionless, (N,)) from the controller at t = 0.

    With the gains of run ``run``, or ``gains = (kp, kv, kR, kw)`` when given (``R_i*(0)`` depends on
    kp and kv only).
    """
    from .control.flatness import N_FLAT
    from .control.formation import C_PSI, N_CTRL, formation_control_agent
    from .planning.polynomial import PiecewisePolynomial
    lead = rs.leader(0.0, order=4)
    href = np.stack([PiecewisePolynomial(rs.h_breaks, rs.h_coeffs[i])(0.0, order=4) for i in range(rs.n_agents)])
    indptr, indices, weights = rs.topology.csr()
    work = np.empty(N_FLAT + 40)
    out = np.empty(N_CTRL)
    jm = rs.body[0, 2:11].copy()
    psi = []
    for i in range(1, rs.n_agents):
        formation_control_agent(i, rs.x0[0], 0, 3, 6, 15, href, lead, rs.psi_ref[i], indptr, indices, weights,
                                rs.gains[run] if gains is None else np.asarray(gains, float), rs.params.g, jm, 0,
                                work, out)
        psi.append(out[C_PSI])
    return np.asarray(psi)


def certificate_text(cert: dict[str, Any]) -> str:
    """Plain-text certificate report for every preset (and the selected gains, if any)."""
    parts = [f"D_i = {np.array2string(np.asarray(cert['D']), precision=3)} m/s^2, Omega1 = {cert['Omega1']:g}"]
    for name, c in cert["presets"].items():
        parts.append(format_certificate(c["theorem2"], label=f"preset {name}"))
        t1 = c["theorem1"]
        parts.append(f"Theorem 1 (attitude subsystem) for preset {name}: {'holds' if t1['ok'] else 'FAILS'}; "
                     f"b-window (27) = (0, {t1['b_upper']:.4g})")
    if "selected" in cert:
        parts.append(format_certificate(cert["selected"], label="selected"))
    return "\n\n".join(parts)


def run_scenario_002(s: Scenario002, out: Path, *, progress: bool = False, figures: bool = True):
    """Simulate a paper-002 scenario into ``out/`` (result.nc, metrics.json, figures).

    ``metrics.json`` is ``{"scenario", "quadswarm_version", "presets": {name: {...}}, "certificates"}``.
    """
    rs = build_runs_002(s)
    s = rs.scenario  # the duration may have been extended to the plan
    ds = simulate(rs, progress=progress)
    v = s.vehicle
    pm = preset_metrics(ds, rpm_min=v.rpm_min, rpm_max=v.rpm_max, eps=s.metrics.epsilons[0],
                        goal=np.asarray(s.leader.goal))
    try:
        cert = certify(s, rs)
        cert_summary = {name: {"theorem1_ok": bool(c["theorem1"]["ok"]), "theorem2_ok": bool(c["theorem2"]["ok"]),
                               "theorem2_failed": [f["condition"] for f in c["theorem2"]["failed"]]}
                        for name, c in cert["presets"].items()}
    except ConfigError as e:  # e.g. a directed follower graph: the theorems do not apply
        cert = None
        cert_summary = {"not_applicable": str(e)}
    if rs.plan is not None:
        from .analysis.metrics002 import obstacle_metrics
        om = obstacle_metrics(ds, rs.cylinders, s.leader.corridor.inflation,
                              s.obstacles.height if s.obstacles is not None else 3.0)
        for name in pm:
            pm[name].update({"plan_duration_s": rs.plan.total_duration, "planning_time_s": rs.plan.planning_time_s,
                             "planning_compile_time_s": rs.plan.compile_time_s, "plan_converged": rs.plan.converged,
                             "plan_iterations": rs.plan.iterations,
                             **om[name]})
    summary = {"scenario": s.name, "quadswarm_version": __version__, "presets": pm, "certificates": cert_summary}
    out.mkdir(parents=True, exist_ok=True)
    write_result(ds, out / "result.nc")
    write_json(summary, out / "metrics.json")
    if figures:
        from .viz.paper002 import save_paper002_figures
        save_paper002_figures(ds, out)
    return ds, summary, cert


def _f(v) -> str:
    """A report cell: ``-`` for a missing or NaN value, ``never`` for inf (not within the run)."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if math.isinf(v):
        return "never" if v > 0 else "-inf"
    return f"{v:.3g}" if abs(v) < 1e-2 else f"{v:.3f}"


def reproduce_paper002(out: Path, *, progress: bool = True, quiet: bool = False) -> str:
    """Run the paper-002 experiments into ``out/paper-002`` and return the report section (Markdown).

    ``paper-002-open`` (straight reference, no obstacles) and ``paper-002-forest`` (MINCO
    through the random forest, the paper's Sec. 5 experiment), both presets each.
    """
    t0 = time.perf_counter()
    root = out / "paper-002"
    from .viz.paper002 import save_paper002_figures
    parts = []
    for name, sub in (("paper-002-open", "open"), ("paper-002-forest", "forest")):
        s = load_scenario(name)
        if not quiet:
            print(f"[paper-002] {name}: presets {', '.join(s.controller.run_presets)}", flush=True)
        ds, summary, cert = run_scenario_002(s, root / sub, progress=progress, figures=False)
        figs = save_paper002_figures(ds, root, prefix=f"{sub}_")
        parts.append((name, ds, summary, cert, figs))
    ctext = certificate_text(parts[0][3])
    atomic_write(root / "certificates.txt", lambda p: p.write_text(ctext + "\n"))
    # what the Algorithm 1 gains do on the vehicle of paper-002-open (Theorem 2 ignores rotor limits)
    s_open = load_scenario("paper-002-open")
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
         ("formation settles below 0.05 m at (s)", "formation_settle_time_s"),
         ("minimum pairwise distance (m)", "min_pairwise_distance_m"),
         ("motor saturation fraction (whole run)", "motor_saturation_fraction"),
         ("motor saturation fraction after 3 s", "motor_saturation_fraction_after_3s"),
         ("max attitude error Psi", "max_attitude_error_psi"),
         ("leader goal error at the end (m)", "leader_goal_error_m"),
         ("plan duration (s)", "plan_duration_s"),
         ("planning time (s, corridor + optimisation)", "planning_time_s"),
         ("compilation / cache loading before planning (s)", "planning_compile_time_s"),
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


def _flight_section(flights: list[dict], selected: dict | None) -> list[str]:
    """Report subsection "Certified gains simulated on the rotor model" (:func:`fly_gains` results)."""
    lines = ["### Certified gains simulated on the rotor model", ""]
    if selected is not None:
        g = selected["gains"]
        lines += [f"Algorithm 1 (Theorem 2) selects kp = {g['kp']:.4g}, kv = {g['kv']:.4g}, kR = {g['kR']:.4g} N m, "
                  f"kw = {g['kw']:.4g} N m s for `paper-002-open` (Omega1 = {g['Omega1']:.3g}; Theorem 2 "
                  f"{'holds' if selected['ok'] else 'fails'} for this start"
                  + ("" if selected["ok"] else ": " + ", ".join(c["condition"] for c in selected["check"]["failed"]))
                  + "). Theorem 2 ignores the rotor limits; the scenario simulated with these gains "
                  "(preset `certified`, the only run):", ""]
    lines += ["| dt (s) | run (s) | rotor saturation | max Psi | first flip (Psi > 1) | max distance from the "
              "reference (m) | status |", "|---|---|---|---|---|---|---|"]
    for f in flights:
        flip = (f"{f['first_flip_time_s']:.3f} s (agent {f['first_flip_agent']})"
                if math.isfinite(f["first_flip_time_s"]) else "none")
        lines.append(f"| {f['dt_s']:g} | {f['duration_s']:g} | {_percent(f['motor_saturation_fraction'])} % | "
                     f"{f['max_attitude_error_psi']:.3f} (agent {f['max_attitude_error_agent']}) | {flip} | "
                     f"{f['max_position_error_m']:.3g} | {f['status_name']} |")
    lines += ["", "Agent 0 is the (tracked) leader. Psi = 1/2 tr(I - R*^T R) between the commanded and the actual "
              "attitude: Psi > 1 is an error beyond 90 deg. With the rotor commands saturated the vehicles cannot "
              "follow their references (the distance column); the certified gains are not flyable on this vehicle.",
              ""]
    return lines


def _section002(parts, ctext, out: Path, elapsed: float, *, flights: list[dict] | None = None,
                selected: dict | None = None) -> str:
    lines = ["## Paper 002: differential-flatness distributed formation control", "",
             f"Leader + 3 followers, triangle formation (circumradius 1 m), RK4 at 1 kHz, rotor model on, both gain "
             f"presets in one batch per scenario ({elapsed:.1f} s for the section).", ""]
    for name, ds, summary, _cert, figs in parts:
        pm = summary["presets"]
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
                      f"{plan.get('message')}); planning {plan.get('planning_time_s', float('nan')):.2f} s "
                      f"(corridor + optimisation) after {plan.get('compile_time_s', float('nan')):.2f} s of "
                      "compiling / loading the planner's compiled code.", ""]
        lines += _metric_table(pm, _ROWS)
        if name != "paper-002-open":
            lines += ["", *_checks_forest(pm)]
        lines += ["", "Figures:", ""] + [f"![{f.stem}]({f.relative_to(out)})" for f in figs] + [""]
    cert = parts[0][3]
    lines += ["### Certificates (Theorem 1-2, Algorithm 1)", ""]
    for pname, c in cert["presets"].items():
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
    if flights:
        lines += _flight_section(flights, selected)
    lines += ["### Deviations and reconstructions (paper 002)", "",
              "- Equations (1), (2), (9), (12), (26), (35), (39), (40) and (53) are lost in the extraction; the "
              "reconstructions of `docs/paper-002.md` (spec 002) are used: Z-X-Y attitude, x_C construction, exact "
              "yaw rate (Mellinger's approximation is an option), topology 'every follower hears the leader + chain "
              "1-2-3', J = diag(2.64e-3, 2.64e-3, 4.96e-3) kg m^2.",
              "- The leader runs the single-agent tracking law (the paper does not give one); `leader_mode: ideal` "
              "makes it follow its plan exactly, as the proof assumes.",
              "- `hummingbird` (k_omega = 0.07) is the ZJU so3_control gain set, three of whose four gains coincide "
              "with the paper's; the printed 0.7 may be a typo. Both are reported.",
              "- The map, goal, obstacle sizes, inflation and v_max are not in the paper: the Swarm-Playground-like "
              "forest of spec 8.5 is used. The corridor is A*-equivalent grid search (scipy Dijkstra) + line-of-sight "
              "shortcut + separating half-spaces instead of RRT* + FIRI; waypoints are free variables (spec 3.7 b); "
              "the body-rate penalty is the yaw-free tilt rate (spec 3.6). One global plan with the full map "
              "(no receding horizon).",
              "- The obstacle-free reference is a rest-to-rest quintic: its jerk jumps at the end (t = 30 s), so the "
              "flatness feed-forward jumps there (Assumption 2 asks for C^4); the MINCO plan is C^4 inside and "
              "rest-to-rest at its ends.", ""]
    return "\n".join(lines)
