"""The blocked, chunked assembly of the Hermite shell against a plain per-point reference.

These guard the fast paths of :mod:`cosserat_fem.fem.kernel` and
:mod:`cosserat_fem.fem.assembly` (pre-scaled tables, widened Gauss-Newton product, CSR-order
accumulation); they check values only, never timings.
"""

import numpy as np
import pytest

from cosserat_fem import Material, Shell, grid, rectangle
from cosserat_fem.fem.assembly import BlockPattern
from cosserat_fem.strain import strain_jacobian, strain_second_variation

MATERIAL = Material.isotropic(100.0, 0.3, 0.05)


def cylinder_patch(a1, a2):
    return np.cos(a1), np.sin(a1), a2 + 0.1 * a1 * a2


def _reference(shell, x, kind):
    """Energy, gradient and dense tangent by a loop over elements and quadrature points."""
    k = shell.kernel
    nq = k.nq
    n = shell.dof_count
    E, g, K = 0.0, np.zeros(n), np.zeros((n, n))
    for e in range(shell.elements.shape[0]):
        dofs = shell.element_dofs[e]
        c = x[dofs]
        sc = np.tile(k.kind_scale[e], 4)  # per local function k = 4 node + kind
        for p in range(nq):
            r = e * nq + p
            # L[(x, a), (k, a)]: dof -> derivative vector at the point
            T = k.T[:, :, p] * k.inv_h[e][:, None] * sc[None, :]  # (5, 16)
            L = np.kron(T, np.eye(3))  # (15, 48)
            q = (L @ c).reshape(1, 5, 3)
            s, ds = strain_jacobian(q, k.G0[r : r + 1], k.B0[r : r + 1])
            Q2 = 2.0 * k.Q[r]
            sigma = Q2 @ s[0]
            w = k.dA0[r]
            E += 0.5 * s[0] @ sigma * w
            g[dofs] += L.T @ (ds[0].T @ sigma) * w
            H = ds[0].T @ Q2 @ ds[0]
            if kind != "gauss-newton":
                H = H + strain_second_variation(q, sigma[None])[0]
            if kind == "projected":
                lam, V = np.linalg.eigh(H * w)
                H = (V * np.maximum(lam, 0.0)) @ V.T / w
            K[np.ix_(dofs, dofs)] += L.T @ H @ L * w
    return E, g, K


@pytest.mark.parametrize("kind", ["exact", "gauss-newton", "projected"])
@pytest.mark.parametrize(
    "mesh",
    [rectangle((0.0, 1.2), (0.0, 1.0), nodes=(4, 3)), grid([0.0, 0.3, 0.5, 1.2], [0.0, 0.4, 1.0])],
    ids=["uniform", "graded"],
)
def test_assembly_matches_per_point_reference(mesh, kind, rng):
    shell = Shell(mesh, MATERIAL, rest=cylinder_patch)
    x = shell.rest_dofs + 0.05 * rng.normal(size=shell.dof_count) * shell.dof_scale
    E, g, K = shell.assemble(x, kind=kind)
    E0, g0, K0 = _reference(shell, x, kind)
    assert E == pytest.approx(E0, rel=1e-12)
    assert np.abs(g - g0).max() <= 1e-11 * np.abs(g0).max()
    assert np.abs(K.toarray() - K0).max() <= 1e-11 * np.abs(K0).max()
    assert K.has_sorted_indices


def test_prescaled_tables_match_per_element_scaling(rng):
    """A linspace grid (sizes equal up to the last bit) takes the pre-scaled tables; the
    per-element path gives the same tangent."""
    shell = Shell(rectangle((0.0, 1.0), (0.0, 0.7), nodes=(9, 7)), MATERIAL, rest=cylinder_patch)
    assert len(shell.kernel._scaled) == len(shell.kernel.chunks)
    x = shell.rest_dofs + 0.05 * rng.normal(size=shell.dof_count) * shell.dof_scale
    E, g, K = shell.assemble(x)
    shell.kernel._scaled.clear()
    shell.kernel._product_tables.clear()
    shell.kernel._plans.clear()
    E1, g1, K1 = shell.assemble(x)
    assert E == pytest.approx(E1, rel=1e-13)
    assert np.abs(g - g1).max() <= 1e-10 * np.abs(g).max()
    assert abs(K - K1).max() <= 1e-10 * abs(K).max()


def test_block_pattern_accumulates_in_csr_order(rng):
    elements = np.array([[0, 3, 4, 1], [1, 4, 5, 2], [3, 6, 7, 4]])
    pattern = BlockPattern(elements, 8, 2)
    blocks = rng.normal(size=(3, 4, 2, 4, 2))
    dense = np.zeros((16, 16))
    for e, nodes in enumerate(elements):
        dofs = (nodes[:, None] * 2 + np.arange(2)).ravel()
        dense[np.ix_(dofs, dofs)] += blocks[e].reshape(8, 8)
    data = pattern.zeros()
    pattern.add(data, slice(0, 3), blocks)
    A = pattern.to_csr(data)
    assert np.array_equal(A.toarray(), dense)
    # symmetric blocks given by their upper node pairs, in both accepted shapes
    pairs = tuple((i, j) for i in range(4) for j in range(i, 4))
    sym = blocks.reshape(3, 8, 8) + blocks.reshape(3, 8, 8).transpose(0, 2, 1)
    sym = sym.reshape(3, 4, 2, 4, 2)
    upper = np.stack([sym[:, i, :, j, :] for i, j in pairs], axis=1)  # (3, 10, 2, 2)
    for shaped in (upper, upper.reshape(3, len(pairs), 1, 2, 1, 2)):
        data = pattern.zeros()
        pattern.add_symmetric(data, slice(0, 3), shaped, pairs)
        assert np.allclose(pattern.to_csr(data).toarray(), dense + dense.T, rtol=0, atol=1e-14)


def test_mass_matrix_is_symmetric_and_integrates_the_area():
    shell = Shell(rectangle((0.0, 2.0), (0.0, 1.0), nodes=(5, 4)), MATERIAL, mass=3.0)
    M = shell.mass_matrix()
    assert abs(M - M.T).max() <= 1e-15 * abs(M).max()
    # a rigid translation (1, 0, 0): value dofs 1, derivative dofs 0, kinetic mass = total mass
    t = np.zeros(shell.dof_count)
    t[shell.dof_index(np.arange(shell.node_count), (0,), (0,))] = 1.0
    assert t @ (M @ t) == pytest.approx(3.0, rel=1e-12)


@pytest.mark.parametrize(
    "mesh", [rectangle((0, 2), (0, 1), nodes=(7, 5)), grid([0, 0.3, 1.0, 1.2], [0, 0.5, 0.6, 2.0])]
)
def test_quadrature_tensor_matrix_is_the_operator_product(mesh, rng):
    """The per-element assembly of sum_q P_q^T D_q P_q (the fluid's damping) equals the product
    of the point-value operator with the block-diagonal D, on a uniform and a graded grid."""
    import scipy.sparse as sp

    shell = Shell(mesh, Material(1.0, 1e-2, 1e-3))
    a1, a2, _ = shell.surface_quadrature()
    P = shell.point_operator(a1, a2)
    A = rng.normal(size=(a1.size, 3, 3))
    D = A + A.transpose(0, 2, 1)
    reference = P.T @ sp.block_diag(list(D), format="csr") @ P
    K = shell.quadrature_tensor_matrix(D)
    assert abs(K - reference).max() <= 1e-13 * abs(reference).max()


def test_tangent_sums_keep_the_assembled_pattern(rng):
    """Sums of matrices on the shell's pattern keep it, explicit zeros included (SciPy's sum
    drops them, which changed the pattern at every step and forced a new symbolic analysis of
    every solve); the values are those of the plain sum; a diagonal shift keeps it too."""
    import scipy.sparse as sp

    from cosserat_fem.linalg import combine, shift_diagonal

    shell = Shell(rectangle((0, 1), (0, 1), nodes=(5, 4)), Material(1.0, 1e-2, 1e-3), mass=2.0, damping=0.5)
    x = shell.rest_dofs + 0.01 * rng.normal(size=shell.dof_count)
    _, _, K = shell.assemble(x, kind="exact")
    M, C = shell.mass_matrix(), shell.damping_matrix(x)
    K.data[::7] = 0.0  # entries that happen to vanish
    other = sp.random(shell.dof_count, shell.dof_count, density=1e-3, random_state=1, format="csr")
    T = combine([(2.0, K), (3.0, M), (0.5, C), (1.0, None), (1.0, sp.csr_matrix(K.shape))])
    assert T.nnz == K.nnz and np.array_equal(T.indices, K.indices) and np.array_equal(T.indptr, K.indptr)
    assert abs(T - (2.0 * K + 3.0 * M + 0.5 * C)).max() <= 1e-14 * abs(T).max()
    U = combine([(1.0, K), (2.0, other)])  # another pattern: the plain sum
    assert abs(U - (K + 2.0 * other)).max() <= 1e-14 * abs(U).max()
    d = rng.uniform(1, 2, size=shell.dof_count)
    S = shift_diagonal(K, d)
    assert S.nnz == K.nnz and abs(S - (K + sp.diags(d))).max() <= 1e-14 * abs(S).max()
    # the diagonal's positions are kept for the last pattern: a second call on K's index arrays
    # reuses them, a matrix of the same shape on other arrays (a diagonal entry missing) does not
    S2 = shift_diagonal(combine([(1.0, K)]), 2.0 * d)
    assert abs(S2 - (K + sp.diags(2.0 * d))).max() <= 1e-14 * abs(S2).max()
    holed = K.tolil()
    holed[3, 3] = 0.0
    holed = sp.csr_matrix(holed.tocsr())
    holed.eliminate_zeros()
    S3 = shift_diagonal(holed, d)
    assert abs(S3 - (holed + sp.diags(d))).max() <= 1e-14 * abs(S3).max()
    shifted = K.copy()  # same pattern on new arrays, other values: compared, not assumed
    shifted.data[:] = rng.normal(size=K.nnz)
    S4 = shift_diagonal(shifted, d)
    assert S4.nnz == K.nnz and abs(S4 - (shifted + sp.diags(d))).max() <= 1e-14 * abs(S4).max()


def test_fd_quadrature_tensor_matrix_is_the_operator_product(rng):
    """The same identity for the finite-difference shell (its quadrature points are the nodes)."""
    import scipy.sparse as sp

    from cosserat_fem.fd import FDShell

    shell = FDShell(rectangle((0, 2), (0, 1), nodes=(6, 4)), Material(1.0, 1e-2, 1e-3))
    a1, a2, _ = shell.surface_quadrature()
    P = shell.point_operator(a1, a2)
    A = rng.normal(size=(a1.size, 3, 3))
    D = A + A.transpose(0, 2, 1)
    reference = P.T @ sp.block_diag(list(D), format="csr") @ P
    assert abs(shell.quadrature_tensor_matrix(D) - reference).max() <= 1e-13 * abs(reference).max()


@pytest.mark.parametrize("kind", [None, "exact", "projected"])
def test_assembly_is_bit_identical_on_any_thread_count(kind, rng):
    """The chunks run on several threads (cosserat_fem.threads); their sums are combined in
    chunk order, so one, two and three threads give the same bits. 17 x 13 nodes: 192 elements,
    two chunks of 96."""
    from cosserat_fem.threads import kernel_threads

    shell = Shell(rectangle((0.0, 1.0), (0.0, 0.7), nodes=(17, 13)), MATERIAL, rest=cylinder_patch)
    assert len(shell.kernel.chunks) == 2
    x = shell.rest_dofs + 0.05 * rng.normal(size=shell.dof_count) * shell.dof_scale
    results = []
    for threads in (1, 2, 3):
        with kernel_threads(threads):
            E, g, K = shell.assemble(x, kind=kind)
            results.append((E, g, None if K is None else K.data.copy(), shell.energy(x), shell.area(x)))
    E1, g1, K1, W1, A1 = results[0]
    assert E1 == pytest.approx(W1, rel=1e-12) and E1 > 0.0
    for E, g, K, W, A in results[1:]:
        assert E == E1 and W == W1 and A == A1
        assert np.array_equal(g, g1)
        assert (K is None and K1 is None) or np.array_equal(K, K1)


def test_kernel_threads_refuses_a_bad_count_and_reports_worker_errors():
    from cosserat_fem.threads import kernel_threads, ordered_map, thread_count

    with pytest.raises(ValueError, match="at least 1"):
        with kernel_threads(0):
            pass
    before = thread_count()

    def fail_on_three(i):
        if i == 3:
            raise ArithmeticError("item 3")
        return i * i

    with kernel_threads(2):
        assert list(ordered_map(lambda i: i * i, range(9))) == [i * i for i in range(9)]
        with pytest.raises(ArithmeticError, match="item 3"):
            list(ordered_map(fail_on_three, range(9)))
    assert thread_count() == before


def test_kernel_threads_follow_the_callers_floating_point_error_state():
    """np.errstate is per thread: the pool threads take the caller's, so that a diverging step
    run under errstate(all="ignore") stays quiet and one under "raise" raises."""
    from cosserat_fem.threads import kernel_threads, ordered_map

    def overflow(i):
        return np.exp(np.array([1000.0 + i]))[0]

    with kernel_threads(2):
        with np.errstate(over="raise"):
            with pytest.raises(FloatingPointError):
                list(ordered_map(overflow, range(4)))
        with np.errstate(over="ignore"):
            import warnings

            with warnings.catch_warnings():
                warnings.simplefilter("error")
                assert all(np.isinf(v) for v in ordered_map(overflow, range(4)))
        calls = []
        with np.errstate(over="call", call=lambda kind, flag: calls.append(kind)):
            assert all(np.isinf(v) for v in ordered_map(overflow, range(4)))
        assert calls == ["overflow"] * 4


def test_shells_pickle_and_copy_with_their_kernel_state(rng):
    """The kernel's per-thread workspaces are left out of a pickle or a deep copy (threading.local
    cannot be pickled), so a shell can be sent to another process and gives the same numbers."""
    import copy
    import pickle

    shell = Shell(rectangle((0.0, 1.0), (0.0, 0.7), nodes=(6, 5)), MATERIAL, rest=cylinder_patch)
    x = shell.rest_dofs + 0.05 * rng.normal(size=shell.dof_count) * shell.dof_scale
    E, g, K = shell.assemble(x)
    for other in (pickle.loads(pickle.dumps(shell)), copy.deepcopy(shell)):
        E1, g1, K1 = other.assemble(x)
        assert E1 == E and np.array_equal(g1, g) and np.array_equal(K1.data, K.data)


def test_kernel_threads_can_change_while_another_thread_assembles(rng):
    """The thread count is process-wide; a pool is never shut down while it may be in use, so an
    assembly running in another thread is not broken when the count changes under it."""
    import threading

    from cosserat_fem.threads import kernel_threads

    shell = Shell(rectangle((0.0, 1.0), (0.0, 0.7), nodes=(17, 13)), MATERIAL)
    x = shell.rest_dofs + 0.02 * rng.normal(size=shell.dof_count) * shell.dof_scale
    E0 = shell.energy(x)
    errors, energies = [], []

    def loop():
        try:
            for _ in range(6):
                energies.append(shell.assemble(x, kind=None)[0])
        except Exception as exc:  # recorded and asserted below
            errors.append(exc)

    worker = threading.Thread(target=loop)
    worker.start()
    for count in (3, 2, 3, 1, 2):
        with kernel_threads(count):
            shell.energy(x)
    worker.join()
    assert not errors and len(energies) == 6 and all(e == pytest.approx(E0, rel=1e-12) for e in energies)


def test_elements_are_split_into_an_even_number_of_equal_chunks():
    """Every element in exactly one chunk, in order, at most CHUNK each, sizes within one of each
    other, and an even number of chunks when there are several (two threads get the same work)."""
    from cosserat_fem.fem.kernel import CHUNK, _chunks

    for count in (1, 5, CHUNK, CHUNK + 1, 192, 900, 3600, 10000, 40000):
        chunks = _chunks(count)
        sizes = [c.stop - c.start for c in chunks]
        assert chunks[0].start == 0 and chunks[-1].stop == count
        assert all(a.stop == b.start for a, b in zip(chunks, chunks[1:]))
        assert max(sizes) <= CHUNK and max(sizes) - min(sizes) <= 1
        assert len(chunks) == 1 or len(chunks) % 2 == 0


def test_damping_matrix_is_the_point_integral_of_its_density(rng):
    """The paper's area-weighted damping matrix (eq. 35) against its definition written out:
    P^T diag(rho_q w_q) P (x) I3 with P the values of the basis at the quadrature points and
    rho_q = lambda0 (A / A0) J_q, on rectangular elements (hx != hy) and a deformed state."""
    grid = rectangle((0, 1.3), (0, 0.7), nodes=(6, 5))
    shell = Shell(grid, Material(1.0, 1e-2, 1e-3), mass=2.0, damping=0.5)
    x = shell.rest_dofs + 0.05 * rng.normal(size=shell.dof_count) * shell.dof_scale
    C = shell.damping_matrix(x).toarray()
    a1, a2, w = shell.surface_quadrature()
    P = shell.point_operator(a1, a2).toarray()  # (3 points, dofs)
    J = shell.kernel.area_ratios(x)
    rho = shell.damping / shell.rest_area() * (shell.area(x) / shell.rest_area()) * J
    expected = P.T @ (np.repeat(rho * w, 3)[:, None] * P)
    assert abs(C - expected).max() <= 1e-13 * abs(expected).max()
    assert abs(C - C.T).max() <= 1e-15 * abs(C).max()
