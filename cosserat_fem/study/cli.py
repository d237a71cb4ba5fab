"""The study commands of ``cosserat-fem``: ``sweep``, ``calibrate``, and ``plot`` of a sweep
folder. :func:`add_commands` adds them to the main parser; the study package itself is
imported only when one runs (it needs the ``study`` extra)."""

from __future__ import annotations

import argparse
import sys

__all__ = ["add_commands"]


def _positive_int(text):
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"takes a whole number >= 1, got {text!r}")
    return n


def _run_options(p, points=True):
    """The folder and cluster options, and with ``points`` the run settings of every point (the
    drape calibration has none: the drape test fixes them)."""
    p.add_argument("--out", required=True, help="the sweep (or calibration) folder")
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="an existing Dask scheduler, tcp://HOST:PORT or tls://HOST:PORT (default: DASK_SCHEDULER_ADDRESS, "
        "else a local cluster on 127.0.0.1)",
    )
    p.add_argument(
        "--workers", type=_positive_int, default=None, help="local cluster: worker processes (default: the CPUs)"
    )
    p.add_argument("--threads", type=_positive_int, default=None, help="cores per run (default: the CPUs / workers)")
    p.add_argument("--timeout", type=float, default=10.0, help="seconds to wait for --scheduler (default 10)")
    p.add_argument("--overwrite", action="store_true", help="replace a folder made by another sweep definition")
    if not points:
        return
    p.add_argument("--static", action="store_true", help="solve each point for its rest state")
    p.add_argument("--t-end", type=float, default=None, help="simulated duration of every point")
    p.add_argument("--dt", type=float, default=None, help="time step of every point")
    p.add_argument("--discretization", default="fem", help="fem (default) or fd[:VARIANT]")
    p.add_argument(
        "--checkpoint-every", type=int, default=50, metavar="N", help="checkpoint every N steps (default 50)"
    )


def add_commands(sub):
    """Add ``sweep``, ``calibrate`` and ``plot`` to the subparsers ``sub``."""
    sw = sub.add_parser("sweep", help="run a scenario over a grid (or zip) of parameter values, on Dask")
    sw.add_argument("scenario", help="a built-in name or a TOML file")
    sw.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="FIELD=V1,V2,...",
        help="a scenario field and its values, e.g. material.xi=0.5,1,2 or mesh.nodes=21x21,31x31 (repeatable)",
    )
    how = sw.add_mutually_exclusive_group()
    how.add_argument("--grid", dest="mode", action="store_const", const="grid", help="every combination (default)")
    how.add_argument("--zip", dest="mode", action="store_const", const="zip", help="the i-th values together")
    sw.add_argument("--render", action="store_true", help="write each point's final.png")
    sw.add_argument("--retry-failed", action="store_true", help="run the points recorded as failed again")
    sw.add_argument(
        "--dashboard", action="store_true", help="local cluster: serve Dask's dashboard on 127.0.0.1 (needs bokeh)"
    )
    _run_options(sw)
    sw.set_defaults(func=_sweep, mode="grid")

    # 'calibrate' and 'plot' may exist already (the fabric tests' calibrations, the run plot):
    # these commands join them
    tests = _subcommands(sub, "calibrate", "calibrate material constants from a test or a metric")
    cal = tests.add_parser("scenario", help="find the value of one scenario field that reproduces a measured metric")
    cal.add_argument("scenario", help="a built-in name or a TOML file")
    cal.add_argument("--vary", required=True, metavar="FIELD=LOW,HIGH", help="the field and its bounds")
    cal.add_argument("--metric", required=True, help="a sweep metric, e.g. lowest_point")
    cal.add_argument("--target", required=True, type=float, help="the measured value of the metric")
    cal.add_argument("--log", action="store_true", help="search in log(value) (bounds > 0)")
    cal.add_argument("--rtol", type=float, default=1e-3, help="relative width of the final bracket (default 1e-3)")
    cal.add_argument("--max-rounds", type=_positive_int, default=10, help="rounds of evaluations (default 10)")
    cal.add_argument("--per-round", type=_positive_int, default=None, help="evaluations per round (default: workers)")
    _run_options(cal)
    cal.set_defaults(func=_calibrate)
    drape = tests.add_parser(
        "drape", help="bending rigidity (material.xi) from a measured drape coefficient (Cusick drape test)"
    )
    drape.add_argument("--measured-dc", type=float, required=True, help="the measured drape coefficient (0.62: 62 %%)")
    drape.add_argument("--fabric", required=True, help="a fabric preset: the start and everything but the bending")
    drape.add_argument(
        "--vary",
        default="material.xi",
        metavar="material.xi[=LOW,HIGH]",
        help="the bending rigidity's xi [N m] (its first entry, B_warp / 6; default bounds 1/8 to 8 times the preset's)",
    )
    drape.add_argument("--specimen", type=float, default=0.30, help="specimen diameter [m] (default 0.30)")
    drape.add_argument("--disc", type=float, default=0.18, help="disc diameter [m] (default 0.18)")
    drape.add_argument("--size", type=float, default=None, help="mesh edge length [m] (default the cusick scenario's)")
    drape.add_argument("--rtol", type=float, default=0.01, help="relative width of the final bracket (default 0.01)")
    drape.add_argument("--max-rounds", type=_positive_int, default=8, help="rounds of evaluations (default 8)")
    drape.add_argument("--per-round", type=_positive_int, default=None, help="evaluations per round (default: workers)")
    _run_options(drape, points=False)
    drape.set_defaults(func=_calibrate_drape)

    plot = sub.choices.get("plot")
    if plot is None:
        plot = sub.add_parser("plot", help="plot a sweep folder: a metric against a swept field (PNG)")
        plot.add_argument("folder")
    for flag, text in (
        ("--x", "sweep folder: a swept field, e.g. material.xi"),
        ("--y", "sweep folder: a metric, e.g. lowest_point"),
        ("--out", "sweep folder: the PNG (default FOLDER/Y_vs_X.png)"),
    ):
        if flag not in plot._option_string_actions:
            plot.add_argument(flag, default=None, dest=f"sweep_{flag[2:]}", metavar=flag[2:].upper(), help=text)
    plot.set_defaults(func=_plot_dispatch(plot.get_default("func")))


def _subcommands(sub, name, help):
    """The subcommands of command ``name`` of the subparsers ``sub``, made if not there."""
    parser = sub.choices.get(name)
    if parser is None:
        parser = sub.add_parser(name, help=help)
        return parser.add_subparsers(dest=f"{name}_kind", required=True)
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return action
    raise RuntimeError(f"the {name!r} command has no subcommands to join")  # a wiring mistake, not user input


def _run_kwargs(args):
    return {
        "scheduler": args.scheduler,
        "workers": args.workers,
        "threads": args.threads,
        "timeout": args.timeout,
        "static": True if args.static else None,
        "t_end": args.t_end,
        "dt": args.dt,
        "discretization": args.discretization,
        "checkpoint_every": args.checkpoint_every,
        "overwrite": args.overwrite,
    }


def _sweep(args):
    from ..errors import StudyError
    from . import parse_set, sweep

    if not args.set:
        raise StudyError("an empty sweep: give at least one --set FIELD=V1,V2,... (e.g. --set material.xi=0.5,1,2)")
    parameters = [parse_set(text) for text in args.set]
    result = sweep(
        args.scenario,
        parameters,
        out=args.out,
        mode=args.mode,
        render=args.render,
        retry_failed=args.retry_failed,
        dashboard=args.dashboard,
        stream=sys.stdout,
        **_run_kwargs(args),
    )
    failed = result.failed
    print(
        f"{len(result.table)} points: {len(result.computed)} run now, {len(result.reused)} already done, "
        f"{len(failed)} failed{' (' + ', '.join(map(str, failed)) + ')' if failed else ''}"
    )
    print(f"  table: {result.folder}/results.parquet, {result.folder}/results.csv")
    return 1 if failed else 0


def _calibrate(args):
    from ..errors import StudyError
    from . import calibrate

    field, sep, bounds = args.vary.partition("=")
    try:
        lo, hi = (float(v) for v in bounds.split(","))
    except ValueError:
        raise StudyError(f"--vary takes FIELD=LOW,HIGH (e.g. material.xi=0.05,0.5), got {args.vary!r}") from None
    result = calibrate(
        args.scenario,
        field.strip(),
        (lo, hi),
        args.metric,
        args.target,
        out=args.out,
        per_round=args.per_round,
        rtol=args.rtol,
        max_rounds=args.max_rounds,
        scale="log" if args.log else "linear",
        stream=sys.stdout,
        **_run_kwargs(args),
    )
    print(result.summary())
    for e in result.evaluations:
        print(
            f"  round {e['round']}: {result.field} = {e['value']:.6g} -> {result.metric} = {e['metric']:.6g} ({e['status']})"
        )
    return 0 if result.converged else 1


def _calibrate_drape(args):
    from ..errors import StudyError
    from .calibrate_drape import calibrate_drape

    field, sep, bounds = args.vary.partition("=")
    if sep:
        try:
            lo, hi = (float(v) for v in bounds.split(","))
        except ValueError:
            raise StudyError(f"--vary takes material.xi or material.xi=LOW,HIGH [N m], got {args.vary!r}") from None
    options = {k: getattr(args, k) for k in ("scheduler", "workers", "threads", "timeout")}
    result = calibrate_drape(
        args.measured_dc,
        args.fabric,
        out=args.out,
        vary=field.strip(),
        bounds=(lo, hi) if sep else None,
        specimen=args.specimen,
        disc=args.disc,
        size=args.size,
        rtol=args.rtol,
        max_rounds=args.max_rounds,
        per_round=args.per_round,
        overwrite=args.overwrite,
        stream=sys.stdout,
        **options,
    )
    print(result.summary())
    for e in result.evaluations:
        print(
            f"  round {e['round']}: material.xi = {e['value']:.6g} N m (B_warp = {6 * e['value']:.4g} N m) -> "
            f"drape coefficient {e['metric']:.4f} ({e['status']})"
        )
    print(
        f"  bending rigidity B_warp = 6 xi = {6 * result.value:.4g} N m ({6 * result.value / 9.80665e-5:.4g} gf cm^2/cm)"
    )
    return 0 if result.converged else 1


def _plot_dispatch(fallback):
    """``cosserat-fem plot FOLDER``: a sweep folder's plot; any other folder goes to ``fallback``
    (the run plot) when there is one."""

    def plot(args):
        from ..errors import StudyError
        from . import is_sweep, plot_sweep

        if is_sweep(args.folder):
            x, y, out = (getattr(args, f"sweep_{k}", None) or getattr(args, k, None) for k in ("x", "y", "out"))
            if not (x and y):
                raise StudyError(
                    f"{args.folder} is a sweep folder: give --x FIELD and --y METRIC (e.g. --y lowest_point)"
                )
            print(f"picture: {plot_sweep(args.folder, x, y, out)}")
            return 0
        if fallback is not None:
            return fallback(args)
        raise StudyError(
            f"{args.folder!r} is not a sweep folder (it has no sweep.json); give a folder that sweep wrote"
        )

    return plot
