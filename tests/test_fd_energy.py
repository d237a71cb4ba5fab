"""Energy, exact gradient and Hessian of the FD shell (conservative variant) against finite
differences; invariance under rigid motions; the paper's force K(r) r - t0 + l."""

import numpy as np
import pytest

import cosserat_fem as cf
from cosserat_fem.errors import MeshError
from cosserat_fem.fd import FDShell

MATERIALS = {
    "simplified": cf.Material((1.0, 1.3, 0.8), (0.02, 0.03, 0.025), (0.004, 0.002, 0.003)),
    "mixed": cf.Material.isotropic(200.0, 0.3, 0.05),
}


def curved_rest(a1, a2):
    return a1 + 0.1 * a2**2, a2 + 0.05 * a1 * a2, 0.3 * a1**2 - 0.2 * a1 * a2 + 0.1 * a2**2


def _shell(variant="conservative", material="simplified", nodes=(6, 7), rest=curved_rest):
    return FDShell(cf.rectangle((0.0, 1.0), (0.0, 1.2), nodes=nodes), MATERIALS[material], rest=rest, variant=variant)


def _random_state(shell, size=0.05, seed=0):
    rng = np.random.default_rng(seed)
    return shell.rest_dofs + size * rng.normal(size=shell.dof_count)


def _rotation(seed=4):
    q, _ = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))


@pytest.mark.parametrize("material", sorted(MATERIALS))
def test_gradient_matches_energy_differences(material):
    shell = _shell(material=material)
    rng = np.random.default_rng(1)
    for seed in range(3):
        x = _random_state(shell, seed=seed)
        g = shell.gradient(x)
        for _ in range(3):
            d = rng.normal(size=shell.dof_count)
            e = 1e-6
            fd = (shell.energy(x + e * d) - shell.energy(x - e * d)) / (2 * e)
            assert abs(fd - g @ d) <= 1e-6 * (abs(g @ d) + np.abs(g).max())


@pytest.mark.parametrize("material", sorted(MATERIALS))
def test_hessian_matches_gradient_differences(material):
    shell = _shell(material=material)
    rng = np.random.default_rng(2)
    x = _random_state(shell, seed=5)
    H = shell.hessian(x, "exact")
    assert abs(H - H.T).max() <= 1e-12 * abs(H).max()
    for _ in range(3):
        d = rng.normal(size=shell.dof_count)
        e = 1e-6
        fd = (shell.gradient(x + e * d) - shell.gradient(x - e * d)) / (2 * e)
        assert np.abs(fd - H @ d).max() <= 1e-6 * np.abs(H @ d).max()


def test_tangent_kinds():
    shell = _shell()
    x = _random_state(shell, size=0.1)
    E, g, H = shell.assemble(x, "exact")
    assert E == pytest.approx(shell.energy(x)) and np.allclose(g, shell.gradient(x))
    assert shell.assemble(x, None)[2] is None
    for kind in ("gauss-newton", "projected"):
        K = shell.hessian(x, kind).toarray()
        assert np.linalg.eigvalsh(K).min() >= -1e-10 * np.abs(K).max(), kind
    assert np.linalg.eigvalsh(H.toarray()).min() < -1e-8 * abs(H).max()  # a curved state is indefinite
    # at rest the stresses vanish, so every kind is the same matrix
    H0 = shell.hessian(shell.rest_dofs, "exact")
    for kind in ("gauss-newton", "projected"):
        assert abs(shell.hessian(shell.rest_dofs, kind) - H0).max() <= 1e-10 * abs(H0).max()
    with pytest.raises(MeshError, match="kind must be one of"):
        shell.assemble(x, "newton")


@pytest.mark.parametrize("variant", ["paper", "one-sided", "conservative"])
def test_rest_and_rigid_motions_are_free(variant):
    shell = _shell(variant)
    X0 = shell.positions(shell.rest_dofs)
    moved = (X0 @ _rotation().T + np.array([0.3, -1.0, 2.0])).ravel()
    scale = np.abs(shell.energy_gradient(_random_state(shell))).max()
    for x in (shell.rest_dofs, moved):
        assert abs(shell.energy(x)) <= 1e-24 + 1e-12 * scale
        assert np.abs(shell.energy_gradient(x)).max() <= 1e-10 * scale
        assert np.abs(shell.internal_force(x)).max() <= 1e-10 * scale
    assert shell.energy(_random_state(shell)) > 0


def test_paper_force_is_the_linearisation_at_flat_rest():
    # K(r) r - t0 + l misses only the dn terms, which are second order at a flat rest state
    for variant in ("paper", "one-sided"):
        shell = _shell(variant, rest=None)
        H0 = shell.energy_hessian(shell.rest_dofs)
        u = np.random.default_rng(7).normal(size=shell.dof_count)
        rel = []
        for eps in (1e-2, 1e-3, 1e-4):
            f = shell.internal_force(shell.rest_dofs + eps * u) / eps
            rel.append(np.abs(f - H0 @ u).max() / np.abs(H0 @ u).max())
        # the mismatch falls like eps (one decade per decade): the linearisations agree
        assert 0.8 < np.log10(rel[0] / rel[1]) < 1.2 and 0.8 < np.log10(rel[1] / rel[2]) < 1.2, rel


def test_paper_stretch_force_is_exact_for_plane_deformations():
    # with no coupling and B = 0 the frozen-normal bending force loses nothing: K r = dE/dr
    mat = cf.Material((1.0, 1.3, 0.8), (0.02, 0.03, 0.025))
    shell = FDShell(cf.rectangle(nodes=(6, 7)), mat, variant="one-sided")
    rng = np.random.default_rng(3)
    x = shell.positions(shell.rest_dofs)
    x[:, :2] += 0.05 * rng.normal(size=(shell.node_count, 2))
    g = shell.energy_gradient(x.ravel())
    assert np.abs(shell.internal_force(x.ravel()) - g).max() <= 1e-12 * np.abs(g).max()
    # with coupling the frozen normal does miss something: the paper force is not the gradient
    shell_c = FDShell(cf.rectangle(nodes=(6, 7)), MATERIALS["simplified"], variant="one-sided")
    g_c = shell_c.energy_gradient(x.ravel())
    assert np.abs(shell_c.internal_force(x.ravel()) - g_c).max() > 1e-6 * np.abs(g_c).max()


def test_rigidity_matrix_properties():
    shell = _shell("paper", rest=None)
    K0 = shell.stiffness_matrix(shell.rest_dofs)
    assert abs(K0 - K0.T).max() == 0.0
    # at rest p = 0: only the bending part, a sum of D^T (2 A Q n n^T) D, positive semi-definite
    assert np.linalg.eigvalsh(K0.toarray()).min() >= -1e-10 * abs(K0).max()
    x = _random_state(shell, 0.05)
    K, t0, l, normals = shell.paper_terms(x)
    assert np.allclose(K @ x - t0 + l, shell.internal_force(x))
    assert np.allclose(t0, 0.0)  # flat rest state: t = K(r) r exactly (eq. 34)
    E, f, T = shell.assemble(x)
    assert np.allclose(f, shell.internal_force(x)) and abs(T - K).max() == 0.0
    assert not np.allclose(f, shell.energy_gradient(x))  # documented: not the exact gradient


def test_previous_normals_are_kept_where_flat():
    shell = _shell("paper", rest=None)
    prev = np.tile([0.0, 0.6, 0.8], (shell.node_count, 1))
    n = shell.normals(shell.rest_dofs, prev)
    assert np.allclose(n, prev)  # everything flat at rest: the previous normals survive
    x = _random_state(shell, 0.05)
    n_cur = shell.normals(x)
    n_kept = shell.normals(x, prev)
    bent = np.linalg.norm(n_cur, axis=1) > 0
    assert np.allclose(n_kept[bent], n_cur[bent])  # curved nodes: the tangents' normal
    k, l = shell.grid.node_kl().T
    far = (k == shell.grid.shape[0] - 1) | (l == shell.grid.shape[1] - 1)
    assert np.all(np.linalg.norm(n_cur[far], axis=1) == 0)  # dropped tangents: no normal
    assert np.allclose(n_kept[far], prev[far])


@pytest.mark.parametrize("variant", ["paper", "one-sided"])
@pytest.mark.parametrize("material", sorted(MATERIALS))
def test_rigidity_matrix_is_the_operator_product(variant, material):
    """K(r) from the fixed-pattern map (cosserat_fem.fd.stiffness) equals S^T blockdiag(M_n) S
    with the node blocks written out: P_n (x) I on (r_1, r_2), p_11 = A sigma_11,
    p_12 = A sigma_12 / 2, p_22 = A sigma_22 (sigma = 2 Q_ee eps), and 2 A Q_kk,pr n n^T on
    (r_p, r_r), on a curved rest state and a random state."""
    import scipy.sparse as sp

    shell = _shell(variant, material, nodes=(7, 6))
    x = _random_state(shell, 0.03, seed=5)
    K, _, _, n = shell.paper_terms(x)
    S, nn, A, Q = shell.stacked_operator, shell.node_count, shell.node_area, shell.Q
    q = (S @ x).reshape(nn, 5, 3)
    r1, r2 = q[:, 0], q[:, 1]
    G = np.column_stack([np.sum(r1 * r1, 1), np.sum(r1 * r2, 1), np.sum(r2 * r2, 1)])
    sig = 2.0 * np.einsum("nij,nj->ni", Q[:, :3, :3], 0.5 * (G - shell.G0))
    P = np.stack([A * sig[:, 0], 0.5 * A * sig[:, 1], 0.5 * A * sig[:, 1], A * sig[:, 2]], 1).reshape(nn, 2, 2)
    M = np.zeros((nn, 15, 15))
    M[:, :6, :6] = np.einsum("nxy,ab->nxayb", P, np.eye(3)).reshape(nn, 6, 6)
    M[:, 6:, 6:] = np.einsum("kpr,ka,kb->kparb", 2.0 * A[:, None, None] * Q[:, 3:, 3:], n, n).reshape(nn, 9, 9)
    reference = S.T @ sp.block_diag(list(M), format="csr") @ S
    assert abs(K - reference).max() <= 1e-14 * abs(reference).max()
    assert abs(K - K.T).max() == 0.0
