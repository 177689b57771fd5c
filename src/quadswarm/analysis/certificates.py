"""Paper 002's Theorems 1-2 and Algorithm 1 for the runs of a scenario (docs/paper-002.md, "Certificates").

The theorems are about the composition *distributed formation law (18) + geometric attitude law (17)
on the rigid body*; :func:`certify` evaluates them for the gains of every run of such a scenario
(with each run's initial attitude errors ``Psi_i(0)`` from the controller at t = 0, for (28)).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..control.gains import check_theorem1, check_theorem2, format_certificate, select_gains
from ..errors import ConfigError
from ..planning.polynomial import PiecewisePolynomial

__all__ = ["certify", "certificate_metrics", "CERTIFICATE_METRICS",
           "certificate_text", "initial_psi", "thrust_bound", "require_certifiable", "certifiable",
           "fly_gains", "flight_text"]


def certifiable(s) -> bool:
    """Whether ``s`` (one run's scenario) is the composition the theorems are about."""
    return s.position_law.law == "distributed-formation" and s.attitude_law.law == "se3" and \
        s.vehicle.model == "rigid-body"


def require_certifiable(s) -> None:
    """ConfigError unless ``s`` is the composition the theorems are about."""
    if s.position_law.law != "distributed-formation" or s.attitude_law.law != "se3" or s.vehicle.model != "rigid-body":
        raise ConfigError("position_law.law", "paper 002's certificates need position_law 'distributed-formation', "
                          f"attitude_law 'se3' and vehicle 'rigid-body' (got {s.position_law.law!r}, "
                          f"{s.attitude_law.law!r}, {s.vehicle.model!r})")


def thrust_bound(rs, n_samples: int = 2001) -> np.ndarray:
    """``D_i = 1.05 max_t c_i*(t)`` per follower (Assumption 5), m/s^2, ``(N,)``: the reference thrust
    ``c_i* = ||h_i*'' + p0*'' + g e3||`` from the flatness map of the plans (:class:`SwarmFlatness`)."""
    from ..control.flatness import SwarmFlatness
    from ..vehicles.models import inertia_matrix
    r = rs.runs[0].scenario
    t = np.linspace(0.0, rs.simulation.duration, n_samples)
    lead = np.moveaxis(rs.leader(t, order=4), 0, 1)                                   # (T, 5, 3)
    h = np.stack([np.moveaxis(PiecewisePolynomial(rs.h_breaks, rs.h_coeffs[i])(t, order=4), 0, 1)
                  for i in range(1, rs.n_agents)], 1)                                  # (T, N, 5, 3)
    flat = SwarmFlatness(inertia=inertia_matrix(r.vehicle), g=r.vehicle.g).reverse(lead[:, None], h, rs.yaw[0, 1:])
    return 1.05 * flat["c"].max(axis=0)


def _gains(r) -> tuple[float, float, float, float]:
    return r.position_law.kp, r.position_law.kv, r.attitude_law.kR, r.attitude_law.kw


def initial_psi(rs, run: int = 0) -> np.ndarray:
    """``Psi(R_i(0), R_i*(0))`` of the followers: the attitude error the controller commands at t = 0."""
    from ..control.flatness import N_FLAT
    from ..control.formation import C_PSI, N_CTRL, formation_control_agent
    from ..vehicles.models import inertia_matrix
    r = rs.runs[run].scenario
    lead = rs.leader(0.0, order=4)
    href = np.stack([rs.formation(i)(0.0, order=4) for i in range(rs.n_agents)])
    indptr, indices, weights = rs.topology.csr()
    work = np.empty(N_FLAT + 40)
    out = np.empty(N_CTRL)
    jm = np.ascontiguousarray(inertia_matrix(r.vehicle).ravel())
    gains = np.asarray(_gains(r), float)
    psi = []
    for i in range(1, rs.n_agents):
        formation_control_agent(i, np.ascontiguousarray(rs.x0[run]), 0, 3, 6, 15, href, lead,
                                np.ascontiguousarray(rs.yaw[run, i]), indptr, indices, weights, gains, r.vehicle.g,
                                jm, 0, work, out)
        psi.append(out[C_PSI])
    return np.asarray(psi)


def certify(s, batch=None, *, select: bool = False) -> dict[str, Any]:
    """Theorem 1-2 certificates for the gains of every run of ``s``.

    Returns ``{"D": (N,), "Omega1": float, "runs": {label: {"theorem1": ..., "theorem2": ...}},
    "selected": select_gains result (if ``select``)}``; a run's label is its ``preset`` (or ``run<k>``).
    """
    from ..scenarios.build import build_run_set
    from ..vehicles.models import inertia_matrix
    batch = batch or build_run_set(s)
    groups = [g for g in batch.groups if certifiable(g.runs[0].scenario)]
    if not groups:
        require_certifiable(s)
        raise ConfigError("position_law.law", "no run of the batch has the certified composition")
    rs = groups[0]
    n = s.topology.followers
    jl = [inertia_matrix(s.vehicle)] * n
    s = rs.runs[0].scenario
    d = np.full(n, s.certificates.D) if s.certificates.D is not None else thrust_bound(rs)
    om = s.certificates.Omega1
    out: dict[str, Any] = {"D": d, "Omega1": om, "runs": {}}
    for g in groups:
        for k, spec in enumerate(g.runs):
            r = spec.scenario
            kp, kv, kR, kw = _gains(r)
            axes = [v for n, v in spec.labels.items() if n not in ("protocol", "preset", "range") and v]
            label = spec.labels.get("preset") or ", ".join(axes) or f"run{int(g.run_index[k])}"
            t1 = check_theorem1(kR, kw, jl)
            t2 = check_theorem2(g.topology, jl, d, om, kp, kv, kR, kw, v_sign=s.certificates.v_sign,
                                Psi0=initial_psi(g, k))
            out["runs"][label] = {"theorem1": t1, "theorem2": t2}
    if select:
        # Algorithm 1 keeps kp, kv of the first run; R_i*(0) depends on kp, kv only, so the initial
        # attitude errors of the selected gains are those of run 0: (28) is checked with them
        r0 = rs.runs[0].scenario
        out["selected"] = select_gains(rs.topology, jl, d, Omega1=om, kp=r0.position_law.kp, kv=r0.position_law.kv,
                                       v_sign=s.certificates.v_sign, Psi0=initial_psi(rs, 0))
    return out


#: the per-run metrics :func:`certificate_metrics` gives (``quadswarm tune`` constraints)
CERTIFICATE_METRICS = ("theorem1_ok", "theorem2_ok", "theorem2_failed_conditions")


def certificate_metrics(batch) -> list[dict[str, Any] | None]:
    """Theorems 1-2 for every run of a batch, in batch order: ``theorem1_ok`` (the initial-condition check
    (21) with the run's ``Psi_i(0)``), ``theorem2_ok`` and ``theorem2_failed_conditions`` (the count of
    (28)-(38) that fail), or ``None`` for a run whose composition the theorems are not about.  ``D_i`` and
    ``Omega1`` as in :func:`certify` (the run's ``certificates`` section)."""
    from ..vehicles.models import inertia_matrix
    out: list[dict[str, Any] | None] = [None] * batch.n_runs
    for g in batch.groups:
        r0 = g.runs[0].scenario
        if not certifiable(r0):
            continue
        jl = [inertia_matrix(r0.vehicle)] * r0.topology.followers
        d = np.full(r0.topology.followers, r0.certificates.D) if r0.certificates.D is not None else thrust_bound(g)
        for k, spec in enumerate(g.runs):
            r = spec.scenario
            kp, kv, kR, kw = _gains(r)
            psi0 = initial_psi(g, k)
            t1 = check_theorem1(kR, kw, jl, Psi0=psi0)
            t2 = check_theorem2(g.topology, jl, d, r.certificates.Omega1, kp, kv, kR, kw,
                                v_sign=r.certificates.v_sign, Psi0=psi0)
            out[int(g.run_index[k])] = {"theorem1_ok": bool(t1["ok"]), "theorem2_ok": bool(t2["ok"]),
                                        "theorem2_failed_conditions": len(t2["failed"])}
    return out


def certificate_text(cert: dict[str, Any]) -> str:
    """Plain-text certificate report for every run (and the selected gains, if any)."""
    parts = [f"D_i = {np.array2string(np.asarray(cert['D']), precision=3)} m/s^2, Omega1 = {cert['Omega1']:g}"]
    for name, c in cert["runs"].items():
        parts.append(format_certificate(c["theorem2"], label=f"preset {name}"))
        t1 = c["theorem1"]
        parts.append(f"Theorem 1 (attitude subsystem) for preset {name}: {'holds' if t1['ok'] else 'FAILS'}; "
                     f"b-window (27) = (0, {t1['b_upper']:.4g})")
    if "selected" in cert:
        parts.append(format_certificate(cert["selected"], label="selected"))
    return "\n\n".join(parts)


def fly_gains(s, gains: dict[str, float], *, duration: float = 5.0, dt: float | None = None) -> dict[str, Any]:
    """Simulate scenario ``s`` with given gains on its own vehicle and actuation (a short single run).

    Theorem 2 ignores the rotor limits; this measures what the gains do on the scenario's vehicle:
    the batch is dropped, ``position_law.kp, kv`` and ``attitude_law.kR, kw`` are set to ``gains``,
    and the run lasts ``min(duration, simulation.duration)`` s (no extension to a plan), recorded at
    every step up to 1 kHz.

    Parameters
    ----------
    s
        A scenario of the certified composition (:func:`require_certifiable`).
    gains
        ``kp`` (1/s^2), ``kv`` (1/s), ``kR`` (N m), ``kw`` (N m s); other keys are ignored.
    duration
        Simulated time, s.
    dt
        Integration step, s (default: the scenario's ``simulation.dt``).

    Returns
    -------
    dict
        ``gains``, ``duration_s``, ``dt_s``, ``motors`` (rotor actuation), ``motor_saturation_fraction``
        (raw rotor commands outside ``[rpm_min, rpm_max]``, fraction of the samples of every agent; 0
        without rotors), ``max_attitude_error_psi`` and its ``..._agent`` (``Psi = 1/2 tr(I - R*^T R)``,
        0..2), ``first_flip_time_s`` (s, first sample with ``Psi > 1``, an attitude error beyond 90 deg;
        ``inf`` if none) and ``first_flip_agent`` (-1 if none), ``max_position_error_m`` (m,
        ``|p_i - p_i^ref|``), ``status`` (code), ``status_name`` and ``status_time_s``.
    """
    from ..scenarios.build import build_run_set
    from ..scenarios.loader import with_overrides
    from ..sim.runner import simulate
    from ..sim.status import status_name
    from .actuators import motor_saturation_fraction
    require_certifiable(s)
    dt = s.simulation.dt if dt is None else float(dt)
    t_end = min(float(duration), s.simulation.duration)
    rate = min(1000.0, 1.0 / dt)
    g = {k: float(gains[k]) for k in ("kp", "kv", "kR", "kw")}
    motors = s.actuation.model == "rotors"
    record = ["position", "reference_position", "attitude_error_psi"] + (["rotor_command_raw"] if motors else [])
    s2 = with_overrides(s, {"batch": None, "simulation.dt": dt, "simulation.duration": t_end,
                            "simulation.extend_to_plan_s": None, "simulation.record_rate_hz": rate,
                            "simulation.record": record, "position_law.kp": g["kp"], "position_law.kv": g["kv"],
                            "attitude_law.kR": g["kR"], "attitude_law.kw": g["kw"]})
    ds = simulate(build_run_set(s2))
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
    sat = float(motor_saturation_fraction(ds, s.actuation.rpm_min, s.actuation.rpm_max)[0]) if motors else 0.0
    code = int(ds.status.values[0])
    return {"gains": g, "duration_s": t_end, "dt_s": dt, "motors": motors, "motor_saturation_fraction": sat,
            "max_attitude_error_psi": float(finite.max()), "max_attitude_error_agent": agent,
            "first_flip_time_s": flip_t, "first_flip_agent": flip_agent,
            "max_position_error_m": float(np.nanmax(perr)) if np.isfinite(perr).any() else math.nan,
            "status": code, "status_name": status_name(code), "status_time_s": float(ds.status_time.values[0])}


def percent(x: float) -> str:
    """``100 x`` with 2 decimals, more where that would round a fraction below 1 up to 100.00."""
    p = f"{100.0 * x:.2f}"
    return f"{100.0 * x:.4f}" if p == "100.00" and x < 1.0 else p


def flight_text(f: dict[str, Any]) -> str:
    """One paragraph on a :func:`fly_gains` result: saturation, attitude error, first flip, status."""
    def who(a: int) -> str:
        return "the leader" if a == 0 else f"follower {a}"
    model = "the rotor model" if f["motors"] else "the vehicle model (ideal actuation)"
    flip = (f"the first flip (Psi > 1, attitude error beyond 90 deg) at t = {f['first_flip_time_s']:.3f} s "
            f"({who(f['first_flip_agent'])})" if math.isfinite(f["first_flip_time_s"])
            else f"no flip (Psi > 1) within {f['duration_s']:g} s")
    status = f["status_name"] + ("" if f["status"] == 0 else f" at t = {f['status_time_s']:.3f} s")
    return (f"the certified gains were simulated on {model}: {f['duration_s']:g} s at dt = {f['dt_s']:g} s "
            f"(kR = {f['gains']['kR']:.4g}, kw = {f['gains']['kw']:.4g}): rotor commands saturated in "
            f"{percent(f['motor_saturation_fraction'])} % of the samples, max attitude error Psi = "
            f"{f['max_attitude_error_psi']:.3f} ({who(f['max_attitude_error_agent'])}), {flip}, max distance from "
            f"the reference {f['max_position_error_m']:.3g} m, status {status}.")
