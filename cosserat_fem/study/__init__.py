"""Studies at scale: parameter sweeps of a scenario on Dask (one run folder per point, one
table of every point's metrics), plots of a sweep, and calibration of one parameter against a
measured metric by a search whose evaluations run as sweep points. Needs the ``study`` extra
(dask.distributed, pandas, pyarrow). See docs/sweeps.md."""

from .calibrate import Calibration, calibrate
from .folder import is_sweep, load_table
from .plot import plot_sweep
from .spec import parse_set
from .sweep import SweepResult, sweep

__all__ = ["sweep", "SweepResult", "calibrate", "Calibration", "plot_sweep", "load_table", "is_sweep", "parse_set"]
