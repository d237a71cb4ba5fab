"""FD against FEM on the paper's scenarios, the border artefact (D4 symmetry of the square
tablecloth) and the mesh invariance of eta, xi, phi.

Distances are taken at common parametric points (the FD nodes, where the FEM surface is
evaluated with ``shell.evaluate``), divided by the largest FEM displacement of the compared state
(so they are relative shape errors): "interior" is the max over the free (not held) points at
least 15 % of the side from every border (8 % for the tablecloths, whose middle lies on the
table), a1_min ... a2_max the max over each outermost row without its end 15 % (the corners);
"interior rms" the root mean square over the interior points; "bulk" the max over the interior
points that are also that far from every held point (the edge of a support is a border as well:
where the cloth leaves the table or hangs from a pin, a bending boundary layer forms whose width
the grids here do not resolve, and the largest interior distances sit in it).

Tolerances (first principles, not the measured numbers):
- interior FD-FEM distance shrinks under refinement: the lowest order of the schemes compared is
  1 (the paper's forward differences for the metric, the semi-implicit step's O(dt) at a fixed
  small dt), so the fitted rate must exceed 0.5 (half of it, for pre-asymptotic grids); the
  same bound for the interior rms and the bulk distances, which leave out (rms: weigh down) the
  unresolved layers along the borders of the supports, and so test the same claim away from them;
- the paper-border variant's band along its ill-defined borders (a1_max, a2_max) is claimed
  (paper, Figure 7) NOT to shrink: fitted rate < 0.5;
- D4 symmetry: FEM and FD one-sided treat the four sides alike, so their deviation from 4-fold
  symmetry is round-off plus the Newton tolerance (1e-8 relative): < 1e-6 of the sag; the paper's
  borders break the symmetry visibly (Figure 7): > 1e-3 of the sag. At rest, a drape can have
  more than one stable equilibrium (fold patterns), and the continuation that computes it need
  not end in the symmetric one; so the symmetric equilibrium is also computed (plain Newton from
  the D4 average of the continuation's state) and its deviation is the check, while the
  continuation's state, its potential and both tangents' inertia are reported;
- mesh invariance: the same eta, xi, phi on a finer grid give a closer shape: the distance to the
  finest grid's shape decreases monotonically with the grid spacing.
"""

from __future__ import annotations

import numpy as np

from cosserat_fem.static import StaticEquations

from .common import Section, SplineSurface, bound, failed, fitted_rate, node_params, shape_distance

BORDERS = ("a1_min", "a1_max", "a2_min", "a2_max")
VARIANTS = ("fd:paper", "fd:one-sided", "fd:conservative")
#: the columns of the rows that :func:`_compare_family` makes
DISTANCE_COLUMNS = [
    "scenario",
    "state",
    "variant",
    "nodes",
    "interior",
    "interior rms",
    "bulk",
    *BORDERS,
    "interior to finest FEM",
]


def _displacement(shell, state, points):
    A1, A2 = points
    return float(np.linalg.norm(shell.evaluate(state, A1, A2) - shell.evaluate(shell.rest_dofs, A1, A2), axis=-1).max())


#: the interior band: 15 % of the side, 8 % for the tablecloths (whose middle lies on the table)
BAND = {"tablecloth": 0.08, "square-tablecloth": 0.08}


def compare(fem, fd, name):
    """Distances of an FD run to a FEM run (same scenario, grid and time), at the FD nodes;
    the held nodes are left out of the interior (both discretisations hold them exactly)."""
    pts = node_params(fd.shell)
    scale = _displacement(fem.shell, fem.final, pts)
    free = np.ones(fd.shell.node_count, dtype=bool)
    free[np.unique(np.asarray(fd.problem.fixed, dtype=int) // 3)] = False
    return shape_distance(
        fd.shell,
        fd.final,
        fem.shell,
        fem.final,
        points=pts,
        size=scale,
        band=BAND.get(name, 0.15),
        free=free.reshape(pts[0].shape),
    )


def compare_dynamic(sec, rows, runner, name, grids, t_end, *, xi=None):
    """FEM against every FD variant of scenario ``name`` at t_end on each grid (bending
    constant ``xi`` when given): rows and rate checks into ``sec`` (:func:`_compare_family`)."""
    fem = {n: runner.dynamic(name, n, "fem", t_end, xi=xi) for n in grids}
    variants = {v: {n: runner.dynamic(name, n, v, t_end, xi=xi) for n in grids} for v in VARIANTS}
    label = f"t={t_end}" if xi is None else f"t={t_end} xi={xi:g}"
    _compare_family(sec, rows, name, grids, fem, variants, label)
    if name in BUCKLING and xi is None:  # also at the first output time, before the folds have grown
        early = {n: _Early(r) for n, r in fem.items()}
        t = next((r.final.t for r in early.values() if r.final is not None), t_end / 8)
        runs = {v: {n: _Early(r) for n, r in rs.items()} for v, rs in variants.items()}
        _compare_family(sec, rows, name, grids, early, runs, f"t={t:g} early")


#: the scenarios whose sheets buckle during the compared time (their shapes are also compared at
#: the first output time, before the folds have grown), and their variants with the node forces
#: spread over disks (the control of the point-load diagnosis in validation/verdicts.py)
BUCKLING = ("folds", "creases", "folds-patch", "creases-patch")


class _Early:
    """A run seen at its first output time after the start (``final`` is that state)."""

    def __init__(self, run):
        self.shell, self.problem, self.key = run.shell, run.problem, run.key
        self.final = run.states[1] if len(run.states) > 1 else None
        self.error = run.error if self.final is None else None

    def describe(self):
        return f"{self.key[0]} {self.key[1]}x{self.key[1]} {self.key[2]} at its first output time"


def fd_vs_fem(runner, cases, statics):
    sec = Section("FD against FEM on the paper's scenarios")
    sec.add(__doc__.split("Distances", 1)[1].join(["Distances", ""]).split("Tolerances")[0].strip(), "")
    rows = []
    for name, grids, t_end in cases:
        compare_dynamic(sec, rows, runner, name, grids, t_end)
    for name, grids in statics:
        fem = runner.static_drape(name, grids, "fem")
        cons = runner.static_drape(name, grids, "fd:conservative")
        _compare_family(sec, rows, name, grids, fem, {"fd:conservative": cons}, "static")
        if name == "square-tablecloth":  # D4-symmetric: its symmetric branch exists on every grid
            fem_sym = symmetric_drapes(runner, name, grids, "fem")
            cons_sym = symmetric_drapes(runner, name, grids, "fd:conservative")
            _compare_family(sec, rows, name, grids, fem_sym, {"fd:conservative": cons_sym}, "static symmetric")
    sec.add(
        "Relative distances (divided by the largest FEM displacement); the last column is the "
        "interior distance of the FD shape to the FEM shape of the finest grid of the row's family:",
        "",
    )
    sec.table(DISTANCE_COLUMNS, rows)
    return sec


def _compare_family(sec, rows, name, grids, fem_runs, variant_runs, label):
    for v, runs in variant_runs.items():
        d = {}
        for n in grids:
            fem, fd = fem_runs[n], runs[n]
            if fem.error or fd.error:
                reason = "; ".join(f"{r.describe()}: {r.error}" for r in (fem, fd) if r.error)
                rows.append([name, label, v, n, "FAIL", "", "", "", "", "", "", ""])
                sec.checks.append(failed(f"fd-fem {name} {label} {v} {n}x{n}", "runs", reason))
                continue
            d[n] = compare(fem, fd, name)
            fine = fem_runs[max(grids)]
            d[n]["to_fine"] = compare(fine, fd, name)["interior"] if not fine.error else float("nan")
            rows.append(
                [
                    name,
                    label,
                    v,
                    n,
                    d[n]["interior"],
                    d[n]["interior_rms"],
                    d[n]["bulk"],
                    *(d[n][b] for b in BORDERS),
                    d[n]["to_fine"],
                ]
            )
        if len(d) < 2:
            continue
        ns = sorted(d)
        hs = [1.0 / (n - 1) for n in ns]
        for key, what in (("interior", "interior"), ("interior_rms", "interior rms"), ("bulk", "bulk")):
            values = [d[n][key] for n in ns]
            if all(np.isfinite(values)) and min(values) > 0:
                sec.checks.append(
                    bound(
                        f"fd-fem {name} {label} {v}: {what} rate",
                        fitted_rate(hs, values),
                        above=0.5,
                        source="lowest scheme order 1, half of it",
                    )
                )
            elif key == "bulk" and all(np.isfinite(d[n]["interior"]) for n in ns):
                # not a failed measurement: on some grid no node lies that far from both the
                # borders and the supports (the square table leaves a free frame of 1/5 of the side)
                sec.add(
                    f"{name} {label} {v}: no bulk rate, no node beyond both bands on some grid "
                    f"(bulk distances {', '.join(f'{x:.3g}' for x in values)}).",
                    "",
                )
            else:
                sec.checks.append(
                    failed(f"fd-fem {name} {label} {v}: {what} rate", "distances", f"no rate: distances {values}")
                )
        rate_fine = fitted_rate(hs, [d[n]["to_fine"] for n in ns])
        sec.checks.append(
            bound(
                f"fd-finest fem {name} {label} {v}: interior rate",
                rate_fine,
                above=0.5,
                source="lowest scheme order 1, half of it",
            )
        )
        if v == "fd:paper" and name in ("tablecloth", "square-tablecloth"):
            band = fitted_rate(hs, [max(d[n]["a1_max"], d[n]["a2_max"]) for n in ns])
            sec.checks.append(
                bound(
                    f"fd-fem {name} {label} paper border band rate (no shrink)",
                    band,
                    below=0.5,
                    source="paper Fig. 7: ill-defined borders",
                )
            )


# ---------------------------------------------------------------------------------- symmetry
def _d4_images(X, center):
    """The 8 images g(X) of node positions X (n, n, 3) under the square's symmetries."""
    c = np.array([center[0], center[1], 0.0])
    Y = X - c
    images = []
    for transpose in (False, True):
        Z = np.swapaxes(Y, 0, 1)[..., [1, 0, 2]] if transpose else Y
        for f1 in (False, True):
            for f2 in (False, True):
                W = Z
                if f1:
                    W = W[::-1] * [-1, 1, 1]
                if f2:
                    W = W[:, ::-1] * [1, -1, 1]
                images.append(W + c)
    return images


def _d4_of(shell, dofs):
    n1, n2 = shell.grid.shape
    X = shell.positions(dofs).reshape(n1, n2, 3)
    X0 = shell.positions(shell.rest_dofs).reshape(n1, n2, 3)
    center = X0[..., :2].reshape(-1, 2).mean(axis=0)
    sag = np.linalg.norm(X - X0, axis=-1).max()
    return max(float(np.abs(img - X).max()) for img in _d4_images(X, center)) / sag, X, center


def d4_deviation(run):
    return _d4_of(run.shell, run.final.dofs)[0]


def _equilibrium_facts(problem, dofs):
    """(potential, relative residual, negative eigenvalues of the reduced tangent or None)."""
    eq = StaticEquations(problem, 1.0, "exact")
    R, K, merit, scale = eq.evaluate(dofs)
    _, negative = problem.reduced_solve(K, -R)
    return merit, float(np.abs(R).max() / scale), negative


def symmetric_equilibrium(run, tolerance=1e-10, iterations=40):
    """The equilibrium reached by plain Newton (backtracking on |R|, no shift: it need not be a
    minimum) from the D4 average of the run's final state. Returns dofs or raises RuntimeError."""
    shell, problem = run.shell, run.problem
    _, X, center = _d4_of(shell, run.final.dofs)
    x = shell.interpolate(SplineSurface(shell.grid.a1, shell.grid.a2, np.mean(_d4_images(X, center), axis=0)))
    x[problem.fixed] = shell.rest_dofs[problem.fixed]
    eq = StaticEquations(problem, 1.0, "exact")
    for _ in range(iterations):
        R, K, _, scale = eq.evaluate(x)
        r = np.abs(R).max()
        if r <= tolerance * scale:
            return x
        dx, _ = problem.reduced_solve(K, -R)
        alpha = 1.0
        while alpha > 1e-3 and np.abs(eq.evaluate(x + alpha * dx, with_tangent=False)[0]).max() >= r:
            alpha *= 0.5
        x = x + alpha * dx
    raise RuntimeError(f"plain Newton from the symmetrised state did not converge in {iterations} iterations")


def symmetric_drapes(runner, name, grids, disc):
    """The symmetric equilibria (:func:`symmetric_equilibrium`) of the static drapes of
    :meth:`Runner.static_drape` on each grid, as {n: Run} (cached in the runner): the one branch
    of rest states that exists on every grid, for comparing the discretisations on it."""
    from cosserat_fem import State

    from .runs import Run

    out = {}
    for n, run in runner.static_drape(name, grids, disc).items():
        key = (name, n, disc, "static-symmetric", None, None)
        if key not in runner.cache:
            sym = Run(key)
            sym.shell, sym.problem = run.shell, run.problem
            if run.error:
                sym.error = f"no continuation state: {run.error}"
            else:
                try:
                    sym.states.append(State.of(run.shell, symmetric_equilibrium(run)))
                except Exception as exc:  # reported as FAIL
                    sym.error = f"{type(exc).__name__}: {exc}"[:400]
            runner.cache[key] = sym
        out[n] = runner.cache[key]
    return out


def symmetry(runner, grid, t_end, static_grids):
    sec = Section("The border artefact: 4-fold symmetry of the square tablecloth")
    sec.add(
        "Deviation from D4 symmetry: max over the 8 symmetries g of the square and over the "
        "nodes of |x(g a) - g x(a)|, divided by the largest displacement (the sag). Source of "
        "the claim: the paper's Figure 7 (two opposite sides crease with its differences).",
        "",
    )
    symmetric = {"below": 1e-6, "source": "symmetric stencils: round-off + Newton tol"}
    cases = []  # (label of the row, run, name of the check, its bound)
    for disc in ("fem", "fd:paper", "fd:one-sided", "fd:conservative"):
        run = runner.dynamic("square-tablecloth", grid, disc, t_end)
        if disc == "fd:paper":
            check = (f"D4 deviation {disc} t={t_end} (paper: broken)", {"above": 1e-3, "source": "paper Fig. 7"})
        else:
            check = (f"D4 deviation {disc} t={t_end}", symmetric)
        cases.append((f"{disc} dynamic t={t_end} {grid}x{grid}", run, *check))
    statics = []
    for disc in ("fem", "fd:conservative"):
        run = runner.static_drape("square-tablecloth", static_grids, disc)[static_grids[-1]]
        statics.append((disc, run))
        label = f"{disc} static {static_grids[-1]}x{static_grids[-1]} (continuation)"
        cases.append((label, run, None, None))
    rows = []
    deviation = {}  # id(run) -> its D4 deviation
    for label, run, name, limits in cases:
        if run.error:
            sec.checks.append(failed(f"D4 {label}", "runs", run.error))
            rows.append([label, "FAIL", run.error])
            continue
        dev = deviation[id(run)] = d4_deviation(run)
        rows.append([label, dev, "" if name else "reported, see below"])
        if name:
            sec.checks.append(bound(name, dev, **limits))
    facts = []
    for disc, run in statics:
        if run.error:
            continue
        sym = symmetric_drapes(runner, "square-tablecloth", static_grids, disc)[static_grids[-1]]
        if sym.error:
            sec.checks.append(failed(f"D4 deviation {disc} static (symmetric equilibrium)", "< 1e-06", sym.error))
            continue
        xs = sym.final.dofs
        dev = _d4_of(run.shell, xs)[0]
        n = run.shell.grid.shape[0]
        rows.append([f"{disc} static {n}x{n} (symmetric equilibrium)", dev, "plain Newton from the D4 average"])
        sec.checks.append(bound(f"D4 deviation {disc} static (symmetric equilibrium)", dev, **symmetric))
        cont, sym = _equilibrium_facts(run.problem, run.final.dofs), _equilibrium_facts(run.problem, xs)
        dev_cont = deviation[id(run)]
        for kind, d, (merit, res, negative) in (("continuation", dev_cont, cont), ("symmetric", dev, sym)):
            facts.append(
                [f"{disc} {n}x{n} {kind}", d, merit, res, "n/a (no inertia)" if negative is None else negative]
            )
        if dev_cont > symmetric["below"] and cont[2] is not None:
            # an asymmetric rest state is physics only if it is a stable equilibrium of lower
            # potential than the symmetric one (another fold pattern); else a solver artefact
            drop = (sym[0] - cont[0]) / abs(sym[0]) if cont[2] == 0 else -1.0
            sec.checks.append(
                bound(
                    f"asymmetric rest state {disc} {n}x{n}: stable, potential below the symmetric one",
                    drop,
                    above=0.0,
                    source="multiple stable drapes; (E_sym - E_asym) / |E_sym|, -1 if unstable",
                )
            )
    sec.table(["state", "D4 deviation / sag", "note"], rows)
    if facts:
        sec.add(
            "Static equilibria of the square tablecloth: potential (elastic energy + gravity), "
            "relative residual, and the number of negative eigenvalues of the tangent on the free "
            "dofs (0: a stable equilibrium, a local minimum; from the solver's LDL^T inertia).",
            "",
        )
        sec.table(["state", "D4 deviation / sag", "potential", "residual", "negative eigenvalues"], facts)
    return sec


# ---------------------------------------------------------------------------------- invariance
def invariance(runner, families, discs=("fem", "fd:paper", "fd:conservative")):
    sec = Section("Mesh invariance of eta, xi, phi")
    sec.add(
        "The paper: eta, xi, phi need no retuning when the mesh changes. Same constants on "
        "several grids; distance of each grid's shape to the finest grid's shape at a fixed "
        "(early, smooth) time, on a common 41 x 41 parametric grid, relative to the largest "
        "displacement. It must decrease as the grid is refined.",
        "",
    )
    rows = []
    for name, grids, t_end in families:
        for disc in discs:
            runs = {n: runner.dynamic(name, n, disc, t_end) for n in grids}
            bad = [r for r in runs.values() if r.error]
            if bad:
                sec.checks.append(
                    failed(f"invariance {name} {disc}", "shrinks", "; ".join(f"{r.describe()}: {r.error}" for r in bad))
                )
                continue
            fine = runs[grids[-1]]
            g = fine.shell.grid
            A = np.meshgrid(np.linspace(g.a1[0], g.a1[-1], 41), np.linspace(g.a2[0], g.a2[-1], 41), indexing="ij")
            scale = _displacement(fine.shell, fine.final, A)
            dist = [
                shape_distance(runs[n].shell, runs[n].final, fine.shell, fine.final, points=A, size=scale)["all"]
                for n in grids[:-1]
            ]
            for n, dd in zip(grids[:-1], dist):
                rows.append([name, disc, f"{n} vs {grids[-1]}", f"t={t_end}", dd])
            worst = max(b / a for a, b in zip(dist[:-1], dist[1:])) if len(dist) > 1 else float("nan")
            if len(dist) > 1:
                sec.checks.append(
                    bound(
                        f"invariance {name} {disc}: max d(next)/d(prev)",
                        worst,
                        below=1.0,
                        source="paper: constants mesh-independent",
                    )
                )
    sec.table(["scenario", "disc.", "grids", "time", "max distance / displacement"], rows)
    return sec
