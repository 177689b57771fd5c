"""Table 2 of paper 000 and the acceptance criteria of docs/paper-000.md ("Acceptance criteria").

Pure functions of per-run metrics (:func:`quadswarm.analysis.metrics.run_metrics`), so the
criteria can be tested on synthetic tables as well as on real results.  Metric values may be
floats or in the encoding of ``metrics.json`` (``"inf"`` = not converged, ``null`` = NaN,
:mod:`quadswarm.io.jsonfmt`), e.g. rows read back with a plain :func:`json.loads`.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable, Sequence

import numpy as np

from ..io.jsonfmt import as_float

__all__ = ["PAPER_TABLE2", "RANGES", "table2_rows", "table2_csv", "monte_carlo_stats", "monte_carlo_csv", "csv_text",
           "criteria_comparison", "criterion_feasibility"]

RANGES = ("(0,2)", "(3,5)", "(5,10)", "(10,20)")

#: Table 2 of paper 000 (FOUND); ">15 s" is written as inf (not converged within 15 s)
PAPER_TABLE2: dict[tuple[str, str], float] = {
    ("(0,2)", "finite-time"): 3.39, ("(3,5)", "finite-time"): 6.49,
    ("(5,10)", "finite-time"): 9.85, ("(10,20)", "finite-time"): math.inf,
    ("(0,2)", "fixed-time"): 2.53, ("(3,5)", "fixed-time"): 2.51,
    ("(5,10)", "fixed-time"): 2.54, ("(10,20)", "fixed-time"): 2.79,
}

KEY = "convergence_time_s@0.05"


def primary_key(epsilons) -> str:
    """Metric key of the primary settling tolerance (the first of ``metrics.epsilons``)."""
    return f"convergence_time_s@{float(epsilons[0]):g}"


def table2_rows(metrics: Iterable[dict], key: str = KEY) -> list[dict]:
    """One row per (range, protocol, preset) of the deterministic sets (``draw == -1``)."""
    rows = []
    for m in metrics:
        if m["draw"] != -1:
            continue
        rows.append({"range": m["range"], "protocol": m["protocol"], "preset": m["preset"],
                     "convergence_time_s": as_float(m.get(key)) if m["status"] == 0 else math.inf,
                     "paper_s": PAPER_TABLE2.get((m["range"], m["protocol"])),
                     "status": m["status"]})
    order = {r: k for k, r in enumerate(RANGES)}
    rows.sort(key=lambda r: (r["preset"] != "repro", r["preset"], r["protocol"], order.get(r["range"], 99)))
    return rows


def _fmt(v: float | str | None) -> str:
    if v is None:
        return ""
    v = as_float(v)
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    if math.isnan(v):
        return "nan"
    return f"{v:.2f}"


def table2_csv(rows: Sequence[dict]) -> str:
    """CSV text with columns ``range,protocol,preset,convergence_time_s,paper_s``."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["range", "protocol", "preset", "convergence_time_s", "paper_s"])
    for r in rows:
        w.writerow([r["range"], r["protocol"], r["preset"], _fmt(r["convergence_time_s"]), _fmt(r["paper_s"])])
    return buf.getvalue()


def monte_carlo_stats(metrics: Iterable[dict], key: str = KEY) -> list[dict]:
    """Per range/protocol/preset: mean (inf if any draw did not converge), sd and mean over the
    converged draws, min, max and the count not converged."""
    groups: dict[tuple[str, str, str], list[float]] = {}
    for m in metrics:
        if m["draw"] < 0:
            continue
        v = as_float(m.get(key)) if m["status"] == 0 else math.inf
        groups.setdefault((m["preset"], m["protocol"], m["range"]), []).append(v)
    order = {r: k for k, r in enumerate(RANGES)}
    out = []
    def sort_key(kv):
        return kv[0][0], kv[0][1], order.get(kv[0][2], 99)

    for (preset, proto, rng), vals in sorted(groups.items(), key=sort_key):
        a = np.asarray(vals, float)
        fin = a[np.isfinite(a)]
        out.append({"preset": preset, "protocol": proto, "range": rng, "draws": int(a.size),
                    "not_converged": int(a.size - fin.size),
                    # the mean is inf as soon as one draw fails: criteria on means must not hide failures
                    "mean_s": float(a.mean()) if fin.size == a.size else math.inf,
                    "sd_s": float(fin.std(ddof=1)) if fin.size > 1 else 0.0,
                    "max_s": float(a.max()), "min_s": float(a.min()),
                    "mean_converged_s": float(fin.mean()) if fin.size else math.inf})
    return out


def _get(rows: Sequence[dict], protocol: str, preset: str, rng: str, field: str = "convergence_time_s") -> float:
    for r in rows:
        if r["protocol"] == protocol and r["preset"] == preset and r["range"] == rng:
            return as_float(r[field])
    return math.nan


def criteria_comparison(rows: Sequence[dict], mc: Sequence[dict], per_draw: Sequence[dict] = (),
                        preset: str = "repro", key: str = KEY) -> list[dict]:
    """Criteria 1-3 of docs/paper-000.md ("Acceptance criteria") for one preset.

    Evaluated on the deterministic sets and on the Monte-Carlo means; per draw only
    "T_c < 4 s" (criterion 1) and "fixed-time faster than finite-time" (criterion 3).

    Returns a list of ``{"criterion", "passed", "detail"}``.
    """
    out = []
    ft = {r: _get(rows, "fixed-time", preset, r) for r in RANGES}
    fn = {r: _get(rows, "finite-time", preset, r) for r in RANGES}
    mft = {m["range"]: m["mean_s"] for m in mc if m["protocol"] == "fixed-time" and m["preset"] == preset}
    mfn = {m["range"]: m["mean_s"] for m in mc if m["protocol"] == "finite-time" and m["preset"] == preset}

    def c1(t: dict) -> bool:
        vals = [t.get(r, math.nan) for r in RANGES]
        return all(v < 4.0 for v in vals) and t.get("(10,20)", math.inf) - t.get("(0,2)", math.nan) <= 3.0

    def c2(t: dict) -> bool:
        vals = [t.get(r, math.nan) for r in RANGES]
        mono = all(b > a for a, b in zip(vals, vals[1:], strict=False))
        return mono and vals[-1] >= 3 * vals[0] and vals[-1] >= 10.0

    def c3(a: dict, b: dict) -> bool:
        return all(a.get(r, math.inf) < b.get(r, math.nan) for r in RANGES)

    def fmt(t: dict) -> str:
        return " / ".join(_fmt(t.get(r)) for r in RANGES)

    out.append({"criterion": "1: fixed-time converges, T_c < 4 s and T_c(10,20) - T_c(0,2) <= 3 s",
                "passed": c1(ft) and (not mft or c1(mft)),
                "detail": f"deterministic {fmt(ft)} s; MC means {fmt(mft) if mft else 'n/a'} s"})
    out.append({"criterion": "2: finite-time grows monotonically, T_c(10,20) >= 3 T_c(0,2) and >= 10 s",
                "passed": c2(fn) and (not mfn or c2(mfn)),
                "detail": f"deterministic {fmt(fn)} s; MC means {fmt(mfn) if mfn else 'n/a'} s"})
    out.append({"criterion": "3: fixed-time faster than finite-time in every range",
                "passed": c3(ft, fn) and (not mft or c3(mft, mfn)),
                "detail": f"fixed {fmt(ft)} vs finite {fmt(fn)} s (deterministic)"})
    if per_draw:
        by = {}
        for m in per_draw:
            if m["draw"] >= 0 and m["preset"] == preset:
                v = as_float(m.get(key)) if m["status"] == 0 else math.inf
                by.setdefault((m["range"], m["draw"]), {})[m["protocol"]] = v
        n = len(by)
        n1 = sum(1 for d in by.values() if d.get("fixed-time", math.inf) < 4.0)
        n3 = sum(1 for d in by.values() if d.get("fixed-time", math.inf) < d.get("finite-time", math.nan))
        out.append({"criterion": "1 per draw: fixed-time T_c < 4 s", "passed": n1 == n,
                    "detail": f"{n1} of {n} draws"})
        out.append({"criterion": "3 per draw: fixed-time faster than finite-time", "passed": n3 == n,
                    "detail": f"{n3} of {n} draws"})
    return out


def criterion_feasibility(m: dict) -> dict:
    """Criterion 4: virtual-velocity consensus within 2 s and formation within 3 s (Sec. 5.1 run).

    The formation time is the settling time of ``max_i ||p_i - p_0 - r_i||`` at 0.05 m
    (docs/paper-000.md); the adjacent-distance settling time is reported beside it.
    """
    tv = as_float(m.get("velocity_consensus_time_s", math.inf))
    tf = as_float(m.get("formation_time_s@0.05", math.inf))
    ta = as_float(m.get("convergence_time_s@0.05", math.inf))
    ok = m["status"] == 0 and tv <= 2.0 and tf <= 3.0
    return {"criterion": "4: virtual-velocity consensus <= 2 s and formation <= 3 s (Sec. 5.1)",
            "passed": bool(ok),
            "detail": f"velocity consensus {_fmt(tv)} s, formation error settles (0.05 m) at {_fmt(tf)} s, "
                      f"adjacent distances at {_fmt(ta)} s"}


def csv_text(rows: list[dict], columns: list[str]) -> str:
    """CSV of ``rows`` (dicts) with ``columns``: floats to 3 decimals, ``inf`` spelt out."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        w.writerow([(f"{r[c]:.3f}" if isinstance(r[c], float) and math.isfinite(r[c]) else
                     ("inf" if isinstance(r[c], float) and math.isinf(r[c]) else r[c])) for c in columns])
    return buf.getvalue()


def monte_carlo_csv(mc: list[dict]) -> str:
    """CSV of :func:`quadswarm.analysis.table2.monte_carlo_stats` rows."""
    return csv_text(mc, ["preset", "protocol", "range", "draws", "not_converged", "mean_s", "sd_s", "min_s", "max_s",
                     "mean_converged_s"])
