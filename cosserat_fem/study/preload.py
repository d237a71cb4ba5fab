"""A Dask worker preload (``distributed.worker.preload``): as the worker starts, a background
thread imports the modules of a run, loads the compiled element kernel from numba's cache (one
tiny assembly) and draws one figure off-screen (matplotlib's fonts), so that a fresh worker's
first point does not wait for them (about 2 s, measured against its later points), while the
worker registers with its scheduler.

The sweep's LocalCluster uses it; on an existing cluster, start the workers with
``dask worker ... --preload cosserat_fem.study.preload`` (docs/sweeps.md).
"""

from __future__ import annotations

import importlib
import threading

#: what a point imports before and during its first run
MODULES = (
    "cosserat_fem.study.worker",
    "cosserat_fem.run",
    "cosserat_fem.scenarios",
    "cosserat_fem.plots",
    "cosserat_fem.fem.numbakernels",
)


def _import_all():
    for name in MODULES:
        try:
            importlib.import_module(name)
        except Exception:  # the point's own import reports it, with its traceback
            return
    try:
        import numpy as np

        import cosserat_fem as cf

        shell = cf.Shell(cf.rectangle((0, 1), (0, 1), nodes=(3, 3)), cf.Material(1.0, 1.0))
        shell.assemble(shell.rest_dofs + 1e-3 * np.arange(shell.dof_count), kind="exact")
        shell.assemble(shell.rest_dofs, kind=None)
    except Exception:
        pass
    try:  # the object API, not pyplot (whose global state a point's thread may be using)
        import io

        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        figure = Figure(figsize=(2, 2))
        FigureCanvasAgg(figure)
        axes = figure.add_subplot()
        axes.plot([0, 1], [0, 1], label="t")
        axes.set_xlabel("t")
        axes.legend()
        figure.savefig(io.BytesIO(), format="png")
    except Exception:
        pass


def dask_setup(worker=None):
    """Called by the worker at its start: the imports run beside its registration."""
    threading.Thread(target=_import_all, name="cosserat-preload", daemon=True).start()
