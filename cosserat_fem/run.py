"""Running a scenario: simulation (or static solve), output as it goes, pictures at the end."""

from __future__ import annotations

import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

from .errors import ScenarioError
from .output import FrameWriter, write_summary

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


def _metrics(shell, state):
    x = state.x
    return {
        "lowest_point": float(x[:, 2].min()),
        "highest_point": float(x[:, 2].max()),
        "centroid": x.mean(axis=0).tolist(),
        "elastic_energy": float(shell.energy(state.dofs)),
        "area": float(shell.area(state.dofs)),
        "rest_area": float(shell.rest_area()),
    }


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
):
    """Run a :class:`~cosserat_fem.scenarios.Scenario` into the folder ``out``.

    Writes frames/*.vtu and result.pvd (ParaView), summary.json (updated at every frame),
    final.png and, with ``animate``, animation.gif. Returns the summary dict.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    tcfg = dict(scenario.time)
    if t_end is not None:
        tcfg["t_end"] = float(t_end)
    if dt is not None:
        tcfg["dt"] = float(dt)
    static = tcfg["static"] if static is None else static
    start = time.perf_counter()
    shell, problem, x0 = scenario.build(nodes=nodes, discretization=discretization)
    summary = {
        "scenario": scenario.name,
        "description": scenario.description,
        "source": scenario.source,
        "nodes": list(shell.grid.shape),
        "dofs": shell.dof_count,
        "discretization": getattr(shell, "discretization", "fem"),
        "mode": "static" if static else "dynamic",
        "time": tcfg,
        "render": scenario.render,
        "machine": {"python": platform.python_version(), "platform": platform.platform()},
        "status": "running",
        "frames": 0,
    }
    writer = FrameWriter(out)
    bar = Progress(tcfg["t_end"]) if progress else None
    last = None
    try:
        if static:
            state = problem.solve_static(load_steps=10, initial=x0, progress=bar)
            writer.write(shell, state)
            last = state
            summary["record"] = state.record.summary()
        else:
            every = tcfg["every"] or tcfg["dt"]
            for state in problem.simulate(
                tcfg["t_end"],
                tcfg["dt"],
                every=every,
                initial=x0,
                integrator=tcfg["integrator"],
                rho_inf=tcfg["rho_inf"],
                progress=bar,
            ):
                writer.write(shell, state)
                last = state
                summary.update(
                    frames=len(writer.entries),
                    t=state.t,
                    energies=state.energies,
                    metrics=_metrics(shell, state),
                    steps=len(state.record.steps),
                    newton_iterations=state.record.iterations,
                    wall_seconds=time.perf_counter() - start,
                )
                write_summary(out, summary)
    except BaseException:
        summary["status"] = "failed"
        summary["wall_seconds"] = time.perf_counter() - start
        write_summary(out, summary)
        raise
    finally:
        if bar is not None:
            bar.close()
    summary.update(
        status="finished",
        frames=len(writer.entries),
        metrics=_metrics(shell, last),
        wall_seconds=time.perf_counter() - start,
    )
    if render:
        from .render import render_mesh

        title = f"{scenario.name} ({shell.grid.shape[0]} x {shell.grid.shape[1]}, {summary['discretization']})"
        render_mesh(
            read_frame(out),
            out / "final.png",
            camera=scenario.render["camera"],
            table=scenario.render["table"],
            scalars=scenario.render["scalars"],
            title=f"{title}, " + ("at rest" if static else f"t = {last.t:g}"),
        )
        summary["picture"] = str(out / "final.png")
        if animate:
            summary["animation"] = str(animate_frames(out, scenario.render))
    write_summary(out, summary)
    return summary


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
    from .render import add_table, import_pyvista

    pv = import_pyvista()
    folder = Path(folder)
    frames = sorted((folder / "frames").glob("frame_*.vtu"))
    values = np.concatenate([np.asarray(pv.read(str(f)).point_data[scalars]) for f in frames[-1:]])
    hi = float(np.percentile(np.abs(values), 98)) or 1.0
    plotter = pv.Plotter(off_screen=True, window_size=[640, 512])
    plotter.set_background("white")
    path = folder / "animation.gif"
    plotter.open_gif(str(path), fps=10)
    mesh = pv.read(str(frames[0]))
    actor = plotter.add_mesh(mesh, scalars=scalars, cmap="coolwarm", clim=(-hi, hi), smooth_shading=True)
    if render_cfg.get("table"):
        add_table(plotter, render_cfg["table"])
    if render_cfg.get("camera"):
        plotter.camera_position = [tuple(c) for c in render_cfg["camera"]]
    else:
        plotter.view_isometric()
    for f in frames:
        new = pv.read(str(f))
        mesh.points = new.points
        mesh.point_data[scalars] = new.point_data[scalars]
        plotter.write_frame()
    del actor
    plotter.close()
    return path


def load_summary(folder):
    return json.loads((Path(folder) / "summary.json").read_text())
