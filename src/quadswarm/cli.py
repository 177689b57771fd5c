"""Command line: a thin layer over the library.

Exit codes: 0 success, 1 a run diverged or an internal error, 2 bad input (the message
names the field and the constraint).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import __version__
from .errors import ConfigError, QuadswarmError

EXIT_OK, EXIT_FAIL, EXIT_CONFIG = 0, 1, 2


def _cmd_list(args: argparse.Namespace) -> int:
    from .scenarios.loader import builtin_names, load_scenario
    groups: dict[str, list] = {}
    for name in builtin_names():
        s = load_scenario(name)
        groups.setdefault(s.category, []).append(s)
    for cat in sorted(groups, key=lambda c: (c != "paper reproduction", c)):
        print(f"{cat}:")
        for s in groups[cat]:
            comp = f"{s.coordination.protocol} + {s.position_law.law} + {s.attitude_law.law} on {s.vehicle.model}"
            if s.batch:
                axes = sorted({a.name for b in s.batch for a in b.axes} | ({"draw"} if any(b.draws for b in s.batch)
                                                                           else set()))
                comp = f"batch over {', '.join(axes)}; base: {comp}"
            print(f"  {s.name:34s} {comp}")
            desc = " ".join(s.description.split())
            if desc:
                print(f"  {'':34s} {desc[:100]}")
    from .tuning.space import load_space
    from .tuning.studies import BUILTIN_SPACES
    print("tuning spaces (quadswarm tune SCENARIO --space NAME):")
    for name, scenario in BUILTIN_SPACES.items():
        sp = load_space(name)
        print(f"  {name:34s} {len(sp.parameters)} parameters of {scenario}, {sp.trials} trials")
        desc = " ".join(sp.description.split())
        if desc:
            print(f"  {'':34s} {desc[:100]}")
    return EXIT_OK


def _cmd_show(args: argparse.Namespace) -> int:
    from .scenarios.loader import builtin_names, builtin_text
    from .tuning.studies import BUILTIN_SPACES, builtin_space_path
    if args.name in BUILTIN_SPACES and args.name not in builtin_names():
        sys.stdout.write(builtin_space_path(args.name).read_text())
        return EXIT_OK
    try:
        sys.stdout.write(builtin_text(args.name))
    except ConfigError:
        raise ConfigError("NAME", f"no built-in scenario or tuning space named {args.name!r}; scenarios: "
                          f"{', '.join(builtin_names())}; tuning spaces: {', '.join(BUILTIN_SPACES)}") from None
    return EXIT_OK


def _load(args: argparse.Namespace, runs_in_memory: int | None = None):
    """The scenario of ``args.scenario`` with its ``--set``/``--draws``/``--only`` changes, checked against
    the size limits (:mod:`quadswarm.limits`)."""
    from . import limits
    from .scenarios.batching import restrict, with_draws
    from .scenarios.loader import load_scenario, parse_override, with_overrides
    sets = getattr(args, "set", None) or []
    big = bool(getattr(args, "allow_large", False))
    # the file alone may be large where its overrides make it small: its size is checked with them
    changed = bool(sets) or getattr(args, "draws", None) is not None or bool(getattr(args, "only", None))
    s = load_scenario(args.scenario, allow_large=big or changed, runs_in_memory=runs_in_memory)
    if sets:
        s = with_overrides(s, dict(parse_override(t) for t in sets), allow_large=True)
    if getattr(args, "draws", None) is not None:
        if args.draws < 0:
            raise ConfigError("--draws", f"must be >= 0, got {args.draws}")
        s = with_draws(s, args.draws)
    only: dict[str, list[str]] = {}
    for t in getattr(args, "only", None) or []:
        if "=" not in t:
            raise ConfigError("--only", f"expected AXIS=LABEL[,LABEL...], got {t!r}")
        k, v = t.split("=", 1)
        only.setdefault(k.strip(), []).extend(x.strip() for x in v.split(","))
    if only:
        s = restrict(s, **only)
    limits.check(s, allow_large=big, runs_in_memory=runs_in_memory)
    return s


def _run_label(ds, r: int) -> str:
    parts = []
    skip = ("run", "draw", "composition", "kernel")
    extra = [k for k, c in ds.coords.items() if c.dims == ("run",) and k not in skip]
    for c in extra:
        v = str(ds[c].values[r])
        if v and v not in parts:
            parts.append(v)
    if "draw" in ds.coords and int(ds.draw.values[r]) >= 0:
        parts.append(f"draw {int(ds.draw.values[r])}")
    return ", ".join(parts) or "-"


def _report_status(ds) -> int:
    from .sim.status import status_name
    bad = [r for r in range(ds.sizes["run"]) if int(ds.status.values[r]) != 0]
    for r in bad:
        print(f"warning: run {int(ds.run.values[r])} ({_run_label(ds, r)}): "
              f"{status_name(int(ds.status.values[r]))} at t = {float(ds.status_time.values[r]):.3f} s, "
              f"agent {int(ds.status_agent.values[r])}", file=sys.stderr)
    return len(bad)


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        if v != v:
            return "nan"
        if v in (float("inf"), float("-inf")):
            return "never" if v > 0 else "-inf"
        return f"{v:.4g}"
    return str(v)


def _cmd_run(args: argparse.Namespace) -> int:
    from .pipeline import run
    s = _load(args)
    out = Path(args.out)
    ds, summary = run(s, out, progress=not args.quiet, figures=not args.no_figures, strict=args.strict)
    n_bad = _report_status(ds)
    print(f"wrote {out / 'result.nc'} and {out / 'metrics.json'} ({ds.sizes['run']} run(s), "
          f"{ds.sizes['time']} samples)")
    keys = ("convergence_time_s@0.05", "formation_time_s@0.05", "final_formation_error_m", "min_pairwise_distance_m",
            "motor_saturation_fraction", "max_tilt_deg")
    runs = summary["runs"]
    for m in runs[:20]:
        vals = ", ".join(f"{k} {_fmt(m[k])}" for k in keys if k in m)
        print(f"  run {m['run']} ({_run_label(ds, runs.index(m))}): {vals}")
    if len(runs) > 20:
        print(f"  ... {len(runs) - 20} more runs in {out / 'metrics.json'}")
    return EXIT_FAIL if n_bad == ds.sizes["run"] else EXIT_OK


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from .reproduce import reproduce
    path = reproduce(Path(args.out), args.sections or None, draws=args.draws, progress=not args.quiet,
                     quiet=args.quiet, workers=args.workers)
    print(f"wrote {path}")
    return EXIT_OK


def _cmd_gains(args: argparse.Namespace) -> int:
    from .analysis.certificates import certificate_text, certify, require_certifiable
    s = _load(args)
    require_certifiable(s)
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
        from .analysis.certificates import flight_text, fly_gains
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


def _cmd_tune(args: argparse.Namespace) -> int:
    from .tuning.results import write_outputs
    from .tuning.space import load_space, parse_objective
    from .tuning.study import run_tuning
    changes: dict = {}
    if args.objective:
        changes["objectives"] = [parse_objective(t) for t in args.objective]
    if args.trials is not None:
        changes["trials"] = args.trials
    if args.sampler is not None or args.seed is not None:
        changes["sampler"] = {k: v for k, v in (("name", args.sampler), ("seed", args.seed)) if v is not None}
    if args.verify_draws is not None:
        changes["verify_draws"] = args.verify_draws
    if args.draws is not None:
        changes["draws"] = args.draws      # the space's own draws would replace the command line's
    space = load_space(args.space, changes)
    s = _load(args)

    def show(k: int, n: int, rec: dict) -> None:
        if args.quiet:
            return
        if "error" in rec:
            print(f"trial {k + 1}/{n}: rejected ({rec['error']})")
            return
        vals = ", ".join(f"{o.label} {_fmt(v)}" for o, v in zip(space.objectives, rec["values"], strict=True))
        print(f"trial {k + 1}/{n}: {vals}; {'feasible' if rec['feasible'] else 'infeasible'} "
              f"({rec['runs']} runs, {rec['seconds']:.2f} s, {rec['runs_per_s']:.1f} runs/s)", flush=True)
    res = run_tuning(s, space, Path(args.out), on_trial=show, allow_large=args.allow_large)
    if res.resumed or res.interrupted:
        print(f"resumed: {res.resumed} stored trial(s) kept, {res.interrupted} interrupted trial(s) evaluated again")
    summary = write_outputs(space, res, Path(args.out), scenario_name=args.scenario,
                            verify_draws=space.verify_draws)
    best = summary["best"]
    print(f"tune {s.name}: {summary['trials']} trials ({res.computed} computed now, {summary['feasible_trials']} "
          f"feasible); median {_fmt(summary['median_runs_per_s'])} runs/s")
    if best is None:
        print("no feasible trial: every setting tried breaks a constraint (see trials.csv)", file=sys.stderr)
    else:
        vals = ", ".join(f"{lab} {_fmt(v)}" for lab, v in zip(summary["objectives"], best["values"], strict=True))
        print(f"best (trial {best['trial']}): {vals}")
        for k, v in best["params"].items():
            print(f"  {k} = {v}")
    for lab, r in (summary.get("verify") or {}).get("settings", {}).items():
        vals = ", ".join(f"{_fmt(v)}" for v in r["values"])
        print(f"  re-simulated {lab}: {vals} ({r['runs']} runs, {r['diverged']} diverged, "
              f"{'feasible' if r['feasible'] else 'infeasible'})")
    if best is not None:
        import shlex
        print(f"use it: quadswarm run {Path(args.out) / 'best.yaml'}  (or, on the scenario as searched: "
              f"--set {shlex.quote(best['set_argument'])})")
    for f in summary["files"]:
        print(f"wrote {f}")
    return EXIT_OK if best is not None else EXIT_FAIL


def _cmd_bounds(args: argparse.Namespace) -> int:
    from .coordination.bounds import fixed_time_bounds, format_bounds
    from .scenarios.loader import topology_of
    s = _load(args)
    ft = s.coordination
    if ft.protocol != "fixed-time":
        raise ConfigError("coordination.protocol", f"the bounds of Theorems 1-2 are for the fixed-time protocol (8), "
                          f"got {ft.protocol!r}")
    topo = topology_of(s)
    b = [fixed_time_bounds(topo, ft.alpha1, ft.beta1, ft.alpha2, ft.beta2, ft.p, ft.q, form=f, mapping=ft.mapping)
         for f in ("(15)", "(15')")]
    print(f"Settling-time bounds of Theorems 1-2 for {s.name} (fixed-time protocol (8), "
          f"alpha1={ft.alpha1}, beta1={ft.beta1}, alpha2={ft.alpha2}, beta2={ft.beta2}, p/q={ft.p}/{ft.q}):")
    print(format_bounds(b))
    return EXIT_OK


def _cmd_plot(args: argparse.Namespace) -> int:
    from .io.results import read_result
    from .pipeline import present
    path = Path(args.result)
    if not path.is_file():
        raise ConfigError("RESULT", f"file not found: {path}")
    try:
        ds = read_result(path)
    except (OSError, ValueError) as e:
        raise ConfigError("RESULT", f"{path} is not a quadswarm result file ({type(e).__name__})") from None
    if "scenario" not in ds.attrs:
        raise ConfigError("RESULT", f"{path} has no 'scenario' attribute: not a quadswarm result file")
    files = present(ds, Path(args.out))
    for f in files:
        print(f"wrote {f}")
    return EXIT_OK


_ALLOW_LARGE = ("run a scenario beyond the size limits (memory: half the available memory; work: 1e11 "
                "agent-steps; 1e6 runs): see quadswarm.limits")


def _cmd_export(args: argparse.Namespace) -> int:
    from .io.exports import export
    opts: dict = {"run": args.run}
    if args.format == "crazyflie":
        from .io.exports.crazyflie import PROFILES, limits_with
        agents = None
        if args.agents:
            try:
                agents = [int(a) for a in args.agents.split(",")]
            except ValueError:
                raise ConfigError("--agents", f"must be comma-separated agent indices, got {args.agents!r}") from None
        opts.update(agents=agents, source=args.source, tolerance=args.tolerance, check=not args.no_check,
                    limits=limits_with(PROFILES["crazyflie-2.x"], args.vmax, args.amax, args.tilt_max_deg))
    elif args.format == "mcap":
        opts["distro"] = args.ros_distro
    elif args.format in ("mp4", "gif"):
        opts.update(fps=args.fps, seconds=args.seconds, size=args.size, progress=not args.quiet)
    res = export(Path(args.result), args.format, Path(args.out), **opts)
    for p in res.paths:
        print(f"wrote {p}")
    for n in res.notes:
        print(f"  {n}")
    return EXIT_OK


def _cmd_view(args: argparse.Namespace) -> int:
    import os
    import shutil
    import subprocess
    import tempfile

    from .io.exports import require_module
    from .io.exports.rerun_rrd import export_rerun
    require_module("rerun", "rerun-sdk", "`quadswarm view`", field="view")
    viewer = shutil.which("rerun") or shutil.which("rerun", path=str(Path(sys.executable).parent))
    if viewer is None:
        raise ConfigError("view", "the rerun viewer executable is not on PATH: pip install 'quadswarm[export]'")
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise ConfigError("view", "no display (DISPLAY / WAYLAND_DISPLAY unset): export a file instead with "
                          "`quadswarm export RESULT --format rerun --out FILE.rrd` and open it where there is one")
    from .io.exports import _result
    ds = _result.load(args.result)
    path = Path(tempfile.mkdtemp(prefix="quadswarm-view-")) / f"{Path(args.result).parent.name or 'result'}.rrd"
    export_rerun(ds, path, run=args.run)
    subprocess.Popen([viewer, str(path)], start_new_session=True)
    print(f"opened {path} in the rerun viewer")
    return EXIT_OK


def _scenario_options(sp: argparse.ArgumentParser, *, batch: bool) -> None:
    """The options every command that loads a scenario takes (read by :func:`_load`): ``--set``,
    ``--allow-large`` and, for a command that runs a batch, ``--only`` and ``--draws``."""
    sp.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a field, e.g. simulation.duration=5")
    sp.add_argument("--allow-large", action="store_true", help=_ALLOW_LARGE)
    if batch:
        sp.add_argument("--only", action="append", metavar="AXIS=LABEL[,LABEL]",
                        help="keep only these values of a batch axis, e.g. protocol=fixed-time")
        sp.add_argument("--draws", type=int, default=None, help="Monte-Carlo draws per batch block that has draws")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="quadswarm", description="Multi-quadrotor formation control: "
                                "simulate, compare and certify formation controllers.")
    p.add_argument("--version", action="version", version=f"quadswarm {__version__}")
    p.add_argument("--debug", action="store_true", help="show tracebacks of internal errors")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    sp = sub.add_parser("list", help="list the built-in scenarios")
    sp.set_defaults(fn=_cmd_list)
    sp = sub.add_parser("show", help="print a built-in scenario or tuning space as YAML (copy it to write your own)")
    sp.add_argument("name")
    sp.set_defaults(fn=_cmd_show)
    sp = sub.add_parser("run", help="simulate a scenario (built-in name or YAML file)")
    sp.add_argument("scenario")
    sp.add_argument("--out", required=True, help="output directory")
    _scenario_options(sp, batch=True)
    sp.add_argument("--no-figures", action="store_true")
    sp.add_argument("--strict", action="store_true", help="a diverged run is an error (exit 1), nothing is written")
    sp.add_argument("--quiet", action="store_true", help="no progress bar")
    sp.set_defaults(fn=_cmd_run)
    sp = sub.add_parser("reproduce", help="reproduce the papers' experiments into a report")
    sp.add_argument("sections", nargs="*", metavar="SECTION",
                    help="paper-000, paper-002, methods, robustness (default: these four); tune (the tuning "
                    "studies, only when named)")
    sp.add_argument("--out", default="out", help="output directory (default: out)")
    sp.add_argument("--draws", type=int, default=None, help="Monte-Carlo draws per range (default 100)")
    sp.add_argument("--workers", type=int, default=None,
                    help="processes running the sections' parts side by side, heaviest first (default: one per CPU)")
    sp.add_argument("--quiet", action="store_true")
    sp.set_defaults(fn=_cmd_reproduce)
    sp = sub.add_parser("sweep", help="resumable Monte-Carlo / parameter sweep in chunks (local, processes, Dask)")
    sp.add_argument("scenario")
    sp.add_argument("--out", required=True, help="output directory (chunk files and merged metrics.json)")
    sp.add_argument("--chunk-runs", type=int, default=200, help="runs per chunk (default 200)")
    sp.add_argument("--executor", default="local", choices=["local", "processes", "dask"])
    sp.add_argument("--workers", type=int, default=1)
    sp.add_argument("--scheduler", default=None, help="Dask scheduler address (default: a local cluster)")
    _scenario_options(sp, batch=True)
    sp.add_argument("--quiet", action="store_true")
    sp.set_defaults(fn=_cmd_sweep)
    sp = sub.add_parser("tune", help="optimise gains / protocol parameters over Monte-Carlo batches (Optuna)")
    sp.add_argument("scenario")
    sp.add_argument("--space", required=True, help="search space YAML (or a built-in: paper-000-headline, "
                    "paper-002-gains)")
    sp.add_argument("--out", required=True, help="output directory (study journal: a rerun resumes)")
    sp.add_argument("--objective", action="append", metavar="SPEC",
                    help="replaces the space's objectives: [maximize:]STAT:METRIC[:over=LABEL][:LABEL=VALUE], "
                    "e.g. q90:convergence_time_s@0.05 (repeat for several: Pareto front)")
    sp.add_argument("--trials", type=int, default=None, help="finished trials wanted (default: the space's)")
    sp.add_argument("--sampler", default=None, choices=["tpe", "cmaes", "nsga2", "random"])
    sp.add_argument("--seed", type=int, default=None, help="sampler seed (default: the space's, 0)")
    sp.add_argument("--verify-draws", type=int, default=None,
                    help="re-simulate the best setting with this many Monte-Carlo draws per block")
    _scenario_options(sp, batch=True)
    sp.add_argument("--quiet", action="store_true")
    sp.set_defaults(fn=_cmd_tune)
    sp = sub.add_parser("bounds", help="settling-time bounds of Theorems 1-2 for a scenario")
    sp.add_argument("scenario")
    _scenario_options(sp, batch=False)
    sp.set_defaults(fn=_cmd_bounds)
    sp = sub.add_parser("gains", help="paper 002's Theorem 1-2 certificates of a scenario's gains (Algorithm 1)")
    sp.add_argument("scenario")
    sp.add_argument("--select", action="store_true", help="also print gains that pass Theorem 2")
    _scenario_options(sp, batch=False)
    sp.set_defaults(fn=_cmd_gains)
    sp = sub.add_parser("plot", help="figures from a result file, without re-simulating")
    sp.add_argument("result", metavar="RESULT")
    sp.add_argument("--out", required=True)
    sp.set_defaults(fn=_cmd_plot)
    sp = sub.add_parser("export", help="export a result: crazyflie trajectories, ROS 2 bag (mcap), rerun, mp4, gif")
    sp.add_argument("result", metavar="RESULT")
    sp.add_argument("--format", required=True, help="crazyflie | mcap | rerun | mp4 | gif")
    sp.add_argument("--out", required=True, help="output (directory for crazyflie and mcap, file otherwise)")
    sp.add_argument("--run", type=int, default=0, help="run index (default 0)")
    sp.add_argument("--agents", default=None, help="crazyflie: comma-separated agents (default all; 0 = leader)")
    sp.add_argument("--source", default="auto", help="crazyflie: plan (exact) | path (fitted) | auto (plan if stored)")
    sp.add_argument("--tolerance", type=float, default=0.01, help="crazyflie: max error of a fitted path, m")
    sp.add_argument("--vmax", type=float, default=None, help="crazyflie: speed limit, m/s (profile crazyflie-2.x)")
    sp.add_argument("--amax", type=float, default=None, help="crazyflie: acceleration limit, m/s^2")
    sp.add_argument("--tilt-max-deg", type=float, default=None, help="crazyflie: tilt limit, deg")
    sp.add_argument("--no-check", action="store_true", help="crazyflie: skip the memory and limit checks")
    sp.add_argument("--ros-distro", default="jazzy", help="mcap: message definitions of jazzy | humble")
    sp.add_argument("--fps", type=float, default=30.0, help="mp4/gif: frames per second (default 30)")
    sp.add_argument("--seconds", type=float, default=10.0, help="mp4/gif: video length at most, s (default 10)")
    sp.add_argument("--size", default="960x720", help="mp4/gif: WIDTHxHEIGHT pixels (default 960x720)")
    sp.add_argument("--quiet", action="store_true", help="no progress bar")
    sp.set_defaults(fn=_cmd_export)
    sp = sub.add_parser("view", help="open a result in the rerun viewer (needs rerun-sdk and a display)")
    sp.add_argument("result", metavar="RESULT")
    sp.add_argument("--run", type=int, default=0, help="run index (default 0)")
    sp.set_defaults(fn=_cmd_view)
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
