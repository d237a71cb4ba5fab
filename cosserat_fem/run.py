"""Running a scenario: simulation (or static solve), output as it goes, pictures at the end."""

from __future__ import annotations

import json
import math
import platform
import sys
import time
from pathlib import Path

from .dynamics import _positive  # the check simulate makes of t_end and dt
from .errors import ScenarioError
from .output import FrameWriter, clear_run, load_checkpoint, save_checkpoint, write_summary
from .scenarios.build import discretization_name
from .state import State
from .static import body_size
from .units import units_of

__all__ = ["run_scenario", "Progress"]


class Progress:
    """A one-line progress bar on a terminal (steps, simulated time, Newton iterations, ETA);
    silent when the stream is not a terminal."""

    def __init__(self, t_end, stream=None):
        self.stream = stream or sys.stderr
        self.enabled = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.t_end = t_end
        self.start = time.perf_counter()
        self.steps = 0
        self.iterations = 0

    def __call__(self, step):
        self.steps += 1
        self.iterations += step.get("iterations", 0)
        if not self.enabled:
            return
        t = step.get("time", step.get("load_factor", 0.0) * self.t_end)
        frac = min(1.0, t / self.t_end) if self.t_end else 1.0
        elapsed = time.perf_counter() - self.start
        eta = elapsed * (1 - frac) / frac if frac > 0 else float("nan")
        bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
        self.stream.write(
            f"\r[{bar}] t = {t:.3g}/{self.t_end:g}  steps {self.steps}  Newton {self.iterations}  "
            f"elapsed {elapsed:.0f} s  ETA {eta:.0f} s "
        )
        self.stream.flush()

    def close(self):
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()


def _metrics(shell, state, drape_disc=None):
    x = state.x
    out = {
        "lowest_point": float(x[:, 2].min()),
        "highest_point": float(x[:, 2].max()),
        "centroid": x.mean(axis=0).tolist(),
        "elastic_energy": float(shell.energy(state.dofs)),
        "area": float(shell.area(state.dofs)),
        "rest_area": float(shell.rest_area()),
    }
    if drape_disc is not None:  # a drape test ([drape] disc): its coefficient and folds
        from .drape import drape_coefficient, node_count

        out["drape_coefficient"] = float(drape_coefficient(shell, state, drape_disc))
        out["drape_nodes"] = node_count(shell, state, drape_disc)
    return out


def run_scenario(
    scenario,
    out,
    *,
    nodes=None,
    t_end=None,
    dt=None,
    discretization="fem",
    static=None,
    animate=False,
    render=True,
    progress=True,
    resume=False,
    overwrite=False,
    checkpoint_every=50,
):
    """Run a :class:`~cosserat_fem.scenarios.Scenario` into the folder ``out``.

    Writes frames/*.vtu and result.pvd (ParaView), summary.json (updated at every frame),
    checkpoint.npz (at every frame and every ``checkpoint_every`` steps; 0: frames only), and at
    the end final.png and, with ``animate``, animation.gif. A folder that is not empty is
    refused unless ``resume`` (continue the run from its checkpoint: the same result as an
    uninterrupted run; dt and t_end may be changed, e.g. a smaller dt after a failure) or
    ``overwrite`` (replace the run's files). If the run fails, the last good state is saved as
    a final frame and checkpoint, summary.json says "failed" with the error, and the error is
    raised. Returns the summary dict.
    """
    out = Path(out)
    if resume and overwrite:
        raise ScenarioError("resume and overwrite exclude each other: continue the run, or replace it")
    if not isinstance(checkpoint_every, int) or isinstance(checkpoint_every, bool) or checkpoint_every < 0:
        raise ScenarioError(
            f"checkpoint_every must be an integer >= 0 (steps; 0: at frames only), got {checkpoint_every!r}"
        )
    # everything is checked before the folder is touched: a bad setting never costs a saved run
    tcfg = dict(scenario.time)
    for key, value in (("t_end", t_end), ("dt", dt)):
        if value is not None:
            tcfg[key] = _positive(key, value)
    static = tcfg["static"] if static is None else bool(static)
    if not static and tcfg["every"] is not None and tcfg["every"] < tcfg["dt"]:
        raise ScenarioError(
            f"time.every = {tcfg['every']:g} is shorter than dt = {tcfg['dt']:g}: frames cannot come more "
            "often than steps; make every >= dt (or leave it out: a frame per step), or use a smaller dt"
        )
    discretization = discretization_name(discretization)
    start = time.perf_counter()
    shell, problem, x0 = scenario.build(nodes=nodes, discretization=discretization)
    every = tcfg["every"] or tcfg["dt"]
    settings = _settings(scenario, shell, tcfg, discretization, static, checkpoint_every)
    _prepare_folder(out, resume=resume, overwrite=overwrite)
    previous = load_checkpoint(out) if resume else None
    if previous is not None:
        _check_resume(out, previous[2], settings)  # a static run saves none: a dynamic one is refused
        if previous[0].t > tcfg["t_end"] * (1 + 1e-12):
            raise ScenarioError(
                f"cannot resume the run in {str(out)!r} to t_end = {tcfg['t_end']:g}: it has already reached "
                f"t = {previous[0].t:g}; give a later --t-end to continue it, or render the folder"
            )
    else:
        clear_run(out)  # a resume without checkpoint starts over
    summary = {
        "scenario": scenario.name,
        "description": scenario.description,
        "source": scenario.source,
        "units": units_of(scenario.units),
        **({"fabric": scenario.fabric} if scenario.fabric else {}),
        "nodes": list(shell.grid.shape),
        "dofs": shell.dof_count,
        "discretization": discretization,
        "mode": "static" if static else "dynamic",
        "time": tcfg,
        "render": scenario.render,
        "machine": {"python": platform.python_version(), "platform": platform.platform()},
        "status": "running",
        "frames": 0,
    }
    if previous is not None:
        summary["resumed_from"] = previous[0].t
        summary.update(_progress_of(out))  # kept if the run has nothing left to do
    contact = problem.contact
    writer = FrameWriter(out, entries=previous[1] if previous else (), fields=contact.frame_fields if contact else None)
    bar = Progress(tcfg["t_end"]) if progress else None
    last = None
    latest = {"checkpoint": None, "steps": 0}

    def save(checkpoint):
        save_checkpoint(out, checkpoint, entries=writer.entries, settings=settings)

    def on_step(checkpoint):  # between frames: a checkpoint every checkpoint_every steps
        latest["checkpoint"] = checkpoint
        latest["steps"] += 1
        if checkpoint_every and latest["steps"] >= checkpoint_every:
            save(checkpoint)
            latest["steps"] = 0
            return True
        return False

    try:
        if static:
            # the loads' long-time values: ramps complete, loads with an end time ('until') off
            state = problem.solve_static(load_steps=10, initial=x0, progress=bar, time=math.inf)
            writer.write(shell, state)
            last = state
            summary["record"] = state.record.summary()
        else:
            for state in problem.simulate(
                tcfg["t_end"],
                tcfg["dt"],
                every=every,
                initial=x0,
                integrator=tcfg["integrator"],
                rho_inf=tcfg["rho_inf"],
                resume=previous[0] if previous else None,
                on_step=on_step,
                progress=bar,
            ):
                writer.write(shell, state)
                last = state
                latest.update(checkpoint=state.checkpoint, steps=0)
                save(state.checkpoint)
                summary.update(
                    frames=len(writer.entries),
                    t=state.t,
                    energies=state.energies,
                    metrics=_metrics(shell, state, getattr(scenario, "drape_disc", None)),
                    steps=state.checkpoint.steps,
                    newton_iterations=state.checkpoint.iterations,
                    wall_seconds=time.perf_counter() - start,
                )
                write_summary(out, summary)
    except BaseException as exc:
        _save_failure(out, shell, writer, summary, exc, latest["checkpoint"], save, start)
        raise
    finally:
        if bar is not None:
            bar.close()
    if last is None:  # resumed a run that had already finished
        last = State.of(shell, previous[0].x, t=previous[0].t, velocity=previous[0].v)
    summary.update(
        status="finished",
        frames=len(writer.entries),
        metrics=_metrics(shell, last, getattr(scenario, "drape_disc", None)),
        wall_seconds=time.perf_counter() - start,
    )
    if contact is not None:
        summary["contact"] = contact.summary(last.dofs, last.t, summary.get("energies"))
    if render:
        from .render import render_mesh

        size = " x ".join(str(n) for n in shell.grid.shape) + (" nodes" if len(shell.grid.shape) == 1 else "")
        title = f"{scenario.name} ({size}, {summary['discretization']})"
        render_mesh(
            read_frame(out),
            out / "final.png",
            camera=scenario.render["camera"],
            table=None if contact is not None and contact.obstacles else scenario.render["table"],
            obstacles=contact.meshes(last.t, body_size(shell)) if contact is not None else (),
            scalars=scenario.render["scalars"],
            title=f"{title}, " + ("at rest" if static else f"t = {last.t:g}"),
        )
        summary["picture"] = str(out / "final.png")
        if animate:
            cfg = scenario.render
            if contact is not None and contact.obstacles:
                cfg = dict(cfg, table=None, obstacles=contact.meshes(last.t, body_size(shell)))
            summary["animation"] = str(animate_frames(out, cfg, scalars=scenario.render["scalars"]))
    write_summary(out, summary)
    return summary


def _prepare_folder(out, *, resume, overwrite):
    """Refuse a non-empty output folder unless resuming or overwriting; create it."""
    if out.exists() and not out.is_dir():
        raise ScenarioError(f"output folder {str(out)!r} is a file; choose another --out")
    if out.is_dir() and any(out.iterdir()) and not (resume or overwrite):
        raise ScenarioError(
            f"output folder {str(out)!r} is not empty (a previous run?); use --resume to continue that run, "
            "--overwrite to replace it, or another --out"
        )
    if overwrite:
        clear_run(out)
    out.mkdir(parents=True, exist_ok=True)


def _progress_of(out):
    """What the summary of the run in ``out`` says of how far it got (t, energies, steps...),
    or nothing if it cannot be read."""
    try:
        saved = load_summary(out)
    except (OSError, ValueError):
        return {}
    keys = ("t", "energies", "metrics", "steps", "newton_iterations")
    return {k: saved[k] for k in keys if k in saved}


def _settings(scenario, shell, tcfg, discretization, static, checkpoint_every):
    """What a resumed run must share with the run it continues (dt and t_end may change; the
    checkpoint schedule is part of it, since the linear solver's analysis is redone there).
    ``every`` is the scenario's (None: a frame per step, whatever dt is)."""
    raw = json.loads(json.dumps(scenario.raw, default=str))
    for key in ("t_end", "dt"):
        raw.get("time", {}).pop(key, None)
    settings = {
        "scenario": raw,
        "nodes": list(shell.grid.shape),
        "discretization": discretization,
        "integrator": tcfg["integrator"],
        "rho_inf": tcfg["rho_inf"],
        "every": tcfg["every"],
        "static": bool(static),
        "checkpoint_every": checkpoint_every,
    }
    return json.loads(json.dumps(settings, default=str))


def _check_resume(out, saved, settings):
    differ = sorted(k for k in set(saved) | set(settings) if saved.get(k) != settings.get(k))
    if differ:
        raise ScenarioError(
            f"cannot resume the run in {str(out)!r}: {', '.join(differ)} differ from that run's "
            f"(saved: {', '.join(f'{k} = {saved.get(k)!r}' for k in differ if k != 'scenario')}"
            f"{'; the scenario file changed' if 'scenario' in differ else ''}); only dt and t_end may change. "
            "Use the same settings, or --overwrite"
        )


def _save_failure(out, shell, writer, summary, exc, checkpoint, save, start):
    """Keep what a failed or interrupted run computed: the last good state (a final frame and a
    checkpoint) and summary.json with the status and the error."""
    state = getattr(exc, "state", None)
    try:
        if state is not None and getattr(state, "checkpoint", None) is not None:
            if not writer.entries or writer.entries[-1][0] < state.t:
                writer.write(shell, state)
            save(state.checkpoint)
            summary["last_good"] = {"t": state.t, "frame": writer.entries[-1][1], "checkpoint": "checkpoint.npz"}
        elif checkpoint is not None:
            save(checkpoint)
            summary["last_good"] = {"t": checkpoint.t, "checkpoint": "checkpoint.npz"}
    except Exception as inner:  # never hide the original error behind a failure to save
        summary["save_error"] = repr(inner)
    summary["status"] = "interrupted" if isinstance(exc, KeyboardInterrupt) else "failed"
    summary["error"] = f"{type(exc).__name__}: {exc}"
    summary["frames"] = len(writer.entries)
    summary["wall_seconds"] = time.perf_counter() - start
    write_summary(out, summary)


def read_frame(folder, index=-1):
    """A frame of a run folder (default the last) as a pyvista mesh."""
    from .render import import_pyvista

    folder = Path(folder)
    frames = sorted((folder / "frames").glob("frame_*.vtu"))
    if not frames:
        raise ScenarioError(f"{folder} holds no frames (frames/frame_*.vtu): is it a run folder?")
    pv = import_pyvista()
    return pv.read(str(frames[index]))


def animate_frames(folder, render_cfg, *, scalars="mean_curvature"):
    """animation.gif from every frame of a run folder, with the camera of the scenario."""
    from .render import add_obstacles, add_table, import_pyvista, shading, shading_range

    pv = import_pyvista()
    folder = Path(folder)
    frames = sorted((folder / "frames").glob("frame_*.vtu"))
    clim = shading_range(shading(pv.read(str(frames[-1])), scalars))  # the last frame's range
    plotter = pv.Plotter(off_screen=True, window_size=[640, 512])
    plotter.set_background("white")
    path = folder / "animation.gif"
    plotter.open_gif(str(path), fps=10)
    mesh = pv.read(str(frames[0]))
    mesh.point_data["shade"] = shading(mesh, scalars)
    actor = plotter.add_mesh(
        mesh, scalars="shade", cmap="coolwarm", clim=clim, smooth_shading=True, scalar_bar_args={"title": scalars}
    )
    if render_cfg.get("table"):
        add_table(plotter, render_cfg["table"])
    if render_cfg.get("obstacles"):
        add_obstacles(plotter, render_cfg["obstacles"])
    if render_cfg.get("camera"):
        plotter.camera_position = [tuple(c) for c in render_cfg["camera"]]
    else:
        plotter.view_isometric()
    for f in frames:
        new = pv.read(str(f))
        mesh.points = new.points
        mesh.point_data["shade"] = shading(new, scalars)
        plotter.write_frame()
    del actor
    plotter.close()
    return path


def load_summary(folder):
    return json.loads((Path(folder) / "summary.json").read_text())
