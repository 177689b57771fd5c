"""Name the compiled numba functions in a ``perf`` profile (a JIT symbol map).

``perf`` attributes samples in JIT-compiled code to ``[JIT] tid N`` with bare addresses unless a map
``/tmp/perf-<pid>.map`` names them.  :func:`write_perf_map` writes one for every numba function compiled
*in this process* (a kernel loaded from numba's on-disk cache has no LLVM module to read its names from:
profile with an empty cache, e.g. ``QUADSWARM_CACHE_DIR=/tmp/empty``, and with the generated kernels compiled in
the profiled process, ``QUADSWARM_COMPILE_IN_PROCESS=1``, which the script sets: they otherwise compile in a child
process, :mod:`quadswarm.sim.compile_child`).  A function's extent is taken up to
the next function's address, so the map is approximate at the edges.

Usage (the machine has no hardware counters: use the ``cpu-clock`` software event)::

    QUADSWARM_CACHE_DIR=/tmp/empty perf record -e cpu-clock -F 4000 -o run.data python tools/perf_map.py \\
        paper-000-batch --runs 200 --steps 4000 --controller sampled
    perf report -i run.data --no-children --sort sym -g none | grep quadswarm

Run as a script it times paper 000's benchmark batch (``benchmarks/throughput.py``'s ``paper-000-batch``
case: ``--runs`` runs of 5 agents) and writes the map at the end, while the process still exists.
"""

from __future__ import annotations

import argparse
import gc
import os
import sys
import time
from pathlib import Path


def write_perf_map(path: str | None = None) -> int:
    """Write ``/tmp/perf-<pid>.map`` (or ``path``): ``<start hex> <size hex> <symbol>`` for every numba function
    compiled in this process; returns the number of functions named."""
    from numba.core.codegen import CPUCodeLibrary

    def libraries():
        for obj in gc.get_objects():
            try:                      # a dead weak proxy among the objects raises on isinstance
                if isinstance(obj, CPUCodeLibrary):
                    yield obj
            except ReferenceError:
                continue

    addrs: dict[int, str] = {}
    for lib in libraries():
        module = getattr(lib, "_final_module", None)
        if module is None:
            continue
        for fn in module.functions:
            if fn.is_declaration:
                continue
            address = lib._codegen._engine.get_function_address(fn.name)
            if address:
                addrs[address] = fn.name
    items = sorted(addrs.items())
    ends = [a for a, _ in items[1:]] + [items[-1][0] + 4096] if items else []
    with open(path or f"/tmp/perf-{os.getpid()}.map", "w") as fh:
        for (start, name), end in zip(items, ends, strict=True):
            fh.write(f"{start:x} {max(end - start, 1):x} {name}\n")
    return len(items)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("case", choices=["paper-000-batch"])
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--steps", type=int, default=4000)
    ap.add_argument("--controller", choices=["continuous", "sampled"], default="sampled")
    args = ap.parse_args()
    os.environ["QUADSWARM_COMPILE_IN_PROCESS"] = "1"     # name the generated kernel: compile it here
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    from dataclasses import replace

    import numba

    import throughput as T
    from quadswarm.sim.runner import simulate

    numba.set_num_threads(1)
    rs = T._runs_for(5 * args.runs)[1]
    if args.controller == "sampled":
        rs = T._sampled(rs)
    dt = rs.simulation.dt
    rs = replace(rs, simulation=rs.simulation.model_copy(
        update={"duration": args.steps * dt, "record_rate_hz": 1.0 / (args.steps * dt)}))
    simulate(rs, chunks=1)                       # compile (or load) and warm up
    t0 = time.perf_counter()
    ds = simulate(rs, chunks=1)
    elapsed = time.perf_counter() - t0
    stopped = ds.status_time.values[ds.status.values != 0]
    # a run that stops early (paper 000's leader leaves the 1e4 m position bound after ~400 s) does fewer steps
    steps = args.steps if stopped.size == 0 else int(round(float(stopped.max()) / dt))
    note = "" if stopped.size == 0 else (f" (runs stopped: {stopped.size}, the last at {float(stopped.max()):.3g} s; "
                                         "the time per step counts the steps done up to then)")
    print(f"{elapsed / max(steps, 1) * 1e6:.1f} us per step{note}; "
          f"{write_perf_map()} functions in /tmp/perf-{os.getpid()}.map")


if __name__ == "__main__":
    main()
