"""A metric of a sweep against one swept parameter, one line per value of the other
parameters, as a PNG (matplotlib, off screen)."""

from __future__ import annotations

from pathlib import Path

from ..errors import StudyError
from ..scenarios.schema import did_you_mean
from .folder import METRICS, load_table

__all__ = ["plot_sweep"]


def plot_sweep(folder, x, y, out=None):
    """Plot metric ``y`` against swept field ``x`` for the finished points of the sweep in
    ``folder``; the other swept fields make one line per combination of their values. Writes
    ``out`` (default FOLDER/Y_vs_X.png) and returns its path."""
    table = load_table(folder)
    import json

    definition = json.loads((Path(folder) / "sweep.json").read_text())
    fields = [p["field"] for p in definition["parameters"]]
    if x not in fields:
        raise StudyError(f"--x {x!r} is not a swept field{did_you_mean(x, fields)}; swept: {', '.join(fields)}")
    if y not in METRICS:
        raise StudyError(f"--y {y!r} is not a metric{did_you_mean(y, METRICS)}; metrics: {', '.join(METRICS)}")
    done = table[table["status"] == "finished"]
    if done.empty:
        raise StudyError(f"sweep {str(folder)!r} has no finished point to plot")
    if done[y].isna().all():
        raise StudyError(f"metric {y!r} is not defined for the runs of this sweep (all NaN); choose another --y")
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in done[x])
    order = [v for v in dict.fromkeys(done[x])]
    others = [f for f in fields if f != x]

    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.4), dpi=120)
    groups = done.groupby(others, sort=False) if others else [((), done)]
    for key, group in groups:
        key = key if isinstance(key, tuple) else (key,)
        group = group.sort_values(x) if numeric else group.set_index(x).loc[[v for v in order if v in set(group[x])]]
        xs = group[x] if numeric else [order.index(v) for v in group.index]
        label = ", ".join(f"{f} = {v}" for f, v in zip(others, key)) or None
        ax.plot(list(xs), list(group[y]), marker="o", label=label)
    if not numeric:
        ax.set_xticks(range(len(order)), [str(v) for v in order])
    ax.set_xlabel(x)
    ax.set_ylabel(y.replace("_", " "))
    failed = int((table["status"] != "finished").sum())
    title = f"{definition['scenario']['name']}: {y.replace('_', ' ')} against {x}"
    ax.set_title(title + (f" ({failed} failed point{'s' * (failed != 1)} left out)" if failed else ""))
    ax.grid(True, alpha=0.3)
    if others:
        ax.legend(fontsize="small")
    out = Path(out) if out is not None else Path(folder) / f"{y}_vs_{x}.png"
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)
    return out
