"""The ``cosserat-fem`` command line: run, list, show and render scenarios, a static demo, and
sweeps, calibrations and their plots (cosserat_fem/study/cli.py)."""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from pathlib import Path

from .errors import CosseratError

__all__ = ["main"]


def _nodes(text):
    try:
        a, b = text.lower().split("x")
        return int(a), int(b)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--nodes takes N1xN2, e.g. 31x31, got {text!r}") from None


def _size(text):
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        w = h = 0
    if not (0 < w <= 16384 and 0 < h <= 16384):
        raise argparse.ArgumentTypeError(
            f"--size takes WIDTHxHEIGHT in pixels, two whole numbers > 0, e.g. 1600x1200; got {text!r}"
        )
    return w, h


def _count(text):
    try:
        n = int(text)
    except ValueError:
        n = -1
    if n < 0:
        raise argparse.ArgumentTypeError(f"takes a whole number >= 0, got {text!r}")
    return n


def _demo(args):
    import numpy as np

    from .examples import RollUp
    from .render import render_png

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    example = RollUp(args.k, nodes=(args.nodes, 3))
    print(f"roll-up of a cantilever strip: k = {args.k}, {example.shell!r}")
    stages = {}

    def keep(step):  # the converged load steps nearest to quarter turns, for the picture
        if step["converged"]:
            for q in (0.25, 0.5, 0.75):
                if abs(step["load_factor"] - q) < abs(stages.get(q, (9.0, None))[0] - q):
                    stages[q] = (step["load_factor"], step["dofs"])

    state = example.solve(progress=keep)
    tip = example.tip(state)
    exact = example.exact_tip()
    err = float(np.hypot(*(tip - exact))) / example.length
    print(f"  {state.record.summary()}")
    print(
        f"  tip (x, z) = ({tip[0]:.5f}, {tip[1]:.5f}); closed form ({exact[0]:.5f}, {exact[1]:.5f}); "
        f"error {100 * err:.3f} % of L"
    )
    ghosts = [example.shell.rest_dofs] + [dofs for _, dofs in stages.values() if dofs is not None]
    png = render_png(
        example.shell,
        state,
        out / "rollup.png",
        ghosts=ghosts,
        title=f"roll-up of a clamped strip by an end moment, k = {args.k:g} (grey: load steps)",
        camera=[(4.0, -26.0, 9.0), (3.0, 0.5, 2.5), (0.0, 0.0, 1.0)],
        ground=False,  # a strip in space, no gravity: nothing to stand on
    )
    print(f"  picture: {png}")
    return 0


def _run(args):
    from .run import run_scenario
    from .scenarios import load_scenario
    from .units import with_unit

    scenario = load_scenario(args.scenario)
    out = Path(args.out) if args.out else Path("results") / scenario.name
    print(f"running {scenario.name}" + (f": {scenario.description}" if scenario.description else ""), flush=True)
    summary = run_scenario(
        scenario,
        out,
        nodes=args.nodes,
        t_end=args.t_end,
        dt=args.dt,
        integrator=args.integrator,
        discretization=args.discretization,
        static=True if args.static else None,
        animate=args.animate,
        render=not args.no_render,
        resume=args.resume,
        overwrite=args.overwrite,
        checkpoint_every=args.checkpoint_every,
        progress=not args.quiet,
        size=args.size,
    )
    m = summary["metrics"]
    system = scenario.units

    def q(value, kind):
        return with_unit(value, kind, system)

    if args.resume and "resumed_from" not in summary:
        print(f"  (no checkpoint in {out}: this was a new run)")
    elif "resumed_from" in summary:
        print(f"  resumed from t = {summary['resumed_from']:g}")
    print(
        f"  {' x '.join(str(n) for n in summary['nodes'])} nodes, {summary['dofs']} dofs, {summary['mode']}, "
        f"{summary['wall_seconds']:.1f} s wall"
    )
    if "energies" in summary:
        e = summary["energies"]
        barrier = (summary.get("contact") or {}).get("barrier_energy")
        stored = (  # the energies' "elastic" is the stored energy: the shell's and, with contact, the barrier's
            f"elastic {q(e['elastic'], 'energy')}"
            if not barrier
            else f"stored {q(e['elastic'], 'energy')} (elastic {q(m['elastic_energy'], 'energy')}, barrier "
            f"{q(barrier, 'energy')})"
        )
        print(
            f"  t = {q(summary['t'], 'time')}: kinetic {q(e['kinetic'], 'energy')}, {stored}, "
            f"external work {q(e['external_work'], 'energy')}, dissipated {q(e['dissipated'], 'energy')}"
        )
        drift = summary.get("energy_check")
        if drift and not drift["ok"]:
            print(_energy_warning(drift, q, summary.get("scenario")))
    if (summary.get("contact") or {}).get("guarantee_misses"):
        print(_guarantee_warning(summary["contact"], q))
    if (summary.get("contact") or {}).get("start_squeezed"):
        c = summary["contact"]
        print(
            f"  warning: the cloth started too close to an obstacle for the guarantee's margins: at "
            f"{c['start_squeezed']} proxy points the barrier saw a gap down to {q(c['start_gap_seen'], 'length')}, "
            f"less than dhat / 2 = {q(0.5 * c['dhat'], 'length')}, so it pushed the cloth off at the start; start "
            "the cloth farther away (the gap at least dhat plus the dip of docs/contact.md), or set "
            "[contact] guarantee = false"
        )
    along = "height along -g" if m.get("height_along") == "-gravity" else "z"
    print(
        f"  lowest point ({along}) {q(m['lowest_point'], 'length')}, sag along gravity {q(m['sag'], 'length')}; "
        f"area {q(m['area'], 'area')} (rest {q(m['rest_area'], 'area')}); units: {system}"
        + (f"; fabric {scenario.fabric}" if scenario.fabric else "")
    )
    print(f"  results: {out}/result.pvd (ParaView), {out}/summary.json")
    if "picture" in summary:
        print(f"  picture: {summary['picture']}")
    if "plots" in summary:
        print(f"  plots: {summary['plots']}")
    if "animation" in summary:
        print(f"  animation: {summary['animation']}")
    return 0


def _plot(args):
    from .plots import plot_run

    print(f"plots: {plot_run(Path(args.folder))}")
    return 0


def _list(args):
    from .scenarios import builtin_names, load_scenario

    for name in builtin_names():
        s = load_scenario(name)
        print(f"{name:20s} {s.units:5s} {s.description}")
    return 0


def _show(args):
    from .scenarios import builtin_text

    print(builtin_text(args.name), end="")
    return 0


def _render(args):
    import json

    from .render import render_mesh
    from .run import read_frame, read_obstacles

    folder = Path(args.result)
    index = -1
    if folder.suffix == ".vtu":
        from .render import import_pyvista

        mesh = import_pyvista().read(str(folder))
        folder = folder.parent.parent
    else:
        mesh = read_frame(folder, index)
    cfg = {"camera": None, "table": None}
    summary = folder / "summary.json"
    gravity = units = None
    if summary.exists():
        saved = json.loads(summary.read_text())
        cfg.update(saved.get("render", {}))
        gravity, units = saved.get("gravity"), saved.get("units")
    scalars = args.scalars or cfg.get("scalars") or "mean_curvature"
    obstacles = read_obstacles(folder)  # a contact run's obstacles at its end, drawn instead of render.table
    out = render_mesh(
        mesh,
        Path(args.out),
        camera=cfg.get("camera"),
        table=None if obstacles else cfg.get("table"),
        obstacles=obstacles,
        scalars=scalars,
        gravity=gravity,
        window_size=args.size,
        units=units,
    )
    print(f"picture: {out}")
    return 0


def main(argv=None):
    parser = argparse.ArgumentParser(prog="cosserat-fem", description=__doc__)
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run a scenario (a built-in name or a TOML file)")
    run.add_argument("scenario")
    run.add_argument("--nodes", type=_nodes, default=None, help="grid, e.g. 31x31 (default: the scenario's)")
    run.add_argument("--out", default=None, help="output folder (default results/NAME)")
    run.add_argument("--t-end", type=float, default=None, help="simulated duration")
    run.add_argument("--dt", type=float, default=None, help="time step")
    run.add_argument(
        "--integrator",
        default=None,
        help="replace the scenario's time integrator: newmark, generalized-alpha, or the dissipative bdf2 and "
        "implicit-euler (docs/scenarios.md)",
    )
    run.add_argument("--discretization", default="fem", help="fem (default) or fd[:paper|one-sided|conservative]")
    run.add_argument("--static", action="store_true", help="solve for the rest state instead of the motion")
    run.add_argument(
        "--animate",
        nargs="?",
        const="mp4",
        default=False,
        choices=("mp4", "gif"),
        help="also write animation.mp4 (H.264, at the output interval's frame rate) or, with 'gif', animation.gif",
    )
    run.add_argument("--no-render", action="store_true", help="write no final.png (headless or batch runs)")
    run.add_argument("--size", type=_size, default=None, metavar="WxH", help="picture size (default 1600x1200)")
    run.add_argument("--quiet", action="store_true", help="no progress display")
    again = run.add_mutually_exclusive_group()
    again.add_argument("--resume", action="store_true", help="continue the run in --out from its last checkpoint")
    again.add_argument("--overwrite", action="store_true", help="replace the run in a non-empty --out")
    run.add_argument(
        "--checkpoint-every",
        type=_count,
        default=50,
        metavar="N",
        help="also checkpoint every N steps between frames (default 50; 0: at frames only)",
    )
    run.set_defaults(func=_run)

    lst = sub.add_parser("list", help="list the built-in scenarios")
    lst.set_defaults(func=_list)
    show = sub.add_parser("show", help="print a built-in scenario's TOML (a start for your own)")
    show.add_argument("name")
    show.set_defaults(func=_show)
    ren = sub.add_parser("render", help="render a run folder (its last frame) or a frame .vtu to a PNG")
    ren.add_argument("result")
    ren.add_argument("--out", required=True)
    ren.add_argument("--size", type=_size, default=(1600, 1200), metavar="WxH", help="picture size (default 1600x1200)")
    ren.add_argument(
        "--scalars",
        default=None,
        help="point array to shade by (default: the run's [render] scalars, else mean_curvature)",
    )
    ren.set_defaults(func=_render)

    plot = sub.add_parser("plot", help="plots.png of a run folder (energies, dt, Newton iterations; static: residuals)")
    plot.add_argument("folder")
    plot.set_defaults(func=_plot)

    demo = sub.add_parser("demo", help="a built-in static example (roll-up of a strip) with a picture")
    demo.add_argument("--k", type=float, default=1.0, help="moment as a fraction of the one that closes a circle")
    demo.add_argument("--nodes", type=int, default=25, help="nodes along the strip")
    demo.add_argument("--out", default="results/demo", help="output folder")
    demo.set_defaults(func=_demo)
    from .cli_fabrics import add_commands

    add_commands(sub)
    from .cli_drape import add_commands as add_drape_command

    add_drape_command(sub)

    from .study.cli import add_commands as add_study_commands  # sweep; calibrate scenario; plot of a sweep

    add_study_commands(sub)

    args = parser.parse_args(argv)
    previous = _on_sigterm_interrupt()
    try:
        return args.func(args)
    except CosseratError as exc:
        if args.debug:
            raise
        print(f"cosserat-fem: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:  # Ctrl-C, or SIGTERM (Terminated)
        how = "terminated (SIGTERM)" if isinstance(exc, Terminated) else "interrupted"
        print(
            f"cosserat-fem: {how}; the frames and the last checkpoint are kept (continue with --resume)",
            file=sys.stderr,
        )
        return 143 if isinstance(exc, Terminated) else 130
    except OSError as exc:  # a full disk, a folder without write permission...
        if args.debug:
            raise
        print(f"cosserat-fem: error: {exc}", file=sys.stderr)
        return 1
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


class Terminated(KeyboardInterrupt):
    """SIGTERM (a `kill`, a job scheduler's time limit), handled as Ctrl-C is: the run saves its
    last good state and marks itself interrupted."""


def _on_sigterm_interrupt():
    """Make SIGTERM raise :class:`Terminated`; returns the previous handler (None off the main
    thread, where handlers cannot be set)."""

    def handler(signum, frame):
        raise Terminated()

    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGTERM, handler)


def _guarantee_warning(contact, q):
    """The CLI's line for a run with ``[contact] guarantee = true`` whose true-surface clearance
    (proxy distance - chord bound - dip, docs/contact.md "The guarantee") was <= 0 at some
    accepted states."""
    parts = [
        f"{what} {q(contact[key], 'length')}"
        for key, what in (("clearance_obstacles", "from the obstacles"), ("clearance_self", "from itself"))
        if contact.get(key) is not None and contact[key] <= 0
    ]
    return (
        f"  warning: the guarantee missed at {contact['guarantee_misses']} accepted states (smallest clearance of "
        f"the true surface {', '.join(parts) or 'not positive'}): the surface may have come closer than the proxy "
        "shows; refine the grid (or set [contact] per_element), start the cloth farther from the obstacles than "
        "dhat plus the dip, or for self-contact set [contact] self_margin = true (docs/contact.md, 'The guarantee')"
    )


def _energy_warning(drift, q, name):
    """The CLI's line for a run whose energy balance (kinetic + stored - external work +
    dissipated, constant for an exact motion) grew past its tolerance (cosserat_fem/energycheck.py)."""
    if not drift.get("finite", True):
        return f"  warning: an energy became NaN or infinite at t = {q(drift['first_t'], 'time')}"
    put_in = q(drift["supplied"], "energy")
    ratio = (
        f"{drift['ratio']:.3g} x the energy put in ({put_in})" if drift.get("ratio") is not None else "nothing put in"
    )
    head = (
        f"  warning: the energy balance (kinetic + stored - external work + dissipated) grew by "
        f"{q(drift['drift'], 'energy')} by t = {q(drift['at'], 'time')}, {ratio}; first past "
        f"{drift['tolerance']:g} x at t = {q(drift['first_t'], 'time')}: "
    )
    if drift.get("driven"):
        return head + "the moving obstacles' work is not counted, so part of it may be theirs (docs/scenarios.md)"
    copy = f"`cosserat-fem show {name} > mine.toml`, " if name else ""
    return head + (
        "the time integration created it and the motion is not to be trusted; set [time] integrator = "
        f'"generalized-alpha" and rho_inf = 0.8 ({copy}then run mine.toml), or run with --integrator bdf2 '
        "(both damp the stiff modes), or a smaller dt (docs/scenarios.md)"
    )


if __name__ == "__main__":
    sys.exit(main())
