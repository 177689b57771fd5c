"""Throughput of the compiled closed loop (agent-steps per second).

Prints one line per case; with ``--json`` one JSON object per line with the keys
``scenario, agents, runs, steps, agent_steps_per_s, composition, backend, compile_s`` (plus
``threads``, ``seconds``, ``first_call_s``, ``cache`` and the ratio to the numpy per-step
reference where it was measured).  ``composition`` names the stage components, ``backend`` the
kernel that ran them (:func:`quadswarm.sim.runner.kernel_of`), ``compile_s`` the first call's time
beyond a timed call's: compilation with ``--cold`` (a fresh, empty numba cache directory for this
process, so every kernel is compiled), else the warm start (loading the cached machine code).
``neighbour_pass`` says how the kernel formed the neighbour sums: ``edges`` (each edge once, a batch of an
antisymmetric pair law: :func:`quadswarm.sim.runner.edge_pass_groups`), ``slots`` (per lane and neighbour).

Cases (paper 000 closed loop, fixed-time protocol (8) + PID tracking + model (3)-(4), RK4):

* ``paper-000-batch``: the paper's formation (4 followers + virtual leader = 5 agents)
  batched over runs so that agents x runs = 5, 100, 1000, 10000, 100000, once with the
  continuous-time controller (``controller: continuous``, evaluated at every RK4 stage: the
  generated kernel, ``sim/generated.py``) and once with the sampled
  digital controller at the step rate (``controller: sampled``, 500 Hz at dt = 2 ms, the same
  generator's sampled kernel: ``sim/sampled.py``);
* ``paper-000-ring``: one run, a ring of N followers (N + 1 agents) -- large formations, both
  controllers;
* ``conditions``: paper 000's batch (1000 agent-runs) and paper 002's rigid body with rotors (1000 agents,
  parasitic and rotor drag on), each ideal, with the network, with wind and Dryden turbulence, with
  sensor noise and bias, and with all three (docs/robustness.md); ``slowdown_vs_ideal`` per row;
* ``paper-002-formation``: paper 002 closed loop (flatness feed-forward, distributed law
  (17)-(18), mixer, motor lag, rigid body on SO(3), RK4 at 1 kHz), one run with N agents
  (leader + N - 1 followers on a 1 m lattice, every follower hears the leader, chain among
  followers), N = 1, 10, 100, 1000, 10000, against the numpy reference in the same run; and again with
  the sampled controller at the step rate (``controller: sampled``: the laws once per step, the thrust
  and torque held over the RK4 stages, as crazyflow's step runs its controllers).

Each line is printed (and flushed) as soon as its case finishes, so a piped run shows progress.
``--quick`` is a smoke test of a few minutes at most (under 2 on this machine with the compiled
code cached): the smaller cases only (batches of 5-1000 agent-runs, the 101-agent ring, paper-002
with 2-100 agents), fewer steps, best of 2 calls; its lines have the same keys.

Agents are counted including the virtual leader.  Numbers are for one thread unless
``--threads`` says otherwise.  A timed call is a whole ``simulate`` (set-up, kernel, result
assembly) of at least 200 steps, so that the set-up -- reported separately as ``setup_s``, the
time of a 2-step call, about 50 ms at 20 000 runs -- stays near a tenth of it or less.  The large
rings are the exception (the 10 001-agent ring's set-up is ~2.4 s of dense graph scans): their rows add
``setup_s`` and ``steps_only_agent_steps_per_s`` (the steps beyond a 2-step call, per second).  Never
used as a test: absolute times depend on the machine.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time

if "--cold" in sys.argv:   # before quadswarm is imported: its numba cache directory is chosen then
    os.environ["QUADSWARM_CACHE_DIR"] = tempfile.mkdtemp(prefix="quadswarm-cold-cache-")
from dataclasses import replace
from pathlib import Path

import numba
import numpy as np

from quadswarm.scenarios import build_run_set
from quadswarm.scenarios.batching import restrict
from quadswarm.scenarios.loader import load_scenario, with_overrides
from quadswarm.sim.paper000_view import view
from quadswarm.sim.runner import edge_pass_groups, kernel_of, simulate

sys.path.insert(0, str(Path(__file__).parent))
from reference_numpy import simulate_reference  # noqa: E402
from reference_numpy_002 import simulate_reference_002  # noqa: E402


def _formation_002(n_agents: int):
    s = load_scenario("paper-002-open")
    nf = n_agents - 1
    side = int(np.ceil(np.sqrt(max(nf, 1) + 1)))
    mid = side // 2
    cells = [(i - mid, j - mid) for i in range(side) for j in range(side) if (i, j) != (mid, mid)]
    offs = [[float(a), float(b), 0.0] for a, b in cells[:nf]]
    rng = np.random.default_rng(3)
    start = np.array([-15.0, 0.0, 1.0])
    pos = [(start + o + rng.uniform(-0.3, 0.3, 3) * [1, 1, 0]).tolist() for o in offs]
    edges = [[i, i + 1] for i in range(1, nf)]
    over = {"topology.followers": max(nf, 1), "topology.edges": edges,
            "topology.leader_links": [[i, 1.0] for i in range(1, nf + 1)], "formation.offsets": offs or [[1, 0, 0]],
            "initial.positions": pos if nf else [(start + [1, 0, 0]).tolist()], "simulation.record": ["position"]}
    return restrict(with_overrides(s, over), preset=["hummingbird"])


def _time_002(n_agents: int, steps: int, with_ref: bool, repeat: int = 5, controller: str = "continuous") -> dict:
    """Paper 002's formation of ``n_agents``; ``controller`` ``"continuous"`` (the laws at every RK4 stage) or
    ``"sampled"`` (once per step, the thrust and torque held over the stages: what crazyflow's step does)."""
    s = _formation_002(n_agents)
    dt = s.simulation.dt
    s = with_overrides(s, {"simulation.duration": steps * dt, "simulation.record_rate_hz": 1.0 / (steps * dt),
                           "simulation.controller": controller})
    rs = build_run_set(s).groups[0]
    first, best = _first_and_best(lambda: simulate(rs, chunks=1), repeat)
    row = {"scenario": "paper-002-formation", "controller": controller, "agents": rs.n_agents, "runs": 1,
           "steps": steps,
           "agent_steps_per_s": rs.n_agents * steps / best, "closed_loop_steps_per_s": steps / best,
           "seconds": best, "first_call_s": first, **_tags(rs)}
    if with_ref:
        ref_steps = max(5, min(200, int(2e4 / rs.n_agents)))
        t0 = time.perf_counter()
        simulate_reference_002(rs, ref_steps, dt)
        ref = (time.perf_counter() - t0) / ref_steps
        row["numpy_reference_agent_steps_per_s"] = rs.n_agents / ref
        row["speedup_vs_numpy"] = row["agent_steps_per_s"] / row["numpy_reference_agent_steps_per_s"]
    return row


def _runs_for(total_agents: int, over: dict | None = None):
    s = load_scenario("paper-000-feasibility")
    n_runs = max(1, total_agents // 5)
    s = with_overrides(s, {"simulation.record": ["position"], "simulation.record_rate_hz": 1.0, **(over or {})})
    rs = build_run_set(s).groups[0]
    if n_runs > 1:
        rng = np.random.default_rng(0)
        rs = rs.subset(np.zeros(n_runs, dtype=int))
        jitter = rng.uniform(-0.5, 0.5, (n_runs, 4, 2))
        rs.x0[:, 1:, 0:2] += jitter
        rs.x0[:, 1:, 12:14] = rs.x0[:, 1:, 0:2]
    return s, rs


def _ring_runs(n_followers: int):
    s = load_scenario("paper-000-feasibility")
    ang = 2 * np.pi * np.arange(n_followers) / n_followers
    radius = 0.5 / np.sin(np.pi / n_followers)  # side 1 m
    offs = np.stack([radius * np.cos(ang), radius * np.sin(ang), 0 * ang], -1)
    rng = np.random.default_rng(1)
    pos = offs + rng.uniform(-1, 1, offs.shape) * [1, 1, 0]
    edges = [[i + 1, (i + 1) % n_followers + 1] for i in range(n_followers)]
    s = with_overrides(s, {"topology.followers": n_followers, "topology.edges": edges,
                           "formation.offsets": offs.tolist(), "formation.adjacent_pairs": [],
                           "initial.positions": pos.tolist(), "simulation.record": ["position"],
                           "simulation.record_rate_hz": 1.0})
    return s, build_run_set(s).groups[0]


CASES = ("paper-000-batch", "paper-000-ring", "paper-002-formation", "paper-000-network", "conditions")

#: the real-conditions stages of the ``conditions`` case (docs/robustness.md), each alone and all together
CONDITIONS = {
    "network": {"network": {"delay_s": 0.05, "jitter_s": 0.01, "loss": 0.1, "own_state": "same-time"}},
    "wind": {"wind": {"velocity": [5.0, 0.0, 0.0], "turbulence": {"w20_m_s": 5.0, "altitude_m": 10.0}}},
    "sensors": {"sensors": {"position_noise_m": 0.01, "velocity_noise_m_s": 0.02, "attitude_noise_rad": 0.005,
                            "position_bias_m": 0.005}},
}
#: the rigid body's drag terms (parasitic, RotorPy's Hummingbird rotor coefficients per rpm), on in every row of
#: the rigid-body ``conditions`` case so that the wind has something to act on
RIGID_DRAG = {"vehicle.parasitic_drag": [0.005, 0.005, 0.01],
              "actuation.rotor_drag": {"k_d": 1.25e-5, "k_z": 2.43e-5, "k_h": 3.39e-3}}
MIN_STEPS = 200   # steps of a timed paper-000 call (see the module docstring)


def _sampled(rs):
    """The same run set with the sampled digital controller."""
    return replace(rs, simulation=rs.simulation.model_copy(update={"controller": "sampled"}))


def _first_and_best(fn, repeat: int = 5) -> tuple[float, float]:
    """Seconds of the first call (compile or cache load) and the best of ``repeat`` further calls (the
    minimum: this shared virtual machine shows 5-10 % run-to-run noise)."""
    t0 = time.perf_counter()
    fn()
    first = time.perf_counter() - t0
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return first, best


def _time_kernel(rs, steps: int, dt: float = 0.002, repeat: int = 5) -> tuple[float, float]:
    """Seconds for ``steps`` steps (best of ``repeat``) and the first call's time (compile or cache load)."""
    sim = rs.simulation.model_copy(update={"duration": steps * dt, "dt": dt, "record_rate_hz": 1.0 / (steps * dt)})
    rs2 = replace(rs, simulation=sim)
    first, best = _first_and_best(lambda: simulate(rs2, chunks=1), repeat)
    return best, first


def _tags(rs) -> dict:
    """``composition`` (stage=component, pipeline order), ``backend`` (the kernel) and ``neighbour_pass`` of a run
    set (``edges``: every group evaluates each edge once; ``slots``: once per lane and neighbour; ``mixed``)."""
    names = rs.composition.names
    comp = " ".join(f"{st}={names[st]}" for st in ("coordinate", "position", "attitude", "actuate", "vehicle"))
    edges = edge_pass_groups(rs)
    nbr = "edges" if edges and all(edges) else "mixed" if any(edges) else "slots"
    return {"composition": comp, "backend": kernel_of(rs), "neighbour_pass": nbr}


CACHE = "cold" if "--cold" in sys.argv else "warm"


def _emit(row: dict, as_json: bool) -> None:
    """Print one result line now (flushed: a piped run shows each case as it finishes)."""
    if "first_call_s" in row and "seconds" in row:
        row = {**row, "compile_s": max(row["first_call_s"] - row["seconds"], 0.0), "cache": CACHE}
    if as_json:
        print(json.dumps(row), flush=True)
        return
    extra = f"  x{row['speedup_vs_numpy']:.1f} vs numpy" if "speedup_vs_numpy" in row else ""
    ctrl = f" [{row['controller']}]" if "controller" in row else ""
    if "conditions" in row:
        ctrl = f" [{row['conditions']}]"
        extra = (f"  x{row['slowdown_vs_ideal']:.2f} of ideal's time (ideal "
                 f"{row['ideal_agent_steps_per_s'] / 1e6:.2f} M, interleaved)")
    print(f"{row['scenario'] + ctrl:30s} agents={row['agents']:6d} runs={row['runs']:6d} steps={row['steps']:6d} "
          f"{row['agent_steps_per_s'] / 1e6:8.2f} M agent-steps/s{extra}  [{row.get('backend', '?')}, "
          f"{CACHE} start {row.get('compile_s', float('nan')):.2f} s]", flush=True)


def _with_network(rs):
    """The same run set with an imperfect network: 50 ms delay + up to 10 ms jitter, 10 % Bernoulli loss,
    own state from the send time (quadswarm.network); each run its own seed."""
    from quadswarm.network import NetworkConfig
    net = NetworkConfig(delay_s=0.05, jitter_s=0.01, loss=0.1, own_state="same-time")
    return replace(rs, network=net, network_seeds=np.arange(rs.n_runs, dtype=np.int64))


#: case sizes: (batch totals of agents x runs, ring followers, paper-002 agents)
FULL_SIZES = ((5, 100, 1000, 10000, 100000), (100, 1000, 10000), (1, 10, 100, 1000, 10000))
QUICK_SIZES = ((5, 100, 1000), (100,), (1, 10, 100))
NETWORK_SIZES = (100, 1000, 10000)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--quick", action="store_true",
                    help="smoke test: the smaller cases, fewer steps, best of 2 (a few minutes at most)")
    ap.add_argument("--cases", nargs="+", choices=CASES, default=list(CASES),
                    help="which cases to time (default: all)")
    ap.add_argument("--cold", action="store_true",
                    help="compile every kernel (an empty numba cache for this process): compile_s is compilation")
    args = ap.parse_args()
    numba.set_num_threads(args.threads)
    budget = 2e5 if args.quick else 3e6  # agent-steps per timed call (best of `repeat`)
    min_steps = 50 if args.quick else MIN_STEPS
    repeat = 2 if args.quick else 5
    batch_sizes, ring_sizes, sizes_002 = QUICK_SIZES if args.quick else FULL_SIZES
    for total in batch_sizes if "paper-000-batch" in args.cases else ():
        s, rs = _runs_for(total)
        agents, runs = rs.n_agents, rs.n_runs
        steps = int(max(min_steps, min(10000, budget / (agents * runs))))
        sec, first = _time_kernel(rs, steps, repeat=repeat)
        row = {"scenario": "paper-000-batch", "controller": "continuous", "agents": agents, "runs": runs,
               "steps": steps, "agent_steps_per_s": agents * runs * steps / sec,
               "closed_loop_steps_per_s": steps / sec, "seconds": sec, "first_call_s": first, "threads": args.threads,
               **_tags(rs)}
        rs_s = _sampled(rs)
        sec_s, first_s = _time_kernel(rs_s, steps, repeat=repeat)
        setup_s = _time_kernel(rs_s, 2, repeat=repeat)[0]
        if agents * runs <= 10000:
            ref_steps = max(20, min(400, int(2e5 / (agents * runs))))
            if args.quick:
                ref_steps = max(5, ref_steps // 10)
            t0 = time.perf_counter()
            simulate_reference(view(rs), ref_steps, 0.002)
            ref = (time.perf_counter() - t0) / ref_steps
            row["numpy_reference_agent_steps_per_s"] = agents * runs / ref
            row["speedup_vs_numpy"] = row["agent_steps_per_s"] / row["numpy_reference_agent_steps_per_s"]
        _emit(row, args.json)
        _emit({**{k: v for k, v in row.items() if "numpy" not in k}, "controller": "sampled",
               "agent_steps_per_s": agents * runs * steps / sec_s, "closed_loop_steps_per_s": steps / sec_s,
               "seconds": sec_s, "first_call_s": first_s, "setup_s": setup_s,
               "speedup_vs_continuous": sec / sec_s, **_tags(rs_s)}, args.json)
    for n in ring_sizes if "paper-000-ring" in args.cases else ():
        s, rs = _ring_runs(n)
        steps = int(max(min_steps, min(10000, budget / rs.n_agents)))
        sec, first = _time_kernel(rs, steps, repeat=repeat)
        # a large formation's set-up (its dense (N+1)^2 graph scans, docs/architecture.md) is seconds at 10 001
        # agents: reported apart (a 2-step call), and the rate of the steps alone beside the whole call's
        setup = _time_kernel(rs, 2, repeat=min(repeat, 3))[0]
        row = {"scenario": "paper-000-ring", "controller": "continuous", "agents": rs.n_agents, "runs": 1,
               "steps": steps, "agent_steps_per_s": rs.n_agents * steps / sec, "seconds": sec, "first_call_s": first,
               "setup_s": setup, "steps_only_agent_steps_per_s": rs.n_agents * (steps - 2) / max(sec - setup, 1e-9),
               "threads": args.threads, **_tags(rs)}
        _emit(row, args.json)
        sec_s, first_s = _time_kernel(_sampled(rs), steps, repeat=repeat)
        setup_s = _time_kernel(_sampled(rs), 2, repeat=min(repeat, 3))[0]
        _emit({**row, "controller": "sampled", "agent_steps_per_s": rs.n_agents * steps / sec_s,
               "seconds": sec_s, "first_call_s": first_s, "setup_s": setup_s,
               "steps_only_agent_steps_per_s": rs.n_agents * (steps - 2) / max(sec_s - setup_s, 1e-9),
               "speedup_vs_continuous": sec / sec_s, **_tags(_sampled(rs))}, args.json)
    for total in (NETWORK_SIZES[:2] if args.quick else NETWORK_SIZES) if "paper-000-network" in args.cases else ():
        # the same composition and runs with and without the network stage, timed in this process
        s, rs = _runs_for(total)
        agents, runs = rs.n_agents, rs.n_runs
        steps = int(max(min_steps, min(10000, budget / (agents * runs))))
        sec, first = _time_kernel(rs, steps, repeat=repeat)
        sec_n, first_n = _time_kernel(_with_network(rs), steps, repeat=repeat)
        base = {"scenario": "paper-000-network", "controller": "continuous", "agents": agents, "runs": runs,
                "steps": steps, "threads": args.threads, **_tags(rs)}
        _emit({**base, "network": "ideal", "agent_steps_per_s": agents * runs * steps / sec, "seconds": sec,
               "first_call_s": first}, args.json)
        _emit({**base, "network": "50 ms + 10 ms jitter, 10 % loss", "agent_steps_per_s": agents * runs * steps / sec_n,
               "seconds": sec_n, "first_call_s": first_n, "slowdown_vs_ideal": sec_n / sec}, args.json)
    if "conditions" in args.cases:
        _conditions(args, budget, min_steps, repeat)
    for n in sizes_002 if "paper-002-formation" in args.cases else ():
        n_eff = max(n, 2)  # N = 1: the leader alone needs one follower in a formation; reported as 2 agents
        steps = int(max(50, min(20000, budget / n_eff)))
        row = _time_002(n_eff, steps, with_ref=True, repeat=repeat)
        row["threads"] = args.threads
        _emit(row, args.json)
        row_s = _time_002(n_eff, steps, with_ref=False, repeat=repeat, controller="sampled")
        row_s["threads"] = args.threads
        row_s["speedup_vs_continuous"] = row_s["agent_steps_per_s"] / row["agent_steps_per_s"]
        _emit(row_s, args.json)


def _rigid_runs(n_agents: int, over: dict):
    """Paper 002's formation of ``n_agents`` (:func:`_formation_002`) with the drag terms and the overrides ``over``."""
    s = with_overrides(_formation_002(n_agents), {**RIGID_DRAG, **over})
    return s, build_run_set(s).groups[0]


def _conditions(args, budget: float, min_steps: int, repeat: int) -> None:
    """The same composition and runs ideal, with each real-conditions stage, and with all of them, in this process:
    paper 000's batch (200 runs of 5 agents) and paper 002's rigid body with rotors (one run of 1000 agents, 100
    with --quick).  This machine's speed drifts by tens of percent within minutes, so each condition is timed
    interleaved with the ideal run (ideal, condition, ideal, condition, ...): ``slowdown_vs_ideal`` is the ratio of
    the two best times of that series."""
    every = {k: v for c in CONDITIONS.values() for k, v in c.items()}
    cases = list(CONDITIONS.items()) + [("all", every)]
    total = 200 if args.quick else 1000
    for family in ("paper-000", "rigid-body"):
        def runs(over, family=family):
            if family == "paper-000":
                return _runs_for(total, over)[1], 0.002
            s, rs = _rigid_runs(max(total // 10, 2) if args.quick else total, over)
            return rs, s.simulation.dt
        rs0, dt = runs({})
        agents, runs0 = rs0.n_agents, rs0.n_runs
        steps = int(max(min_steps, min(10000, budget / (agents * runs0))))
        for label, over in cases:
            rs, _ = runs(over)
            best0, best, first = np.inf, np.inf, None
            for _ in range(repeat):
                sec0, _f0 = _time_kernel(rs0, steps, dt=dt, repeat=1)
                sec, f = _time_kernel(rs, steps, dt=dt, repeat=1)
                first = f if first is None else first
                best0, best = min(best0, sec0), min(best, sec)
            base = {"scenario": f"conditions-{family}", "controller": "continuous", "agents": agents, "runs": runs0,
                    "steps": steps, "threads": args.threads, **_tags(rs)}
            _emit({**base, "conditions": label, "agent_steps_per_s": agents * runs0 * steps / best, "seconds": best,
                   "first_call_s": first, "ideal_agent_steps_per_s": agents * runs0 * steps / best0,
                   "slowdown_vs_ideal": best / best0}, args.json)


if __name__ == "__main__":
    main()
