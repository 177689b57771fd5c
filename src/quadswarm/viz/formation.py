"""Formation figures: geometry, adjacent distances by initial range, convergence tables (paper 000's Figs. 3-6).

Used for results with Euler-angle attitudes and virtual states (:mod:`quadswarm.viz.figure_sets`).

Every function reads a result :class:`xarray.Dataset` (as returned by
:func:`quadswarm.io.results.read_result`) and returns a :class:`matplotlib.figure.Figure`
built without :mod:`matplotlib.pyplot` (no global state; PNGs are rendered by Agg). Nothing
is re-simulated.

Figures and the files :func:`save_formation_figures` writes:

* :func:`fig3_panel` (``"a"`` ... ``"f"``): Fig. 3 (a)-(f), the Sec. 5.1 feasibility run ->
  ``fig3a.png`` ... ``fig3f.png``; :func:`fig3`: the same six panels on one page (not saved);
* :func:`fig_adjacent_by_range`: Figs. 4 and 5, adjacent distances per initial range (the
  paper's Fig. 4 is the finite-time law (34), Fig. 5 the proposed fixed-time law (8)) ->
  ``fig4_finite-time.png``, ``fig5_fixed-time.png``, ``fig_adjacent_linear.png``, and the
  same names with ``_paper-literal`` for that preset;
* :func:`fig6`: Fig. 6, 3-D paths from (10,20): (a) finite-time (34), (b) the proposed
  fixed-time law -> ``fig6.png`` (``fig6_paper-literal.png``);
* :func:`fig_convergence_summary`: Table 2 as bars, the paper's values beside ->
  ``convergence_times.png``;
* :func:`fig_monte_carlo`: Monte-Carlo convergence times as box plots ->
  ``monte_carlo_convergence.png``.

Conventions: agent 0 is the virtual leader (always red), followers 1..N have fixed colours
(:mod:`quadswarm.viz.style`), protocols have fixed colours. Non-finite samples (a diverged run
is NaN after its divergence) are drawn as gaps; a run with ``status != 0`` is flagged in its
title. A convergence time of ``inf`` (not converged within the horizon) is drawn at the horizon
and labelled ``>T``, never dropped.
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from matplotlib.figure import Figure, FigureBase
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from mpl_toolkits.mplot3d import Axes3D  # noqa: F401  (registers the "3d" projection)

from ..analysis.metrics import adjacent_distances, run_metrics, settling_time
from .style import (
    LEADER_COLOR,
    PRESET_ALPHA,
    agent_color,
    finite_or_nan,
    new_figure,
    pair_color,
    protocol_color,
    protocol_label,
    save_figure,
)

__all__ = [
    "RANGES",
    "PROTOCOLS",
    "formation_spec",
    "select_runs",
    "fig3",
    "fig3_panel",
    "fig_adjacent_by_range",
    "fig6",
    "convergence_table",
    "fig_convergence_summary",
    "fig_monte_carlo",
    "save_formation_figures",
]

#: Initial ranges of Table 2, in the paper's order.
RANGES = ("(0,2)", "(3,5)", "(5,10)", "(10,20)")
#: Protocols in drawing order.
PROTOCOLS = ("fixed-time", "finite-time", "linear")
_PRESETS = ("repro", "paper-literal")
_AXES = ("x", "y", "z")
_FIG3_PANELS = ("a", "b", "c", "d", "e", "f")
#: paper figure number of the adjacent-distance figure of each protocol (paper 000: Fig. 4 is the
#: finite-time law (34), Fig. 5 the proposed fixed-time law (8))
_ADJ_FIGNO = {"finite-time": 4, "fixed-time": 5}
#: protocols of Fig. 6 in panel order: (a) finite-time (34), (b) the proposed fixed-time law
FIG6_PROTOCOLS = ("finite-time", "fixed-time")


# --------------------------------------------------------------------------------------
# dataset helpers
# --------------------------------------------------------------------------------------

def _scenario(ds: xr.Dataset) -> dict:
    try:
        return json.loads(ds.attrs.get("scenario", "{}")) or {}
    except (TypeError, ValueError):
        return {}


def formation_spec(ds: xr.Dataset) -> tuple[list[tuple[int, int]], float | None]:
    """Monitored pairs and desired distance ``d*`` (m) of a result.

    Taken from ``formation.adjacent_pairs`` / ``formation.adjacent_distance`` of the scenario
    JSON in ``ds.attrs["scenario"]``; without it, the ring ``(1,2), ..., (N,1)`` and the mean
    pair distance of ``formation_offset`` are used.
    """
    f = _scenario(ds).get("formation") or {}
    pairs = [(int(i), int(j)) for i, j in (f.get("adjacent_pairs") or [])]
    d_star = f.get("adjacent_distance")
    if not pairs:
        n = ds.sizes["agent"] - 1
        pairs = [(i, i % n + 1) for i in range(1, n + 1)] if n > 1 else []
    if d_star is None and pairs and "formation_offset" in ds:
        off = np.asarray(ds.formation_offset.values)[0]
        d_star = float(np.mean([np.linalg.norm(off[i] - off[j]) for i, j in pairs]))
    return pairs, (None if d_star is None else float(d_star))


def _label(ds: xr.Dataset, name: str) -> np.ndarray | None:
    return np.asarray(ds[name].values).astype(str) if name in ds.coords or name in ds else None


def select_runs(ds: xr.Dataset, *, protocol: str | None = None, preset: str | None = None,
                range: str | None = None, draw: int | None = None,  # noqa: A002
                min_draw: int | None = None) -> np.ndarray:
    """Indices (positions along ``run``) of the runs matching every given label."""
    keep = np.ones(ds.sizes["run"], bool)
    for name, want in (("protocol", protocol), ("preset", preset), ("range", range)):
        if want is not None:
            lab = _label(ds, name)
            keep &= (lab == str(want)) if lab is not None else False
    if draw is not None or min_draw is not None:
        d = np.asarray(ds["draw"].values) if "draw" in ds.coords or "draw" in ds else np.full(keep.size, -1)
        if draw is not None:
            keep &= d == draw
        if min_draw is not None:
            keep &= d >= min_draw
    return np.flatnonzero(keep)


def _horizon(ds: xr.Dataset) -> float:
    return float(ds.time.values[-1])


def _status_note(ds: xr.Dataset, r: int) -> str:
    if "status" not in ds or int(ds.status.values[r]) == 0:
        return ""
    code = int(ds.status.values[r])
    names = {}
    try:
        names = json.loads(ds.attrs.get("status_codes", "{}"))
    except (TypeError, ValueError):
        pass
    t = float(ds.status_time.values[r]) if "status_time" in ds else math.nan
    a = int(ds.status_agent.values[r]) if "status_agent" in ds else -1
    what = names.get(str(code), f"status {code}")
    at = f" at t = {t:.2f} s" if math.isfinite(t) else ""
    who = f", agent {a}" if a >= 0 else ""
    return f" [{what}{at}{who}]"


def _run_title(ds: xr.Dataset, r: int) -> str:
    parts = []
    for name in ("protocol", "preset", "range"):
        lab = _label(ds, name)
        if lab is not None and lab[r]:
            parts.append(f"range {lab[r]} m" if name == "range" else str(lab[r]))
    if "draw" in ds.coords and int(ds.draw.values[r]) >= 0:
        parts.append(f"draw {int(ds.draw.values[r])}")
    return ", ".join(parts) + _status_note(ds, r)


def _series(ds: xr.Dataset, var: str, r: int) -> np.ndarray:
    """``ds[var]`` of run ``r`` as float (NaN for non-finite), dims ``(time, agent[, axis])``."""
    return finite_or_nan(ds[var].isel(run=r).values)


def _pair_distances(ds: xr.Dataset, r: int, pairs: Sequence[tuple[int, int]]) -> np.ndarray:
    """``(T, P)`` adjacent distances of run ``r`` (NaN where not finite)."""
    d = adjacent_distances(ds.position.isel(run=[r]), pairs).values[:, 0, :]
    return finite_or_nan(d)


def _followers(ds: xr.Dataset) -> list[int]:
    return [int(a) for a in ds.agent.values if int(a) != 0]


def _last_finite(p: np.ndarray) -> np.ndarray | None:
    ok = np.flatnonzero(np.all(np.isfinite(p), axis=-1))
    return None if ok.size == 0 else p[ok[-1]]


def _missing(ax, what: str) -> None:
    text = getattr(ax, "text2D", ax.text)      # a 3-D axes places 2-D text with text2D
    text(0.5, 0.5, what, transform=ax.transAxes, ha="center", va="center", color="0.4")


# --------------------------------------------------------------------------------------
# panel drawers (draw into a Figure or SubFigure)
# --------------------------------------------------------------------------------------

def _draw_paths3d(ax, ds: xr.Dataset, r: int, *, legend: bool = True, formation: bool = True) -> np.ndarray:
    """3-D paths of run ``r`` into ``ax``; returns the finite points drawn (for shared limits)."""
    p = _series(ds, "position", r)  # (T, A, 3)
    pts = []
    for k, a in enumerate(int(v) for v in ds.agent.values):
        x = p[:, k]
        c = agent_color(a)
        lab = "leader (virtual)" if a == 0 else f"quadrotor {a}"
        ax.plot(x[:, 0], x[:, 1], x[:, 2], color=c, lw=2.0 if a == 0 else 1.4,
                ls="--" if a == 0 else "-", label=lab)
        ax.scatter([x[0, 0]], [x[0, 1]], [x[0, 2]], color=c, marker="o", s=28, depthshade=False)
        end = _last_finite(x)
        if end is not None:
            ax.scatter([end[0]], [end[1]], [end[2]], color=c, marker="s", s=18, depthshade=False)
        pts.append(x[np.all(np.isfinite(x), axis=-1)])
    if formation:
        pairs, _ = formation_spec(ds)
        idx = {int(a): k for k, a in enumerate(ds.agent.values)}
        first = True
        for i, j in pairs:
            if i in idx and j in idx:
                ei, ej = _last_finite(p[:, idx[i]]), _last_finite(p[:, idx[j]])
                if ei is not None and ej is not None:
                    ax.plot([ei[0], ej[0]], [ei[1], ej[1]], [ei[2], ej[2]], color="0.35", lw=0.9, ls=":",
                            label="final formation" if first else None)
                    first = False
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    if legend:
        h, lab = ax.get_legend_handles_labels()
        h += [Line2D([], [], ls="", marker="o", color="0.3"), Line2D([], [], ls="", marker="s", color="0.3")]
        lab += ["start", "end"]
        ax.legend(h, lab, loc="upper left", fontsize=7.5, ncols=2)
    return np.concatenate(pts) if pts else np.zeros((0, 3))


def _panel_a(fb: FigureBase, ds: xr.Dataset, r: int) -> None:
    ax = fb.add_subplot(projection="3d")
    if "position" not in ds:
        _missing(ax, "position not recorded")
    else:
        _draw_paths3d(ax, ds, r)
    ax.set_title("(a) trajectories of the quadrotors and the leader" + _status_note(ds, r), fontsize=10)


def _draw_distances(ax, ds: xr.Dataset, r: int, pairs, d_star: float | None, eps: float | None) -> float:
    """Adjacent distances of run ``r``: one line per pair first (in ``pairs`` order), then d*.

    Returns the settling time of ``max |d - d*|`` at ``eps`` (``nan`` if not computed).
    """
    t = ds.time.values
    d = _pair_distances(ds, r, pairs)
    for k, (i, j) in enumerate(pairs):
        ax.plot(t, d[:, k], color=pair_color(k), lw=1.4, label=rf"$\|p_{i}-p_{j}\|$")
    tc = math.nan
    if d_star is not None:
        ax.axhline(d_star, color="k", ls="--", lw=1.1, label=f"$d^*$ = {d_star:g} m")
        if eps is not None and d.shape[1]:
            ax.axhspan(d_star - eps, d_star + eps, color="0.6", alpha=0.3, lw=0,
                       label=rf"$d^*\pm${eps:g} m")
            # e_d of docs/paper-000.md; a NaN sample (diverged) propagates through max and counts as
            # not converged in settling_time, as in run_metrics
            tc = float(settling_time(t, np.abs(d - d_star).max(axis=-1), eps))
            if math.isfinite(tc):
                ax.axvline(tc, color="0.25", ls=":", lw=1.0)
                ax.annotate(rf"$T_c$ = {tc:.2f} s", (tc, 1.0), xycoords=("data", "axes fraction"),
                            xytext=(3, -3), textcoords="offset points", ha="left", va="top", fontsize=8)
            else:
                ax.text(0.98, 0.97, f"not converged within {t[-1]:g} s", transform=ax.transAxes,
                        ha="right", va="top", fontsize=8, color="#b00")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("adjacent distance (m)")
    ax.set_xlim(t[0], t[-1])
    ax.grid(alpha=0.3)
    return tc


def _panel_b(fb: FigureBase, ds: xr.Dataset, r: int) -> None:
    ax = fb.add_subplot()
    pairs, d_star = formation_spec(ds)
    if "position" not in ds or not pairs:
        _missing(ax, "position not recorded")
    else:
        _draw_distances(ax, ds, r, pairs, d_star, None)
        ax.legend(fontsize=8, ncols=2, loc="upper right")
    ax.set_title("(b) distances between adjacent quadrotors" + _status_note(ds, r), fontsize=10)


def _panel_xyz(fb: FigureBase, ds: xr.Dataset, r: int, var: str, title: str, sym: str, unit: str, *,
               leader_var: str | None = None, leader_label: str = "leader", scale: float = 1.0,
               comp_names: Sequence[str] = _AXES) -> None:
    """Three stacked axes (one per component) of ``var`` for the followers (+ the leader)."""
    axs = fb.subplots(3, 1, sharex=True)
    t = ds.time.values
    fol = _followers(ds)
    idx = {int(a): k for k, a in enumerate(ds.agent.values)}
    if var not in ds:
        for ax in axs:
            _missing(ax, f"{var} not recorded")
    else:
        y = _series(ds, var, r) * scale
        lead = None
        if leader_var is not None and leader_var in ds and 0 in idx:
            lead = _series(ds, leader_var, r)[:, idx[0]] * scale
        for c, ax in enumerate(axs):
            for a in fol:
                ax.plot(t, y[:, idx[a], c], color=agent_color(a), lw=1.2, label=f"quadrotor {a}")
            if lead is not None:
                ax.plot(t, lead[:, c], color=LEADER_COLOR, lw=1.6, ls="--", label=leader_label)
            ax.set_ylabel(f"{sym.format(comp_names[c])} ({unit})")
            ax.grid(alpha=0.3)
        axs[0].legend(fontsize=7.5, ncols=min(5, len(fol) + 1), loc="best")
    axs[-1].set_xlabel("time (s)")
    axs[-1].set_xlim(t[0], t[-1])
    axs[0].set_title(title + _status_note(ds, r), fontsize=10)


def _leader_velocity_var(ds: xr.Dataset, fallback: str) -> str:
    # leader_velocity is the reference itself; agent 0 of the (virtual) velocity channels is
    # the leader state, whose first sample may differ from the reference
    return "leader_velocity" if "leader_velocity" in ds else fallback


def _draw_fig3(fb: FigureBase, ds: xr.Dataset, panel: str, r: int) -> None:
    if panel == "a":
        _panel_a(fb, ds, r)
    elif panel == "b":
        _panel_b(fb, ds, r)
    elif panel == "c":
        _panel_xyz(fb, ds, r, "virtual_velocity", r"(c) virtual velocities $\hat v_i$", r"$\hat v_{{{}}}$",
                   "m/s", leader_var=_leader_velocity_var(ds, "virtual_velocity"),
                   leader_label=r"leader $v_0$")
    elif panel == "d":
        _panel_xyz(fb, ds, r, "velocity", r"(d) velocities of the quadrotors $v_i$", r"$v_{{{}}}$", "m/s",
                   leader_var=_leader_velocity_var(ds, "velocity"), leader_label=r"leader $v_0$")
    elif panel == "e":
        _panel_xyz(fb, ds, r, "position", r"(e) positions of the quadrotors $p_i$", r"$p_{{{}}}$", "m",
                   leader_var="position", leader_label=r"leader $p_0$")
    elif panel == "f":
        _panel_xyz(fb, ds, r, "attitude", "(f) attitude angles of the quadrotors", "{}", "deg",
                   scale=180.0 / math.pi, comp_names=("roll $\\phi$", "pitch $\\theta$", "yaw $\\psi$"))
    else:
        raise ValueError(f"Fig. 3 has panels 'a'-'f', not {panel!r}")


_FIG3_SIZE = {"a": (6.6, 5.6), "b": (7.0, 4.0), "c": (7.0, 6.6), "d": (7.0, 6.6), "e": (7.0, 6.6),
              "f": (7.0, 6.6)}


def fig3_panel(ds: xr.Dataset, panel: str, run: int = 0) -> Figure:
    """One panel of Fig. 3 (Sec. 5.1 feasibility run) as its own figure.

    Parameters
    ----------
    ds
        Result of the feasibility scenario (``record: all`` gives every panel; a panel whose
        channel is missing says so instead of failing).
    panel
        ``"a"``: 3-D trajectories (leader red, dashed; start ``o``, end ``s``; dotted: the final
        formation over the adjacent pairs) -- one 3-D axes;
        ``"b"``: adjacent distances ``||p_i - p_j||`` with ``d*`` dashed -- one axes, the pair
        lines are ``ax.get_lines()[0 .. P-1]`` in ``formation.adjacent_pairs`` order;
        ``"c"``: virtual velocities ``v_hat`` and ``"d"``: real velocities -- three axes (x, y, z),
        followers plus the leader's reference velocity (red, dashed);
        ``"e"``: positions -- three axes, followers plus the leader;
        ``"f"``: roll, pitch, yaw in degrees -- three axes, followers only.
    run
        Position along ``run``.
    """
    fig = new_figure(*_FIG3_SIZE[panel]) if panel in _FIG3_SIZE else new_figure(7, 5)
    _draw_fig3(fig, ds, panel, run)
    return fig


def fig3(ds: xr.Dataset, run: int = 0) -> Figure:
    """Fig. 3, all six panels (a)-(f) on one page (3 x 2 sub-figures, 14 axes).

    :func:`save_formation_figures` writes the panels as six files ``fig3a.png`` ...
    ``fig3f.png`` instead (one :func:`fig3_panel` each), which read better in a report.
    """
    fig = new_figure(15.0, 17.0)
    subs = fig.subfigures(3, 2)
    for fb, panel in zip(subs.ravel(), _FIG3_PANELS, strict=True):
        _draw_fig3(fb, ds, panel, run)
    fig.suptitle("Fig. 3: fixed-time hierarchical formation, feasibility run" +
                 (f" ({_run_title(ds, run)})" if _run_title(ds, run) else ""), fontsize=12)
    return fig


# --------------------------------------------------------------------------------------
# Figs. 4, 5, 6 (comparison)
# --------------------------------------------------------------------------------------

def _ordered(values: Iterable[str], order: Sequence[str]) -> list[str]:
    vals = list(dict.fromkeys(str(v) for v in values))
    return sorted(vals, key=lambda v: (order.index(v) if v in order else len(order), vals.index(v)))


def fig_adjacent_by_range(ds: xr.Dataset, protocol: str, preset: str = "repro", *, eps: float = 0.05,
                          draw: int = -1, ranges: Sequence[str] | None = None) -> Figure:
    """Figs. 4 and 5: adjacent distances of the real quadrotors per initial range.

    One panel per range (2 x 2 for the paper's four), the deterministic run (``draw == -1``)
    of ``protocol`` and ``preset``. In each panel the pair lines come first
    (``ax.get_lines()[k]`` is pair ``k`` of ``formation.adjacent_pairs``), then ``d*``
    (dashed), a band ``d* +- eps`` and the settling time ``T_c`` (dotted, or a note when not
    converged within the horizon). The paper's Fig. 4 is ``protocol="finite-time"`` (34),
    Fig. 5 ``"fixed-time"`` (the proposed law).
    """
    pairs, d_star = formation_spec(ds)
    if ranges is None:
        lab = _label(ds, "range")
        ranges = _ordered(lab if lab is not None else [""], RANGES)
    n = max(1, len(ranges))
    ncols = 1 if n == 1 else 2
    nrows = math.ceil(n / ncols)
    fig = new_figure(6.0 * ncols, 3.6 * nrows + 0.5)
    axs = np.atleast_1d(fig.subplots(nrows, ncols, squeeze=False).ravel())
    for ax, rng in zip(axs, ranges, strict=False):
        idx = select_runs(ds, protocol=protocol, preset=preset, range=rng, draw=draw)
        ax.set_title(f"initial range {rng} m", fontsize=10)
        if idx.size == 0 or "position" not in ds:
            _missing(ax, "no such run")
            continue
        r = int(idx[0])
        _draw_distances(ax, ds, r, pairs, d_star, eps)
        note = _status_note(ds, r)
        if note:
            ax.set_title(f"initial range {rng} m{note}", fontsize=9, color="#b00")
        ax.legend(fontsize=7.5, ncols=2, loc="upper right", bbox_to_anchor=(1.0, 0.9))
    for ax in axs[len(ranges):]:
        ax.set_visible(False)
    no = _ADJ_FIGNO.get(protocol)
    head = f"Fig. {no}: " if no is not None else ""
    fig.suptitle(f"{head}adjacent distances of the quadrotors: {protocol_label(protocol)} "
                 f"(preset {preset})", fontsize=12)
    return fig


def fig6(ds: xr.Dataset, preset: str = "repro", *, range: str = "(10,20)",  # noqa: A002
         protocols: Sequence[str] = FIG6_PROTOCOLS, draw: int = -1) -> Figure:
    """Fig. 6: 3-D paths from the initial range ``range`` for each protocol, side by side.

    Panels are labelled (a), (b), ... in ``protocols`` order; the paper's order (the default) is
    (a) the finite-time law (34), (b) the proposed fixed-time law (8).  Deterministic run
    (``draw == -1``) of ``preset``; leader red (dashed), start ``o``, end ``s``, dotted: the final
    formation. Both panels share their axis limits.
    """
    fig = new_figure(6.2 * len(protocols), 5.6)
    axs, pts = [], []
    for k, proto in enumerate(protocols):
        ax = fig.add_subplot(1, len(protocols), k + 1, projection="3d")
        axs.append(ax)
        idx = select_runs(ds, protocol=proto, preset=preset, range=range, draw=draw)
        if idx.size == 0 or "position" not in ds:
            ax.set_title(f"({chr(97 + k)}) {protocol_label(proto)}: "
                         f"{'no such run' if idx.size == 0 else 'position not recorded'}", fontsize=10)
            continue
        r = int(idx[0])
        pts.append(_draw_paths3d(ax, ds, r, legend=(k == 0)))
        ax.set_title(f"({chr(97 + k)}) {protocol_label(proto)}{_status_note(ds, r)}", fontsize=10,
                     color=protocol_color(proto))
    if pts:
        allp = np.concatenate(pts)
        if allp.size:
            lo, hi = allp.min(axis=0), allp.max(axis=0)
            pad = np.maximum(0.05 * (hi - lo), 0.1)
            for ax in axs:
                ax.set_xlim(lo[0] - pad[0], hi[0] + pad[0])
                ax.set_ylim(lo[1] - pad[1], hi[1] + pad[1])
                ax.set_zlim(lo[2] - pad[2], hi[2] + pad[2])
    fig.suptitle(f"Fig. 6: paths of the quadrotors from the initial range {range} m, preset {preset}",
                 fontsize=12)
    return fig


# --------------------------------------------------------------------------------------
# convergence times (Table 2 and Monte-Carlo)
# --------------------------------------------------------------------------------------

def _metrics(ds: xr.Dataset, eps: float, runs: np.ndarray | None = None) -> list[dict]:
    """``run_metrics`` on the positions only (cheap), optionally on a subset of runs."""
    pairs, d_star = formation_spec(ds)
    keep = [v for v in ("position", "status") if v in ds]
    sub = ds[keep]
    if "time" not in sub.coords:                   # no position recorded: the time axis still matters
        sub = sub.assign_coords(time=ds.time)
    if runs is not None:
        sub = sub.isel(run=runs)
    if "status" not in sub:
        sub = sub.assign(status=("run", np.zeros(sub.sizes["run"], np.int64)))
    with warnings.catch_warnings():  # a diverged (all-NaN) run is expected, and reported as inf
        warnings.filterwarnings("ignore", "All-NaN slice", RuntimeWarning)
        ms = run_metrics(sub, pairs=pairs, d_star=d_star, epsilons=(eps,))
    if runs is not None:
        for m, r in zip(ms, runs, strict=True):
            m["run"] = int(r)
    return ms


def _paper_table2() -> dict:
    try:  # Table 2 values live beside the acceptance criteria
        from ..analysis.table2 import PAPER_TABLE2
    except ImportError:  # pragma: no cover - module absent
        return {}
    return dict(PAPER_TABLE2)


def convergence_table(ds: xr.Dataset, *, metrics: Sequence[dict] | None = None,
                      eps: float = 0.05) -> list[dict]:
    """Rows ``range, protocol, preset, convergence_time_s, paper_s`` of the deterministic runs.

    ``convergence_time_s`` is ``convergence_time_s@eps`` of
    :func:`quadswarm.analysis.metrics.run_metrics` (``inf`` if not converged or diverged);
    ``paper_s`` is the paper's Table 2 value when known (``inf`` = ">15 s"), else ``None``.
    """
    key = f"convergence_time_s@{eps:g}"
    if metrics is None:
        metrics = _metrics(ds, eps, select_runs(ds, draw=-1))
    paper = _paper_table2()
    rows = []
    for m in metrics:
        if m.get("draw", -1) != -1 or key not in m:
            continue
        v = m[key] if m.get("status", 0) == 0 else math.inf
        rows.append({"range": m["range"], "protocol": m["protocol"], "preset": m["preset"],
                     "convergence_time_s": float(v), "paper_s": paper.get((m["range"], m["protocol"]))})
    return rows


def _as_time(v: Any) -> float | None:
    """A convergence time from a table cell: float, ``inf``, ``">15"`` (-> inf) or None/NaN -> None."""
    if v is None:
        return None
    if isinstance(v, str):
        s = v.strip()
        if not s:
            return None
        if s.startswith(">") or s.lower() in ("inf", "+inf"):
            return math.inf
        v = float(s)
    v = float(v)
    return None if math.isnan(v) else v


def fig_convergence_summary(table: Sequence[dict], *, horizon_s: float = 15.0, eps: float | None = 0.05,
                            title: str | None = None) -> Figure:
    """Table 2 as grouped bars: convergence time per initial range, one bar per protocol/preset.

    Parameters
    ----------
    table
        Dicts with keys ``range``, ``protocol``, ``preset``, ``convergence_time_s`` and
        ``paper_s`` (``None`` if unknown). Times may be ``inf`` (or a string ``">15"``).
    horizon_s
        Simulation horizon: a time of ``inf`` is drawn as a hatched bar up to it and labelled
        ``">15"`` (``f">{horizon_s:g}"``).
    eps
        Tolerance of the settling time, only for the axis label.

    Colour = protocol, face opacity = preset (``repro`` solid, ``paper-literal`` light);
    the paper's value is a black bar-wide tick on every bar of that range and protocol
    (a triangle at the horizon, labelled ``>15``, where the paper reports no convergence).
    """
    rows = [r for r in table if r.get("range") is not None]
    ranges = _ordered((r["range"] for r in rows), RANGES)
    protos = _ordered((r["protocol"] for r in rows), PROTOCOLS)
    presets = _ordered((r.get("preset", "") for r in rows), _PRESETS)
    series = [(p, s) for s in presets for p in protos
              if any(r["protocol"] == p and r.get("preset", "") == s for r in rows)]
    fig = new_figure(max(8.0, 3.4 + 0.3 * len(series) * max(1, len(ranges))), 5.2)
    ax = fig.add_subplot()
    ns = max(1, len(series))
    width = 0.84 / ns
    hz = float(horizon_s)
    top = hz
    paper_done: set[tuple[str, str, int]] = set()
    for k, (p, s) in enumerate(series):
        for g, rng in enumerate(ranges):
            row = next((r for r in rows if r["range"] == rng and r["protocol"] == p
                        and r.get("preset", "") == s), None)
            if row is None:
                continue
            x = g + (k - (ns - 1) / 2) * width
            v = _as_time(row.get("convergence_time_s"))
            c = protocol_color(p)
            alpha = PRESET_ALPHA.get(s, 0.7)
            if v is None:
                ax.text(x, 0.2, "n/a", ha="center", va="bottom", fontsize=7, rotation=90)
            elif math.isinf(v) or v > hz:
                ax.bar(x, hz, width * 0.92, color=c, alpha=alpha * 0.5, hatch="xx", edgecolor="k", lw=0.8)
                ax.text(x, hz, f">{hz:g}", ha="center", va="bottom", fontsize=7.5, fontweight="bold")
            else:
                ax.bar(x, v, width * 0.92, color=c, alpha=alpha, edgecolor=c, lw=0.8)
                # value at the foot of the bar, clear of the paper ticks (all >= 2.5 s)
                ax.text(x, 0.12, f"{v:.2f}", ha="center", va="bottom", fontsize=6.5, rotation=90)
                top = max(top, v)
            ps = _as_time(row.get("paper_s"))
            if ps is not None:
                if math.isinf(ps) or ps > hz:
                    ax.plot([x], [hz], marker="^", color="k", ms=6, ls="")
                    if (rng, p, -1) not in paper_done:
                        ax.annotate(f"paper >{hz:g}", (x, hz), xytext=(0, 12), textcoords="offset points",
                                    ha="center", fontsize=7)
                        paper_done.add((rng, p, -1))
                else:
                    ax.plot([x - width * 0.46, x + width * 0.46], [ps, ps], color="k", lw=2.2,
                            solid_capstyle="butt")
    ax.set_xticks(range(len(ranges)), [f"{r} m" for r in ranges])
    ax.set_xlabel("initial range of the followers")
    lab = "convergence time $T_c$ (s)"
    if eps is not None:
        lab += rf", $\max|\,\|p_i-p_j\|-d^*| \leq$ {eps:g} m"
    ax.set_ylabel(lab, fontsize=9)
    ax.axhline(hz, color="0.3", ls="--", lw=0.9)
    ax.set_ylim(0, top * 1.18)
    ax.grid(axis="y", alpha=0.3)
    handles = [Patch(facecolor=protocol_color(p), alpha=PRESET_ALPHA.get(s, 0.7), edgecolor=protocol_color(p),
                     label=f"{protocol_label(p)}, {s}") for p, s in series]
    handles += [Patch(facecolor="white", hatch="xx", edgecolor="k", label=f"not converged (>{hz:g} s)"),
                Line2D([], [], color="k", lw=2.2, label="paper (Table 2)"),
                Line2D([], [], color="0.3", ls="--", lw=0.9, label=f"horizon {hz:g} s")]
    fig.legend(handles=handles, fontsize=8, loc="outside right upper")
    ax.set_title(title or "Table 2: convergence time of the real formation vs initial range", fontsize=11)
    return fig


def fig_monte_carlo(ds: xr.Dataset, *, metrics: Sequence[dict] | None = None, eps: float = 0.05,
                    horizon_s: float | None = None) -> Figure:
    """Box plots of the Monte-Carlo convergence times (``draw >= 0``) per range and protocol.

    The time is ``convergence_time_s@eps`` of :func:`quadswarm.analysis.metrics.run_metrics`
    (pairs and ``d*`` from the scenario); a diverged run (``status != 0``) counts as not
    converged. Not-converged draws (``inf``) are clipped at the horizon for the box, drawn as
    red ``x`` at the horizon and counted above the box (``k/n >T``); converged draws are
    drawn as jittered dots. ``metrics`` (per-run dicts, e.g. from a previous
    :func:`run_metrics` call on ``ds``) avoids recomputing.
    """
    key = f"convergence_time_s@{eps:g}"
    hz = _horizon(ds) if horizon_s is None else float(horizon_s)
    if metrics is None:
        idx = select_runs(ds, min_draw=0)
        metrics = _metrics(ds, eps, idx) if idx.size else []
    mc = [m for m in metrics if m.get("draw", -1) >= 0 and key in m]
    groups: dict[tuple[str, str, str], list[float]] = {}
    for m in mc:
        v = float(m[key]) if m.get("status", 0) == 0 else math.inf
        groups.setdefault((m["protocol"], m["preset"], m["range"]), []).append(v)
    ranges = _ordered((k[2] for k in groups), RANGES)
    protos = _ordered((k[0] for k in groups), PROTOCOLS)
    presets = _ordered((k[1] for k in groups), _PRESETS)
    series = [(p, s) for s in presets for p in protos if any(k[0] == p and k[1] == s for k in groups)]
    ns = max(1, len(series))
    fig = new_figure(max(8.0, 3.4 + 0.45 * ns * max(1, len(ranges))), 5.0)
    ax = fig.add_subplot()
    if not groups:
        _missing(ax, "no Monte-Carlo draws (draw >= 0) in this result")
        return fig
    width = 0.84 / ns
    rng_jit = np.random.default_rng(0)
    n_draws = set()
    any_nc = False
    for k, (p, s) in enumerate(series):
        c = protocol_color(p)
        for g, rr in enumerate(ranges):
            vals = groups.get((p, s, rr))
            if not vals:
                continue
            a = np.asarray(vals, float)
            n_draws.add(a.size)
            a = np.where(np.isnan(a), np.inf, a)
            nc = ~(a <= hz)
            clipped = np.minimum(a, hz)
            x = g + (k - (ns - 1) / 2) * width
            bp = ax.boxplot([clipped], positions=[x], widths=width * 0.7, patch_artist=True,
                            showfliers=False, whis=(0, 100), manage_ticks=False)
            for b in bp["boxes"]:
                b.set_facecolor(c)
                b.set_alpha(PRESET_ALPHA.get(s, 0.7) * 0.55)
                b.set_edgecolor(c)
            for part in ("whiskers", "caps"):
                for ln in bp[part]:
                    ln.set_color(c)
            for ln in bp["medians"]:
                ln.set_color("k")
            jit = (rng_jit.random(a.size) - 0.5) * width * 0.55
            ok = ~nc
            ax.plot(x + jit[ok], clipped[ok], ls="", marker=".", ms=3, color=c, alpha=0.5)
            if nc.any():
                any_nc = True
                ax.plot(x + jit[nc], np.full(nc.sum(), hz), ls="", marker="x", ms=5, color="#c00000")
                ax.annotate(f"{int(nc.sum())}/{a.size}\n>{hz:g}", (x, hz), xytext=(0, 4),
                            textcoords="offset points", ha="center", va="bottom", fontsize=6.5,
                            color="#c00000")
    ax.axhline(hz, color="0.3", ls="--", lw=0.9)
    ax.set_xticks(range(len(ranges)), [f"{r} m" for r in ranges])
    ax.set_xlim(-0.6, len(ranges) - 0.4)
    ax.set_ylim(0, hz * 1.15)
    ax.set_xlabel("initial range of the followers (uniform draws)")
    ax.set_ylabel(rf"convergence time $T_c$ (s), $\varepsilon$ = {eps:g} m", fontsize=9)
    ax.grid(axis="y", alpha=0.3)
    handles = [Patch(facecolor=protocol_color(p), alpha=PRESET_ALPHA.get(s, 0.7) * 0.55,
                     edgecolor=protocol_color(p), label=f"{protocol_label(p)}, {s}") for p, s in series]
    handles += [Line2D([], [], ls="", marker="x", color="#c00000",
                       label=f"not converged, clipped at {hz:g} s" + ("" if any_nc else " (none)")),
                Line2D([], [], color="0.3", ls="--", lw=0.9, label=f"horizon {hz:g} s")]
    fig.legend(handles=handles, fontsize=8, loc="outside right upper")
    nd = ", ".join(str(n) for n in sorted(n_draws))
    ax.set_title(f"Monte-Carlo convergence times ({nd} draws per box; box: quartiles, whiskers: min-max)",
                 fontsize=10)
    return fig


# --------------------------------------------------------------------------------------
# saving
# --------------------------------------------------------------------------------------

def _adjacent_name(protocol: str, preset: str) -> str:
    no = _ADJ_FIGNO.get(protocol)
    base = f"fig{no}_{protocol}" if no is not None else f"fig_adjacent_{protocol}"
    return base + ("" if preset == "repro" else f"_{preset}")


def save_formation_figures(ds_feasibility: xr.Dataset | None, ds_comparison: xr.Dataset | None,
                          out_dir: str | Path, *, run: int = 0, dpi: int = 120, eps: float = 0.05,
                          table: Sequence[dict] | None = None,
                          metrics: Sequence[dict] | None = None) -> list[Path]:
    """Write the paper-000 figures as PNG into ``out_dir`` and return their paths.

    From ``ds_feasibility`` (skipped if ``None``): ``fig3a.png`` ... ``fig3f.png``, the six
    panels of Fig. 3 for run ``run``.

    From ``ds_comparison`` (skipped if ``None``), per preset present (``repro`` without
    suffix, others with ``_<preset>``): ``fig4_finite-time.png``, ``fig5_fixed-time.png``,
    ``fig_adjacent_<protocol>.png`` for any other protocol (``linear``), ``fig6.png``;
    then ``convergence_times.png`` (from ``table``, default :func:`convergence_table` with the
    paper's Table 2 values) and ``monte_carlo_convergence.png`` if there are draws ``>= 0``.
    ``metrics`` (per-run dicts of :func:`run_metrics` on ``ds_comparison``, with the key
    ``convergence_time_s@eps``) avoids recomputing the convergence times.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []
    if ds_feasibility is not None:
        for panel in _FIG3_PANELS:
            paths.append(save_figure(fig3_panel(ds_feasibility, panel, run), out / f"fig3{panel}.png", dpi))
    if ds_comparison is not None:
        ds = ds_comparison
        presets = _ordered(_label(ds, "preset") if _label(ds, "preset") is not None else ["repro"], _PRESETS)
        protos = _ordered(_label(ds, "protocol") if _label(ds, "protocol") is not None else [], PROTOCOLS)
        for preset in presets:
            det = select_runs(ds, preset=preset, draw=-1)
            if det.size == 0:
                continue
            for proto in protos:
                if select_runs(ds, protocol=proto, preset=preset, draw=-1).size:
                    fig = fig_adjacent_by_range(ds, proto, preset, eps=eps)
                    paths.append(save_figure(fig, out / f"{_adjacent_name(proto, preset)}.png", dpi))
            six = [p for p in FIG6_PROTOCOLS if p in protos]
            rng6 = "(10,20)" if select_runs(ds, range="(10,20)").size else None
            if six and rng6:
                fig = fig6(ds, preset, range=rng6, protocols=six)
                name = "fig6.png" if preset == "repro" else f"fig6_{preset}.png"
                paths.append(save_figure(fig, out / name, dpi))
        key = f"convergence_time_s@{eps:g}"
        if metrics is None or not all(key in m for m in metrics):
            metrics = _metrics(ds, eps)
        rows = list(table) if table is not None else convergence_table(ds, metrics=metrics, eps=eps)
        if rows:
            fig = fig_convergence_summary(rows, horizon_s=_horizon(ds), eps=eps)
            paths.append(save_figure(fig, out / "convergence_times.png", dpi))
        if any(m.get("draw", -1) >= 0 for m in metrics):
            fig = fig_monte_carlo(ds, metrics=metrics, eps=eps)
            paths.append(save_figure(fig, out / "monte_carlo_convergence.png", dpi))
    return paths
