"""Planning time of the leader trajectory (MINCO s = 3 through a corridor) against problem size.

Prints one line per case (``--json``: one JSON object per line) with the number of polytopes,
MINCO pieces, L-BFGS iterations and cost evaluations, the corridor and optimisation times
(ms, best of 3) and the time per cost evaluation.  Cases:

* the paper-002 forest (seeds 1..3) with 1, 2 and 3 pieces per 3 m of corridor
  (``piece_length`` 6, 3, 1.5 m);
* synthetic corridors of 4..64 polytopes (a zig-zag through box polytopes), 1 piece each,
  to show how one cost evaluation scales with the number of pieces.

Never used as a test: absolute times depend on the machine.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from quadswarm.planning.corridor import Corridor, CorridorSpec, build_corridor
from quadswarm.planning.forest import ForestSpec, random_forest
from quadswarm.planning.leader import LeaderPlanner, PlannerSpec, warm_up

START, GOAL = np.array([-15.0, 0.0, 1.0]), np.array([15.0, 0.0, 1.0])


def _best(fn, repeat=3):
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def _zigzag(n: int) -> tuple[Corridor, np.ndarray, np.ndarray]:
    xs = np.linspace(0.0, 3.0 * n, n + 1)
    ys = np.where(np.arange(n + 1) % 2 == 0, 0.0, 2.0)
    path = np.column_stack([xs, ys, np.ones(n + 1)])
    polys = []
    for a, b in zip(path[:-1], path[1:], strict=True):
        lo, hi = np.minimum(a, b) - 1.0, np.maximum(a, b) + 1.0
        polys.append(np.array([[1, 0, 0, -hi[0]], [-1, 0, 0, lo[0]], [0, 1, 0, -hi[1]], [0, -1, 0, lo[1]],
                               [0, 0, 1, -2.5], [0, 0, -1, 0.5]], float))
    return Corridor(path=path, polytopes=polys, discs=np.zeros((0, 3))), path[0], path[-1]


def _plan(corridor, start, goal, spec):
    head, tail = np.zeros((3, 3)), np.zeros((3, 3))
    head[0], tail[0] = start, goal
    pl = LeaderPlanner(corridor, head, tail, spec)
    sec, res = _best(pl.plan)
    x = pl.pack(pl.T0, pl.q0)
    ev, _ = _best(lambda: [pl.cost(x) for _ in range(50)])
    return sec, res, ev / 50


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    rows = []
    rows.append({"case": "warm-up (numba compile or cache load)", "seconds": warm_up()})
    for seed in (1, 2, 3):
        forest = random_forest(ForestSpec(seed=seed), START[:2], GOAL[:2])
        t_corr, corridor = _best(lambda f=forest: build_corridor(f, START, GOAL, CorridorSpec()))
        for pl_len in (6.0, 3.0, 1.5):
            sec, res, per = _plan(corridor, START, GOAL, PlannerSpec(piece_length=pl_len))
            rows.append({"case": f"forest seed {seed}", "polytopes": corridor.n_polytopes,
                         "pieces": len(res.durations), "iterations": res.iterations, "evaluations": res.evaluations,
                         "converged": res.converged, "corridor_ms": 1e3 * t_corr, "optimise_ms": 1e3 * sec,
                         "total_ms": 1e3 * (t_corr + sec), "ms_per_evaluation": 1e3 * per,
                         "plan_duration_s": res.total_duration})
    for n in (4, 8, 16, 32, 64):
        corridor, a, b = _zigzag(n)
        sec, res, per = _plan(corridor, a, b, PlannerSpec(piece_length=1e9))
        rows.append({"case": "zig-zag", "polytopes": n, "pieces": len(res.durations), "iterations": res.iterations,
                     "evaluations": res.evaluations, "converged": res.converged, "optimise_ms": 1e3 * sec,
                     "ms_per_evaluation": 1e3 * per})
    for r in rows:
        if args.json:
            print(json.dumps(r))
        elif "polytopes" not in r:
            print(f"{r['case']}: {r['seconds'] * 1e3:.0f} ms")
        else:
            extra = f" corridor {r['corridor_ms']:6.1f} ms  total {r['total_ms']:7.1f} ms" if "corridor_ms" in r else ""
            print(f"{r['case']:14s} polytopes={r['polytopes']:3d} pieces={r['pieces']:3d} it={r['iterations']:4d} "
                  f"evals={r['evaluations']:4d} optimise {r['optimise_ms']:7.1f} ms{extra}  "
                  f"{r['ms_per_evaluation']:.3f} ms/eval  converged={r['converged']}")


if __name__ == "__main__":
    main()
