"""How the coordination methods degrade on an imperfect network (``robustness``).

The four methods of :mod:`.methods` (paper 000's fixed-time, finite-time and linear virtual layers
behind the single-agent SE(3) law, paper 002's distributed law (18)) on paper 002's rigid body, with
every neighbour link delayed (0-200 ms plus a 0-5 ms jitter) or lossy (10-50 % Bernoulli, hold the
last value), three network seeds per cell: settling time, final formation error and closest approach
per cell, and the formation error at the leader's top speed against the steady lag a delay predicts
(docs/robustness.md).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from .. import pipeline
from .parts import Part, run_here

__all__ = ["compose", "parts", "reproduce_robustness", "cell_table", "predicted_lag"]

METHODS = ("fixed-time", "finite-time", "linear", "distributed")
AXES = (("delay", "link delay"), ("loss", "packet loss"), ("wind", "mean wind + Dryden gusts"),
        ("noise", "sensor noise (position)"), ("rotor", "rotor 0 of follower 1 from 10 s: efficiency"))


def _num(v) -> float:
    return math.nan if v is None else float(v)


def cell_table(runs: list[dict], axis: str) -> dict[tuple[str, str], dict]:
    """Per ``(method, axis label)``: over the seeds, the median and worst settling time (s, inf: never),
    the median final formation error (m), the smallest closest approach (m), colliding runs and
    non-running statuses."""
    cells: dict[tuple[str, str], list[dict]] = {}
    for m in runs:
        if axis in m:
            cells.setdefault((m["method"], m[axis]), []).append(m)
    out = {}
    for key, ms in cells.items():
        ts = np.array([_num(m.get("formation_time_s@0.05")) for m in ms])
        out[key] = {"n": len(ms), "t_median": float(np.median(ts)), "t_worst": float(np.max(ts)),
                    "final_median": float(np.median([_num(m.get("final_formation_error_m")) for m in ms])),
                    "closest": float(np.min([_num(m.get("closest_approach_m")) for m in ms])),
                    "colliding": int(sum(1 for m in ms if (m.get("colliding_pairs") or 0) > 0)),
                    "failed": int(sum(1 for m in ms if m.get("status", 0) != 0)),
                    "statuses": sorted({int(m.get("status", 0)) for m in ms if m.get("status", 0) != 0})}
    return out


def predicted_lag(topology) -> np.ndarray:
    """Steady lag ``L (N,)`` of each follower behind a leader moving at unit speed, per second of link delay,
    when every agent compares its current state with its neighbours' delayed ones (``own_state: current``):
    ``sum_j a_ij (L_i - (L_j + tau v)) + b_i (L_i - tau v) = 0``, i.e. ``H L = d tau v`` with ``d_i`` the
    weighted degree including the leader link -- so ``L = H^-1 d`` (s, times ``tau v`` in m)."""
    H = topology.H()
    d = topology.follower_adjacency.sum(axis=1) + topology.pinning
    return np.linalg.solve(H, d)


def _cell_outcome(c: dict) -> str:
    """A cell's median final error (m), or the status of its runs when every one failed."""
    if c and c["failed"] == c["n"]:
        from ..sim.status import status_name
        return "failed (" + ", ".join(status_name(k) for k in c["statuses"]) + ")"
    return _f(c.get("final_median", math.nan), 4) + " m"


def _f(v: float, nd: int = 2) -> str:
    if math.isnan(v):
        return "-"
    if math.isinf(v):
        return "never"
    return f"{v:.{nd}f}"


def _figure(tables: dict[str, dict], labels: dict[str, list[str]], path: Path) -> Path:
    from ..viz.style import new_figure, save_figure
    fig = new_figure(14.0, 7.0)
    axes = fig.subplots(2, 3).ravel()
    for ax in axes[len(AXES):]:
        ax.set_visible(False)
    for ax, (axis, unit) in zip(axes, AXES, strict=False):
        tab = tables[axis]
        xs = labels[axis]
        for meth in METHODS:
            y = [tab.get((meth, lab), {}).get("t_median", math.nan) for lab in xs]
            worst = [tab.get((meth, lab), {}).get("t_worst", math.nan) for lab in xs]
            y = [35.0 if math.isinf(v) else v for v in y]
            worst = [35.0 if math.isinf(v) else v for v in worst]
            line, = ax.plot(range(len(xs)), y, "o-", label=meth)
            ax.plot(range(len(xs)), worst, "x:", color=line.get_color())
        ax.set_xticks(range(len(xs)), xs)
        ax.set_xlabel(unit)
        ax.set_ylabel("settling time below 0.05 m (s)")
        ax.axhline(35.0, color="0.6", lw=0.8)
        ax.text(0, 35.3, "35 s = never settled", fontsize=7, color="0.4")
    axes[0].legend(fontsize=8)
    axes[0].set_title("median (o) and worst (x) of 3 seeds (rotor faults: one run)", fontsize=9)
    return save_figure(fig, path)


def _safety_study(root: Path, progress: bool) -> list[str]:
    """Paper 000's Table-2 Monte-Carlo draws (repro preset, 10 per range) with and without the CBF filter at
    two arm lengths: the convergence time and the closest approach per protocol and range."""
    from ..scenarios.batching import restrict, with_draws
    base = with_draws(restrict(pipeline.load("paper-000-comparison"), preset=["repro"]), 10)
    arm = float(base.vehicle.arm_length)
    rows = {}
    t0 = time.perf_counter()
    for tag, over in (("off", {}), ("on", {"safety": {"distance_m": 2.0 * arm, "sensing_range_m": 3.0}})):
        s = pipeline.load(base, over) if over else base
        ds = pipeline.simulate(pipeline.build(s), progress=progress)
        summary = pipeline.analyse(ds, s)
        pipeline.save(root / f"safety_{tag}", ds, summary)
        p0 = ds.position.values[0]                                            # (runs, agents, 3) at t = 0
        d0 = np.linalg.norm(p0[:, :, None, :] - p0[:, None, :, :], axis=-1)
        d0[:, np.arange(d0.shape[1]), np.arange(d0.shape[1])] = np.inf
        for r, m in enumerate(summary["runs"]):
            if m.get("draw", -1) < 0:
                continue
            m["start_distance_m"] = float(d0[r].min())
            rows.setdefault((m["protocol"], m["range"]), {}).setdefault(tag, []).append(m)
    elapsed = time.perf_counter() - t0
    lines = ["### The safety filter on Table 2's draws", "",
             "Paper 000's comparison (repro preset, 10 Monte-Carlo draws per range and protocol) without and with "
             f"the CBF safety filter at two arm lengths ({2 * arm:.1f} m, sensing range 3 m; docs/robustness.md), "
             f"{elapsed:.1f} s for both batches. Convergence: the real layer's adjacent-distance error below 0.05 m "
             "(Table 2's measure; median and worst over the draws); closest approach between the samples too.", "",
             "| protocol | range | converges at, off / on, median (s) | worst, off / on (s) | closest approach, "
             "off / on, min (m) | draws below 2 arm lengths, off / on | of them starting farther apart, on | "
             "runs failed, off / on |", "|---|---|---|---|---|---|---|---|"]
    for (proto, rng), d in rows.items():
        off, on = d.get("off", []), d.get("on", [])

        def below(ms, later=False):
            """Draws closer than two arm lengths at some time (``later``: that started farther apart)."""
            return sum(1 for m in ms if _num(m.get("closest_approach_m")) < 2 * arm
                       and (not later or m["start_distance_m"] >= 2 * arm))

        def stat(ms, key, fn):
            v = [_num(m.get(key)) for m in ms]
            return fn(v) if v else math.nan
        key = "convergence_time_s@0.05"
        lines.append(
            f"| {proto} | {rng} | {_f(stat(off, key, np.median))} / {_f(stat(on, key, np.median))} | "
            f"{_f(stat(off, key, np.max))} / {_f(stat(on, key, np.max))} | "
            f"{_f(stat(off, 'closest_approach_m', np.min), 3)} / {_f(stat(on, 'closest_approach_m', np.min), 3)} | "
            f"{below(off)} / {below(on)} of {len(off)} | {below(on, later=True)} | "
            f"{sum(1 for m in off if m.get('status', 0) != 0)} / {sum(1 for m in on if m.get('status', 0) != 0)} |")
    def overall(tag):
        v = [_num(m.get("closest_approach_m")) for d in rows.values() for m in d.get(tag, [])]
        return min(v) if v else math.nan
    def below(ms, later=False):
        return sum(1 for m in ms if _num(m.get("closest_approach_m")) < 2 * arm
                   and (not later or m["start_distance_m"] >= 2 * arm))
    later = sum(below(d.get("on", []), later=True) for d in rows.values())
    n_on = sum(len(d.get("on", [])) for d in rows.values())
    lines += ["", f"Closest approach over all these draws: {overall('off'):.3f} m without the filter, "
              f"{overall('on'):.3f} m with it. Many draws start closer than two arm lengths (the uniform draws "
              "in the range's square), which no filter can undo at t = 0; but in "
              f"{later} of {n_on} filtered draws that started farther apart two agents still come closer (in the "
              "ranges " + ", ".join(sorted({rng for (_, rng), d in rows.items() if below(d.get("on", []), True)}))
              + ": agents closing from metres away, from the ground): the double-integrator guarantee does not "
              "survive paper 000's PID tracking layer "
              "and attitude loop, through which the filtered command reaches the vehicle (in the two-agent "
              "crossing of tests/sim/test_safety_filter.py, same vehicle and PID at moderate speed, it holds). The "
              "filter also slows convergence and stops it in some draws (agents that block each other's way: "
              "the CBF deadlock). Not investigated further: a filter for this vehicle needs the tracking "
              "layer's dynamics in the barrier.", "", "Data: `robustness/safety_off/`, `robustness/safety_on/`.",
              ""]
    return lines


def _part_network(out: Path, progress: bool, quiet: bool) -> list[str]:
    """The robustness batch (network, wind, sensor noise, rotor faults) into ``out/robustness/network``; its report
    lines."""
    t0 = time.perf_counter()
    root = Path(out) / "robustness"
    s = pipeline.load("robustness")
    if not quiet:
        print("[robustness] robustness: 4 methods x (5 delays, 3 losses, 4 winds, 3 noise levels) x 3 seeds "
              "+ 4 methods x 3 rotor faults", flush=True)
    ds, summary = pipeline.run(s, root / "network", progress=progress, figures=False)
    elapsed = time.perf_counter() - t0
    runs = summary["runs"]
    ideal = cell_table(runs, "delay")
    labels = {"delay": list(s.batch[0].axes[1].values), "loss": ["0 %"] + list(s.batch[1].axes[1].values),
              "wind": list(s.batch[2].axes[1].values), "noise": ["0"] + list(s.batch[3].axes[1].values),
              "rotor": ["100 %"] + list(s.batch[4].axes[1].values)}
    loss = cell_table(runs, "loss")
    noise = cell_table(runs, "noise")
    rotor = cell_table(runs, "rotor")
    for meth in METHODS:                                  # 0 % loss, no noise, no fault: the 0 ms delay cell
        if (meth, "0 ms") in ideal:
            loss[(meth, "0 %")] = ideal[(meth, "0 ms")]
            noise[(meth, "0")] = ideal[(meth, "0 ms")]
            rotor[(meth, "100 %")] = ideal[(meth, "0 ms")]
    tables = {"delay": ideal, "loss": loss, "wind": cell_table(runs, "wind"), "noise": noise, "rotor": rotor}
    fig = _figure(tables, labels, root / "robustness_settling.png")
    # the formation error at the leader's top speed (mid-flight) against the steady lag the delay predicts
    from ..scenarios.build import topology_of
    lag = predicted_lag(topology_of(s))
    t = ds.time.values
    k_mid = int(np.argmin(np.abs(t - 0.5 * float(s.leader.duration))))
    speed = float(np.linalg.norm(ds.velocity.values[k_mid, 0, 0, :]))
    with np.errstate(invalid="ignore"):
        err = np.linalg.norm((ds.position.values[k_mid, :, 1:, :] - ds.position.values[k_mid, :, :1, :])
                             - ds.formation_offset.values[:, 1:, :], axis=-1).max(axis=-1)     # (runs,)
    delay_s = {lab: float(v.get("network.delay_s", 0.0)) for lab, v in s.batch[0].axes[1].values.items()}
    mid = {}
    for r in range(ds.sizes["run"]):
        key = (str(ds.method.values[r]), str(ds.delay.values[r]))
        if key[1] in delay_s:
            mid.setdefault(key, []).append(float(err[r]))
    lines = ["## Robustness: network, wind, sensor noise, rotor faults", "",
             "The methods of the previous section (same vehicle, leader, formation, start and gains) with every "
             "neighbour link -- the leader's included -- carrying packets: a transport delay with a uniform "
             "0-5 ms jitter, or Bernoulli packet loss with the last packet held, sent every 1 ms step, the own "
             "state current (docs/robustness.md). Three network seeds per cell, "
             f"{ds.sizes['run']} runs in {elapsed:.1f} s. Settling: the last time the formation error exceeds "
             "0.05 m within 35 s (median and worst over the seeds; \"never\": still above at 35 s); closest "
             "approach: the smallest over the seeds, between the record samples too.", ""]
    for axis, title in AXES:
        extra = (f" error at t = {t[k_mid]:.0f} s, median (m) | predicted lag (m) |" if axis == "delay" else "")
        lines += [f"| method | {title} | settles at, median (s) | worst (s) | final error, median (m) | "
                  f"closest approach (m) | runs colliding | runs failed |{extra}",
                  "|---|---|---|---|---|---|---|---|" + ("---|---|" if axis == "delay" else "")]
        tab = tables[axis]
        for meth in METHODS:
            for lab in labels[axis]:
                c = tab.get((meth, lab))
                if c is None:
                    continue
                # a cell whose runs all failed: not their last finite value
                final = "failed" if c["failed"] == c["n"] else _f(c["final_median"], 4)
                row = (f"| {meth} | {lab} | {_f(c['t_median'])} | {_f(c['t_worst'])} | "
                       f"{final} | {_f(c['closest'], 3)} | {c['colliding']} of {c['n']} | "
                       f"{c['failed']} |")
                if axis == "delay":
                    row += (f" {_f(float(np.median(mid.get((meth, lab), [math.nan]))), 3)} | "
                            f"{_f(float(lag.max()) * delay_s[lab] * speed, 3)} |")
                lines.append(row)
        lines.append("")
    last_lab = labels["delay"][-1]
    cdx = float(s.batch[2].set["vehicle.parasitic_drag"][0])
    mass, kp = float(s.vehicle.mass), float(s.position_law.kp)
    winds = [float(v["wind"]["velocity"][0]) for v in s.batch[2].axes[1].values.values()]
    ratios = [tables["wind"][(meth, lab)]["final_median"] / (cdx * w * w / (mass * kp))
              for meth in METHODS for lab, w in zip(labels["wind"], winds, strict=True)
              if w > 0 and (meth, lab) in tables["wind"]]
    wind_ratio = (min(ratios), max(ratios)) if ratios else (math.nan, math.nan)
    lines += [f"The leader flies its 30 m line at up to {speed:.3f} m/s (t = {t[k_mid]:.0f} s). An agent that "
              "compares its current state with its neighbours' delayed ones settles, while the leader moves at "
              "speed v, at a lag L behind it that solves `H L = d tau v` (d: each follower's weighted degree, "
              "its leader link included): " + ", ".join(f"{x:.2f}" for x in lag) + " tau v for the followers "
              "here -- more than the delay itself, because each neighbour is itself behind. The table's "
              "\"predicted lag\" is the largest of these; the measured errors mid-flight grow linearly with the "
              f"delay, measured / predicted at {last_lab}: "
              + ", ".join(f"{meth} {np.median(mid[(meth, last_lab)]) / (lag.max() * delay_s[last_lab] * speed):.2f}"
                          for meth in METHODS if (meth, last_lab) in mid)
              + " (the consensus layers' second-order virtual dynamics add to the lag), so no method settles below "
              "0.05 m before the leader slows down "
              "near its goal, whatever its convergence rate: under a delay, the formation error of a moving "
              "formation is set mainly by the delay and the graph (the protocol by the factors above). Loss with the "
              "last value held "
              "costs little at a 1 kHz message rate (a 50 % loss holds a packet for 2 ms on average) on the "
              "settling time; the final formation errors (median over the seeds, ideal -> 10 / 30 / 50 % loss): "
              + "; ".join(f"{meth} {_f(loss[(meth, '0 %')]['final_median'], 4)} -> "
                          + " / ".join(_f(loss.get((meth, lab), {}).get('final_median', math.nan), 4)
                                       for lab in labels['loss'][1:]) + " m"
                          for meth in METHODS if (meth, "0 %") in loss)
              + ". The fixed-time law's `sig^mu` terms (mu < 1: not Lipschitz at consensus) react most to a "
              "held (stale) value.", ""]
    lines += [f"![settling time against delay and loss]({fig.relative_to(out)})", "",
              "Wind: a constant wind along x with Dryden gusts (MIL-F-8785C low altitude at 10 m, W20 = the wind "
              "speed, three turbulence seeds); the rigid body then has RotorPy's AscTec Hummingbird parasitic drag "
              "(c_D = 0.005, 0.005, 0.01 N/(m/s)^2 in body axes), without which it feels no wind. Sensor noise: "
              "white, a new sample every step, on the position (the label), velocity (twice the label, m/s) and "
              "attitude (0.2 rad per m of the label) that the position and attitude laws see (docs/robustness.md).",
              "", "Under a steady wind the formation does not settle below 0.05 m beyond a few m/s: the position "
              "laws here are PD laws on the position (no integral action), so a drag force `c_Dx w^2` leaves an "
              "offset of the order of `c_Dx w^2 / (m k_p)` = " + ", ".join(
                  f"{cdx * w * w / (mass * kp):.3f} m at {w:g} m/s" for w in winds if w > 0)
              + " (the same for every method, each follower blown downwind alike against the prescribed leader); "
              f"the measured final errors above are {wind_ratio[0]:.2f}-{wind_ratio[1]:.2f} times it (the gusts at "
              "the last sample and the tilted body's drag, not separated here). Sensor noise of this size costs "
              "little: the final errors grow about linearly with it and the settling times barely move.", "",
              "Rotor fault: from 10 s on, rotor 0 (+x_B) of follower 1 gives the fraction of its thrust and drag "
              "torque in the label; the controller is not told (docs/robustness.md, `faults.rotors`). The vehicle "
              "keeps flying (its other rotors and the SE(3) law take the torque imbalance) but, with no integral "
              "action anywhere, it holds the mixer's torque bias with a steady attitude error, hence a tilted "
              "thrust and a steady position offset, which grows faster than the lost fraction; at some loss the "
              "run fails. Final errors (median, ideal -> " + " / ".join(labels["rotor"][1:]) + "): "
              + "; ".join(f"{meth} {_f(rotor[(meth, '100 %')]['final_median'], 4)} -> "
                          + " / ".join(_cell_outcome(rotor.get((meth, lab), {})) for lab in labels['rotor'][1:])
                          for meth in METHODS if (meth, "100 %") in rotor) + ".", "",
              "Data: `robustness/network/result.nc`, `robustness/network/metrics.json`.", ""]
    return lines


def _part_safety(out: Path, progress: bool, quiet: bool) -> list[str]:
    """The safety filter on paper 000's Table-2 draws (:func:`_safety_study`); its report lines."""
    if not quiet:
        print("[robustness] the safety filter on paper 000's Table-2 draws", flush=True)
    return _safety_study(Path(out) / "robustness", progress)


def parts(out: Path, *, draws: int | None = None, progress: bool = True, quiet: bool = False) -> list[Part]:
    """The section's independent parts (:mod:`quadswarm.reproduce.parts`; ``weight``: their seconds, warm cache)."""
    kw = {"out": out, "progress": progress, "quiet": quiet}
    return [Part("robustness", "network", _part_network, kw, 57.0),
            Part("robustness", "safety", _part_safety, kw, 20.0)]


def compose(out: Path, results: dict[str, list[str]], seconds: dict[str, float]) -> str:
    """The report section: the robustness batch's lines, then the safety filter's."""
    return "\n".join(results["network"] + results["safety"])


def reproduce_robustness(out: Path, *, progress: bool = True, quiet: bool = False) -> str:
    """Run the robustness studies into ``out/robustness`` in this process and return the report section
    (Markdown)."""
    return run_here(parts(out, progress=progress, quiet=quiet), lambda r, s: compose(out, r, s))
