"""Whether a run created energy from nothing: the drift of its energy balance against the
energy put in.

The balance, kinetic + stored - external work + dissipated, is constant for an exact motion.
Each step of :func:`~cosserat_fem.dynamics.simulate` is checked against the energy of the run
so far (``energy_tolerance``), so a step that creates energy at once is cut back. That test
cannot see a slow creep: an energy that grows by a few per cent a step grows the scale it is
measured against. This one measures the whole run: the balance's growth since the first frame
against the energy put in, the first frame's energy plus the largest external work reached by
then. Measured (2026-12-17): ``flag-si`` on 11 x 16 nodes with the average-acceleration rule
(a stiff membrane turning fast in the wind) reached 20 J of kinetic energy by t = 1.5 s, a
balance of 54 J against at most 0.14 J put in by the wind, while every step passed its own test;
with generalized-alpha (rho_inf 0.8) the balance stayed at -0.03 J (its dissipation).

Not counted as put in: the work of obstacles that move (their contact forces are not external
forces here), so a driven run can drift without a fault of the integrator; such a run is marked
``driven``.
"""

from __future__ import annotations

import math

__all__ = ["energy_drift", "energy_floor"]


def energy_floor(shell, t_end):
    """The energy below which a drift is round-off [energy], in simulate's per-step test and in
    this one: 1e-12 of the kinetic energy of crossing the body's size in t_end, 1e-12 x mass x
    (body size / t_end)^2."""
    from .static import body_size

    return 1e-12 * float(shell.mass) * (body_size(shell) / float(t_end)) ** 2


def energy_drift(frames, tolerance=0.1, floor=0.0, driven=False):
    """The energy balance's drift over ``frames`` (dicts with ``t`` and ``energies``: kinetic,
    elastic, external_work, dissipated, balance [energy], in time order).

    Returns a dict, or None when there are fewer than two frames:
    - ``drift``: the largest growth of the balance since the first frame, and ``at``: its time;
    - ``supplied``: the energy put in by then, the first frame's |balance| plus the largest
      external work reached;
    - ``ratio``: drift / supplied (None when nothing was put in);
    - ``ok``: whether the drift stayed within tolerance x supplied + floor at every frame (False
      when an energy is NaN or infinite); ``first_t``: the first frame time it did not;
    - ``driven``: as given, True when obstacles move (their work is not counted as put in, so the
      verdict is not the integrator's alone).
    floor: an absolute energy below which a drift is round-off (:func:`energy_floor`); a drift
    below 1e-9 of the largest energy seen so far is round-off too."""
    keys = ("kinetic", "elastic", "external_work", "dissipated", "balance")
    frames = [f for f in frames if isinstance(f, dict) and isinstance(f.get("energies"), dict)]
    if len(frames) < 2:
        return None
    start = None
    work, size = -math.inf, 0.0
    first_t, worst, at, supplied_then, finite = None, -math.inf, None, 0.0, True
    for f in frames:
        e = f["energies"]
        values = [float(e.get(k, math.nan)) for k in keys]
        if not all(math.isfinite(v) for v in values):
            finite = False
            first_t = float(f["t"]) if first_t is None else first_t
            break
        kinetic, elastic, external, dissipated, balance = values
        start = balance if start is None else start
        work = max(work, external)
        size = max(size, abs(kinetic) + abs(elastic) + abs(external) + abs(dissipated))
        supplied = abs(start) + max(work, 0.0)
        drift = balance - start
        if drift > worst:
            worst, at, supplied_then = drift, float(f["t"]), supplied
        if first_t is None and drift > tolerance * supplied + max(float(floor), 1e-9 * size):
            first_t = float(f["t"])
    return {
        "drift": worst if finite else None,
        "at": at if finite else None,
        "supplied": supplied_then,
        "ratio": (worst / supplied_then) if finite and supplied_then > 0 else None,
        "ok": first_t is None,
        "first_t": first_t,
        "finite": finite,
        "tolerance": float(tolerance),
        "driven": bool(driven),
    }
