"""Cost of the Argyris triangle shell against the Hermite rectangles and scikit-fem.

For a square cut into n x n nodes (rectangles; the same nodes, every cell cut in two, for the
triangles), in one run, in alternating rounds (the best time of each kept, so that the ratios
are not ratios of two phases of a shared machine):

- the exact Hessian assembly (with the gradient, as Newton does) of the triangle shell, and
  scikit-fem's ``BilinearForm`` assembly of a linear biharmonic + membrane operator on the same
  space (``ElementVector(ElementTriArgyris(), 3)``, intorder 8: the shell's 16-point rule);
- one Newton iteration (assembly + reduced sparse solve, one edge clamped) per dof, triangles
  against rectangles.

    python validation/bench_triangles.py            # 11, 21, 31
    python validation/bench_triangles.py --quick    # 21 only
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def _best(f, best):
    t = time.perf_counter()
    out = f()
    return min(best, time.perf_counter() - t), out


def _skfem_assembly(mesh):
    import skfem
    from skfem.helpers import dd, grad

    # a new element per mesh: ElementGlobal caches its inverse on the instance (TOOLCHAIN.md)
    basis = skfem.CellBasis(
        skfem.MeshTri(mesh.points.T.copy(), mesh.triangles.T.copy()),
        skfem.ElementVector(skfem.ElementTriArgyris(), 3),
        intorder=8,
    )

    @skfem.BilinearForm
    def plate_membrane(u, v, w):
        return np.einsum("ijk...,ijk...->...", dd(u), dd(v)) + np.einsum("ij...,ij...->...", grad(u), grad(v))

    return lambda: plate_membrane.assemble(basis), basis.N


def _newton(shell, problem, x):
    def iteration():
        _, g, K = shell.assemble(x, kind="exact")
        R = g.copy()
        R[problem.fixed] = 0.0
        return problem.reduced_solve(K, -R)

    iteration()  # the symbolic analysis, once per pattern
    return iteration


def bench(n, rounds):
    import cosserat_fem as cf
    from cosserat_fem.fem.trishell import TriShell
    from cosserat_fem.meshes import triangulated_rectangle

    material = cf.Material(1.0, 1e-3, 1e-4)
    shape = lambda a1, a2: (a1, a2, 0.1 * np.sin(np.pi * a1) * np.cos(np.pi * a2))  # noqa: E731
    edge = lambda a1, a2: np.isclose(a1, 0.0)  # noqa: E731
    mesh = triangulated_rectangle((0, 1), (0, 1), nodes=(n, n))
    tri = TriShell(mesh, material)
    rect = cf.Shell(cf.rectangle((0, 1), (0, 1), nodes=(n, n)), material)
    out = {}
    iterations = {}
    for name, shell in (("tri", tri), ("rect", rect)):
        x = shell.interpolate(shape)
        problem = cf.Problem(shell, constraints=[cf.Clamp(edge)], loads=[cf.SurfaceLoad((0, 0, -1e-3))])
        shell.assemble(x)
        iterations[name] = (shell, x, _newton(shell, problem, x))
    skfem_assemble, ndofs = _skfem_assembly(mesh)
    assert ndofs == tri.dof_count
    t = {k: np.inf for k in ("tri grad", "tri both", "skfem", "tri newton", "rect newton")}
    shell, x, newton = iterations["tri"]
    for _ in range(rounds):
        t["tri grad"], _ = _best(lambda: shell.assemble(x, kind=None), t["tri grad"])
        t["tri both"], _ = _best(lambda: shell.assemble(x, kind="exact"), t["tri both"])
        t["skfem"], _ = _best(skfem_assemble, t["skfem"])
        t["tri newton"], _ = _best(newton, t["tri newton"])
        t["rect newton"], _ = _best(iterations["rect"][2], t["rect newton"])
    hessian = t["tri both"] - t["tri grad"]
    per_dof = (t["tri newton"] / tri.dof_count) / (t["rect newton"] / rect.dof_count)
    out.update(
        {
            "nodes": f"{n} x {n}",
            "tri dofs": tri.dof_count,
            "tri hessian s": hessian,
            "skfem BilinearForm s": t["skfem"],
            "speed-up": t["skfem"] / hessian,
            "rect dofs": rect.dof_count,
            "tri newton s": t["tri newton"],
            "rect newton s": t["rect newton"],
            "newton per dof tri/rect": per_dof,
        }
    )
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="21 x 21 only")
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args(argv)
    from cosserat_fem.threads import thread_count

    print(f"kernel threads: {thread_count()} (COSSERAT_THREADS); scikit-fem: 1")
    rows = [bench(n, args.rounds) for n in ([21] if args.quick else [11, 21, 31])]
    cols = list(rows[0])
    print(" | ".join(cols))
    for row in rows:
        print(" | ".join(f"{row[c]:.3g}" if isinstance(row[c], float) else str(row[c]) for c in cols))


if __name__ == "__main__":
    main()
