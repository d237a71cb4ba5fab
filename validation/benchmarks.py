"""Convergence against published benchmarks: Kirchhoff plates and the roll-up of a strip.

References
- Kirchhoff square plate under uniform load q, centre deflection w = alpha q a^4 / D:
  simply supported alpha = 0.00406, clamped alpha = 0.00126 (Timoshenko & Woinowsky-Krieger,
  Theory of Plates and Shells, 1959, tables 8 and 35); for the fits the more precise values
  0.00406235 (Navier's series) and 0.00126532 (Taylor & Govindjee 2004).
- Roll-up of a cantilever strip by an end moment M = k 2 pi E I / L: it bends into an arc of
  angle 2 pi k, tip at (L sin(theta)/theta, L (1 - cos(theta))/theta) (elastica closed form;
  :class:`cosserat_fem.examples.RollUp`).

Expected orders (the tolerances): bicubic Hermite (Bogner-Fox-Schmit) elements are conforming
C1 cubics, so the deflection converges at least at O(h^2) (bound: fitted rate > 1.8, i.e. 2
less 10 %); the FD clamp acts half a spacing inside the grid and the one-sided edge stencils
stiffen the edge by O(h) (``tests/test_fd_static.py``), so FD converges at O(h) (bound > 0.8).
The finest FEM plate must be within 1 % of the 3-digit published value (its rounding is 0.4 %).
"""

from __future__ import annotations

import numpy as np

import cosserat_fem as cf
from cosserat_fem.examples import RollUp
from cosserat_fem.fd import FDShell

from .common import Section, Timer, bound, failed, fitted_rate

YOUNG, POISSON, THICKNESS, SIDE = 1.0e4, 0.3, 0.01, 1.0
PUBLISHED = {"simply supported": 0.00406, "clamped": 0.00126}
PRECISE = {"simply supported": 0.00406235, "clamped": 0.00126532}
MATERIAL = cf.Material.isotropic(YOUNG, POISSON, THICKNESS)
D = MATERIAL.bending_stiffness
LOAD = 1e-3 * THICKNESS * D / (PRECISE["clamped"] * SIDE**4)  # w / thickness ~ 1e-3: linear regime


def _edge(lo, hi):
    return lambda a1, a2: np.isclose(a1, lo) | np.isclose(a1, hi) | np.isclose(a2, lo) | np.isclose(a2, hi)


def plate(discretization, support, n):
    """(alpha, dof count, seconds) of the square plate on an n x n grid."""
    with Timer() as clock:
        if discretization == "fem":
            lo, hi = 0.0, SIDE
            shell = cf.Shell(cf.rectangle((lo, hi), (lo, hi), nodes=(n, n)), MATERIAL)
        else:
            # the FD clamp holds two rows and acts midway between them: the grid reaches h/2 beyond
            # the plate (tests/test_fd_static.py); pins act on the edge row itself
            h = SIDE / (n - 2) if support == "clamped" else SIDE / (n - 1)
            lo, hi = (-h / 2, SIDE + h / 2) if support == "clamped" else (0.0, SIDE)
            shell = FDShell(cf.rectangle((lo, hi), (lo, hi), nodes=(n, n)), MATERIAL, variant="conservative")
        where = _edge(lo, hi)
        constraint = cf.Pin(where) if support == "simply supported" else cf.Clamp(where)
        problem = cf.Problem(shell, constraints=[constraint], loads=[cf.SurfaceLoad((0.0, 0.0, -LOAD))])
        state = problem.solve_static(load_steps=1)
        w = -float(shell.evaluate(state, np.array(SIDE / 2), np.array(SIDE / 2))[2])
    return w * D / (LOAD * SIDE**4), shell.dof_count, clock.seconds


def fd_rollup(k, n):
    """Tip error / L of the FD (conservative) roll-up on an n x 4 grid, dofs, seconds."""
    ex = RollUp  # the constants of the FEM example
    L, b = ex.length, ex.width
    h = L / (n - 1.5)  # clamp midway between the first two rows: the strip starts h/2 inside
    material = cf.Material.isotropic(ex.young, ex.poisson, ex.thickness)
    lo = -h / 2
    with Timer() as clock:
        shell = FDShell(cf.rectangle((lo, L), (0.0, b), nodes=(n, 4)), material, variant="conservative")
        inertia = b * ex.thickness**3 / 12.0
        moment = k * 2.0 * np.pi * ex.young * inertia / L
        problem = cf.Problem(
            shell,
            constraints=[cf.Clamp(lambda a1, a2: np.isclose(a1, lo))],
            loads=[cf.EdgeMoment(lambda a1, a2: np.isclose(a1, L), moment / b, (0.0, -1.0, 0.0))],
        )
        state = problem.solve_static(load_steps=max(4, int(round(24 * k))), saddles=True)  # as RollUp.solve
        r = shell.evaluate(state, np.array(L), np.array(b / 2))
    th = 2 * np.pi * k
    exact = np.array([L * np.sin(th) / th, L * (1 - np.cos(th)) / th])
    return float(np.hypot(r[0] - exact[0], r[2] - exact[1]) / L), shell.dof_count, clock.seconds


def fem_rollup(k, n):
    with Timer() as clock:
        example = RollUp(k, nodes=(n, 3))
        state = example.solve()
    tip = example.tip(state)
    err = float(np.hypot(*(tip - example.exact_tip())) / example.length)
    return err, example.shell.dof_count, clock.seconds, tip


def run(quick):
    sec = Section("Benchmarks: Kirchhoff plates and the roll-up")
    sec.add(__doc__.split("References", 1)[1].join(["References", ""]).strip(), "")
    grids = {"fem": (5, 9, 17) if quick else (5, 9, 17, 33), "fd": (11, 21, 41) if quick else (11, 21, 41, 81, 161)}
    results = {}
    for support in ("simply supported", "clamped"):
        rows = []
        for disc in ("fem", "fd"):
            out = [plate(disc, support, n) for n in grids[disc]]
            results[(disc, support)] = out
            alphas = np.array([o[0] for o in out])
            err = np.abs(alphas / PRECISE[support] - 1)
            hs = [SIDE / (n - 1) for n in grids[disc]]
            rate = fitted_rate(hs, err)
            for n, (a, dofs, secs), e in zip(grids[disc], out, err):
                rows.append([disc, n, a, e, dofs, secs, e * dofs, e * secs])
            expected = 1.8 if disc == "fem" else 0.8
            sec.checks.append(
                bound(
                    f"plate {support}: {disc} fitted rate",
                    rate,
                    above=expected,
                    source="expected order: 2 (Hermite), 1 (FD clamp/pin)",
                )
            )
            if disc == "fem":
                rel = abs(alphas[-1] / PUBLISHED[support] - 1)
                sec.checks.append(
                    bound(
                        f"plate {support}: fem {grids[disc][-1]}^2 vs T&W-K {PUBLISHED[support]}",
                        rel,
                        below=0.01,
                        source="Timoshenko & Woinowsky-Krieger tables 8, 35",
                    )
                )
        sec.add(f"**{support} plate** (alpha = w D / (q a^4); reference {PRECISE[support]}):", "")
        sec.table(["disc.", "nodes/side", "alpha", "rel. error", "dofs", "seconds", "error x dofs", "error x s"], rows)

    # cost to accuracy on the clamped plate: wall time to reach 1 % error
    sec.add(
        "**Cost to accuracy (clamped plate)**: wall time to reach 1 % error, from a power law "
        "fitted to error against wall time over the runs above (interpolated when a run reaches "
        "1 %, extrapolated otherwise, marked *).",
        "",
    )
    times = {}
    for disc in ("fem", "fd"):
        out = results[(disc, "clamped")]
        err = np.array([abs(o[0] / PRECISE["clamped"] - 1) for o in out])
        secs = np.array([o[2] for o in out])
        slope, icpt = np.polyfit(np.log(secs[-3:]), np.log(err[-3:]), 1)
        t1 = float(np.exp((np.log(0.01) - icpt) / slope)) if slope < 0 else float("nan")
        reached = bool(np.any(err <= 0.01))
        first = float(secs[np.argmax(err <= 0.01)]) if reached else float("nan")
        times[disc] = first if reached else t1
        first_text = f"first run under 1 %: {first:.3g} s" if reached else "no run under 1 %"
        sec.text.append(f"- {disc}: {first_text}; power-law estimate {t1:.3g} s{'' if reached else ' *'}")
    ratio = times["fd"] / times["fem"]
    sec.text.append("")
    sec.checks.append(
        bound(
            "cost to 1 % (clamped plate): time FD / time FEM",
            ratio,
            above=1.0,
            source="FEM O(h^2) vs FD O(h): FEM should be cheaper at 1 %",
        )
    )

    # roll-up
    rows = []
    ks = (0.5,) if quick else (0.5, 1.0)
    for k in ks:
        fem_n = (7, 13) if quick else (7, 13, 25)
        ref_n = 2 * fem_n[-1] - 1
        try:
            example = RollUp(k, nodes=(ref_n, 3))
            ref_tip = example.tip(example.solve())
        except Exception as exc:  # report, do not hide (see the note on the full circle)
            ref_tip = None
            sec.checks.append(
                failed(
                    f"roll-up k={k}: fem rate vs fem {ref_n} x 3",
                    "> 1.8",
                    f"fem {ref_n} x 3: {type(exc).__name__}: {exc}",
                )
            )
        tips = {}  # grid -> (tip error / L against the elastica, tip); failed grids left out
        for n in fem_n:
            try:
                e, dofs, secs, tip = fem_rollup(k, n)
            except Exception as exc:
                sec.checks.append(failed(f"roll-up k={k}: fem {n} x 3", "converges", f"{type(exc).__name__}: {exc}"))
                rows.append(["fem", k, f"{n} x 3", "FAIL", "", "", "", "", ""])
                continue
            tips[n] = (e, tip)
            to_ref = float(np.hypot(*(tip - ref_tip)) / RollUp.length) if ref_tip is not None else ""
            rows.append(["fem", k, f"{n} x 3", e, to_ref, dofs, secs, e * dofs, e * secs])
        if fem_n[-1] in tips:
            sec.checks.append(
                bound(
                    f"roll-up k={k}: fem tip error/L at {fem_n[-1]} x 3",
                    tips[fem_n[-1]][0],
                    below=0.005,
                    source="elastica closed form; 0.5 % of L as tests/test_benchmarks_static.py",
                )
            )
        if ref_tip is not None and len(tips) == len(fem_n):
            sec.checks.append(
                bound(
                    f"roll-up k={k}: fem rate vs fem {ref_n} x 3",
                    fitted_rate(
                        [1 / (n - 1) for n in fem_n],
                        [float(np.hypot(*(tips[n][1] - ref_tip)) / RollUp.length) for n in fem_n],
                    ),
                    above=1.8,
                    source="expected order >= 2 (Hermite)",
                )
            )
        # no rate against the elastica: it is not the limit of the shell model (which stretches
        # its membrane and applies the moment as a load on the edge), so that error stalls at
        # the model difference (~1e-4 L here); the table shows it beside the discretisation error
        fd_n = (25, 49) if quick else (25, 49, 97)
        errs, hs = [], []
        n = fd_n[0]
        try:
            for n in fd_n:
                e, dofs, secs = fd_rollup(k, n)
                errs.append(e)
                hs.append(RollUp.length / (n - 1.5))
                rows.append(["fd", k, f"{n} x 4", e, "", dofs, secs, e * dofs, e * secs])
            sec.checks.append(
                bound(
                    f"roll-up k={k}: fd fitted rate",
                    fitted_rate(hs, errs),
                    above=0.8,
                    source="expected order 1 (FD clamp)",
                )
            )
        except Exception as exc:  # report, do not hide
            sec.checks.append(
                failed(
                    f"roll-up k={k}: fd fitted rate", "> 0.8", f"fd conservative {n} x 4: {type(exc).__name__}: {exc}"
                )
            )
            rows.append(["fd", k, f"{n} x 4", "FAIL", "", "", "", "", ""])
    sec.add(
        "**Roll-up** (tip error / L against the elastica, and the distance to a FEM solution on a grid twice "
        "as fine, whose fitted rate is the check; the elastica error stops falling at the difference between "
        "the shell model and the inextensible elastica, far below the 0.5 % tolerance):",
        "",
    )
    sec.table(
        [
            "disc.",
            "k",
            "grid",
            "tip error / L (elastica)",
            "tip distance / L to fine FEM",
            "dofs",
            "seconds",
            "error x dofs",
            "error x s",
        ],
        rows,
    )
    return sec
