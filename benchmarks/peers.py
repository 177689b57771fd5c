"""quadswarm against its peers, crazyflow and RotorPy, on the same work, timed in one process.

The work (every simulator, the same for all): ``N`` quadrotors on a 1 m grid, each starting
(0.3, -0.2, 0.1) m away from its own hover set-point and flying to it under the simulator's own
geometric controller with rotor dynamics, for ``steps`` steps of ``dt = 2 ms`` (500 Hz), float64:

* **quadswarm**: rigid body on SO(3) + rotors (mixer, motor lag, rpm limits) + SE(3) attitude
  law + single-agent SE(3) position law (``position_law: se3-tracking``) on a hover plan, one
  thread (``numba.set_num_threads(1)``), the generated kernel, in two modes:

  - ``quadswarm``: the controller once per step, its thrust and torque held over the RK4 stages
    (``simulation.controller: sampled`` at the step rate).  This is the peers' work: crazyflow's
    step runs its controllers, then integrates the dynamics under the held rotor command, and
    RotorPy's loop calls ``SE3Control`` once per step before ``solve_ivp``.  The peers' ``ratio``
    is against this row.
  - ``quadswarm-continuous``: the controller at every RK4 stage (the papers' continuous-time
    loop, the default), four controller evaluations per step: more work than the peers do;
    its ``ratio`` is the sampled row's rate over its own;
* **crazyflow** (JAX): ``Sim(dynamics=first_principles, control=state, integrator=rk4)``, as one
  world of N drones (``crazyflow``) and as N worlds of one drone (``crazyflow-worlds``), the
  Mellinger state and attitude controllers at the step rate, ``jax_enable_x64``, XLA on one thread;
  the rotor-speed states are part of its first-principles model;
* **RotorPy**: ``Multirotor`` (``scipy.integrate.solve_ivp``, its default RK45 over each step:
  RotorPy has no fixed-step RK4) with ``SE3Control``, one Python call per vehicle and step.
  It is ~10^4 times slower, so it is timed on ``min(N, 4)`` vehicles and ``min(steps, 50)`` steps;
  its rate is per vehicle-step all the same.

Each line gives a peer's vehicle-steps per second and ``ratio`` = quadswarm's rate (the same work) / the peer's,
both measured in this run; compilation (numba cache load, JAX tracing and XLA compile) is timed
apart (``compile_s``) and excluded from the rates (best of ``--repeat`` calls).  The position
error at the end (``final_error_m``, max over vehicles) shows that every simulator flew the task.
A peer that is not installed is reported as skipped (``pip install '.[peers]'``).

    python benchmarks/peers.py [--agents 1 10 100 1000] [--steps 1000] [--no-continuous] [--json]

With ``--json`` one object per peer and case: ``peer, agents, steps, vehicle_steps_per_s, ratio``
(plus ``dt, seconds, compile_s, final_error_m, integrator``).  Never used as a test.
"""

from __future__ import annotations

import os

# one thread for XLA as well, set before JAX is imported (by crazyflow); crazyflow refuses to load
# unless scipy's array-API mode is on before scipy is first imported (numpy inputs are unaffected)
os.environ.setdefault("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1")
os.environ.setdefault("SCIPY_ARRAY_API", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numba  # noqa: E402
import numpy as np  # noqa: E402

DT = 0.002
START_OFFSET = np.array([0.3, -0.2, 0.1])   # m, from each vehicle's set-point


def grid(n: int) -> np.ndarray:
    """``(n, 3)`` hover set-points on a 1 m grid at 1 m height."""
    side = int(np.ceil(np.sqrt(n)))
    ij = np.array([(i % side, i // side) for i in range(n)], float)
    return np.column_stack([ij, np.ones(n)])


def _emit(row: dict, as_json: bool) -> None:
    if as_json:
        print(json.dumps(row), flush=True)
    elif "skipped" in row:
        print(f"{row['peer']:10s} skipped: {row['skipped']}", flush=True)
    else:
        print(f"{row['peer']:10s} agents={row['agents']:6d} steps={row['steps']:5d} "
              f"{row['vehicle_steps_per_s'] / 1e6:9.4f} M vehicle-steps/s  quadswarm/peer x{row['ratio']:.3g}  "
              f"compile {row['compile_s']:.2f} s  final error {row['final_error_m']:.3f} m", flush=True)


# --------------------------------------------------------------------------- quadswarm
def quadswarm_case(n: int, steps: int, repeat: int, controller: str = "sampled") -> dict:
    """quadswarm's vehicle-steps/s on the work (the hover leader is prescribed, not counted); ``controller``
    ``"sampled"`` (once per step, held: the peers' work) or ``"continuous"`` (at every RK4 stage)."""
    from quadswarm.scenarios import build_run_set
    from quadswarm.scenarios.loader import load_scenario, with_overrides
    from quadswarm.sim.runner import kernel_of, simulate

    sp = grid(n)
    over = {"leader": {"kind": "hover", "mode": "prescribed", "position": [0.0, 0.0, 1.0]},
            "position_law": {"law": "se3-tracking", "kp": 2.0, "kv": 1.8},
            "attitude_law": {"law": "se3", "kR": 1.0, "kw": 0.07},
            "topology.followers": n, "topology.edges": [], "topology.leader_links": [[i, 1.0] for i in range(1, n + 1)],
            "formation.offsets": (sp - [0.0, 0.0, 1.0]).tolist(), "formation.transition": None,
            "initial.leader_position": [0.0, 0.0, 1.0], "initial.positions": (sp + START_OFFSET).tolist(),
            "simulation.dt": DT, "simulation.duration": steps * DT, "simulation.record": ["position"],
            "simulation.record_rate_hz": 1.0 / (steps * DT), "simulation.controller": controller, "batch": None}
    s = with_overrides(load_scenario("paper-002-open"), over)
    rs = build_run_set(s).groups[0]
    t0 = time.perf_counter()
    ds = simulate(rs, chunks=1)
    first = time.perf_counter() - t0
    best = min(_timed(lambda: simulate(rs, chunks=1)) for _ in range(repeat))
    err = np.linalg.norm(ds.position.values[-1, 0, 1:] - sp, axis=-1).max()
    peer = "quadswarm" if controller == "sampled" else f"quadswarm-{controller}"
    return {"peer": peer, "agents": n, "steps": steps, "vehicle_steps_per_s": n * steps / best, "ratio": 1.0,
            "dt": DT, "seconds": best, "compile_s": max(first - best, 0.0), "final_error_m": float(err),
            "integrator": "rk4", "controller": controller, "kernel": kernel_of(rs),
            "status_ok": bool((ds.status.values == 0).all())}


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


# --------------------------------------------------------------------------- crazyflow
def crazyflow_case(n: int, steps: int, repeat: int, worlds: bool = False) -> dict:
    """crazyflow's vehicle-steps/s: one world of ``n`` drones (``worlds``: ``n`` worlds of one drone each,
    its batch layout), Mellinger state control, RK4."""
    import jax
    jax.config.update("jax_enable_x64", True)
    from crazyflow.control import Control
    from crazyflow.dynamics import Dynamics
    from crazyflow.sim import Sim
    from crazyflow.sim.integration import Integrator

    n_w, n_d = (n, 1) if worlds else (1, n)
    sim = Sim(n_worlds=n_w, n_drones=n_d, dynamics=Dynamics.first_principles, control=Control.state,
              integrator=Integrator.rk4, freq=round(1 / DT), state_freq=round(1 / DT), attitude_freq=round(1 / DT),
              device="cpu")
    sp = grid(n)

    def start():
        sim.reset()
        sim.data = sim.data.replace(states=sim.data.states.replace(
            pos=jax.numpy.asarray((sp + START_OFFSET).reshape(n_w, n_d, 3), dtype=jax.numpy.float64)))
        cmd = np.zeros((n, 16))
        cmd[:, 0:3] = sp
        cmd[:, 12] = 1.0            # set-point attitude: identity quaternion (x, y, z, w)
        sim.state_control(cmd.reshape(n_w, n_d, 16))

    def run():
        start()
        sim.step(steps)
        jax.block_until_ready(sim.data.states.pos)

    t0 = time.perf_counter()
    run()
    first = time.perf_counter() - t0
    best = min(_timed(run) for _ in range(repeat))
    err = np.linalg.norm(np.asarray(sim.data.states.pos).reshape(n, 3) - sp, axis=-1).max()
    return {"peer": "crazyflow-worlds" if worlds else "crazyflow", "agents": n, "steps": steps,
            "vehicle_steps_per_s": n * steps / best, "dt": DT,
            "seconds": best, "compile_s": max(first - best, 0.0), "final_error_m": float(err), "integrator": "rk4",
            "dtype": str(np.asarray(sim.data.states.pos).dtype)}


# --------------------------------------------------------------------------- RotorPy
def rotorpy_case(n: int, steps: int, repeat: int) -> dict:
    """RotorPy's vehicle-steps/s: ``Multirotor`` + ``SE3Control`` per vehicle (Python loop, RK45 per step)."""
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.vehicles.crazyflie_params import quad_params
    from rotorpy.vehicles.multirotor import Multirotor

    sp = grid(n)
    ctrl = SE3Control(quad_params)
    flat = [{"x": p, "x_dot": np.zeros(3), "x_ddot": np.zeros(3), "x_dddot": np.zeros(3), "x_ddddot": np.zeros(3),
             "yaw": 0.0, "yaw_dot": 0.0} for p in sp]
    hover = float(np.sqrt(quad_params["mass"] * 9.81 / (quad_params["num_rotors"] * quad_params["k_eta"])))

    def run():
        vehicles, states = [], []
        for p in sp:
            x0 = {"x": p + START_OFFSET, "v": np.zeros(3), "q": np.array([0.0, 0.0, 0.0, 1.0]), "w": np.zeros(3),
                  "wind": np.zeros(3), "rotor_speeds": np.full(4, hover)}
            vehicles.append(Multirotor(quad_params, initial_state=x0))
            states.append(x0)
        t = 0.0
        for _ in range(steps):
            for k, v in enumerate(vehicles):
                u = ctrl.update(t, states[k], flat[k])
                states[k] = v.step(states[k], u, DT)
            t += DT
        return states

    t0 = time.perf_counter()
    states = run()
    first = time.perf_counter() - t0
    best = min([first] + [_timed(run) for _ in range(repeat - 1)])
    err = max(float(np.linalg.norm(st["x"] - p)) for st, p in zip(states, sp, strict=True))
    return {"peer": "rotorpy", "agents": n, "steps": steps, "vehicle_steps_per_s": n * steps / best, "dt": DT,
            "seconds": best, "compile_s": 0.0, "final_error_m": err, "integrator": "scipy solve_ivp RK45 per step"}


PEERS = {"crazyflow": crazyflow_case, "rotorpy": rotorpy_case}
#: the layouts timed per peer: crazyflow both as one world of N drones and as N worlds of one drone
LAYOUTS = {"crazyflow": ({}, {"worlds": True}), "rotorpy": ({},)}


def _installed(peer: str) -> str:
    """``""`` when ``peer`` can be imported, else why not."""
    try:
        __import__(peer)
    except ImportError as exc:   # a missing package or one of its dependencies
        return f"not installed ({exc}); pip install '.[peers]'"
    return ""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--agents", type=int, nargs="+", default=[1, 10, 100, 1000])
    ap.add_argument("--steps", type=int, default=1000, help="steps of 2 ms per timed call (default 1000 = 2 s)")
    ap.add_argument("--repeat", type=int, default=3, help="timed calls per case, best reported (default 3)")
    ap.add_argument("--peers", nargs="+", choices=sorted(PEERS), default=sorted(PEERS))
    ap.add_argument("--continuous", action=argparse.BooleanOptionalAction, default=True,
                    help="also time quadswarm with the controller at every RK4 stage (default: yes)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    numba.set_num_threads(1)
    missing = {p: _installed(p) for p in args.peers}
    for p, why in missing.items():
        if why:
            _emit({"peer": p, "skipped": why}, args.json)
    for n in args.agents:
        ours = quadswarm_case(n, args.steps, args.repeat)
        _emit(ours, args.json)
        if args.continuous:
            cont = quadswarm_case(n, args.steps, args.repeat, controller="continuous")
            cont["ratio"] = ours["vehicle_steps_per_s"] / cont["vehicle_steps_per_s"]
            _emit(cont, args.json)
        for p in args.peers:
            if missing[p]:
                continue
            n_p, steps_p = (min(n, 4), min(args.steps, 50)) if p == "rotorpy" else (n, args.steps)
            for layout in LAYOUTS[p]:
                row = PEERS[p](n_p, steps_p, args.repeat if p != "rotorpy" else 1, **layout)
                row["ratio"] = ours["vehicle_steps_per_s"] / row["vehicle_steps_per_s"]
                _emit(row, args.json)
    sys.stdout.flush()


if __name__ == "__main__":
    main()
