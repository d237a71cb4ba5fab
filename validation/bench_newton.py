"""Cost of one Newton iteration of the Hermite shell, and its assembly against scikit-fem's.

For each grid: dofs; seconds for energy + gradient, for the exact Hessian (assembled together
with the gradient, as the Newton loop does), for the sparse solve; one whole Newton iteration;
and the speed ratio of this Hessian assembly against scikit-fem's own ``BilinearForm`` assembly
of a linear biharmonic + membrane operator on the same vector basis (ElementVector of the
element-local BFS element), measured in the same run. Peak memory (max RSS) is printed at the end.

The element kernels run on the kernel threads (``COSSERAT_THREADS``, default all CPUs of the
process; scikit-fem's assembly runs on one). The Hessian is timed on those threads and on one
thread in the same rounds, and both ratios are printed.

    python validation/bench_newton.py            # 31, 61, 101 (and 201 without the skfem run)
    python validation/bench_newton.py --quick    # 31 only
"""

from __future__ import annotations

import argparse
import resource
import time

import numpy as np


def timed(f, repeat=1):
    best = np.inf
    out = None
    for _ in range(repeat):
        t = time.perf_counter()
        out = f()
        best = min(best, time.perf_counter() - t)
    return best, out


def skfem_bilinear_form(grid):
    """scikit-fem's assembly of a linear biharmonic + membrane operator on the vector basis of
    the element-local BFS element: returns (assemble, dof count)."""
    import skfem
    from skfem.helpers import dd, grad

    from cosserat_fem.fem.element import ElementQuadHermite

    basis = skfem.CellBasis(grid.to_skfem(), skfem.ElementVector(ElementQuadHermite(), 3), intorder=7)

    @skfem.BilinearForm
    def plate_membrane(u, v, w):
        # vector fields: hessians (3, 2, 2, ...), gradients (3, 2, ...)
        return np.einsum("ijk...,ijk...->...", dd(u), dd(v)) + np.einsum("ij...,ij...->...", grad(u), grad(v))

    return (lambda: plate_membrane.assemble(basis)), basis.N


def bench(n, compare, rounds):
    import cosserat_fem as cf
    from cosserat_fem.threads import kernel_threads, thread_count

    threads = thread_count()

    mesh = cf.rectangle((0.0, 1.0), (0.0, 1.0), nodes=(n, n))
    shell = cf.Shell(mesh, cf.Material(1.0, 1e-3, 1e-4))
    problem = cf.Problem(
        shell, constraints=[cf.Clamp(lambda a1, a2: np.isclose(a1, 0.0))], loads=[cf.SurfaceLoad((0.0, 0.0, -1e-3))]
    )
    # a smooth, curved, deformed state
    x = shell.interpolate(lambda a1, a2: (a1, a2, 0.1 * np.sin(np.pi * a1) * np.cos(np.pi * a2)))
    shell.assemble(x, kind="exact")  # first call: builds the scatter plans (once per shell)
    skfem_assemble = None
    if compare:
        skfem_assemble, ndofs = skfem_bilinear_form(mesh)
        assert ndofs == shell.dof_count
    # The machine's speed drifts by tens of per cent over seconds (a shared VM), so the two
    # assemblies being compared are timed in alternation, each round taking both, and the
    # best time of each is kept: their ratio is then not a ratio of two different phases.
    t_grad = t_both = t_skfem = t_grad1 = t_both1 = np.inf
    for _ in range(rounds):
        t_grad = min(t_grad, timed(lambda: shell.assemble(x, kind=None))[0])
        t, (E, g, K) = timed(lambda: shell.assemble(x, kind="exact"))
        t_both = min(t_both, t)
        if threads > 1:
            with kernel_threads(1):
                t_grad1 = min(t_grad1, timed(lambda: shell.assemble(x, kind=None))[0])
                t_both1 = min(t_both1, timed(lambda: shell.assemble(x, kind="exact"))[0])
        if skfem_assemble is not None:
            t_skfem = min(t_skfem, timed(skfem_assemble)[0])
    if threads == 1:
        t_grad1, t_both1 = t_grad, t_both
    R = g.copy()
    R[problem.fixed] = 0.0
    problem.reduced_solve(K, -R)  # first call: symbolic analysis (done once per pattern)
    t_solve, _ = timed(lambda: problem.reduced_solve(K, -R), repeat=2)

    def iteration():
        _, g, K = shell.assemble(x, kind="exact")
        R = g.copy()
        R[problem.fixed] = 0.0
        return problem.reduced_solve(K, -R)

    t_iter, _ = timed(iteration, repeat=3)
    row = {
        "nodes": f"{n} x {n}",
        "dofs": shell.dof_count,
        "energy+gradient s": t_grad,
        "hessian s": t_both - t_grad,
        "solve s": t_solve,
        "newton iteration s": t_iter,
        "hessian s 1 thread": t_both1 - t_grad1,
        "backend": problem.linear_solver.backend,
    }
    if compare:
        row["skfem BilinearForm s"] = t_skfem
        row["speed-up"] = t_skfem / (t_both - t_grad)
        row["speed-up 1 thread"] = t_skfem / (t_both1 - t_grad1)
    return row


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="31 x 31 only")
    parser.add_argument("--nodes", type=int, help="one grid of N x N nodes only (e.g. to read its peak memory)")
    parser.add_argument("--no-compare", action="store_true", help="skip scikit-fem's assembly (its memory too)")
    args = parser.parse_args(argv)
    sizes = [(31, True)] if args.quick else [(31, True), (61, True), (101, True), (201, False)]
    if args.nodes:
        sizes = [(args.nodes, args.nodes <= 101)]
    if args.no_compare:
        sizes = [(n, False) for n, _ in sizes]
    from cosserat_fem.threads import thread_count

    print(f"kernel threads: {thread_count()} (COSSERAT_THREADS); scikit-fem: 1")
    cols = [
        "nodes",
        "dofs",
        "energy+gradient s",
        "hessian s",
        "solve s",
        "newton iteration s",
        "skfem BilinearForm s",
        "speed-up",
        "hessian s 1 thread",
        "speed-up 1 thread",
        "backend",
    ]
    print(" | ".join(cols))
    for n, compare in sizes:
        row = bench(n, compare, rounds=9 if n <= 31 else 5 if n <= 61 else 3)
        cells = []
        for c in cols:
            v = row.get(c, "-")
            cells.append(f"{v:.3f}" if isinstance(v, float) else str(v))
        print(" | ".join(cells), flush=True)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak memory (max RSS of this process): {peak:.0f} MB")


if __name__ == "__main__":
    main()
