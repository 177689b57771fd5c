"""Command line: a thin layer over the library.

Exit codes: 0 success, 1 a run diverged or an internal error, 2 bad input (the message
names the field and the constraint).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from . import __version__
from .errors import ConfigError, QuadswarmError

EXIT_OK, EXIT_FAIL, EXIT_CONFIG = 0, 1, 2


def _cmd_list(args: argparse.Namespace) -> int:
    from .scenarios.loader import builtin_names, load_scenario
    for name in builtin_names():
        s = load_scenario(name)
        desc = " ".join(s.description.split())
        print(f"{name:28s} paper {s.paper}  {desc[:90]}")
    return EXIT_OK


def _cmd_show(args: argparse.Namespace) -> int:
    from .scenarios.loader import builtin_text
    sys.stdout.write(builtin_text(args.name))
    return EXIT_OK


def _load(args: argparse.Namespace, runs_in_memory: int | None = None):
    """The scenario of ``args.scenario`` with its ``--set`` overrides, checked against the size limits."""
    from .scenarios.loader import load_scenario, parse_override, with_overrides
    sets = getattr(args, "set", None) or []
    big = bool(getattr(args, "allow_large", False))
    # the file alone may be large where its overrides make it small: its size is checked with them
    s = load_scenario(args.scenario, allow_large=big or bool(sets), runs_in_memory=runs_in_memory)
    if sets:
        s = with_overrides(s, dict(parse_override(t) for t in sets), allow_large=big, runs_in_memory=runs_in_memory)
    return s


def _require_paper(s, paper: str, command: str, other: str) -> None:
    if s.paper != paper:
        raise ConfigError("scenario", f"{s.name} is a paper-{s.paper} scenario; `{command}` is for paper {paper} "
                          f"(use `quadswarm {other}` instead)")


def _report_status(ds) -> int:
    from .sim.engine import STATUS_NAMES
    bad = [int(r) for r in ds.run.values if int(ds.status.values[r]) != 0]
    for r in bad:
        labels = ", ".join(str(ds[c].values[r]) or "-" for c in ("protocol", "preset", "range") if c in ds.coords)
        print(f"warning: run {r} ({labels}): "
              f"{STATUS_NAMES[int(ds.status.values[r])]} at t = {float(ds.status_time.values[r]):.3f} s, "
              f"agent {int(ds.status_agent.values[r])}", file=sys.stderr)
    return len(bad)


def _cmd_run(args: argparse.Namespace) -> int:
    from .reproduce import run_scenario
    s = _load(args)
    out = Path(args.out)
    ds, metrics = run_scenario(s, out, progress=not args.quiet, figures=not args.no_figures)
    n_bad = _report_status(ds)
    print(f"wrote {out / 'result.nc'} and {out / 'metrics.json'} ({ds.sizes['run']} run(s), "
          f"{ds.sizes['time']} samples)")
    if s.paper == "002":
        def num(m: dict, key: str, fmt: str, scale: float = 1.0, unit: str = "") -> str:
            v = m.get(key)
            return "n/a (not recorded)" if v is None else f"{scale * v:{fmt}}{unit}"

        for name, m in metrics["presets"].items():
            st = m.get("formation_settle_time_s")
            settle = "n/a" if st is None else "never" if math.isinf(st) else f"{st:.2f} s"
            print(f"  {name}: final formation error {num(m, 'final_formation_error_m', '.3g', unit=' m')}, settles "
                  f"(0.05 m) at {settle}, min distance {num(m, 'min_pairwise_distance_m', '.3f', unit=' m')}, "
                  f"motor saturation {num(m, 'motor_saturation_fraction', '.2f', 100.0, ' %')}")
    elif ds.sizes["run"] == 1:
        m = metrics[0]
        for k in ("convergence_time_s@0.05", "velocity_consensus_time_s", "final_formation_error_m", "max_tilt_deg"):
            if k in m:
                print(f"  {k}: {m[k]:.4g}")
    return EXIT_FAIL if n_bad == ds.sizes["run"] else EXIT_OK


PAPERS = ("paper-000", "paper-002")


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from .reproduce import reproduce_paper000, write_report
    from .reproduce002 import reproduce_paper002
    out = Path(args.out)
    papers = args.papers or list(PAPERS)
    for p in papers:
        if p not in PAPERS:
            raise ConfigError("PAPER", f"unknown paper {p!r}; choose from {list(PAPERS)}")
    sections = []
    for p in papers:
        if p == "paper-000":
            sections.append(reproduce_paper000(out, draws=args.draws, progress=not args.quiet, quiet=args.quiet))
        else:
            sections.append(reproduce_paper002(out, progress=not args.quiet, quiet=args.quiet))
    path = write_report(out, sections)
    print(f"wrote {path}")
    return EXIT_OK


def _cmd_gains(args: argparse.Namespace) -> int:
    from .reproduce002 import certificate_text, certify
    s = _load(args)
    _require_paper(s, "002", "gains", "bounds")
    cert = certify(s, select=args.select)
    print(f"Theorem 1-2 certificates (paper 002, Algorithm 1) for {s.name}:")
    print(certificate_text(cert))
    if args.select:
        res = cert["selected"]
        sel = res["gains"]
        failed = ", ".join(c["condition"] for c in res["check"]["failed"])
        verdict = "PASS" if res["ok"] else f"FAIL ({failed})"
        print(f"\nselected gains (Algorithm 1): kp={sel['kp']:.4g} kv={sel['kv']:.4g} kR={sel['kR']:.4g} "
              f"kw={sel['kw']:.4g} (a={sel['a']:.4g}, Omega1={sel['Omega1']:.3g}); Theorem 2 for this scenario's "
              f"start: {verdict}")
        from .reproduce002 import flight_text, fly_gains
        print(flight_text(fly_gains(s, sel)))
    return EXIT_OK


def _cmd_sweep(args: argparse.Namespace) -> int:
    from .sweep import run_sweep
    if args.chunk_runs < 1:
        raise ConfigError("--chunk-runs", "must be >= 1")
    s = _load(args, runs_in_memory=args.chunk_runs)
    res = run_sweep(s, Path(args.out), chunk_runs=args.chunk_runs, executor=args.executor, workers=args.workers,
                    scheduler=args.scheduler, progress=not args.quiet)
    print(f"sweep {s.name}: {len(res['runs'])} runs in {res['chunks']} chunks "
          f"({len(res['computed'])} computed now, {len(res['reused'])} reused); wrote {res['metrics_path']}")
    bad = [m for m in res["runs"] if m.get("status", 0) != 0]
    if bad:
        print(f"warning: {len(bad)} run(s) diverged", file=sys.stderr)
    return EXIT_OK


def _cmd_bounds(args: argparse.Namespace) -> int:
    from .coordination.bounds import fixed_time_bounds, format_bounds
    from .scenarios.loader import topology_of
    s = _load(args)
    _require_paper(s, "000", "bounds", "gains")
    ft = s.coordination.fixed_time
    topo = topology_of(s)
    b = [fixed_time_bounds(topo, ft.alpha1, ft.beta1, ft.alpha2, ft.beta2, ft.p, ft.q, form=f, mapping=ft.mapping)
         for f in ("(15)", "(15')")]
    print(f"Settling-time bounds of Theorems 1-2 for {s.name} (fixed-time protocol (8), "
          f"alpha1={ft.alpha1}, beta1={ft.beta1}, alpha2={ft.alpha2}, beta2={ft.beta2}, p/q={ft.p}/{ft.q}):")
    print(format_bounds(b))
    return EXIT_OK


def _cmd_plot(args: argparse.Namespace) -> int:
    from .io.results import read_result
    from .viz.paper000 import save_paper000_figures
    path = Path(args.result)
    if not path.is_file():
        raise ConfigError("RESULT", f"file not found: {path}")
    try:
        ds = read_result(path)
    except (OSError, ValueError) as e:
        raise ConfigError("RESULT", f"{path} is not a quadswarm result file ({type(e).__name__})") from None
    if "scenario" not in ds.attrs:
        raise ConfigError("RESULT", f"{path} has no 'scenario' attribute: not a quadswarm result file")
    out = Path(args.out)
    if str(ds.attrs.get("paper")) == "002":
        from .viz.paper002 import save_paper002_figures
        files = save_paper002_figures(ds, out)
    else:
        is_batch = bool(ds.sizes.get("run", 1) > 1 and any(str(r) for r in ds.range.values))
        files = save_paper000_figures(None if is_batch else ds, ds if is_batch else None, out)
    for f in files:
        print(f"wrote {f}")
    return EXIT_OK


_ALLOW_LARGE = ("run a scenario beyond the size limits (memory: half the available memory; work: 1e11 "
                "agent-steps; 1e6 runs): see quadswarm.limits")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="quadswarm", description="Multi-quadrotor formation control: "
                                "simulate, compare and certify formation controllers.")
    p.add_argument("--version", action="version", version=f"quadswarm {__version__}")
    p.add_argument("--debug", action="store_true", help="show tracebacks of internal errors")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    sp = sub.add_parser("list", help="list the built-in scenarios")
    sp.set_defaults(fn=_cmd_list)
    sp = sub.add_parser("show", help="print a built-in scenario as YAML (copy it to write your own)")
    sp.add_argument("name")
    sp.set_defaults(fn=_cmd_show)
    sp = sub.add_parser("run", help="simulate a scenario (built-in name or YAML file)")
    sp.add_argument("scenario")
    sp.add_argument("--out", required=True, help="output directory")
    sp.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a field, e.g. simulation.duration=5")
    sp.add_argument("--allow-large", action="store_true", help=_ALLOW_LARGE)
    sp.add_argument("--no-figures", action="store_true")
    sp.add_argument("--quiet", action="store_true", help="no progress bar")
    sp.set_defaults(fn=_cmd_run)
    sp = sub.add_parser("reproduce", help="reproduce the papers' experiments into a report")
    sp.add_argument("papers", nargs="*", metavar="PAPER", help="paper-000, paper-002 (default: all)")
    sp.add_argument("--out", default="out", help="output directory (default: out)")
    sp.add_argument("--draws", type=int, default=None, help="Monte-Carlo draws per range (default 100)")
    sp.add_argument("--quiet", action="store_true")
    sp.set_defaults(fn=_cmd_reproduce)
    sp = sub.add_parser("sweep", help="resumable Monte-Carlo / parameter sweep in chunks (local, processes, Dask)")
    sp.add_argument("scenario")
    sp.add_argument("--out", required=True, help="output directory (chunk files and merged metrics.json)")
    sp.add_argument("--chunk-runs", type=int, default=200, help="runs per chunk (default 200)")
    sp.add_argument("--executor", default="local", choices=["local", "processes", "dask"])
    sp.add_argument("--workers", type=int, default=1)
    sp.add_argument("--scheduler", default=None, help="Dask scheduler address (default: a local cluster)")
    sp.add_argument("--set", action="append", metavar="KEY=VALUE")
    sp.add_argument("--allow-large", action="store_true", help=_ALLOW_LARGE)
    sp.add_argument("--quiet", action="store_true")
    sp.set_defaults(fn=_cmd_sweep)
    sp = sub.add_parser("bounds", help="settling-time bounds of Theorems 1-2 for a scenario")
    sp.add_argument("scenario")
    sp.add_argument("--set", action="append", metavar="KEY=VALUE")
    sp.add_argument("--allow-large", action="store_true", help=_ALLOW_LARGE)
    sp.set_defaults(fn=_cmd_bounds)
    sp = sub.add_parser("gains", help="Theorem 1-2 certificates of a paper-002 scenario's gains (Algorithm 1)")
    sp.add_argument("scenario")
    sp.add_argument("--select", action="store_true", help="also print gains that pass Theorem 2")
    sp.add_argument("--set", action="append", metavar="KEY=VALUE")
    sp.add_argument("--allow-large", action="store_true", help=_ALLOW_LARGE)
    sp.set_defaults(fn=_cmd_gains)
    sp = sub.add_parser("plot", help="figures from a result file, without re-simulating")
    sp.add_argument("result", metavar="RESULT")
    sp.add_argument("--out", required=True)
    sp.set_defaults(fn=_cmd_plot)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "fn", None):
        parser.print_help()
        return EXIT_CONFIG
    try:
        return int(args.fn(args))
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return EXIT_CONFIG
    except QuadswarmError as e:
        print(f"error: {e}", file=sys.stderr)
        return EXIT_FAIL
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except Exception as e:  # noqa: BLE001 - last resort: one line unless --debug
        if args.debug:
            raise
        print(f"internal error: {type(e).__name__}: {e} (rerun with --debug for a traceback)", file=sys.stderr)
        return EXIT_FAIL


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
