"""Speed in the stiff regime (issue 15): stretch far stiffer than bending, small and large grids.

Cases (the issue's table):
- ``hang``: a 1 m SI cloth, 21 x 21 nodes, hung from one corner, 2 s (validation/scenarios/hang.toml);
- ``curtain``: 2 x 1.5 m, 21 x 16 nodes, hung from five points in a breeze, 2 s
  (validation/scenarios/curtain-breeze.toml);
- ``hang-plain``, ``curtain-plain``: the same with the kept factorisation of modified Newton used as
  it was made (``reuse_tangent="plain"``), against the default that turns it with each node's
  rotation (:mod:`cosserat_fem.corotation`); the ratio of the two is printed;
- ``tablecloth-31``, ``flag-20``: the paper's scenarios, 3 and 10 time units (no slower than before);
- ``tablecloth-101``: the paper's tablecloth on 101 x 101 nodes, 3 time units (``--large``).

For each: wall time, steps, Newton iterations and residual evaluations per step, factorisations,
and the split of the wall time into assembly (energy, gradient, tangent), linear solves
(factorisations and substitutions), the damping matrix, and the rest (Newton's own work, the
loads, the time stepping). The line search's evaluations are counted among the evaluations; its
share of the time is printed too. One Newton iteration at 21 x 21 (gradient, Hessian, factorisation
and solve) is timed on the hanging cloth's state at t = 0.5 s.

``--save-reference DIR`` writes every case's final dofs; ``--reference DIR`` compares the final
dofs with those (the largest difference over the body's size), so that a faster solver is shown
to reach the same states. The VM's speed varies by up to 2.5x between sessions: compare runs made
in one session, and read the ratios, not the seconds.

NVIDIA Newton's VBD, measured on the 2026-12-17 VM (shared/TOOLCHAIN.md, after JIT): the 21 x 21
cloth hung from a corner, 2 s in 14.7 s; the 31 x 31 tablecloth, 3 s in 41.8 s.

Run: python validation/bench_stiff.py [--quick] [--large] [--cases hang,curtain]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from cosserat_fem import static
from cosserat_fem.linalg import combine
from cosserat_fem.scenarios import load_scenario

HERE = Path(__file__).parent
VBD_SECONDS = {"hang": 14.7, "tablecloth-31": 41.8}  # TOOLCHAIN.md, 2026-12-17
TARGETS = {"hang": 5.0, "hang-alpha": 5.0, "curtain": 20.0, "tablecloth-101": 120.0}  # issue 15
#: case -> (scenario, nodes, t_end, quick t_end[, integrator options])
CASES = {
    "hang": (str(HERE / "scenarios" / "hang.toml"), None, 2.0, 0.5),
    # the same with generalized-alpha (rho_inf 0.8): it damps the stiff membrane modes that
    # Newmark's average acceleration rule leaves ringing (a different scheme, not the same states)
    "hang-alpha": (str(HERE / "scenarios" / "hang.toml"), None, 2.0, 0.5, {"integrator": "generalized-alpha"}),
    # modified Newton with the kept factorisation as it was made (before 2026-12-18 the only
    # kind), against the default that turns it with the body (cosserat_fem/corotation.py)
    "hang-plain": (str(HERE / "scenarios" / "hang.toml"), None, 2.0, 0.5, {"reuse_tangent": "plain"}),
    # BDF2 (cosserat_fem/bdf.py), the dissipative second-order scheme of graphics cloth: like
    # hang-alpha a different scheme, so not the same states
    "hang-bdf2": (str(HERE / "scenarios" / "hang.toml"), None, 2.0, 0.5, {"integrator": "bdf2"}),
    "curtain": (str(HERE / "scenarios" / "curtain-breeze.toml"), None, 2.0, 0.2),
    "curtain-bdf2": (str(HERE / "scenarios" / "curtain-breeze.toml"), None, 2.0, 0.2, {"integrator": "bdf2"}),
    "curtain-plain": (str(HERE / "scenarios" / "curtain-breeze.toml"), None, 2.0, 0.2, {"reuse_tangent": "plain"}),
    # the paper's held nodes (the built-in tablecloth drapes by contact by default)
    "tablecloth-31": ("tablecloth", (31, 31), 3.0, 1.0, {"support": "held"}),
    "flag-20": ("flag-20", None, 10.0, 2.0, {"support": "held"}),  # the paper's: no contact (its file has self-contact)
    "tablecloth-101": ("tablecloth", (101, 101), 3.0, 0.15, {"support": "held"}),
}


class Timers:
    """Wall time and calls of the wrapped functions; nested calls count in the outermost only
    for the total 'accounted' time."""

    def __init__(self):
        self.seconds, self.calls = {}, {}

    def wrap(self, owner, name, key):
        inner = getattr(owner, name)

        def timed(*args, **kwargs):
            start = time.perf_counter()
            try:
                return inner(*args, **kwargs)
            finally:
                self.seconds[key] = self.seconds.get(key, 0.0) + time.perf_counter() - start
                self.calls[key] = self.calls.get(key, 0) + 1

        setattr(owner, name, timed)
        return inner


def run_case(name, quick, tolerance=1e-8, folder=None, fluid_stiffness=None, line_search=None):
    source, nodes, t_end, t_quick, *extra = CASES[name]
    if folder is not None and source.endswith(".toml"):
        source = str(folder / Path(source).name)
    t_end = t_quick if quick else t_end
    scenario = load_scenario(source)
    options = dict(extra[0]) if extra else {}
    support = options.pop("support", None)
    try:
        shell, problem, x0 = scenario.build(nodes=nodes, **({"support": support} if support else {}))
    except TypeError:  # a checkout from before contact: its scenarios hold the table's nodes
        shell, problem, x0 = scenario.build(nodes=nodes)
    if fluid_stiffness is not None:  # the fluid's position derivative: exact (LU), its symmetric part, or none
        for load in problem.loads:
            if hasattr(load, "STIFFNESS"):
                load.stiffness = fluid_stiffness
        problem.symmetric = all(getattr(load, "symmetric_tangent", True) for load in problem.loads)
    timers = Timers()
    timers.wrap(shell, "assemble", "assembly")
    timers.wrap(shell, "damping_matrix", "damping matrix")
    timers.wrap(problem.linear_solver, "solve", "factorise + solve")
    timers.wrap(problem.linear_solver, "resolve", "substitution")
    original = timers.wrap(static, "_line_search", "line search")
    tc = dict(scenario.time)
    tc.update(options)
    start = time.perf_counter()
    try:
        frames = problem.simulate(
            t_end,
            tc["dt"],
            every=tc["every"] or tc["dt"],
            initial=x0,
            integrator=tc["integrator"],
            rho_inf=tc["rho_inf"],
            tolerance=tolerance,
            **({} if line_search is None else {"line_search": line_search}),
            **({"reuse_tangent": tc["reuse_tangent"]} if "reuse_tangent" in tc else {}),
        )
        state = list(frames)[-1]
    finally:
        static._line_search = original
    wall = time.perf_counter() - start
    steps = state.record.steps
    accepted = sum(1 for s in steps if s["converged"])
    iterations = sum(s["iterations"] for s in steps)
    factorisations = sum(s["factorisations"] for s in steps)
    return {
        "case": name,
        "t_end": t_end,
        "wall": wall,
        "steps": accepted,
        "rejected": len(steps) - accepted,
        "iterations": iterations,
        "evaluations": timers.calls.get("assembly", 0),
        "factorisations": factorisations,
        "seconds": dict(timers.seconds),
        "dofs": state.dofs,
        "positions": state.x,
        "size": float(np.ptp(shell.positions(shell.rest_dofs), axis=0).max()),
    }


def newton_iteration_21(repeats=10, folder=None):
    """Seconds of one full Newton iteration (gradient, tangent, factorisation, solve) at 21 x 21
    nodes, on the hanging cloth's state at t = 0.5 s (median of ``repeats``)."""
    scenario = load_scenario(CASES["hang"][0] if folder is None else str(folder / "hang.toml"))
    shell, problem, x0 = scenario.build()
    x = list(problem.simulate(0.5, 0.01, every=0.5, initial=x0))[-1].dofs
    M = shell.mass_matrix()
    times = {"gradient": [], "tangent": [], "solve": [], "iteration": [], "substitution": [], "damping": []}
    for _ in range(repeats):
        t0 = time.perf_counter()
        shell.assemble(x, kind=None)
        t1 = time.perf_counter()
        _, g, K = shell.assemble(x, kind="exact")
        t2 = time.perf_counter()
        problem.reduced_solve(combine([(1.0, K), (1.0 / (0.25 * 0.01**2), M)]), -g)
        t3 = time.perf_counter()
        problem.reduced_resolve(-g)  # a modified-Newton iteration's solve: the factorisation kept
        t4 = time.perf_counter()
        shell.damping_matrix(x)  # once per step (the paper's area rule)
        t5 = time.perf_counter()
        times["gradient"].append(t1 - t0)
        times["tangent"].append(t2 - t1)
        times["solve"].append(t3 - t2)
        times["iteration"].append(t3 - t1)
        times["substitution"].append(t4 - t3)
        times["damping"].append(t5 - t4)
    return {k: float(np.median(v)) for k, v in times.items()}, shell.dof_count


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="shorter runs (the quick t_end of each case)")
    parser.add_argument("--large", action="store_true", help="also the 101 x 101 tablecloth")
    parser.add_argument("--cases", default=None, help="comma-separated subset of " + ", ".join(CASES))
    parser.add_argument("--save-reference", type=Path, default=None, help="write the final dofs here")
    parser.add_argument("--reference", type=Path, default=None, help="compare the final dofs with these")
    parser.add_argument(
        "--tolerance",
        type=float,
        default=1e-8,
        help="Newton's tolerance (default the integrator's 1e-8); a tighter one shows whether two codes reach "
        "the same states where the motion is sensitive (buckling, flutter)",
    )
    parser.add_argument(
        "--fluid-stiffness",
        choices=("exact", "symmetric", "none"),
        default=None,
        help="the fluid loads' position derivative in the tangent (default the scenario's: none)",
    )
    parser.add_argument(
        "--line-search",
        choices=("residual", "held"),
        default=None,
        help="the merit of steps with a fluid stream: |R|^2, or the potential with the stream held (LineMerit; "
        "the integrator's default)",
    )
    parser.add_argument(
        "--scenario-dir", type=Path, default=None, help="read hang.toml and curtain-breeze.toml from here instead"
    )
    args = parser.parse_args(argv)
    names = args.cases.split(",") if args.cases else [c for c in CASES if c != "tablecloth-101" or args.large]
    for n in names:
        if n not in CASES:
            parser.error(f"unknown case {n!r}; the cases are {', '.join(CASES)}")
    it, dofs = newton_iteration_21(folder=args.scenario_dir)
    print(
        f"one Newton iteration at 21 x 21 ({dofs} dofs): {1e3 * it['iteration']:.1f} ms "
        f"(tangent assembly {1e3 * it['tangent']:.1f}, factorisation + solve {1e3 * it['solve']:.1f}); "
        f"a residual evaluation {1e3 * it['gradient']:.1f} ms; target 8 ms. With the factorisation kept: a solve "
        f"{1e3 * it['substitution']:.1f} ms; the damping matrix (once per step) {1e3 * it['damping']:.1f} ms",
        flush=True,
    )
    print(
        f"{'case':15s} {'t_end':>6s} {'wall s':>8s} {'steps':>6s} {'rej':>4s} {'it/step':>8s} {'ev/step':>8s} "
        f"{'fact':>5s} {'ms/it':>6s} {'assembly':>9s} {'solve':>7s} {'damping':>8s} {'other':>7s} {'l.search':>9s} "
        f"{'target':>7s} {'VBD':>6s} {'d/size':>8s}"
    )
    runs = {}  # case -> (wall, factorisations, final dofs, final node positions, size)
    for name in names:
        r = run_case(name, args.quick, args.tolerance, args.scenario_dir, args.fluid_stiffness, args.line_search)
        runs[name] = (r["wall"], r["factorisations"], r["dofs"], r["positions"], r["size"])
        s = r["seconds"]
        solve = s.get("factorise + solve", 0.0) + s.get("substitution", 0.0)
        other = r["wall"] - s.get("assembly", 0.0) - solve - s.get("damping matrix", 0.0)
        diff = ""
        if args.save_reference is not None:
            args.save_reference.mkdir(parents=True, exist_ok=True)
            np.savez(args.save_reference / f"{name}-{r['t_end']:g}-{args.tolerance:g}.npz", dofs=r["dofs"])
        path = None if args.reference is None else args.reference / f"{name}-{r['t_end']:g}-{args.tolerance:g}.npz"
        if path is not None and path.exists():
            ref = np.load(path)["dofs"]
            diff = f"{np.abs(r['dofs'] - ref).max() / r['size']:.1e}"
        per = max(r["steps"], 1)
        target = TARGETS.get(name) if not args.quick else None
        vbd = VBD_SECONDS.get(name) if not args.quick else None
        print(
            f"{name:15s} {r['t_end']:6g} {r['wall']:8.2f} {r['steps']:6d} {r['rejected']:4d} "
            f"{r['iterations'] / per:8.2f} {r['evaluations'] / per:8.2f} {r['factorisations']:5d} "
            f"{1e3 * r['wall'] / max(r['iterations'], 1):6.1f} "
            f"{s.get('assembly', 0.0):9.2f} {solve:7.2f} {s.get('damping matrix', 0.0):8.2f} {other:7.2f} "
            f"{s.get('line search', 0.0):9.2f} {'' if target is None else f'{target:g}':>7s} "
            f"{'' if vbd is None else f'{vbd:g}':>6s} {diff:>8s}",
            flush=True,
        )
    # a case against its variant in the same run: the kept factorisation turned with the body
    # against it as it was made (-plain: the same states); BDF2 against Newmark (-bdf2: a
    # different scheme, its states differ by the two schemes' truncation errors, not the solver's)
    pairs = (("-plain", "corotated / plain kept factorisation", True), ("-bdf2", "BDF2 / Newmark", False))
    for suffix, label, base_on_top in pairs:
        for name in names:
            base = name[: -len(suffix)]
            if name.endswith(suffix) and base in runs:
                top, bottom = (runs[base], runs[name]) if base_on_top else (runs[name], runs[base])
                (w1, f1, q1, x1, size), (w0, f0, q0, x0, _) = top, bottom
                print(
                    f"{base}: {label}, same run: wall {w1 / w0:.2f}, factorisations {f1} / {f0}; final node "
                    f"positions {np.abs(x1 - x0).max() / size:.1e} and dofs {np.abs(q1 - q0).max() / size:.1e} of the "
                    "size apart (the dofs include the slopes, where Newmark's undamped membrane modes ring)"
                )
    print(
        "ms/it: the wall time per Newton iteration of the run (modified Newton: most iterations reuse a "
        "factorisation); assembly, solve, damping, other: seconds of the wall time; l.search: seconds inside the line search "
        "(its residual evaluations, counted in assembly too); d/size: largest difference of the final dofs from "
        "the reference over the body's size"
    )
    return 0


if __name__ == "__main__":
    np.seterr(all="ignore")
    raise SystemExit(main())
