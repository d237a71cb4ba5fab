"""Running a scenario: simulation (or static solve), output as it goes, pictures at the end."""

from __future__ import annotations

import json
import math
import platform
import time
from pathlib import Path

import numpy as np

from .dynamics import _positive  # the check simulate makes of t_end and dt
from .energycheck import energy_drift, energy_floor
from .errors import CosseratError, ScenarioError
from .output import FrameWriter, atomic_write_text, clear_run, load_checkpoint, save_checkpoint, write_summary
from .progress import Progress
from .scenarios.build import discretization_name
from .state import State
from .static import body_size
from .units import units_of

__all__ = ["run_scenario", "Progress", "gravity_of"]


def gravity_of(problem):
    """The sum of the problem's Gravity loads' accelerations, a 3-vector [L/T^2], or None."""
    from .loads import Gravity

    loads = [load for load in problem.loads if isinstance(load, Gravity)]
    if not loads:
        return None
    g = np.sum([load.g for load in loads], axis=0)
    return g if np.linalg.norm(g) > 0 else None


def _metrics(shell, state, gravity=None, drape_disc=None):
    """Summary numbers of a state. Heights are measured along up = -g/|g| when there is gravity
    (along z otherwise): lowest_point and highest_point are the extreme heights [L], sag the
    drop of the lowest point below the rest shape's lowest point along gravity [L]. With a
    drape test ([drape] disc): its coefficient and folds."""
    from .render import up_direction

    x = state.x
    up = up_direction(gravity)
    heights = x @ up
    rest = shell.positions(shell.rest_dofs) @ up
    out = {
        "height_along": "-gravity" if gravity is not None else "z",
        "up": up.tolist(),
        "lowest_point": float(heights.min()),
        "highest_point": float(heights.max()),
        "sag": float(rest.min() - heights.min()),
        "centroid": x.mean(axis=0).tolist(),
        "elastic_energy": float(shell.energy(state.dofs)),
        "area": float(shell.area(state.dofs)),
        "rest_area": float(shell.rest_area()),
    }
    if drape_disc is not None:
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
    integrator=None,
    discretization="fem",
    static=None,
    animate=False,
    render=True,
    progress=False,
    resume=False,
    overwrite=False,
    checkpoint_every=50,
    size=None,
    plots=True,
):
    """Run a :class:`~cosserat_fem.scenarios.Scenario` into the folder ``out``.

    Writes frames/*.vtu and result.pvd (ParaView), summary.json (updated at every frame),
    checkpoint.npz (at every frame and every ``checkpoint_every`` steps; 0: frames only),
    history.json (energies at the frames, dt and Newton iterations of every step, a static
    solve's residuals), and at the end plots.png (``plots``), final.png (``render``; ``size``
    (width, height) in pixels, default 1600 x 1200) and, with ``animate`` (True or "mp4": an
    H.264 film at the output interval's frame rate; "gif"), animation.mp4 or .gif. ``progress``:
    True for a :class:`~cosserat_fem.progress.Progress` display on stderr, a callable receiving
    the step dicts, or False (the default: the library is silent; the CLI shows it). A folder that is not empty is
    refused unless ``resume`` (continue the run from its checkpoint: the same result as an
    uninterrupted run; dt and t_end may be changed, e.g. a smaller dt after a failure) or
    ``overwrite`` (replace the run's files). If the run fails, the last good state is saved as
    a final frame and checkpoint, summary.json says "failed" with the error, and the error is
    raised. ``integrator``: replaces the file's [time] integrator (None: the file's). Returns the
    summary dict.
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
    if integrator is not None:  # the file's [time] integrator, replaced (a resume must keep it)
        from .dynamics import INTEGRATORS

        if integrator not in INTEGRATORS:
            raise ScenarioError(f"integrator must be one of {sorted(INTEGRATORS)}, got {integrator!r}")
        tcfg["integrator"] = integrator
    static = tcfg["static"] if static is None else bool(static)
    if not static and tcfg["every"] is not None and tcfg["every"] < tcfg["dt"]:
        raise ScenarioError(
            f"time.every = {tcfg['every']:g} is shorter than dt = {tcfg['dt']:g}: frames cannot come more "
            "often than steps; make every >= dt (or leave it out: a frame per step), or use a smaller dt"
        )
    discretization = discretization_name(discretization)
    if animate not in (False, True, "mp4", "gif", None):
        raise ScenarioError(f"animate must be True, False, 'mp4' or 'gif', got {animate!r}")
    if size is not None:
        from .render import window_size

        size = window_size(size)
    start = time.perf_counter()
    shell, problem, x0 = scenario.build(nodes=nodes, discretization=discretization)
    gravity = gravity_of(problem)
    every = tcfg["every"] or tcfg["dt"]
    settings = _settings(scenario, shell, tcfg, discretization, static, checkpoint_every)
    if not resume:  # an obstacle overlapping the start is refused before the folder is touched
        problem.check_contact(x0, 0.0)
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
        "gravity": None if gravity is None else gravity.tolist(),
        "machine": {"python": platform.python_version(), "platform": platform.platform()},
        "status": "running",
        "frames": 0,
    }
    if previous is not None:
        summary["resumed_from"] = previous[0].t
        summary.update(_progress_of(out))  # kept if the run has nothing left to do
    contact = problem.contact
    writer = FrameWriter(out, entries=previous[1] if previous else (), fields=contact.frame_fields if contact else None)
    if progress is True:
        bar = Progress(None if static else tcfg["t_end"], label=scenario.name)
    else:
        bar = progress or None
    history = _history_of(out, previous[0].t if previous else None)
    # moving obstacles put energy in that the balance does not count as work (energycheck.py)
    driven = bool(contact is not None and any(getattr(o, "motion", None) is not None for o in contact.obstacles))

    def on_progress(step):  # every attempted step: its time, dt, Newton iterations, acceptance
        if not static:
            history["steps"].append([step["time"], step["dt"], step["iterations"], bool(step["converged"])])
        if bar is not None:
            bar(step)

    last = None
    latest = {"checkpoint": None, "steps": 0}

    def energy_check():  # the whole run's energy balance, from the frames so far
        return energy_drift(history["frames"], floor=energy_floor(shell, tcfg["t_end"]), driven=driven)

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
            state = problem.solve_static(
                load_steps=tcfg.get("load_steps", 10), initial=x0, progress=on_progress, time=math.inf
            )
            writer.write(shell, state)
            last = state
            summary["record"] = state.record.summary()
            history["static"] = [
                {k: step[k] for k in ("load_factor", "iterations", "residuals", "converged")}
                for step in state.record.steps
            ]
            _write_history(out, history)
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
                progress=on_progress,
            ):
                writer.write(shell, state)
                last = state
                latest.update(checkpoint=state.checkpoint, steps=0)
                history["frames"].append({"t": state.t, "energies": state.energies})
                _write_history(out, history)
                summary.update(
                    frames=len(writer.entries),
                    t=state.t,
                    energies=state.energies,
                    energy_check=energy_check(),
                    metrics=_metrics(shell, state, gravity, getattr(scenario, "drape_disc", None)),
                    steps=state.checkpoint.steps,
                    newton_iterations=state.checkpoint.iterations,
                    wall_seconds=time.perf_counter() - start,
                )
                write_summary(out, summary)
                # the checkpoint last: a run killed before it redoes this frame, so that the
                # summary and the history never lag behind the checkpoint a resume starts from
                save(state.checkpoint)
    except BaseException as exc:
        _write_history(out, history)
        _save_failure(out, shell, writer, summary, exc, latest["checkpoint"], save, start)
        raise
    finally:
        if progress is True:
            bar.close()
    if last is None:  # resumed a run that had already finished
        done = previous[0]
        last = State.of(shell, done.x, t=done.t, velocity=done.v)
        summary.update(t=done.t, energies=dict(done.energies), steps=done.steps, newton_iterations=done.iterations)
        if history["frames"]:
            summary["energy_check"] = energy_check()
    summary.update(
        status="finished",
        frames=len(writer.entries),
        metrics=_metrics(shell, last, gravity, getattr(scenario, "drape_disc", None)),
        wall_seconds=time.perf_counter() - start,
    )
    if contact is not None:
        summary["contact"] = contact.summary(last.dofs, last.t, summary.get("energies"))
    obstacles = (
        contact.meshes(last.t, body_size(shell), shell.positions(last.dofs).mean(axis=0))
        if contact is not None and contact.obstacles
        else ()
    )
    if obstacles:  # for `cosserat-fem render RUN_DIR`, which has no scenario to rebuild them from
        _save_obstacles(out / "obstacles.npz", obstacles)
    if plots:
        from .plots import plot_run

        summary["plots"] = str(plot_run(out, summary=summary))
    if render:
        from .render import DEFAULT_SIZE, render_mesh

        grid = " x ".join(str(n) for n in shell.grid.shape) + (" nodes" if len(shell.grid.shape) == 1 else "")
        title = f"{scenario.name} ({grid}, {summary['discretization']})"
        render_mesh(
            read_frame(out),
            out / "final.png",
            camera=scenario.render["camera"],
            table=None if obstacles else scenario.render["table"],
            obstacles=obstacles,
            scalars=scenario.render["scalars"],
            title=f"{title}, " + ("at rest" if static else f"t = {last.t:g}"),
            gravity=gravity,
            window_size=size or DEFAULT_SIZE,
            units=summary.get("units"),
        )
        summary["picture"] = str(out / "final.png")
        if animate:
            from .video import VIDEO_SIZE, animate_frames, frame_rate

            fmt = "gif" if animate == "gif" else "mp4"
            fps = frame_rate(every)
            cfg = dict(scenario.render, table=None, obstacles=obstacles) if obstacles else scenario.render
            path = animate_frames(
                out,
                cfg,
                scalars=scenario.render["scalars"],
                fmt=fmt,
                fps=fps,
                size=size or VIDEO_SIZE,
                gravity=gravity,
            )
            summary["animation"] = str(path)
            summary["animation_fps"] = fps
    write_summary(out, summary)
    return summary


def _history_of(out, resumed_at):
    """The history.json of the run in ``out`` cut at the resumed time (a new history without
    resume): steps [[t, dt, iterations, accepted], ...], frames [{t, energies}], static."""
    from .plots import read_history

    fresh = {"steps": [], "frames": [], "static": []}
    if resumed_at is None:
        return fresh
    try:
        old = read_history(out)
    except CosseratError:
        return fresh
    eps = 1e-12 * max(1.0, abs(resumed_at))
    fresh["steps"] = [s for s in old.get("steps", []) if s[0] <= resumed_at + eps]
    fresh["frames"] = [f for f in old.get("frames", []) if f["t"] <= resumed_at + eps]
    return fresh


def _write_history(out, history):
    atomic_write_text(out / "history.json", json.dumps(history, default=float))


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
    keys = ("t", "energies", "metrics", "steps", "newton_iterations", "energy_check")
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
    if not folder.is_dir():
        raise ScenarioError(f"{folder} does not exist: give the folder of a run (cosserat-fem run ... --out DIR)")
    frames = sorted((folder / "frames").glob("frame_*.vtu"))
    if not frames:
        raise ScenarioError(f"{folder} holds no frames (frames/frame_*.vtu): is it a run folder?")
    pv = import_pyvista()
    return pv.read(str(frames[index]))


def animate_frames(folder, render_cfg, *, scalars="mean_curvature", fmt="mp4", **options):
    """animation.mp4 (or .gif) from every frame of a run folder (:func:`cosserat_fem.video.animate_frames`)."""
    from .video import animate_frames as animate

    return animate(folder, render_cfg, scalars=scalars, fmt=fmt, **options)


def load_summary(folder):
    return json.loads((Path(folder) / "summary.json").read_text())


def _save_obstacles(path, meshes):
    """The obstacles' triangulations at the end of a run: V0, F0, V1, F1, ... in one .npz."""
    arrays = {}
    for i, (V, F) in enumerate(meshes):
        arrays[f"V{i}"], arrays[f"F{i}"] = np.asarray(V, dtype=float), np.asarray(F, dtype=np.int64)
    tmp = path.with_suffix(".tmp.npz")
    np.savez(tmp, **arrays)
    tmp.replace(path)


def read_obstacles(folder):
    """The triangulations [(V, F), ...] a run saved in ``obstacles.npz`` (empty if none)."""
    path = Path(folder) / "obstacles.npz"
    if not path.exists():
        return []
    with np.load(path) as data:
        return [(data[f"V{i}"], data[f"F{i}"]) for i in range(len(data.files) // 2)]
