"""plots.png of a run folder (matplotlib, no display): for a simulation the energies (kinetic,
elastic, external work, dissipated, balance), the step size dt and the Newton iterations per step
against time; for a static solve the residual history of every Newton iteration with the load
factor it was taken at. Reads summary.json and history.json (written by the runner)."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np

from .errors import RenderError

__all__ = ["plot_run", "is_run_folder", "read_history"]


def is_run_folder(folder):
    """Whether ``folder`` holds a run (a summary.json written by `cosserat-fem run`)."""
    path = Path(folder) / "summary.json"
    if not path.is_file():
        return False
    try:
        return "mode" in json.loads(path.read_text())
    except (OSError, ValueError):
        return False


def read_history(folder):
    """history.json of a run folder as a dict (steps, frames, static), empty if there is none."""
    path = Path(folder) / "history.json"
    if not path.exists():
        return {}
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise RenderError(f"{path} cannot be read ({exc}); rerun the run with --overwrite") from None


def plot_run(folder, path=None, *, summary=None):
    """Write ``folder/plots.png`` (or ``path``) for the run in ``folder``; returns the path.
    summary: the run's summary dict (default: its summary.json; the runner passes it, so that
    summary.json says "finished" only once every file of the run is written). RenderError if the
    folder is not a run or has no history to plot."""
    folder = Path(folder)
    if summary is None and not is_run_folder(folder):
        raise RenderError(
            f"{str(folder)!r} is not a run folder (no summary.json from `cosserat-fem run`); "
            "give the --out folder of a run"
        )
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    if summary is None:
        summary = json.loads((folder / "summary.json").read_text())
    history = read_history(folder)
    path = folder / "plots.png" if path is None else Path(path)
    nodes = summary["nodes"]
    grid = " x ".join(str(n) for n in nodes) + (" nodes" if len(nodes) == 1 else "")  # a triangle mesh: a count
    title = f"{summary['scenario']} ({grid}, {summary['discretization']})"
    if summary["mode"] == "static":
        fig = _static(plt, history.get("static", []), title)
    else:
        fig = _dynamic(plt, history, title)
    with warnings.catch_warnings():  # a flat curve (one dt, constant iterations): matplotlib widens it itself
        warnings.filterwarnings("ignore", message="Attempting to set identical low and high")
        fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _dynamic(plt, history, title):
    frames = history.get("frames", [])
    steps = history.get("steps", [])
    if not frames and not steps:
        raise RenderError("the run has no history to plot (history.json is missing or empty): rerun it")
    fig, (ax_e, ax_dt, ax_n) = plt.subplots(3, 1, figsize=(9, 9), sharex=True, constrained_layout=True)
    fig.suptitle(title)
    if frames:
        t = np.array([f["t"] for f in frames])
        for key, style in (
            ("kinetic", "-"),
            ("elastic", "-"),
            ("external_work", "--"),
            ("dissipated", "-."),
            ("balance", ":"),
        ):
            ax_e.plot(t, [f["energies"][key] for f in frames], style, marker=".", label=key.replace("_", " "))
        ax_e.legend(loc="best", fontsize="small", ncol=3)
    ax_e.set_ylabel("energy [E]")
    ax_e.set_title("energies (balance = kinetic + elastic - external work + dissipated: constant if exact)", fontsize=9)
    if steps:
        s = np.array([[st[0], st[1], st[2], st[3]] for st in steps], dtype=float)
        ok = s[:, 3] > 0
        ax_dt.semilogy(s[ok, 0], s[ok, 1], ".-", label="accepted")
        if (~ok).any():
            ax_dt.semilogy(s[~ok, 0], s[~ok, 1], "rx", label="cut back")
        ax_dt.legend(loc="best", fontsize="small")
        ax_n.plot(s[ok, 0], s[ok, 2], ".", label="accepted")
        if (~ok).any():
            ax_n.plot(s[~ok, 0], s[~ok, 2], "rx", label="failed attempt")
    ax_dt.set_ylabel("time step dt [T]")
    ax_n.set_ylabel("Newton iterations")
    ax_n.set_xlabel("time t [T]")
    for ax in (ax_e, ax_dt, ax_n):
        ax.grid(alpha=0.3)
    return fig


def _static(plt, steps, title):
    if not steps:
        raise RenderError("the static run has no residual history to plot (history.json is missing): rerun it")
    fig, ax = plt.subplots(figsize=(9, 5), constrained_layout=True)
    fig.suptitle(title)
    k = 0
    twin = ax.twinx()
    for st in steps:
        res = np.asarray(st["residuals"], dtype=float)
        it = np.arange(k, k + res.size)
        ax.semilogy(it, np.maximum(res, 1e-300), ".-", color="C0" if st["converged"] else "C3", lw=1)
        twin.plot([k, k + max(res.size - 1, 0)], [st["load_factor"]] * 2, color="C1", lw=2)
        k += res.size
    ax.set_xlabel("Newton iteration (all load steps in order; red: a step that did not converge)")
    ax.set_ylabel("relative residual")
    twin.set_ylabel("load factor", color="C1")
    twin.set_ylim(0, 1.05)
    ax.grid(alpha=0.3)
    return fig
