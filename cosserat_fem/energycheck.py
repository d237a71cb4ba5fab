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

Not counted as put in: the work of supports or obstacles that move (their reactions are not
external forces here), so a driven run can drift without a fault of the integrator.
"""

from __future__ import annotations

import math

__all__ = ["energy_drift", "energy_floor"]


def energy_floor(shell, t_end):
    """The energy below which a drift is round-off [energy]: the one of simulate's per-step test,
    1e-12 x mass x (body size / t_end)^2."""
    from .static import body_size

    return 1e-12 * float(shell.mass) * (body_size(shell) / float(t_end)) ** 2


def energy_drift(frames, tolerance=0.1, floor=0.0):
    """The energy balance's drift over ``frames`` (dicts with ``t`` and ``energies``: kinetic,
    elastic, external_work, dissipated, balance [energy], in time order).

    Returns a dict: ``drift`` (the balance now minus at the first frame), ``supplied`` (the
    first frame's |balance| plus the largest external work reached), ``ratio`` (drift /
    supplied), ``ok`` (drift <= tolerance x supplied + floor), ``first_t`` (the first frame time
    at which it failed, or None); or None when there are fewer than two frames. floor: an
    absolute energy below which a drift is round-off (:func:`energy_floor`)."""
    frames = [f for f in frames if isinstance(f, dict) and isinstance(f.get("energies"), dict)]
    if len(frames) < 2:
        return None
    start = float(frames[0]["energies"]["balance"])
    # round-off: a run at rest under no load has supplied 0 and a drift of 1e-16
    size = max(
        sum(abs(float(f["energies"][k])) for k in ("kinetic", "elastic", "external_work", "dissipated")) for f in frames
    )
    floor = max(float(floor), 1e-9 * size)
    work = -math.inf
    first_t = None
    for f in frames:
        e = f["energies"]
        work = max(work, float(e["external_work"]))
        supplied = abs(start) + max(work, 0.0)
        drift = float(e["balance"]) - start
        if first_t is None and drift > tolerance * supplied + floor:
            first_t = float(f["t"])
    ratio = drift / supplied if supplied > 0 else (math.inf if drift > 0 else 0.0)
    return {
        "drift": drift,
        "supplied": supplied,
        "ratio": ratio,
        "ok": first_t is None,
        "first_t": first_t,
        "tolerance": float(tolerance),
    }
