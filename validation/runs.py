"""Scenario runs shared by the checks, cached per (scenario, grid, discretisation, phi).

Dynamic runs start from the scenario's initial state and stop at an early time, while the motion
is still deterministic (before flutter or folds that depend on round-off). Time steps: FEM and
the conservative FD variant use Newmark (second order, unconditionally stable) with
``dt_newmark``; the paper-force variants use the paper's semi-implicit step (first order, stable
only for dt below ~h / c, c the membrane wave speed, ``cosserat_fem.fd.semi_implicit``) with the
much smaller ``dt_semi``, so that its time error stays below its space error.
Failures are kept (with the message), never skipped.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import cosserat_fem as cf
from cosserat_fem.scenarios import load_scenario

from .common import SplineSurface, Timer, fem_dofs_like, integrator_for


class Run:
    """The outcome of one run: shell, problem, states (output times), seconds, error or None."""

    def __init__(self, key):
        self.key = key
        self.shell = self.problem = None
        self.states = []
        self.seconds = 0.0
        self.error = None

    @property
    def final(self):
        return self.states[-1] if self.states else None

    def describe(self):
        name, n, disc, phi, t_end = self.key[:5]
        xi = self.key[6] if len(self.key) > 6 else None
        return f"{name} {n}x{n} {disc}{'' if phi is None else f' phi={phi}'}{'' if xi is None else f' xi={xi:g}'} to t={t_end}"


#: scenarios of the validation suite that are not built in (variants of the paper's), by name
VALIDATION_SCENARIOS = {
    name: Path(__file__).parent / "scenarios" / f"{name}.toml" for name in ("flag-pole", "folds-patch", "creases-patch")
}


def scenario(name):
    """The suite's scenario ``name``: built in, or one of :data:`VALIDATION_SCENARIOS`."""
    return load_scenario(VALIDATION_SCENARIOS.get(name, name))


def scenario_with(name, phi=None, xi=None):
    """:func:`scenario` with the coupling constant phi and/or the bending constant xi replaced
    when given (the scenario's simplified material otherwise)."""
    sc = scenario(name)
    if phi is not None or xi is not None:
        m = sc.raw["material"]
        sc.material = cf.Material(m["eta"], m["xi"] if xi is None else xi, m.get("phi", 0.0) if phi is None else phi)
    return sc


class Runner:
    def __init__(self, *, dt_newmark, dt_semi, log=print, progress=False):
        self.dt_newmark, self.dt_semi = dt_newmark, dt_semi
        self.cache = {}
        self.log = log
        self.progress = progress  # a progress display for every run (cosserat_fem.progress)

    def _bar(self, t_end, label):
        from cosserat_fem.progress import Progress

        return Progress(t_end, label=label, interval=10.0, last_line=False) if self.progress else None

    def dynamic(self, name, n, disc, t_end, *, every=None, phi=None, xi=None):
        key = (name, n, disc, phi, t_end, every) + (() if xi is None else (xi,))
        if key in self.cache:
            return self.cache[key]
        run = Run(key)
        sc = scenario_with(name, phi, xi)
        integrator = integrator_for(disc)
        dt = self.dt_semi if integrator == "semi-implicit" else self.dt_newmark
        with Timer() as clock:
            try:
                run.shell, run.problem, x0 = sc.build(nodes=(n, n), discretization=disc, support="held")
                bar = self._bar(t_end, run.describe())
                gen = run.problem.simulate(
                    t_end, dt, every=every or t_end / 8, initial=x0, integrator=integrator, progress=bar
                )
                try:
                    for state in gen:
                        run.states.append(state)
                        if not np.all(np.isfinite(state.dofs)):
                            raise FloatingPointError(f"non-finite positions at t = {state.t:.4g}")
                finally:
                    if bar is not None:
                        bar.close()
            except Exception as exc:  # kept and reported as FAIL
                t = run.states[-1].t if run.states else 0.0
                run.error = f"{type(exc).__name__} after t = {t:.4g}: {exc}"[:400]
        run.seconds = clock.seconds
        self.log(
            f"  run {run.describe()} dt={dt}: {run.seconds:.1f} s" + (f"  FAILED: {run.error}" if run.error else "")
        )
        self.cache[key] = run
        return run

    def static_drape(self, name, grids, disc):
        """Static rest states on refining grids by continuation: the conservative FD solution on
        the coarsest grid from the flat start (load stepping), each finer grid (and FEM on every
        grid) started from the bicubic spline of the previous FD solution. Returns {n: Run}."""
        out = {}
        sc = scenario(name)
        prev = None
        for n in grids:
            key = (name, n, disc, "static", None, None)
            if key in self.cache:
                out[n] = prev = self.cache[key]
                continue
            run = Run(key)
            with Timer() as clock:
                try:
                    fd = (
                        self.static_drape(name, [g for g in grids if g <= n], "fd:conservative")[n]
                        if disc != "fd:conservative"
                        else None
                    )
                    run.shell, run.problem, x0 = sc.build(nodes=(n, n), discretization=disc, support="held")
                    if disc == "fd:conservative":
                        if prev is None:
                            guess, steps = x0, 4
                        else:
                            guess = run.shell.interpolate(
                                SplineSurface(prev.shell.grid.a1, prev.shell.grid.a2, prev.final.x)
                            )
                            steps = 1
                    else:
                        if fd.error:
                            raise RuntimeError(f"no FD start: {fd.error}")
                        guess, steps = fem_dofs_like(run.shell, fd.shell, fd.final), 1
                    run.states.append(run.problem.solve_static(load_steps=steps, initial=guess))
                except Exception as exc:
                    run.error = f"{type(exc).__name__}: {exc}"[:400]
            run.seconds = clock.seconds
            self.log(
                f"  static {name} {n}x{n} {disc}: {run.seconds:.1f} s" + (f"  FAILED: {run.error}" if run.error else "")
            )
            self.cache[key] = out[n] = prev = run
        return out
