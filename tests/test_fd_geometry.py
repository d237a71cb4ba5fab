"""G, B, H, K and the Mainardi-Codazzi residual from FDShell.geometry on analytic surfaces:
fitted convergence rates, and the paper variant's undefined borders."""

import warnings

import numpy as np
import pytest
from test_fd_surfaces import SURFACES, exact_geometry, slope

import cosserat_fem as cf
from cosserat_fem.fd import FDShell

SIZES = (9, 17, 33, 65)
MATERIAL = cf.Material(1.0, 0.01)
FIELDS = ("G", "B", "H", "K")
# fields that are exact for the surface: K = 0 on the cylinder (r_12 = r_22 = 0 exactly), and
# everything on the quadratic saddle for second-order stencils
EXACT = {("cylinder", "K")} | {("saddle", f) for f in FIELDS}


def _run(variant, name, depth):
    """h, errors per field in the nodes at least ``depth`` from the border and in the others."""
    fun, exact, r1, r2 = SURFACES[name]
    h, err = [], {key: ([], []) for key in FIELDS + ("codazzi",)}
    for n in SIZES:
        g = cf.rectangle(r1, r2, nodes=(n, n))
        shell = FDShell(g, MATERIAL, rest=fun, variant=variant)
        a = g.nodes()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # NaN on the paper's singular borders
            geo = shell.geometry(shell.rest_dofs, a[:, 0], a[:, 1])
        ex = exact_geometry(exact(a[:, 0], a[:, 1]))
        k, l = g.node_kl().T
        inner = (k >= depth) & (l >= depth) & (k <= n - 1 - depth) & (l <= n - 1 - depth)
        h.append(g.a1[1] - g.a1[0])
        for key in FIELDS:
            e = np.abs(getattr(geo, key) - ex[key]).reshape(n * n, -1).max(axis=1)
            err[key][0].append(e[inner].max())
            err[key][1].append(e[~inner].max())
        c = np.abs(geo.codazzi).max(axis=1)
        err["codazzi"][0].append(c[inner].max())
        err["codazzi"][1].append(c[~inner].max())
    return np.array(h), {k: (np.array(a), np.array(b)) for k, (a, b) in err.items()}


@pytest.mark.parametrize("name", sorted(SURFACES))
@pytest.mark.parametrize("variant", ["one-sided", "conservative"])
def test_geometry_converges_at_second_order_everywhere(variant, name):
    h, err = _run(variant, name, depth=1)
    for key in FIELDS:
        for part, region in zip(err[key], ("interior", "border")):
            if (name, key) in EXACT:
                assert part.max() < 1e-9, (key, region, part)
            else:
                assert 1.8 <= slope(h, part) <= 2.3, (key, region, part)
    # Codazzi residual: a difference of B, so one order less smooth near the borders; it still
    # vanishes at (nearly) second order
    whole = np.maximum(*err["codazzi"])
    if name == "cylinder":
        assert whole.max() < 1e-8
    else:
        assert 1.6 <= slope(h, whole) <= 2.5, whole


@pytest.mark.parametrize("name", ["sphere", "saddle"])
def test_paper_geometry_is_first_order_inside(name):
    h, err = _run("paper", name, depth=1)
    for key in FIELDS:
        assert 0.85 <= slope(h, err[key][0]) <= 1.15, (key, err[key][0])
    # Codazzi: first order two nodes in; next to the border it picks up the dropped B and grows
    h2, err2 = _run("paper", name, depth=2)
    assert 0.85 <= slope(h2, err2["codazzi"][0]) <= 1.15, err2["codazzi"][0]
    assert slope(h, err["codazzi"][0]) < -0.5, err["codazzi"][0]


@pytest.mark.parametrize("name", sorted(SURFACES))
def test_paper_borders_are_ill_defined(name):
    fun, exact, r1, r2 = SURFACES[name]
    n = 33
    g = cf.rectangle(r1, r2, nodes=(n, n))
    shell = FDShell(g, MATERIAL, rest=fun, variant="paper")
    a = g.nodes()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        geo = shell.geometry(shell.rest_dofs, a[:, 0], a[:, 1])
    k, l = g.node_kl().T
    far = (k == n - 1) | (l == n - 1)  # a forward tangent is dropped: singular metric
    assert np.all(np.isnan(geo.H[far])) and np.all(np.isnan(geo.K[far]))
    assert np.all(np.isfinite(geo.H[~far]))
    # on the near borders the curvature is defined but wrong by O(1): B_11 dropped at k = 0
    ex = exact_geometry(exact(a[:, 0], a[:, 1]))
    near = (k == 0) & (l < n - 1)
    err = np.abs(geo.B[near, 0, 0] - ex["B"][near, 0, 0]).max()
    assert err > 0.5 * np.abs(ex["B"][near, 0, 0]).max() > 0


def test_geometry_interpolates_between_nodes():
    fun, exact, r1, r2 = SURFACES["sphere"]
    shell = FDShell(cf.rectangle(r1, r2, nodes=(33, 33)), MATERIAL, rest=fun, variant="conservative")
    rng = np.random.default_rng(0)
    a1, a2 = rng.uniform(*r1, size=(4, 5)), rng.uniform(*r2, size=(4, 5))
    geo = shell.geometry(shell.rest_dofs, a1, a2)
    assert geo.r.shape == (4, 5, 3) and geo.christoffel.shape == (4, 5, 2, 2, 2) and geo.codazzi.shape == (4, 5, 2)
    assert np.allclose(np.linalg.norm(geo.n, axis=-1), 1.0)
    assert np.allclose(geo.H, -1.0 / 1.5, atol=2e-3) or np.allclose(geo.H, 1.0 / 1.5, atol=2e-3)
    assert np.allclose(geo.K, 1.0 / 1.5**2, atol=2e-3)
