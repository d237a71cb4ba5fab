"""The sparse solver: accuracy, inertia (Cholesky first, LDL^T when indefinite), reuse."""

import numpy as np
import pytest
import scipy.sparse as sp

from cosserat_fem.linalg import LinearSolver, available_backends

needs_pardiso = pytest.mark.skipif("pardiso" not in available_backends(), reason="PARDISO does not load here")


def symmetric(n, shift, seed=2):
    A = sp.random(n, n, density=0.05, random_state=seed)
    A = (A + A.T + shift * sp.eye(n)).tocsr()
    return A, np.linalg.eigvalsh(A.toarray())


@needs_pardiso
@pytest.mark.parametrize("shift", [8.0, 2.0, 0.7, -1.0])
def test_pardiso_reports_the_inertia_and_solves_accurately(shift, rng):
    A, eig = symmetric(120, shift)
    assert np.abs(eig).min() > 1e-3  # well away from singular
    solver = LinearSolver("pardiso")
    b = rng.normal(size=A.shape[0])
    x = solver.solve(sp.triu(A, format="csr"), b)
    assert solver.negative == int((eig < 0).sum())
    assert np.abs(A @ x - b).max() <= 1e-9 * (np.abs(A).max() * np.abs(x).max() + np.abs(b).max())


@needs_pardiso
def test_cholesky_first_then_ldlt_while_indefinite_then_cholesky_again(rng):
    spd, eig = symmetric(80, 10.0)
    assert eig.min() > 0
    indefinite, eig_i = symmetric(80, 0.5)
    assert (eig_i < 0).sum() > 0
    solver = LinearSolver("pardiso")
    impl = solver._impl
    b = rng.normal(size=80)
    solver.solve(sp.triu(spd, format="csr"), b)
    assert impl._active is impl._chol and solver.negative == 0
    solver.solve(sp.triu(indefinite, format="csr"), b)
    assert impl._active is impl._ldlt and solver.negative == int((eig_i < 0).sum())
    # the next SKIP factorisations, positive definite or not, go straight to LDL^T ...
    for _ in range(impl.SKIP):
        solver.solve(sp.triu(spd, format="csr"), b)
        assert impl._active is impl._ldlt and solver.negative == 0
    # ... and then Cholesky is tried again
    solver.solve(sp.triu(spd, format="csr"), b)
    assert impl._active is impl._chol
    # a checkpoint resets the choice as well as the analysis
    solver.solve(sp.triu(indefinite, format="csr"), b)
    solver.reset_analysis()
    solver.solve(sp.triu(spd, format="csr"), b)
    assert impl._active is impl._chol


@pytest.mark.parametrize("backend", available_backends())
def test_both_backends_agree(backend, rng):
    A, _ = symmetric(60, -0.3, seed=5)
    b = rng.normal(size=60)
    x = LinearSolver(backend).solve(sp.triu(A, format="csr"), b)
    assert np.allclose(x, np.linalg.solve(A.toarray(), b), rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("backend", available_backends())
def test_a_matrix_without_stored_diagonal_entries_is_solved(backend, rng):
    """PARDISO needs every diagonal entry stored; a matrix missing some (zero on the diagonal,
    nonzero off it) is completed with explicit zeros instead of crashing the solver."""
    n = 6
    A = np.diag([2.0, 0.0, 3.0, 0.0, 5.0, 4.0])
    A[0, 1] = A[1, 0] = 1.0
    A[2, 3] = A[3, 2] = 1.0
    U = sp.triu(sp.csr_matrix(A), format="csr")
    U.eliminate_zeros()
    assert U.diagonal()[1] == 0.0 and U.nnz == 6
    b = rng.normal(size=n)
    solver = LinearSolver(backend)
    x = solver.solve(U, b)
    assert np.allclose(A @ x, b, atol=1e-10)
    if solver.reports_inertia:
        assert solver.negative == int((np.linalg.eigvalsh(A) < 0).sum())


def test_symmetric_infinity_norm_from_the_upper_triangle(rng):
    """The norm used by the backward-error check, computed from the stored upper triangle, equals
    the dense infinity norm of the full symmetric matrix (explicit zero diagonals included)."""
    import scipy.sparse as sp

    from cosserat_fem.linalg import _sym_inf_norm, _with_diagonal

    A = sp.random(40, 40, density=0.15, random_state=3, format="csr")
    A = A + A.T - sp.diags(rng.normal(size=40))
    A = A.tolil()
    A[7, 7] = 0.0  # a row whose diagonal is missing from the pattern
    U = _with_diagonal(sp.triu(A.tocsr(), format="csr"))
    assert np.array_equal(U.data[U.indptr[:-1]], A.toarray().diagonal())
    assert _sym_inf_norm(U) == pytest.approx(np.abs(A.toarray()).sum(axis=1).max(), rel=1e-14)


@pytest.mark.parametrize("backend", available_backends())
def test_recorded_backward_error_bounds_the_exact_one(backend, rng):
    """The backward error is recorded as |r| / |b| when that bound already meets the tolerance
    (the norm of A is then not computed), else exactly; either way it is at least the exact
    normwise backward error |r| / (|A| |x| + |b|) of the returned solution."""
    A, _ = symmetric(90, 3.0, seed=7)
    solver = LinearSolver(backend)
    b = rng.normal(size=90)
    norm_A = np.abs(A).sum(axis=1).max()
    x = solver.solve(sp.triu(A, format="csr"), b)
    # the solver forms A x from the upper triangle, this test from all of A: the two residuals
    # differ by the round-off of the product, up to a few eps (|A| |x| + |b|)
    roundoff = 16 * np.finfo(float).eps * (norm_A * np.abs(x).max() + np.abs(b).max())
    r = np.abs(A @ x - b).max()
    exact = r / (norm_A * np.abs(x).max() + np.abs(b).max())
    assert exact <= solver.backward_error * (1 + 1e-12) + roundoff / (norm_A * np.abs(x).max() + np.abs(b).max())
    assert solver.backward_error <= solver.tolerance
    x = solver.resolve(b)  # the same check on a reused factorisation
    assert np.abs(A @ x - b).max() <= solver.backward_error * np.abs(b).max() * (1 + 1e-12) + roundoff


def test_same_pattern_knows_views_of_the_same_index_arrays():
    """Matrices built on the same index arrays (SciPy wraps them in new views) have the same
    pattern without a comparison; a copied pattern compares equal by value; a changed one not."""
    from cosserat_fem.linalg import pattern_of, same_pattern

    A = sp.random(30, 30, density=0.2, random_state=1, format="csr")
    A.sort_indices()
    B = sp.csr_matrix((2.0 * A.data, A.indices, A.indptr), shape=A.shape)
    assert same_pattern(A, B) and same_pattern(pattern_of(A), B) and same_pattern(B, pattern_of(A))
    C = sp.csr_matrix((A.data.copy(), A.indices.copy(), A.indptr.copy()), shape=A.shape)
    assert same_pattern(pattern_of(A), C)
    D = A.copy().tolil()
    D[0, 0] = D[0, 0] + 1.0 if A[0, 0] == 0 else 0.0
    D = D.tocsr()
    D.eliminate_zeros()
    assert not same_pattern(pattern_of(A), D)


@needs_pardiso
def test_a_new_pardiso_solver_does_not_search_the_environment_for_mkl(monkeypatch, rng):
    """pypardiso searched every lib* tree of the environment recursively for MKL at each solver
    (0.4 to 0.9 s, twice per run); the library is located once per process (linalg._locate_mkl_rt)."""
    import glob
    import os
    from ctypes.util import find_library

    assert os.environ.get("PYPARDISO_MKL_RT") or find_library("mkl_rt") or find_library("mkl_rt.1")

    def refuse(*args, **kwargs):
        raise AssertionError(f"a recursive search for MKL: glob{args}")

    monkeypatch.setattr(glob, "glob", refuse)
    A, _ = symmetric(60, 8.0)
    b = rng.normal(size=A.shape[0])
    x = LinearSolver("pardiso").solve(sp.triu(A, format="csr"), b)
    assert np.abs(A @ x - b).max() < 1e-9 * np.abs(b).max()


def test_compact_products_equal_the_stored_pattern_s_to_the_bit():
    """linalg.compact drops a matrix's stored zeros for products: on the mass and damping
    matrices of a 7 x 5 shell (stored on the tangent's pattern, two thirds zeros) A @ v is the
    same to the bit, the compact form keeps the nonzeros of the matrices seen on the pattern (the
    damping matrix has some where the mass matrix has zeros), a matrix with a nonzero outside
    them grows the kept entries (and stays exact), and
    a matrix given again is not compacted again (the mass matrix between steps' damping matrices)."""
    import scipy.sparse as sp

    from cosserat_fem import Material, Shell, linalg, rectangle

    shell = Shell(rectangle((0, 1.0), (0, 0.8), nodes=(7, 5)), Material(10.0, 1e-3), mass=0.3, damping=0.2)
    x = shell.rest_dofs + 0.05 * np.random.default_rng(1).standard_normal(shell.dof_count)
    M, C = shell.mass_matrix(), shell.damping_matrix(x)
    assert M.nnz == C.nnz and np.count_nonzero(M.data) < 0.4 * M.nnz
    v = np.random.default_rng(2).standard_normal(shell.dof_count)
    seen = np.zeros(M.nnz, dtype=bool)
    for A in (M, C):
        B = linalg.compact(A)
        seen |= A.data != 0
        assert B.nnz == np.count_nonzero(seen) and np.array_equal(B @ v, A @ v)
        assert linalg.compact(A) is B
    D = sp.csr_matrix((M.data.copy(), M.indices, M.indptr), shape=M.shape)
    zeros = np.flatnonzero(D.data == 0)
    D.data[zeros[::7]] = 1.5  # nonzeros where M has stored zeros
    E = linalg.compact(D)
    seen |= D.data != 0
    assert E.nnz == np.count_nonzero(seen) > B.nnz and np.array_equal(E @ v, D @ v)
    assert np.array_equal(linalg.compact(sp.csr_matrix(M.copy())) @ v, M @ v)  # on the grown plan
    kept = linalg.compact(M)  # a run: the mass matrix stays compacted while each step's damping matrix comes and goes
    for step in range(3):
        assert linalg.compact(shell.damping_matrix(x + 0.01 * step)) is not None and linalg.compact(M) is kept
