"""A sweep folder on disk: ``sweep.json`` (the definition), ``points/NNNN/`` (one ordinary run
folder per point) and ``results.parquet`` / ``results.csv`` (one row per point).

Everything here is JSON or a table: nothing is unpickled from a folder.
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

from ..errors import StudyError
from ..output import atomic_write_text
from .spec import column_value

__all__ = ["SweepFolder", "is_sweep", "row_of", "METRICS", "load_table"]

DEFINITION = "sweep.json"
KIND = "cosserat-fem sweep"
#: the table's metric columns, from a run's summary.json (NaN where a run does not define one)
METRICS = (
    "elastic_energy",
    "kinetic_energy",
    "lowest_point",
    "highest_point",
    "area",
    "rest_area",
    "drape_coefficient",
    "t",
    "steps",
    "newton_iterations",
    "wall_seconds",
    "energy_drift_ratio",
)
_COMPARED = ("scenario", "parameters", "mode", "run")


def is_sweep(folder):
    """Whether ``folder`` holds a sweep (its sweep.json)."""
    path = Path(folder) / DEFINITION
    if not path.is_file():
        return False
    try:
        return json.loads(path.read_text()).get("kind") == KIND
    except (OSError, ValueError, AttributeError):
        return False


def row_of(summary):
    """A table row's run part from a run's summary dict: status, error and the metrics
    (plain numbers; NaN where absent)."""
    metrics = summary.get("metrics") or {}
    energies = summary.get("energies") or {}
    values = {
        "elastic_energy": metrics.get("elastic_energy"),
        "kinetic_energy": energies.get("kinetic"),
        "lowest_point": metrics.get("lowest_point"),
        "highest_point": metrics.get("highest_point"),
        "area": metrics.get("area"),
        "rest_area": metrics.get("rest_area"),
        "drape_coefficient": metrics.get("drape_coefficient"),
        "t": summary.get("t"),
        "steps": summary.get("steps"),
        "newton_iterations": summary.get("newton_iterations"),
        "wall_seconds": summary.get("wall_seconds"),
        # the energy balance's growth over the energy put in (cosserat_fem/energycheck.py)
        "energy_drift_ratio": (summary.get("energy_check") or {}).get("ratio"),
    }
    row = {"status": str(summary.get("status", "missing")), "error": str(summary.get("error", ""))}
    for key in METRICS:
        value = values[key]
        row[key] = float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else math.nan
    return row


class SweepFolder:
    """The folder of one sweep. :meth:`prepare` makes it, or checks that an existing one was
    made by the same definition (resume), or replaces it (``overwrite``)."""

    def __init__(self, path, definition):
        self.path = Path(path)
        self.definition = definition

    @classmethod
    def prepare(cls, path, definition, *, overwrite=False):
        path = Path(path)
        if path.exists() and not path.is_dir():
            raise StudyError(f"sweep folder {str(path)!r} is a file; choose another --out")
        if path.is_dir() and any(path.iterdir()):
            if not is_sweep(path):
                raise StudyError(
                    f"folder {str(path)!r} is not empty and holds no {DEFINITION} (it is not a sweep folder); "
                    "choose another --out"
                )
            saved = json.loads((path / DEFINITION).read_text())
            differ = [k for k in _COMPARED if saved.get(k) != definition.get(k)]
            if differ and not overwrite:
                raise StudyError(
                    f"sweep folder {str(path)!r} was made by a different {' and '.join(_describe(k) for k in differ)}"
                    f" ({_difference(saved, definition, differ)}); use --overwrite to replace it, or another --out"
                )
            if overwrite:
                cls._clear(path)
        path.mkdir(parents=True, exist_ok=True)
        (path / "points").mkdir(exist_ok=True)
        atomic_write_text(path / DEFINITION, json.dumps(definition, indent=2))
        return cls(path, definition)

    @staticmethod
    def _clear(path):
        """Remove what a sweep writes (its points' run folders, tables, definition), nothing else."""
        shutil.rmtree(path / "points", ignore_errors=True)
        for name in (DEFINITION, "results.parquet", "results.csv"):
            (path / name).unlink(missing_ok=True)

    def discard(self, remove_folder=True):
        """Remove what :meth:`prepare` wrote (a sweep that could not start), and with
        ``remove_folder`` the folder itself if nothing else is in it."""
        self._clear(self.path)
        if remove_folder:
            try:
                self.path.rmdir()
            except OSError:
                pass

    def point_folder(self, index):
        return self.path / self.definition["points"][index]["folder"]

    def saved_summary(self, index):
        """The point's summary.json as a dict, or None (not started, or unreadable)."""
        try:
            return json.loads((self.point_folder(index) / "summary.json").read_text())
        except (OSError, ValueError):
            return None

    def write_table(self, rows):
        """results.parquet and results.csv from {index: run row}; returns the DataFrame."""
        import pandas as pd

        records = []
        for point in self.definition["points"]:
            i = point["index"]
            run = rows.get(i) or {"status": "pending", "error": "", **{k: math.nan for k in METRICS}}
            record = {"point": i}
            record.update({f: column_value(v) for f, v in point["parameters"].items()})
            record.update(run)
            record["folder"] = point["folder"]
            records.append(record)
        table = pd.DataFrame.from_records(records)
        table.to_csv(self.path / "results.csv.tmp", index=False)
        (self.path / "results.csv.tmp").replace(self.path / "results.csv")
        try:
            table.to_parquet(self.path / "results.parquet.tmp", index=False)
            (self.path / "results.parquet.tmp").replace(self.path / "results.parquet")
        except ImportError:  # pyarrow missing: the CSV is the table
            pass
        return table


def load_table(folder):
    """The results table of a sweep folder (Parquet, else CSV) as a DataFrame."""
    import pandas as pd

    folder = Path(folder)
    if not is_sweep(folder):
        raise StudyError(
            f"{str(folder)!r} is not a sweep folder (it has no {DEFINITION}); give a folder that sweep wrote"
        )
    try:
        return pd.read_parquet(folder / "results.parquet")
    except (ImportError, OSError, ValueError):
        pass
    try:
        return pd.read_csv(folder / "results.csv")
    except OSError:
        raise StudyError(
            f"sweep folder {str(folder)!r} has no results table yet (results.csv); run the sweep"
        ) from None


def _describe(key):
    return {"scenario": "scenario", "parameters": "set of parameters", "mode": "mode", "run": "run settings"}[key]


def _difference(saved, new, keys):
    parts = []
    for k in keys:
        if k == "scenario":
            a, b = saved.get(k, {}).get("name"), new[k].get("name")
            parts.append(f"scenario {a!r} then, {b!r} now" if a != b else f"the contents of scenario {a!r} changed")
        elif k == "parameters":
            parts.append(f"parameters {_fields(saved.get(k))} then, {_fields(new[k])} now")
        else:
            parts.append(f"{k} {saved.get(k)!r} then, {new[k]!r} now")
    return "; ".join(parts)


def _fields(params):
    return ", ".join(f"{p['field']}={p['values']}" for p in params or [])
