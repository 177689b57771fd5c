"""Flight figures: tracking errors, formation error, distances, rotors, attitude error, paths and map
(paper 002's figures), for results with rotation matrices (:mod:`quadswarm.viz.figure_sets`).

Every function reads a result :class:`xarray.Dataset` (as returned by
:func:`quadswarm.io.results.read_result` or :func:`quadswarm.sim.runner.simulate`) and returns
a :class:`matplotlib.figure.Figure` built without :mod:`matplotlib.pyplot` (no global state;
PNGs are rendered by Agg, constrained layout). Nothing is re-simulated.

Figures and the files :func:`save_flight_figures` writes (``<preset>`` is the ``preset``
label of each run, ``<prefix>`` the optional file-name prefix):

* :func:`fig3_errors`: Fig. 3, local errors ``e_p`` (a) and ``e_v`` (b) of eq. (17) of each
  follower per axis -> ``<prefix>fig3_errors_<preset>.png``;
* :func:`fig_rotors`: rotor speeds of every agent with the rpm limits and the raw (unclamped)
  mixer commands -> ``<prefix>fig_rotors_<preset>.png``;
* :func:`fig_paths_xy`: top view of the leader's reference and of every path (obstacle-free
  version of Fig. 2) -> ``<prefix>fig_paths_xy_<preset>.png``;
* :func:`fig_formation_error`: ``max_i ||p_i - p_0 - h_i*||`` per preset, log scale, with the
  0.05 m threshold -> ``<prefix>fig_formation_error.png``;
* :func:`fig_min_distance`: minimum pairwise inter-agent distance per preset, with two drone
  radii for reference -> ``<prefix>fig_min_distance.png``;
* :func:`fig_attitude_error`: attitude error ``Psi_i`` per agent, one panel per preset, log
  scale -> ``<prefix>fig_attitude_error.png``.

Conventions: agent 0 is the leader. The agents use the paper's colours (leader blue,
follower 1 yellow, 2 purple, 3 green; :func:`agent_color_002`), not the paper-000 palette of
:mod:`quadswarm.viz.style`. Non-finite samples (a diverged run is NaN after its divergence) are
drawn as gaps, and a run with ``status != 0`` is flagged in its title. On logarithmic axes,
non-positive samples are masked (gaps).
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ..analysis.metrics import formation_error
from .style import finite_or_nan, new_figure, protocol_color, save_figure

__all__ = [
    "PAPER002_LEADER_COLOR",
    "PAPER002_FOLLOWER_COLORS",
    "PRESET_COLORS_002",
    "FORMATION_THRESHOLD_M",
    "DRONE_RADIUS_M",
    "agent_color_002",
    "preset_color_002",
    "run_labels",
    "fig3_errors",
    "fig_formation_error",
    "fig_min_distance",
    "fig_rotors",
    "fig_attitude_error",
    "fig_paths_xy",
    "save_flight_figures",
]

#: The leader in the paper's figures (blue).
PAPER002_LEADER_COLOR = "#1f5fbf"
#: Followers 1, 2, 3 in the paper's figures: yellow, purple, green (then tab10 for more).
PAPER002_FOLLOWER_COLORS = ("#e6b400", "#8e44ad", "#2ca02c", "#d62728", "#8c564b", "#e377c2", "#17becf")
#: One colour per gain preset (others get a stable colour from :func:`style.protocol_color`).
PRESET_COLORS_002 = {"paper": "#d62728", "hummingbird": "#1f77b4"}
#: Formation-error threshold of the spec (m).
FORMATION_THRESHOLD_M = 0.05
#: Drone radius used for the reference line of :func:`fig_min_distance` (m).
DRONE_RADIUS_M = 0.25
#: Line styles of rotors 1..4 (the colour is the agent's).
_ROTOR_STYLES = ("-", "--", "-.", ":")
_AXES = ("x", "y", "z")
#: rpm limits in the rotor figure (distinct from every agent colour)
_LIMIT_COLOR = "#c00000"


def agent_color_002(i: int) -> str:
    """Colour of agent ``i`` in the paper-002 figures (0 = leader, blue; 1.. = followers)."""
    i = int(i)
    return PAPER002_LEADER_COLOR if i == 0 else PAPER002_FOLLOWER_COLORS[(i - 1) % len(PAPER002_FOLLOWER_COLORS)]


def preset_color_002(preset: str) -> str:
    """Colour of a gain preset (stable for unknown names too)."""
    return PRESET_COLORS_002.get(str(preset)) or protocol_color(str(preset))


def _agent_label(a: int) -> str:
    return "leader (agent 0)" if int(a) == 0 else f"follower {int(a)}"


# --------------------------------------------------------------------------------------
# dataset helpers
# --------------------------------------------------------------------------------------

def _scenario(ds: xr.Dataset) -> dict:
    try:
        return json.loads(ds.attrs.get("scenario", "{}")) or {}
    except (TypeError, ValueError):
        return {}


def run_labels(ds: xr.Dataset) -> list[str]:
    """One label per run, made unique: the ``preset`` coordinate, or else the first other batch label
    that names the runs (``method``, ...), or ``run<k>``."""
    n = ds.sizes["run"]
    skip = ("run", "draw", "composition", "kernel", "range")
    cands = ["preset"] + [k for k, c in ds.coords.items() if c.dims == ("run",) and k not in skip + ("preset",)]
    raw = [f"run{k}" for k in range(n)]
    for c in cands:
        if c in ds.coords:
            vals = [str(v) for v in np.asarray(ds[c].values).reshape(-1)]
            if all(vals):
                raw = vals
                break
    out = []
    for k, lab in enumerate(raw):
        lab = lab or f"run{k}"
        out.append(lab if raw.count(lab) == 1 else f"{lab}-run{k}")
    return out


def _run_index(ds: xr.Dataset, run: int | str) -> int:
    """Position along ``run`` of ``run`` (an index, or a preset label)."""
    if isinstance(run, str):
        labels = run_labels(ds)
        raw = ([str(v) for v in np.asarray(ds["preset"].values).reshape(-1)]
               if "preset" in ds.coords or "preset" in ds else [])
        for names in (labels, raw):
            if run in names:
                return names.index(run)
        raise KeyError(f"no run with preset {run!r}; have {labels}")
    r = int(run)
    n = ds.sizes["run"]
    if not -n <= r < n:
        raise IndexError(f"run {r} out of range for {n} runs")
    return r % n


def _status_note(ds: xr.Dataset, r: int) -> str:
    if "status" not in ds or int(ds.status.values[r]) == 0:
        return ""
    code = int(ds.status.values[r])
    try:
        names = json.loads(ds.attrs.get("status_codes", "{}")) or {}
    except (TypeError, ValueError):
        names = {}
    t = float(ds.status_time.values[r]) if "status_time" in ds else math.nan
    a = int(ds.status_agent.values[r]) if "status_agent" in ds else -1
    at = f" at t = {t:.2f} s" if math.isfinite(t) else ""
    who = f", agent {a}" if a >= 0 else ""
    return f" [{names.get(str(code), f'status {code}')}{at}{who}]"


def _gains_note(ds: xr.Dataset, r: int) -> str:
    parts = []
    for name, sym in (("position_law.kp", "k_p"), ("position_law.kv", "k_v"), ("attitude_law.kR", "k_R"),
                      ("attitude_law.kw", r"k_\omega")):
        if name in ds:
            v = float(ds[name].values[r])
            if math.isfinite(v):
                parts.append(rf"${sym}$={v:g}")
    return ", ".join(parts)


def _run_title(ds: xr.Dataset, r: int) -> str:
    g = _gains_note(ds, r)
    return f"preset {run_labels(ds)[r]}" + (f" ({g})" if g else "") + _status_note(ds, r)


def _series(ds: xr.Dataset, var: str, r: int) -> np.ndarray:
    """``ds[var]`` of run ``r`` as float (NaN for non-finite), dims ``(time, agent[, ...])``."""
    return finite_or_nan(ds[var].isel(run=r).values)


def _agents(ds: xr.Dataset) -> list[int]:
    return [int(a) for a in ds.agent.values]


def _followers(ds: xr.Dataset) -> list[int]:
    return [a for a in _agents(ds) if a != 0]


def _missing(ax, what: str) -> None:
    ax.text(0.5, 0.5, what, transform=ax.transAxes, ha="center", va="center", color="0.4")


def _rpm_limits(ds: xr.Dataset) -> tuple[float | None, float | None]:
    v = _scenario(ds).get("actuation") or {}
    lo, hi = v.get("rpm_min"), v.get("rpm_max")
    return (None if lo is None else float(lo)), (None if hi is None else float(hi))


def _time_axis(ax, t: np.ndarray) -> None:
    ax.set_xlim(t[0], t[-1])
    ax.grid(alpha=0.3)


def _set_log(ax) -> None:
    ax.set_yscale("log", nonpositive="mask")
    ax.grid(alpha=0.3, which="major")
    ax.grid(alpha=0.12, which="minor")


def _finite_positive(y: np.ndarray) -> bool:
    return bool(np.any(np.isfinite(y) & (y > 0)))


# --------------------------------------------------------------------------------------
# figures
# --------------------------------------------------------------------------------------

def fig3_errors(ds: xr.Dataset, run: int | str = 0) -> Figure:
    """Fig. 3: (a) position errors ``e_p`` and (b) velocity errors ``e_v`` of the followers.

    ``e_p``/``e_v`` are the local (neighbourhood) errors of eq. (17), variables
    ``position_error_local`` / ``velocity_error_local``; one row per axis (x, y, z), column
    (a) for ``e_p`` (m) and (b) for ``e_v`` (m/s), one line per follower in the paper's
    colours. Six axes in all (3 rows x 2 columns). ``run`` is an index or a preset label.
    """
    r = _run_index(ds, run)
    t = ds.time.values
    fig = new_figure(11.0, 7.0)
    axs = fig.subplots(3, 2, sharex=True, squeeze=False)
    fol = _followers(ds)
    idx = {a: k for k, a in enumerate(_agents(ds))}
    for col, (var, sym, unit, head) in enumerate((
            ("position_error_local", "e_{{p,{}}}", "m", "(a) position errors $e_p$ of the followers"),
            ("velocity_error_local", "e_{{v,{}}}", "m/s", "(b) velocity errors $e_v$ of the followers"))):
        if var not in ds:
            for ax in axs[:, col]:
                _missing(ax, f"{var} not recorded")
        else:
            y = _series(ds, var, r)  # (T, A, 3)
            for c in range(3):
                ax = axs[c, col]
                for a in fol:
                    ax.plot(t, y[:, idx[a], c], color=agent_color_002(a), lw=1.3, label=_agent_label(a))
                ax.axhline(0.0, color="0.5", lw=0.6)
        for c in range(3):
            ax = axs[c, col]
            ax.set_ylabel(f"${sym.format(_AXES[c])}$ ({unit})")
            _time_axis(ax, t)
        axs[0, col].set_title(head, fontsize=10)
        axs[-1, col].set_xlabel("time (s)")
    handles = [Line2D([], [], color=agent_color_002(a), lw=1.3, label=_agent_label(a)) for a in fol]
    if handles:
        fig.legend(handles=handles, loc="outside lower center", ncols=len(handles), fontsize=9)
    fig.suptitle(f"Fig. 3, local formation errors (eq. 17), {_run_title(ds, r)}", fontsize=11)
    return fig


def fig_formation_error(ds: xr.Dataset, *, threshold: float = FORMATION_THRESHOLD_M,
                        log: bool = True) -> Figure:
    """Formation error ``max_i ||p_i - p_0 - h_i*||`` (m) vs time, one line per run/preset.

    The line data is exactly :func:`quadswarm.analysis.metrics.formation_error`
    (non-finite samples as NaN), in run order; ``threshold`` is drawn dashed.
    """
    t = ds.time.values
    fig = new_figure(8.0, 4.2)
    ax = fig.add_subplot()
    labels = run_labels(ds)
    if "position" not in ds or "formation_reference" not in ds:
        _missing(ax, "position / formation_reference not recorded")
        fe = np.full((t.size, ds.sizes["run"]), np.nan)
        drawn = False
    else:
        with np.errstate(invalid="ignore", over="ignore"):
            fe = finite_or_nan(formation_error(ds.position, ds.reference_position))
        drawn = True
    if drawn:
        for r, lab in enumerate(labels):
            ax.plot(t, fe[:, r], color=preset_color_002(lab), lw=1.5,
                    label=f"{lab}{_status_note(ds, r)}", gid=f"formation_error:{lab}")
    ax.axhline(threshold, color="k", ls="--", lw=1.0, label=f"threshold {threshold:g} m", gid="threshold")
    if log and _finite_positive(fe):
        _set_log(ax)
    else:
        ax.grid(alpha=0.3)
    ax.set_xlim(t[0], t[-1])
    ax.set_xlabel("time (s)")
    ax.set_ylabel(r"$\max_i \|p_i - p_0 - h_i^*\|$ (m)")
    ax.set_title("Formation error (actual leader position $p_0$)", fontsize=10)
    ax.legend(fontsize=8.5, loc="upper right")
    return fig


def _min_distance_series(ds: xr.Dataset) -> np.ndarray:
    """``(T, R)`` minimum distance over all agent pairs (leader included), NaN if none finite."""
    p = finite_or_nan(ds.position.values)  # (T, R, A, 3)
    n = p.shape[2]
    out = np.full(p.shape[:2], np.nan)
    for i in range(n):
        for j in range(i + 1, n):
            out = np.fmin(out, np.linalg.norm(p[:, :, i] - p[:, :, j], axis=-1))
    return out


def fig_min_distance(ds: xr.Dataset, *, radius: float | None = None) -> Figure:
    """Minimum pairwise inter-agent distance (m, all pairs incl. the leader) vs time per preset.

    A dotted line marks ``2 * radius`` (two drone radii; ``radius`` defaults to
    ``vehicle.radius`` of the scenario, else :data:`DRONE_RADIUS_M`). The closest approach of
    each run is marked and annotated. The methods have no collision avoidance: this is
    reported, not enforced.
    """
    if radius is None:
        radius = float((_scenario(ds).get("vehicle") or {}).get("radius", DRONE_RADIUS_M))
    t = ds.time.values
    fig = new_figure(8.0, 4.2)
    ax = fig.add_subplot()
    labels = run_labels(ds)
    if "position" not in ds or ds.sizes["agent"] < 2:
        _missing(ax, "position not recorded")
    else:
        d = _min_distance_series(ds)
        for r, lab in enumerate(labels):
            c = preset_color_002(lab)
            ax.plot(t, d[:, r], color=c, lw=1.5, label=f"{lab}{_status_note(ds, r)}", gid=f"min_distance:{lab}")
            if np.any(np.isfinite(d[:, r])):
                k = int(np.nanargmin(d[:, r]))
                ax.plot([t[k]], [d[k, r]], ls="", marker="v", color=c, ms=6)
                ax.annotate(f"min {d[k, r]:.3f} m at {t[k]:.2f} s", (t[k], d[k, r]), xytext=(7, 2),
                            textcoords="offset points", fontsize=7.5, color=c, va="bottom",
                            bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.75))
    ax.axhline(2 * radius, color="k", ls=":", lw=1.1, label=f"2 × drone radius = {2 * radius:g} m",
               gid="two_radii")
    ax.set_ylim(bottom=0.0)
    _time_axis(ax, t)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(r"$\min_{i<j} \|p_i - p_j\|$ (m)")
    ax.set_title("Minimum inter-agent distance (all pairs, leader included)", fontsize=10)
    ax.legend(fontsize=8.5, loc="upper right")
    return fig


def fig_rotors(ds: xr.Dataset, run: int | str = 0, *, raw: bool = True) -> Figure:
    """Rotor speeds (rpm) of each agent vs time, one panel per agent, 4 rotors each.

    ``rpm_min``/``rpm_max`` of the scenario's vehicle are drawn dashed (gids ``rpm_min`` and
    ``rpm_max``); with ``raw`` the raw mixer commands before clamping (``rotor_command_raw``)
    are drawn faintly: where they leave the limits the rotors saturate. An agent without
    rotor data (an ideal leader records zeros) is marked as such.
    """
    r = _run_index(ds, run)
    t = ds.time.values
    agents = _agents(ds)
    ncols = 2 if len(agents) > 1 else 1
    nrows = math.ceil(len(agents) / ncols)
    fig = new_figure(11.0, 2.6 * nrows + 1.0)
    axs = np.atleast_1d(fig.subplots(nrows, ncols, sharex=True, sharey=True, squeeze=False)).ravel()
    lo, hi = _rpm_limits(ds)
    w = _series(ds, "rotor_speed", r) if "rotor_speed" in ds else None
    u = _series(ds, "rotor_command_raw", r) if raw and "rotor_command_raw" in ds else None
    sat = {}
    for k, a in enumerate(agents):
        ax = axs[k]
        c = agent_color_002(a)
        wa = None if w is None else w[:, k]
        ua = None if u is None else u[:, k]
        idle = all(x is None or not np.any(np.nan_to_num(x) != 0.0) for x in (wa, ua))
        if w is None:
            _missing(ax, "rotor_speed not recorded")
        elif idle:
            _missing(ax, "no rotor data (ideal leader)")
        else:
            nrot = wa.shape[-1]
            for q in range(nrot):
                ls = _ROTOR_STYLES[q % len(_ROTOR_STYLES)]
                if ua is not None:
                    ax.plot(t, ua[:, q], color=c, ls=ls, lw=0.7, alpha=0.3)
                ax.plot(t, wa[:, q], color=c, ls=ls, lw=1.2, label=f"rotor {q + 1}")
            if ua is not None and lo is not None and hi is not None:
                x = ua[np.isfinite(ua)]
                sat[a] = float(np.mean((x < lo) | (x > hi))) if x.size else math.nan
        if lo is not None:
            ax.axhline(lo, color=_LIMIT_COLOR, ls="--", lw=1.2, gid="rpm_min")
        if hi is not None:
            ax.axhline(hi, color=_LIMIT_COLOR, ls="--", lw=1.2, gid="rpm_max")
        note = f", raw command saturated {100 * sat[a]:.1f}% of samples" if a in sat else ""
        ax.set_title(_agent_label(a) + note, fontsize=9.5, color=c)
        ax.set_ylabel("rotor speed (rpm)")
        _time_axis(ax, t)
    for ax in axs[len(agents):]:
        ax.set_axis_off()
    for ax in axs[max(0, len(agents) - ncols):len(agents)]:
        ax.set_xlabel("time (s)")
    handles = [Line2D([], [], color="0.2", ls=_ROTOR_STYLES[q % 4], lw=1.2, label=f"rotor {q + 1}")
               for q in range(ds.sizes.get("rotor", 4))]
    if u is not None:
        handles.append(Line2D([], [], color="0.2", lw=0.7, alpha=0.3, label="raw mixer command"))
    lim = [f"{v:g}" for v in (lo, hi) if v is not None]
    if lim:
        handles.append(Line2D([], [], color=_LIMIT_COLOR, ls="--", lw=1.2, label=f"limits {' / '.join(lim)} rpm"))
    fig.legend(handles=handles, loc="outside lower center", ncols=len(handles), fontsize=8.5)
    fig.suptitle(f"Rotor speeds, {_run_title(ds, r)}", fontsize=11)
    return fig


def fig_attitude_error(ds: xr.Dataset, *, log: bool = True) -> Figure:
    r"""Attitude error ``Psi_i(t)`` (in [0, 2]) of every agent, one panel per run/preset, log y."""
    t = ds.time.values
    labels = run_labels(ds)
    n = len(labels)
    fig = new_figure(min(5.2 * n, 16.0) if n > 1 else 7.0, 4.2)
    axs = np.atleast_1d(fig.subplots(1, n, sharey=True, squeeze=False)).ravel()
    agents = _agents(ds)
    for r, lab in enumerate(labels):
        ax = axs[r]
        if "attitude_error_psi" not in ds:
            _missing(ax, "attitude_error_psi not recorded")
            ax.grid(alpha=0.3)
        else:
            psi = _series(ds, "attitude_error_psi", r)  # (T, A)
            for k, a in enumerate(agents):
                ax.plot(t, psi[:, k], color=agent_color_002(a), lw=1.5 if a == 0 else 1.2,
                        ls="--" if a == 0 else "-", label=_agent_label(a))
            if log and _finite_positive(psi):
                _set_log(ax)
            else:
                ax.grid(alpha=0.3)
        ax.set_xlim(t[0], t[-1])
        ax.set_xlabel("time (s)")
        ax.set_title(f"{lab}{_status_note(ds, r)}", fontsize=10)
    axs[0].set_ylabel(r"$\Psi_i = \frac{1}{2}\,\mathrm{tr}(I - R_{d,i}^\top R_i)$ (-)")
    handles = [Line2D([], [], color=agent_color_002(a), ls="--" if a == 0 else "-", label=_agent_label(a))
               for a in agents]
    fig.legend(handles=handles, loc="outside lower center", ncols=len(handles), fontsize=8.5)
    fig.suptitle(r"Attitude error $\Psi_i(t)$ per agent", fontsize=11)
    return fig


def fig_paths_xy(ds: xr.Dataset, run: int | str = 0) -> Figure:
    """Top view (x-y, m) of the leader's reference, the leader's path and the followers' paths.

    Circles mark the start of each path, squares its last finite sample; the star is the
    leader's goal (``leader.goal`` of the scenario, else the last reference sample) and the
    hollow markers the desired formation there (goal + ``h_i*``). Obstacle-free version of
    Fig. 2 (equal axis scales).
    """
    r = _run_index(ds, run)
    fig = new_figure(11.0, 4.8)
    ax = fig.add_subplot()
    _draw_map(ax, ds)
    agents = _agents(ds)
    idx = {a: k for k, a in enumerate(agents)}
    goal = None
    lead = _scenario(ds).get("leader") or {}
    if lead.get("goal") is not None:
        goal = np.asarray(lead["goal"], float)[:3]
    ref0 = None
    if "reference_position" in ds and 0 in idx:
        ref0 = _series(ds, "reference_position", r)[:, idx[0]]
        ax.plot(ref0[:, 0], ref0[:, 1], color="k", ls=(0, (5, 3)), lw=1.0, alpha=0.8, zorder=3,
                label=r"leader reference $p_0^*$")
        if goal is None:
            ok = np.flatnonzero(np.all(np.isfinite(ref0), axis=-1))
            goal = ref0[ok[-1]] if ok.size else None
    if "position" not in ds:
        _missing(ax, "position not recorded")
    else:
        p = _series(ds, "position", r)
        for a in agents:
            x = p[:, idx[a]]
            c = agent_color_002(a)
            ax.plot(x[:, 0], x[:, 1], color=c, lw=2.0 if a == 0 else 1.4, zorder=2 if a == 0 else 1,
                    label=_agent_label(a))
            ok = np.flatnonzero(np.all(np.isfinite(x[:, :2]), axis=-1))
            if ok.size:
                ax.plot([x[ok[0], 0]], [x[ok[0], 1]], ls="", marker="o", ms=6, color=c, zorder=4)
                ax.plot([x[ok[-1], 0]], [x[ok[-1], 1]], ls="", marker="s", ms=5, color=c, zorder=4)
    if goal is not None and np.all(np.isfinite(goal[:2])):
        ax.plot([goal[0]], [goal[1]], ls="", marker="*", ms=14, color="k", mfc="none", zorder=5)
        if "formation_reference" in ds:
            h = _series(ds, "formation_reference", r)[-1]
            for a in _followers(ds):
                hi = h[idx[a]]
                if np.all(np.isfinite(hi[:2])):
                    ax.plot([goal[0] + hi[0]], [goal[1] + hi[1]], ls="", marker="o", ms=9, mfc="none",
                            mec=agent_color_002(a), mew=1.2, zorder=5)
    handles, labs = ax.get_legend_handles_labels()
    extra = [("o", "start", "0.3", None), ("s", "end (last finite sample)", "0.3", None),
             ("*", "leader goal", "k", "none"), ("o", r"desired formation at goal ($h_i^*$)", "0.3", "none")]
    for m, lab, c, mfc in extra:
        handles.append(Line2D([], [], ls="", marker=m, color=c, mfc=mfc if mfc else c,
                              ms=10 if m == "*" else 6))
        labs.append(lab)
    fig.legend(handles, labs, fontsize=8, loc="outside right upper")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"Paths, top view, {_run_title(ds, r)}", fontsize=10)
    return fig


def _corridor_polygons(ds: xr.Dataset) -> list[np.ndarray]:
    """Vertices (x, y) of each corridor polytope at flight altitude, from the half-space rows."""
    from scipy.spatial import HalfspaceIntersection
    if "corridor_polytopes" not in ds.attrs:
        return []
    polys = json.loads(ds.attrs["corridor_polytopes"])
    path = np.asarray(json.loads(ds.attrs["corridor_path"]), float)
    out = []
    for k, h in enumerate(polys):
        h = np.asarray(h, float)
        h2 = h[np.abs(h[:, 2]) < 0.5][:, [0, 1, 3]]   # vertical faces: n_x x + n_y y + d <= 0
        inner = 0.5 * (path[k, :2] + path[k + 1, :2])
        try:
            hs = HalfspaceIntersection(h2, inner)
        except Exception:  # noqa: BLE001 - a degenerate polygon is skipped, not fatal for a figure
            continue
        v = hs.intersections
        c = v.mean(axis=0)
        out.append(v[np.argsort(np.arctan2(v[:, 1] - c[1], v[:, 0] - c[0]))])
    return out


def _draw_map(ax, ds: xr.Dataset) -> None:
    """Obstacles (raw filled, inflated dashed) and the corridor polygons, if the result has them."""
    from matplotlib.patches import Circle, Polygon
    if "obstacles" not in ds.attrs:
        return
    cyl = np.asarray(json.loads(ds.attrs["obstacles"]), float).reshape(-1, 3)
    inflate = float(ds.attrs.get("corridor_inflation_m", 0.0))
    for k, v in enumerate(_corridor_polygons(ds)):
        ax.add_patch(Polygon(v, closed=True, fc="tab:green", ec="tab:green", alpha=0.08, lw=0.6,
                             label="corridor polytopes" if k == 0 else None))
    for k, (x, y, rad) in enumerate(cyl):
        ax.add_patch(Circle((x, y), rad, fc="0.35", ec="0.2", lw=0.5, label="obstacles" if k == 0 else None))
        if inflate > 0:
            ax.add_patch(Circle((x, y), rad + inflate, fill=False, ec="0.6", lw=0.4, ls=":",
                                label=f"inflated by $r_{{inf}}$ = {inflate:g} m" if k == 0 else None))
    if cyl.size:
        r = cyl[:, 2] + inflate
        ax.update_datalim(np.c_[cyl[:, 0] - r, cyl[:, 1] - r])
        ax.update_datalim(np.c_[cyl[:, 0] + r, cyl[:, 1] + r])


def fig_clearance(ds: xr.Dataset) -> Figure:
    """Obstacle clearance over time per preset: leader to the inflated cylinders, followers to the raw ones."""
    from ..analysis.clearance import clearance_series
    fig = new_figure(10.0, 4.2)
    ax = fig.add_subplot()
    if "obstacles" not in ds.attrs:
        _missing(ax, "no obstacles in this result")
        return fig
    cyl = np.asarray(json.loads(ds.attrs["obstacles"]), float).reshape(-1, 3)
    inflate = float(ds.attrs.get("corridor_inflation_m", 0.0))
    lead, fol = clearance_series(ds, cyl, inflate)
    t = ds.time.values
    for r, name in enumerate(run_labels(ds)):
        c = preset_color_002(name)
        ax.plot(t, lead[:, r], color=c, lw=1.4, label=f"{name}: leader to inflated obstacles")
        ax.plot(t, fol[:, r], color=c, lw=1.0, ls="--", label=f"{name}: closest follower to obstacles")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.axhline(0.25, color="tab:red", lw=0.8, ls=":", label="drone radius 0.25 m")
    ax.set_ylim(-0.5, min(6.0, np.nanmax(np.r_[lead.ravel(), fol.ravel(), 1.0]) + 0.5))
    _time_axis(ax, t)
    ax.set_ylabel("horizontal clearance (m)")
    ax.set_title("Obstacle clearance", fontsize=10)
    ax.grid(alpha=0.3)
    fig.legend(fontsize=8, loc="outside right upper")
    return fig


# --------------------------------------------------------------------------------------
# saving
# --------------------------------------------------------------------------------------

def save_flight_figures(ds: xr.Dataset, out_dir: str | Path, *, prefix: str = "", dpi: int = 120,
                          runs: Sequence[int | str] | None = None, **kwargs: Any) -> list[Path]:
    """Write the paper-002 figures of ``ds`` as PNG into ``out_dir`` and return their paths.

    Per run (every run, or those of ``runs``: indices or preset labels), with the run's
    preset label in the name: ``fig3_errors_<preset>.png``, ``fig_rotors_<preset>.png``,
    ``fig_paths_xy_<preset>.png``. Then, for the whole dataset (all presets in one figure):
    ``fig_formation_error.png``, ``fig_min_distance.png``, ``fig_attitude_error.png``, and
    for a result with obstacles ``fig_clearance.png``; the path figure then draws the
    obstacles, their inflation and the corridor (the paper's Fig. 2). Every name starts with
    ``prefix``.  Further keyword arguments are accepted for forward compatibility and ignored.
    """
    if kwargs:
        warnings.warn(f"save_flight_figures: ignoring unsupported options {sorted(kwargs)}",
                      stacklevel=2)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    labels = run_labels(ds)
    sel = range(ds.sizes["run"]) if runs is None else [_run_index(ds, x) for x in runs]
    paths: list[Path] = []

    def _save(fig: Figure, name: str) -> None:
        paths.append(save_figure(fig, out / f"{prefix}{name}.png", dpi))

    for r in sel:
        lab = labels[r]
        _save(fig3_errors(ds, r), f"fig3_errors_{lab}")
        _save(fig_rotors(ds, r), f"fig_rotors_{lab}")
        _save(fig_paths_xy(ds, r), f"fig_paths_xy_{lab}")
    _save(fig_formation_error(ds), "fig_formation_error")
    _save(fig_min_distance(ds), "fig_min_distance")
    _save(fig_attitude_error(ds), "fig_attitude_error")
    if "obstacles" in ds.attrs and json.loads(ds.attrs["obstacles"]):
        _save(fig_clearance(ds), "fig_clearance")
    return paths
