"""A Dask worker preload (``distributed.worker.preload``): the modules of a run are imported in
a background thread as the worker starts, so that the first point does not wait for them
(about 1 s of a fresh worker's first run), while the worker registers with its scheduler.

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
    try:
        import matplotlib

        matplotlib.use("Agg", force=False)  # as cosserat_fem.plots does, before pyplot
        import matplotlib.pyplot  # noqa: F401  (plots.png at the end of every point)
    except Exception:
        pass
    for name in MODULES:
        try:
            importlib.import_module(name)
        except Exception:  # the point's own import reports it, with its traceback
            return


def dask_setup(worker=None):
    """Called by the worker at its start: the imports run beside its registration."""
    threading.Thread(target=_import_all, name="cosserat-preload", daemon=True).start()
