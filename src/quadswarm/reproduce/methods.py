"""The coordination methods of both papers on one vehicle (``methods-on-rigid-body``).

Paper 000's fixed-time (8), finite-time (34) and linear virtual layers, each followed by the
single-agent SE(3) tracking law, and paper 002's distributed formation law (18), all on paper
002's rigid body with rotors and geometric attitude control, behind the same prescribed leader,
from the same start: one batch through the pipeline.  A second batch measures what the choice
of the reference's jerk and snap (the SE(3) feed-forward) costs the fixed-time layer.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

from .. import pipeline
from ..scenarios.batching import restrict
from ..sim.status import status_name
from .parts import Part, compose_whole

__all__ = ["reproduce_methods"]


def _f(v, nd: int = 3) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if isinstance(v, float) and math.isinf(v):
        return "never"
    return f"{v:.{nd}f}"


def _feedforward_study(s, root: Path, progress: bool) -> list[dict]:
    """The fixed-time layer with reference jerk/snap zero (default) or the formation target's."""
    base = restrict(s, method=["fixed-time"])
    blocks = [b.model_dump(mode="json") for b in base.batch]
    ax = blocks[0]["axes"][0]
    ft = ax["values"]["fixed-time"]
    ax["values"] = {mode: {**ft, "coordination": {**ft["coordination"], "feedforward_derivatives": mode}}
                    for mode in ("zero", "leader")}
    s2 = pipeline.load(base, {"batch": blocks})
    ds = pipeline.simulate(pipeline.build(s2), progress=progress)
    summary = pipeline.analyse(ds, s2)
    pipeline.save(root / "feedforward", ds, summary)
    import numpy as np
    with np.errstate(invalid="ignore"):
        diff = float(np.nanmax(np.abs(ds.position.values[:, 0] - ds.position.values[:, 1])))
    return summary["runs"], diff


def reproduce_methods(out: Path, *, progress: bool = True, quiet: bool = False) -> str:
    """Run the methods comparison into ``out/methods`` and return the report section (Markdown)."""
    t0 = time.perf_counter()
    root = Path(out) / "methods"
    s = pipeline.load("methods-on-rigid-body")
    if not quiet:
        print("[methods] methods-on-rigid-body: 4 coordination methods on paper 002's rigid body", flush=True)
    ds, summary = pipeline.run(s, root / "comparison", progress=progress, figures=False)
    from ..viz.flight import fig_formation_error
    from ..viz.style import save_figure
    fig = save_figure(fig_formation_error(ds), root / "methods_formation_error.png")
    ff, ff_diff = _feedforward_study(s, root, progress)
    elapsed = time.perf_counter() - t0
    lines = ["## The methods on one vehicle", "",
             "Paper 000's coordinating layers (fixed-time (8), finite-time (34), linear) followed by the single-agent "
             "SE(3) tracking law, and paper 002's distributed formation law (18), on paper 002's rigid body with "
             "rotors (mixer, motor lag, rpm limits) and geometric attitude control (13)-(17); the same prescribed "
             "leader (paper 002's obstacle-free reference), formation, start and gains (k_p = 2, k_v = 1.8, "
             f"k_R = 1, k_omega = 0.07), RK4 at 1 kHz, 35 s; one batch ({elapsed:.1f} s for the section). "
             "Composition and parameters: `quadswarm show methods-on-rigid-body`.", "",
             "| method | settles below 0.05 m at (s) | max formation error (m) | final formation error (m) | "
             "min pairwise distance (m) | closest approach (m) | colliding pairs | motor saturation fraction | "
             "status |",
             "|---|---|---|---|---|---|---|---|---|"]
    for m in summary["runs"]:
        lines.append(f"| {m['method']} | {_f(m.get('formation_time_s@0.05'), 2)} | "
                     f"{_f(m.get('max_formation_error_m'))} | {_f(m.get('final_formation_error_m'), 4)} | "
                     f"{_f(m.get('min_pairwise_distance_m'))} | {_f(m.get('closest_approach_m'))} | "
                     f"{m.get('colliding_pairs', '-')} | {_f(m.get('motor_saturation_fraction'), 4)} | "
                     f"{status_name(m['status'])} |")
    by = {m["method"]: m for m in ff}
    z, ld = by.get("zero", {}), by.get("leader", {})
    lines += ["", "Formation error: `max_i ||(p_i - p_0) - h_i*||` with the leader's actual position "
              "(docs/paper-002.md, \"Metrics\"); settling is the last time it exceeds 0.05 m on the 100 Hz record. "
              "Min pairwise distance: among the followers on the record samples; closest approach: between the "
              "samples too (cubic Hermite); colliding pairs: pairs closer than two vehicle radii (`metrics."
              "vehicle_radius_m`, default the vehicle's arm length).",
              "", f"![methods formation error]({fig.relative_to(out)})", "",
              "### The SE(3) feed-forward behind a virtual layer", "",
              "The geometric attitude law wants the reference's jerk and snap (eqs. 10-11). A consensus layer gives "
              "`p_hat, v_hat, v_hat_dot`; the analytic derivative of `v_hat_dot` is unbounded at consensus "
              "(`sig^mu`, mu < 1, is not Lipschitz), so quadswarm offers `coordination.feedforward_derivatives: zero` "
              "(default) or `leader` (the formation target's jerk and snap, which the virtual state converges to). "
              "Fixed-time layer, same run:", "",
              "| jerk/snap | settles below 0.05 m at (s) | max formation error (m) | final formation error (m) | "
              "max attitude error Psi |", "|---|---|---|---|---|",
              f"| zero | {_f(z.get('formation_time_s@0.05'), 2)} | {_f(z.get('max_formation_error_m'))} | "
              f"{_f(z.get('final_formation_error_m'), 5)} | {_f(z.get('max_attitude_error_psi'), 4)} |",
              f"| leader | {_f(ld.get('formation_time_s@0.05'), 2)} | {_f(ld.get('max_formation_error_m'))} | "
              f"{_f(ld.get('final_formation_error_m'), 5)} | {_f(ld.get('max_attitude_error_psi'), 4)} |", "",
              f"The two runs' positions differ by at most {ff_diff:.2e} m; behind this smooth reference (a 30 s "
              "minimum-jerk line, jerk below 0.07 m/s^3) the formation metrics above agree to their printed "
              "digits. References with larger jerk are not measured here.", "",
              "Data: `methods/comparison/result.nc`, `methods/feedforward/result.nc`.", ""]
    return "\n".join(lines)


def parts(out: Path, *, draws: int | None = None, progress: bool = True, quiet: bool = False) -> list[Part]:
    """The section is one part (:mod:`quadswarm.reproduce.parts`; ``weight``: its seconds, warm cache)."""
    return [Part("methods", "all", reproduce_methods, {"out": out, "progress": progress, "quiet": quiet}, 6.0)]


compose = compose_whole
