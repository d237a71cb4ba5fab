"""``cosserat-fem drape --fabric NAME [--specimen 0.30 --disc 0.18] [--size H] [--out DIR]``:
the Cusick drape test of a fabric preset, run to rest into a run folder (the built-in ``cusick``
scenario with the fabric and sizes put in), with its drape coefficient, node count and a top
view with the shadow's outline."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

__all__ = ["add_commands", "drape_scenario", "run_drape"]


def drape_scenario(fabric_name, *, specimen=0.30, disc=0.18, size=None, imperfection=None):
    """The built-in ``cusick`` scenario with the fabric preset ``fabric_name``, the specimen and
    disc diameters [m], the mesh size [m] (default the scenario's) and an imperfection dict
    (amplitude [m], modes, seed; default the scenario's). Bad values are refused with one line:
    an unknown fabric (with the closest name), disc >= specimen, sizes <= 0."""
    from .drape import check_sizes
    from .fabrics import fabric
    from .scenarios import Scenario, builtin_text

    fabric(fabric_name)  # a MaterialError with the closest name for an unknown one
    data = tomllib.loads(builtin_text("cusick"))
    specimen, disc, size = check_sizes(specimen, disc, data["mesh"]["shape"]["size"] if size is None else size)
    data["scenario"]["name"] = f"cusick-{fabric_name}"
    data["scenario"]["description"] = f"Cusick drape test: a {specimen:g} m {fabric_name} specimen on a {disc:g} m disc"
    data["scenario"]["notes"] = f"The cusick scenario (cosserat-fem show cusick) with the fabric {fabric_name!r}."
    data["material"]["fabric"] = fabric_name
    data["mesh"]["shape"] = {"annulus": {"inner": disc / 2, "outer": specimen / 2}, "size": size}
    data["constraints"][0]["where"]["disk"]["radius"] = disc / 2
    data["drape"]["disc"] = disc
    if imperfection is not None:
        data["drape"]["imperfection"] = {k: list(v) if k == "modes" else v for k, v in imperfection.items()}
    return Scenario.from_dict(data, origin="cusick")


def run_drape(scenario, out, *, resume=False, overwrite=False, progress=False, render=True, size=None):
    """Run ``scenario`` (from :func:`drape_scenario`) to rest into the run folder ``out`` and
    write ``top.png`` (the top view with the shadow's outline). A finished folder of the same
    scenario is kept as it is with ``resume`` (nothing is recomputed; the static solve keeps
    no checkpoint, so an unfinished one starts over). Returns the summary dict, with ``drape``:
    coefficient, nodes, mesh nodes, the rest state's residual and the wall time."""
    from .output import write_summary
    from .run import load_summary, read_frame, run_scenario

    out = Path(out)
    raw = json.loads(json.dumps(scenario.raw, default=str))
    summary = None
    if resume and (out / "summary.json").is_file():
        saved = load_summary(out)
        if saved.get("status") == "finished" and saved.get("drape", {}).get("scenario") == raw:
            summary = saved
    if summary is None:
        summary = run_scenario(
            scenario,
            out,
            static=True,
            render=False,
            resume=resume,
            overwrite=overwrite,
            progress=progress,
        )
        m = summary["metrics"]
        history = json.loads((out / "history.json").read_text()).get("static", [])
        residual = history[-1]["residuals"][-1] if history and history[-1]["residuals"] else float("nan")
        summary["drape"] = {
            "scenario": raw,
            "fabric": scenario.fabric,
            "drape_coefficient": m["drape_coefficient"],
            "nodes": m["drape_nodes"],
            "mesh_nodes": summary["nodes"][0],
            "dofs": summary["dofs"],
            "solve": summary.get("record", ""),
            "residual": residual,
            "wall_seconds": summary["wall_seconds"],
        }
        write_summary(out, summary)
    if render and not (out / "top.png").is_file():
        from .drape_render import render_top_view

        d = summary["drape"]
        disc = scenario.drape_disc
        specimen = 2 * scenario.triangles["args"]["outer"]
        title = (
            f"{scenario.name}: DC {100 * d['drape_coefficient']:.1f} %, {d['nodes']} nodes "
            f"({d['mesh_nodes']} mesh nodes, size {scenario.triangles['size'] * 100:g} cm)"
        )
        render_top_view(
            read_frame(out), out / "top.png", disc=disc, specimen=specimen, title=title, size=size or (1200, 1200)
        )
        summary["picture"] = str(out / "top.png")
        write_summary(out, summary)
    return summary


def _drape(args):
    scenario = drape_scenario(args.fabric, specimen=args.specimen, disc=args.disc, size=args.size)
    out = Path(args.out) if args.out else Path("results") / scenario.name
    print(f"drape test: {scenario.description}, mesh size {scenario.triangles['size']:g} m", flush=True)
    summary = run_drape(
        scenario,
        out,
        resume=args.resume,
        overwrite=args.overwrite,
        progress=not args.quiet,
        render=not args.no_render,
    )
    d = summary["drape"]
    print(
        f"  drape coefficient {100 * d['drape_coefficient']:.1f} %, {d['nodes']} nodes; "
        f"{d['mesh_nodes']} mesh nodes, {d['dofs']} dofs, {d['wall_seconds']:.1f} s wall"
    )
    print(
        f"  rest state (static, gravity ramped): {d['solve']}; final residual {d['residual']:.2g} "
        "(relative max-norm), kinetic energy 0"
    )
    print(f"  results: {out}/summary.json, {out}/result.pvd")
    if "picture" in summary:
        print(f"  top view: {summary['picture']}")
    return 0


def add_commands(sub):
    """Add ``drape`` to the CLI's subparsers ``sub``."""
    dr = sub.add_parser("drape", help="the Cusick drape test of a fabric preset: drape coefficient, nodes, top view")
    dr.add_argument("--fabric", required=True, help="a fabric preset (cosserat-fem fabrics)")
    dr.add_argument("--specimen", type=float, default=0.30, help="specimen diameter [m] (default 0.30)")
    dr.add_argument("--disc", type=float, default=0.18, help="disc diameter [m] (default 0.18)")
    dr.add_argument("--size", type=float, default=None, help="mesh edge length [m] (default: the cusick scenario's)")
    dr.add_argument("--out", default=None, help="output folder (default results/cusick-FABRIC)")
    dr.add_argument("--no-render", action="store_true", help="write no top.png")
    dr.add_argument("--quiet", action="store_true", help="no progress display")
    again = dr.add_mutually_exclusive_group()
    again.add_argument("--resume", action="store_true", help="keep a finished run in --out (or start it again)")
    again.add_argument("--overwrite", action="store_true", help="replace the run in a non-empty --out")
    dr.set_defaults(func=_drape)
