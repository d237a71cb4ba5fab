"""The Mainardi-Codazzi residual over time, and the effect of phi on folds and creases.

Codazzi: the residual of eq. 16 vanishes for every real surface, so for a discretisation it is a
consistency measure that must shrink as the mesh is refined (MODEL.md). The FEM surface is a
real (piecewise bicubic) surface, evaluated inside the elements, so its residual is round-off
(check: < 1e-10); the FD residual, from nodal difference quotients, must decrease from the
coarse to the fine grid. Measured as the RMS over
a 4x-refined parametric grid of the interior (15 % from the borders, where the paper variant's
differences are undefined), at every output time.

phi: the paper (Figures 4-5) says the coupling phi makes the mean curvature rise while the
Gaussian curvature stays. Measured by the integrals of |H| and |K| over the surface (rest-area
weights, trapezoidal rule on a 4x-refined grid) with phi = 0 and with the scenario's phi, at the
same time. Checks: int |H| rises (ratio > 1) and int |K| changes less than int |H|
(|ratio_K - 1| < |ratio_H - 1|), which is what "stays" can mean without a number from the paper.
"""

from __future__ import annotations

import numpy as np

from .common import Section, bound, failed
from .runs import scenario


def _refined(shell, per=4, band=0.0):
    """Sample coordinates refining every element ``per`` times, without a ``band`` (fraction
    of the side) along the borders."""
    s1, s2 = shell.grid.refined(per)
    if band:
        L1, L2 = s1[-1] - s1[0], s2[-1] - s2[0]
        s1 = s1[(s1 - s1[0] >= band * L1) & (s1[-1] - s1 >= band * L1)]
        s2 = s2[(s2 - s2[0] >= band * L2) & (s2[-1] - s2 >= band * L2)]
    return s1, s2


def codazzi_rms(shell, state):
    s1, s2 = _refined(shell, band=0.15)
    A1, A2 = np.meshgrid(s1, s2, indexing="ij")
    c = shell.geometry(state, A1, A2).codazzi
    return float(np.sqrt(np.nanmean(np.sum(c**2, axis=-1))))


def curvature_integrals(shell, state):
    s1, s2 = _refined(shell)
    A1, A2 = np.meshgrid(s1, s2, indexing="ij")
    geo = shell.geometry(state, A1, A2)
    w1 = np.gradient(s1) * 1.0
    w1[[0, -1]] = np.diff(s1)[[0, -1]] / 2
    w2 = np.gradient(s2) * 1.0
    w2[[0, -1]] = np.diff(s2)[[0, -1]] / 2
    W = np.outer(w1, w2)
    return float(np.nansum(np.abs(geo.H) * W)), float(np.nansum(np.abs(geo.K) * W))


def codazzi(runner, name, grids, t_end, every, out_dir, discs=("fem", "fd:paper", "fd:one-sided", "fd:conservative")):
    sec = Section("Mainardi-Codazzi residual over time")
    sec.add(__doc__.split("phi:")[0].strip(), "")
    series = {}
    rows = []
    for disc in discs:
        values = {}
        for n in grids:
            run = runner.dynamic(name, n, disc, t_end, every=every)
            if run.error:
                sec.checks.append(failed(f"codazzi {name} {disc} {n}x{n}", "runs", run.error))
                continue
            values[n] = [(s.t, codazzi_rms(run.shell, s)) for s in run.states]
            series[(disc, n)] = values[n]
        if disc == "fem" and values:
            # the Hermite surface is a polynomial inside each element, and eq. 16 is an identity of
            # every C3 surface: the residual at interior points is round-off (derivatives ~ 1,
            # eps ~ 1e-16), so the check is an absolute bound, not a rate
            worst = max(x for v in values.values() for _, x in v)
            sec.checks.append(
                bound(
                    f"codazzi {name} fem: max rms over grids and times",
                    worst,
                    below=1e-10,
                    source="identity of a C3 surface: round-off only",
                )
            )
        elif len(values) == 2:
            (n0, v0), (n1, v1) = sorted(values.items())
            r = v1[-1][1] / v0[-1][1]
            sec.checks.append(
                bound(
                    f"codazzi {name} {disc} t={t_end}: rms({n1})/rms({n0})",
                    r,
                    below=1.0,
                    source="eq. 16 holds for real surfaces: vanishes on refinement",
                )
            )
    times = sorted({round(t, 6) for v in series.values() for t, _ in v})
    for (disc, n), v in series.items():
        d = dict((round(t, 6), x) for t, x in v)
        rows.append([disc, n] + [d.get(t, float("nan")) for t in times])
    sec.add(f"RMS Codazzi residual on the {name}, interior:", "")
    sec.table(["disc.", "nodes"] + [f"t={t:g}" for t in times], rows)
    png = _plot(series, out_dir / "codazzi.png", name)
    if png:
        sec.add(f"![Codazzi residual over time]({png.name})", "")
    return sec


def _plot(series, path, name):
    try:
        from cosserat_fem.render import import_pyvista

        pv = import_pyvista()
        chart = pv.Chart2D(x_label="t", y_label="log10 rms Codazzi residual")
        colors = {"fem": "black", "fd:paper": "red", "fd:one-sided": "blue", "fd:conservative": "green"}
        sizes = sorted({n for _, n in series})
        for (disc, n), v in series.items():
            t = np.array([a for a, b in v])
            y = np.log10(np.maximum([b for a, b in v], 1e-300))
            chart.line(
                t,
                y,
                color=colors.get(disc, "grey"),
                width=3.0 if n == sizes[-1] else 1.0,
                style="-" if n == sizes[-1] else "--",
                label=f"{disc} {n}x{n}",
            )
        chart.title = f"{name}: Codazzi residual (solid: finer grid)"
        pl = pv.Plotter(off_screen=True, window_size=(600, 420))
        pl.add_chart(chart)
        pl.screenshot(str(path))
        pl.close()
        return path
    except Exception as exc:  # a plot is a bonus; the table above carries the numbers
        print(f"  (codazzi plot skipped: {type(exc).__name__}: {exc})")
        return None


def phi_effect(runner, cases, discs=("fem", "fd:paper", "fd:conservative")):
    sec = Section("The effect of phi: folds and creases")
    sec.add(__doc__.split("phi:")[1].strip(), "")
    rows = []
    for name, n, t_end in cases:
        phi = float(np.atleast_1d(runner_material_phi(name))[0])
        for disc in discs:
            off = runner.dynamic(name, n, disc, t_end, phi=0.0)
            on = runner.dynamic(name, n, disc, t_end)
            bad = [r for r in (off, on) if r.error]
            if bad:
                sec.checks.append(
                    failed(f"phi {name} {disc}", "runs", "; ".join(f"{r.describe()}: {r.error}" for r in bad))
                )
                continue
            H0, K0 = curvature_integrals(off.shell, off.final)
            H1, K1 = curvature_integrals(on.shell, on.final)
            rH, rK = H1 / H0, K1 / K0
            rows.append([name, disc, f"{n}x{n}", f"t={t_end}", H0, H1, rH, K0, K1, rK])
            sec.checks.append(bound(f"phi {name} {disc}: int|H| ratio (rises)", rH, above=1.0, source="paper Fig. 4-5"))
            sec.checks.append(
                bound(
                    f"phi {name} {disc}: |rK-1| - |rH-1| (K stays)",
                    abs(rK - 1) - abs(rH - 1),
                    below=0.0,
                    source="paper Fig. 4-5",
                )
            )
        sec.text.append(f"(phi != 0 is the scenario's phi = {phi:g})")
    sec.add("")
    sec.table(
        [
            "scenario",
            "disc.",
            "grid",
            "time",
            "int|H| phi=0",
            "int|H| phi",
            "ratio H",
            "int|K| phi=0",
            "int|K| phi",
            "ratio K",
        ],
        rows,
    )
    return sec


def runner_material_phi(name):
    return scenario(name).raw["material"].get("phi", 0.0)
