"""Calibration of one scenario field against a measured metric: a bracketing search, guided by
a monotone surrogate, whose evaluations run as sweep points in parallel (one sweep per round,
in ``OUT/round-NN``, so that a calibration started again reuses every finished evaluation).

Each round evaluates ``per_round`` values of the field (the workers of the cluster, at least
2): the first round spreads them over the bounds; the next ones place them around the root of
a monotone piecewise-cubic interpolant (PCHIP) of ``metric - target`` through the evaluations,
a 2 (per_round + 1)-th of the current bracket apart, or closer: the group spans twice the
distance the root estimate moved in the last round on either side (down to half the
tolerance), so that as the surrogate converges the bracket shrinks to that size; a round that
shrinks the bracket less than twofold is followed by one that divides it evenly (plain
bracketing: never worse than (per_round + 1) per round).
"""

from __future__ import annotations

import json
import math
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import StudyError
from ..output import atomic_write_text
from ..scenarios import Scenario, load_scenario
from ..scenarios.schema import did_you_mean
from .cluster import client_for, require_study
from .folder import METRICS, is_sweep
from .sweep import sweep

__all__ = ["calibrate", "Calibration"]


@dataclass
class Calibration:
    """value: the fitted field value (the surrogate's root in the final bracket); bracket: (low,
    high) values of the field between which ``metric - target`` changes sign; evaluations: every
    evaluation as {value, metric, status, round}; converged: the bracket is within rtol."""

    field: str
    metric: str
    target: float
    value: float
    bracket: tuple
    evaluations: list = field(default_factory=list)
    rounds: int = 0
    converged: bool = False
    monotone: bool = True

    def summary(self):
        lo, hi = self.bracket
        ok = sum(e["status"] == "finished" for e in self.evaluations)
        return (
            f"{self.field} = {self.value:.6g} (bracket [{lo:.6g}, {hi:.6g}], {100 * (hi - lo) / abs(self.value):.2g} % wide) "
            f"reproduces {self.metric} = {self.target:.6g}; {len(self.evaluations)} evaluations ({ok} finished) "
            f"in {self.rounds} rounds" + ("" if self.converged else "; NOT converged (raise max_rounds)")
        )


def calibrate(
    scenario,
    field,
    bounds,
    metric,
    target,
    *,
    out,
    per_round=None,
    rtol=1e-3,
    max_rounds=10,
    scale="linear",
    scheduler=None,
    workers=None,
    threads=None,
    overwrite=False,
    progress=True,
    stream=None,
    timeout=10.0,
    values_of=None,
    **run,
):
    """Find the value of ``field`` in ``bounds`` = (low, high) at which the sweep metric
    ``metric`` of ``scenario`` equals ``target``; evaluations run as sweep points (``run``:
    static, t_end, dt, discretization, checkpoint_every as for :func:`sweep`). scale: "linear"
    or "log" (search in log(value); the bounds must be > 0). Stops when the bracket is narrower
    than ``rtol`` times the value, or after ``max_rounds`` rounds. values_of: a callable from the
    searched number to what the field is set to (default the number itself; e.g. a triple that
    keeps a material's ratios). Returns a :class:`Calibration`."""
    require_study()  # before any folder is made
    base = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    if metric not in METRICS:
        raise StudyError(
            f"metric {metric!r} is not known{did_you_mean(metric, METRICS)}; metrics: {', '.join(METRICS)}"
        )
    target = _finite("target", target)
    lo, hi = _bounds(bounds, scale)
    if not (isinstance(rtol, (int, float)) and 0 < rtol < 1):
        raise StudyError(f"rtol must be a number in (0, 1), got {rtol!r}")
    if not (isinstance(max_rounds, int) and max_rounds >= 1):
        raise StudyError(f"max_rounds must be a whole number >= 1, got {max_rounds!r}")
    to_u, to_p = (math.log, math.exp) if scale == "log" else (float, float)
    out = Path(out)
    definition = {
        "field": field,
        "bounds": [lo, hi],
        "metric": metric,
        "target": target,
        "scale": scale,
        "rtol": rtol,
        "scenario": json.loads(json.dumps(base.raw, default=str)),
    }
    _prepare(out, definition, overwrite)
    evals = []
    with client_for(scheduler, workers=workers, threads=threads, timeout=timeout) as (client, _, _dash):
        k = per_round or max(2, len(client.scheduler_info().get("workers", {})))
        if not (isinstance(k, int) and k >= 2):
            raise StudyError(f"per_round must be a whole number >= 2, got {per_round!r}")
        definition["per_round"] = k
        atomic_write_text(out / "calibration.json", json.dumps(definition, indent=2))

        def evaluate(values, round_):
            result = sweep(
                base,
                {field: values if values_of is None else [values_of(v) for v in values]},
                mode="zip",
                out=out / f"round-{round_:02d}",
                scheduler=client,
                threads=threads,
                progress=progress,
                stream=stream,
                **run,
            )
            table = result.table
            for value, status, m, err in zip(values, table["status"], table[metric], table["error"]):
                evals.append(
                    {
                        "value": value,
                        "u": to_u(value),
                        "metric": float(m),
                        "status": status,
                        "error": err,
                        "round": round_,
                    }
                )

        inner = [to_p(float(u)) for u in np.linspace(to_u(lo), to_u(hi), k)[1:-1]]
        evaluate([lo, *inner, hi], 0)
        (a, b), monotone = _bracket(evals, target, field, metric, lo, hi)
        rounds, plain, previous = 1, False, None
        while rounds < max_rounds and not _narrow(a, b, to_p, rtol, evals, target):
            w = b - a
            r = _root(evals, target, a, b)
            if plain:
                us = [a + w * j / (k + 1) for j in range(1, k + 1)]
            else:
                h = w / (2 * (k + 1))
                if previous is not None:
                    # the estimate moved by |r - previous| in the last round: a group spanning
                    # twice that on either side brackets the root, down to half the tolerance
                    tol = abs(to_u(to_p(r) * (1 + rtol)) - r)
                    h = min(h, max(4 * abs(r - previous) / (k - 1), tol / 2, 1e-12 * (abs(r) + w)))
                us = [r + (j - (k - 1) / 2) * h for j in range(k)]
                shift = max(0.0, (a + h / 2) - us[0]) - max(0.0, us[-1] - (b - h / 2))  # keep the group inside
                us = [u + shift for u in us]
            evaluate([to_p(u) for u in us], rounds)
            rounds += 1
            (a2, b2), monotone2 = _bracket(evals, target, field, metric, lo, hi)
            plain = (b2 - a2) > w / 2
            previous = None if plain else r
            (a, b), monotone = (a2, b2), monotone and monotone2
    value = to_p(_root(evals, target, a, b))
    return Calibration(
        field=field,
        metric=metric,
        target=target,
        value=value,
        bracket=(to_p(a), to_p(b)),
        evaluations=[{k_: e[k_] for k_ in ("value", "metric", "status", "error", "round")} for e in evals],
        rounds=rounds,
        converged=_narrow(a, b, to_p, rtol, evals, target),
        monotone=monotone,
    )


def _finite(name, value):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise StudyError(f"{name} must be a finite number, got {value!r}")
    return float(value)


def _bounds(bounds, scale):
    if scale not in ("linear", "log"):
        raise StudyError(f"scale = {scale!r} is not known; choose 'linear' or 'log'")
    if not (isinstance(bounds, (list, tuple)) and len(bounds) == 2):
        raise StudyError(f"bounds must be (low, high), two numbers, got {bounds!r}")
    lo, hi = (_finite("a bound", b) for b in bounds)
    if not lo < hi:
        raise StudyError(f"bounds must be (low, high) with low < high, got {bounds!r}")
    if scale == "log" and lo <= 0:
        raise StudyError(f"a log-scale search needs bounds > 0, got {bounds!r}; use scale='linear'")
    return lo, hi


def _prepare(out, definition, overwrite):
    path = out / "calibration.json"
    if out.is_dir() and any(out.iterdir()):
        if not path.is_file():
            raise StudyError(f"folder {str(out)!r} is not empty and holds no calibration.json; choose another --out")
        saved = {k: v for k, v in json.loads(path.read_text()).items() if k != "per_round"}
        if saved != definition and not overwrite:
            differ = sorted(k for k in set(saved) | set(definition) if saved.get(k) != definition.get(k))
            raise StudyError(
                f"calibration folder {str(out)!r} was made by a different calibration ({', '.join(differ)} differ); "
                "use --overwrite to replace it, or another --out"
            )
        if overwrite:
            for sub in out.glob("round-*"):
                if is_sweep(sub):
                    shutil.rmtree(sub)
    out.mkdir(parents=True, exist_ok=True)


def _finished(evals):
    ok = sorted((e["u"], e["metric"]) for e in evals if e["status"] == "finished" and math.isfinite(e["metric"]))
    us, ms = [], []
    for u, m in ok:  # one value per u (a repeated evaluation gives the same metric)
        if not us or u > us[-1]:
            us.append(u)
            ms.append(m)
    return np.array(us), np.array(ms)


def _bracket(evals, target, field, metric, lo, hi):
    """The first adjacent pair of finished evaluations across which metric - target changes
    sign (u values), and whether there is only one such pair (monotone in the range)."""
    us, ms = _finished(evals)
    if len(us) < 2:
        raise StudyError(f"calibration of {field}: fewer than two evaluations finished; see the round folders' errors")
    g = ms - target
    exact = np.flatnonzero(g == 0)
    if exact.size:
        u = us[exact[0]]
        return (u, u), True
    changes = np.flatnonzero(np.sign(g[:-1]) != np.sign(g[1:]))
    if not changes.size:
        raise StudyError(
            f"{metric} goes from {ms.min():.6g} to {ms.max():.6g} over {field} in [{lo:g}, {hi:g}]; the target "
            f"{target:.6g} is outside: widen the bounds"
        )
    i = changes[0]
    return (us[i], us[i + 1]), changes.size == 1


def _root(evals, target, a, b):
    """The root in [a, b] of the monotone (PCHIP) interpolant of metric - target through the
    finished evaluations."""
    if a == b:
        return a
    from scipy.interpolate import PchipInterpolator
    from scipy.optimize import brentq

    us, ms = _finished(evals)
    f = PchipInterpolator(us, ms - target)
    ga, gb = f(a), f(b)
    if ga == 0:
        return a
    if gb == 0 or np.sign(ga) == np.sign(gb):
        return 0.5 * (a + b) if gb != 0 else b
    return float(brentq(f, a, b, xtol=1e-14 * max(1.0, abs(a) + abs(b))))


def _narrow(a, b, to_p, rtol, evals, target):
    pa, pb = to_p(a), to_p(b)
    return abs(pb - pa) <= rtol * max(abs(pa), abs(pb))
