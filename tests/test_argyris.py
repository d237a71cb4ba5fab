"""The Argyris element: reference duality, interpolation at fitted rates (offset and graded
meshes, unstructured disks), and C1 continuity measured across every interior edge."""

import numpy as np
import pytest
from conftest import fitted_rate

from cosserat_fem.fem import argyris
from cosserat_fem.fem.argyris import reference_basis
from cosserat_fem.fem.trispace import ArgyrisSpace
from cosserat_fem.meshes import disk, triangulated_rectangle
from cosserat_fem.trimesh import TriMesh


def _field(x0, y0):
    """f = sin(X) cos(2 Y) with X = x - x0, Y = y - y0, and its partial derivatives."""

    def f(p, q, x, y):
        X, Y = x - x0, y - y0
        fx = [np.sin(X), np.cos(X), -np.sin(X), -np.cos(X)][p]
        fy = [np.cos(2 * Y), -2 * np.sin(2 * Y), -4 * np.cos(2 * Y), 8 * np.sin(2 * Y)][q]
        return fx * fy

    def jet(x, y):
        return {(p, q): f(p, q, x, y)[..., None] for p in range(3) for q in range(3 - p)}

    return f, jet


def _max_errors(mesh, f, jet, points):
    S = ArgyrisSpace(mesh)
    c = S.interpolate(jet)
    x, y = points
    return [np.abs(S.evaluate(c, x, y, p, q)[:, 0] - f(p, q, x, y)).max() for p, q in ((0, 0), (1, 0), (0, 2))]


def test_reference_basis_is_dual_to_the_functionals():
    D = np.zeros((21, 21))
    for v, (x, y) in enumerate(argyris.VERTICES):
        for j, (p, q) in enumerate(argyris.VERTEX_DERIVATIVES):
            D[6 * v + j] = reference_basis(x, y, p, q)
    for i in range(3):
        (x, y), (nx, ny) = argyris._MID[i], argyris.REFERENCE_NORMALS[i]
        D[18 + i] = nx * reference_basis(x, y, 1, 0) + ny * reference_basis(x, y, 0, 1)
    assert np.abs(D - np.eye(21)).max() < 1e-12
    # the quintic midpoint-slope weights reproduce g'(1/2) of random quintics
    rng = np.random.default_rng(0)
    g = np.polynomial.Polynomial(rng.normal(size=6))
    ends = [g(0), g.deriv()(0), g.deriv(2)(0), g(1), g.deriv()(1), g.deriv(2)(1)]
    assert argyris.MIDPOINT_SLOPE @ ends == pytest.approx(g.deriv()(0.5), rel=1e-13)


@pytest.mark.parametrize("offset", [0.0, 1e3])
def test_interpolation_rates_structured_and_offset(offset):
    """Max-norm errors of u, du/da1 and d2u/da2^2 at random points: O(h^6), O(h^5), O(h^4), the
    same far from the origin (a basis on global monomials loses everything at +1e3)."""
    f, jet = _field(offset, offset)
    rng = np.random.default_rng(1)
    pts = (offset + rng.uniform(0, 2, 1500), offset + rng.uniform(0, 1.5, 1500))
    hs, errs = [], []
    for n in (5, 9, 17, 33):
        m = triangulated_rectangle((offset, offset + 2), (offset, offset + 1.5), nodes=(n, n))
        hs.append(2.0 / (n - 1))
        errs.append(_max_errors(m, f, jet, pts))
    errs = np.array(errs)
    rates = [fitted_rate(hs, errs[:, k]) for k in range(3)]
    assert rates[0] == pytest.approx(6.0, abs=0.3)
    assert rates[1] == pytest.approx(5.0, abs=0.3)
    assert rates[2] == pytest.approx(4.0, abs=0.3)
    assert errs[-1, 0] < 3e-10


def _grade(s):
    """(s, t) in the unit square -> a graded, sheared quadrilateral: spacing from h/3 at 0 to
    5 h/3 at 1 along each side (ratio 5), edges slanted by the shear."""
    g = (s + 2 * s**2) / 3
    return np.column_stack([g[:, 0], g[:, 1] + 0.2 * g[:, 0]])


def test_interpolation_rates_graded_mesh():
    """A graded, sheared mesh (element sizes vary by 5 across it): the same rates in the largest
    edge length."""
    f, jet = _field(0.3, -0.2)
    rng = np.random.default_rng(2)
    x = _grade(rng.uniform(0, 1, (1500, 2)))
    hs, errs = [], []
    for n in (5, 9, 17, 33):
        base = triangulated_rectangle((0, 1), (0, 1), nodes=(n, n))
        m = TriMesh(_grade(base.points), base.triangles)
        hs.append(m.edge_lengths().max())
        errs.append(_max_errors(m, f, jet, (x[:, 0], x[:, 1])))
    errs = np.array(errs)
    rates = [fitted_rate(hs, errs[:, k]) for k in range(3)]
    assert rates[0] == pytest.approx(6.0, abs=0.4)
    assert rates[1] == pytest.approx(5.0, abs=0.4)
    assert rates[2] == pytest.approx(4.0, abs=0.4)


def test_interpolation_rates_unstructured_disk_far_away():
    """Triangle's unstructured meshes of a disk centred at (1e3, -1e3)."""
    c = np.array([1e3, -1e3])
    f, jet = _field(*c)
    rng = np.random.default_rng(3)
    r, phi = 0.95 * np.sqrt(rng.uniform(0, 1, 1500)), rng.uniform(0, 2 * np.pi, 1500)
    pts = (c[0] + r * np.cos(phi), c[1] + r * np.sin(phi))
    hs, errs = [], []
    for size in (0.4, 0.2, 0.1, 0.05):
        m = disk(1.0, size=size, center=c)
        hs.append(m.edge_lengths().max())
        errs.append(_max_errors(m, f, jet, pts))
    errs = np.array(errs)
    rates = [fitted_rate(hs, errs[:, k]) for k in range(3)]
    assert rates[0] == pytest.approx(6.0, abs=0.4)
    assert rates[1] == pytest.approx(5.0, abs=0.4)
    assert rates[2] == pytest.approx(4.0, abs=0.4)


def _one_sided(space, coefficients, element, x, p, q):
    """d^(p+q) u at physical points x (k, 2) evaluated with the polynomial of one element."""
    K = space.K[element]
    xi = (x - space.origin[element]) @ K.T
    terms = {(0, 0): 1.0}
    for c in [0] * p + [1] * q:
        nxt = {}
        for (i, j), coef in terms.items():
            for a, step in ((0, (1, 0)), (1, (0, 1))):
                key = (i + step[0], j + step[1])
                nxt[key] = nxt.get(key, 0.0) + coef * K[a, c]
        terms = nxt
    ref = sum(coef * reference_basis(xi[:, 0], xi[:, 1], i, j) for (i, j), coef in terms.items())
    return (space.W[element] @ coefficients[space.element_scalar[element]]) @ ref


def test_c1_continuity_across_every_interior_edge():
    """With random dofs (not an interpolant), value and gradient agree on both sides of every
    interior edge to round-off; the second derivatives do not (the space is C1, not C2)."""
    m = disk(1.0, size=0.25, center=(500.0, 0.0))
    S = ArgyrisSpace(m)
    rng = np.random.default_rng(4)
    h = m.node_sizes()
    scale = np.concatenate([(h[:, None] ** np.array([0, 1, 1, 2, 2, 2])).ravel(), m.edge_lengths()])
    c = rng.normal(size=S.scalar_count) / scale  # a field of size O(1) with O(1/h) slopes
    owners = {}
    for e, edges in enumerate(m.element_edges):
        for g in edges:
            owners.setdefault(int(g), []).append(e)
    s = np.array([0.0, 0.17, 0.5, 0.83, 1.0])
    jumps = {(0, 0): 0.0, (1, 0): 0.0, (0, 1): 0.0, (2, 0): 0.0}
    sizes = {(0, 0): 0.0, (1, 0): 0.0, (0, 1): 0.0, (2, 0): 0.0}
    for g, es in owners.items():
        if len(es) != 2:
            continue
        a, b = m.points[m.edges[g]]
        x = a + s[:, None] * (b - a)
        for pq in jumps:
            u0 = _one_sided(S, c, es[0], x, *pq)
            u1 = _one_sided(S, c, es[1], x, *pq)
            jumps[pq] = max(jumps[pq], np.abs(u0 - u1).max())
            sizes[pq] = max(sizes[pq], np.abs(u0).max())
    for pq in ((0, 0), (1, 0), (0, 1)):
        assert jumps[pq] < 1e-9 * sizes[pq], (pq, jumps[pq], sizes[pq])
    assert jumps[(2, 0)] > 1e-3 * sizes[(2, 0)]
