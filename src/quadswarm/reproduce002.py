"""Paper 002 workflows: run a scenario into result + metrics + figures, certify gains, report section."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__
from .analysis.metrics002 import preset_metrics
from .control.gains import check_theorem1, check_theorem2, format_certificate, select_gains
from .io.results import atomic_write, write_json, write_result
from .scenarios.builder002 import RunSet002, build_runs_002
from .scenarios.loader import load_scenario
from .scenarios.models002 import Scenario002
from .sim.runner import simulate

__all__ = ["run_scenario_002", "certify", "reproduce_paper002"]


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
    psi0 = _initial_psi(rs)
    for name in s.controller.run_presets:
        g = s.controller.presets[name]
        t1 = check_theorem1(g.kR, g.kw, jl)
        t2 = check_theorem2(rs.topology, jl, d, om, g.kp, g.kv, g.kR, g.kw, v_sign=s.certificates.v_sign,
                            Psi0=psi0)
        out["presets"][name] = {"theorem1": t1, "theorem2": t2}
    if select:
        out["selected"] = select_gains(rs.topology, jl, d, Omega1=om, kp=s.controller.presets[
            s.controller.run_presets[0]].kp, kv=s.controller.presets[s.controller.run_presets[0]].kv)
    return out


def _initial_psi(rs: RunSet002) -> np.ndarray:
    """``Psi(R_i(0), R_i*(0))`` of the followers from the controller at t = 0."""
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
                                rs.gains[0], rs.params.g, jm, 0, work, out)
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
        parts.append(format_certificate(cert["selected"]["check"], label="selected gains (Algorithm 1)"))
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
    cert = certify(s, rs)
    if rs.plan is not None:
        from .analysis.metrics002 import obstacle_metrics
        om = obstacle_metrics(ds, rs.cylinders, s.leader.corridor.inflation,
                              s.obstacles.height if s.obstacles is not None else 3.0)
        for name in pm:
            pm[name].update({"plan_duration_s": rs.plan.total_duration, "planning_time_s": rs.plan.planning_time_s,
                             "plan_converged": rs.plan.converged, "plan_iterations": rs.plan.iterations,
                             **om[name]})
    summary = {"scenario": s.name, "quadswarm_version": __version__, "presets": pm,
               "certificates": {name: {"theorem1_ok": bool(c["theorem1"]["ok"]),
                                       "theorem2_ok": bool(c["theorem2"]["ok"]),
                                       "theorem2_failed": [f["condition"] for f in c["theorem2"]["failed"]]}
                                for name, c in cert["presets"].items()}}
    out.mkdir(parents=True, exist_ok=True)
    write_result(ds, out / "result.nc")
    write_json(summary, out / "metrics.json")
    if figures:
        from .viz.paper002 import save_paper002_figures
        save_paper002_figures(ds, out)
    return ds, summary, cert


def _f(v) -> str:
    return "-" if v is None else (f"{v:.3g}" if abs(v) < 1e-2 else f"{v:.3f}")


def reproduce_paper002(out: Path, *, progress: bool = True, quiet: bool = False) -> str:
    """Run the paper-002 experiments into ``out/paper-002`` and return the report section (Markdown)."""
    t0 = time.perf_counter()
    root = out / "paper-002"
    s = load_scenario("paper-002-open")
    if not quiet:
        print("[paper-002] obstacle-free formation flight, presets paper and hummingbird", flush=True)
    ds, summary, cert = run_scenario_002(s, root / "open", progress=progress, figures=False)
    from .viz.paper002 import save_paper002_figures
    figs = save_paper002_figures(ds, root)
    ctext = certificate_text(cert)
    atomic_write(root / "certificates.txt", lambda p: p.write_text(ctext + "\n"))
    return _section002(summary, cert, ctext, figs, out, time.perf_counter() - t0)


def _section002(summary, cert, ctext, figs, out: Path, elapsed: float) -> str:
    pm = summary["presets"]
    names = list(pm)
    lines = ["## Paper 002: differential-flatness distributed formation control", "",
             f"Scenario `paper-002-open`: leader + 3 followers, triangle formation, straight minimum-jerk "
             f"leader reference (-15, 0, 1) -> (15, 0, 1) m in 30 s, 35 s of flight, RK4 at 1 kHz, rotor model "
             f"on. Both gain presets in one batch ({elapsed:.1f} s for the section).", "",
             "| metric | " + " | ".join(f"`{n}`" for n in names) + " |", "|---|" + "---|" * len(names)]
    rows = [("final formation error (m)", "final_formation_error_m"),
            ("max formation error (m)", "max_formation_error_m"),
            ("mean formation error over 30-35 s (m)", "mean_formation_error_30_35_m"),
            ("formation settles below 0.05 m at (s)", "formation_settle_time_s"),
            ("minimum pairwise distance (m)", "min_pairwise_distance_m"),
            ("motor saturation fraction (whole run)", "motor_saturation_fraction"),
            ("motor saturation fraction after 3 s", "motor_saturation_fraction_after_3s"),
            ("max attitude error Psi", "max_attitude_error_psi"),
            ("leader goal error at 35 s (m)", "leader_goal_error_m")]
    for label, key in rows:
        lines.append(f"| {label} | " + " | ".join(_f(pm[n].get(key)) for n in names) + " |")
    lines += ["", "### Certificates (Theorem 1-2, Algorithm 1)", ""]
    for name, c in cert["presets"].items():
        failed = c["theorem2"]["failed"]
        if failed:
            desc = "; ".join(f"{f['condition']} needs {f['required']:.4g}, has {f['actual']:.4g}" for f in failed)
            lines.append(f"- **`{name}` gains do NOT satisfy Theorem 2**: {desc}.")
        else:
            lines.append(f"- `{name}` gains satisfy Theorem 2.")
        lines.append(f"  Theorem 1 (attitude) {'holds' if c['theorem1']['ok'] else 'fails'}; "
                     f"b-window (0, {c['theorem1']['b_upper']:.4g}).")
    lines += ["", "The paper states its gains were selected by Algorithm 1; with the reconstructed inertia they "
              "are not: Theorem 2 is a sufficient condition that is extremely conservative here (it asks for "
              "k_omega of order 1e8). The simulations converge anyway.", "", "```", ctext, "```", "", "### Figures", ""]
    for f in figs:
        lines.append(f"![{f.stem}]({f.relative_to(out)})")
    lines += ["", "### Deviations and reconstructions (paper 002)", "",
              "- Equations (1), (2), (9), (12), (26), (35), (39), (40) and (53) are lost in the extraction; the "
              "reconstructions of `docs/paper-002.md` (spec 002) are used: Z-X-Y attitude, x_C construction, exact "
              "yaw rate (Mellinger's approximation is an option), topology 'every follower hears the leader + chain "
              "1-2-3', J = diag(2.64e-3, 2.64e-3, 4.96e-3) kg m^2.",
              "- The leader runs the single-agent tracking law (the paper does not give one); `leader_mode: ideal` "
              "makes it follow its plan exactly, as the proof assumes.",
              "- `hummingbird` (k_omega = 0.07) is the ZJU so3_control gain set, three of whose four gains coincide "
              "with the paper's; the printed 0.7 may be a typo. Both are reported.",
              "- This section uses an obstacle-free straight reference; the forest experiment (MINCO planning) is "
              "not implemented yet.", ""]
    return "\n".join(lines)
