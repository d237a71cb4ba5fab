"""Observed orders of the difference operators on analytic surfaces, interior and borders apart.

Theory: central differences (and the second-order one-sided border stencils) are O(h^2);
forward differences are O(h); the paper's dropped border differences are O(1) wrong (Figure 7).
Cases where a stencil is exact for the surface (a polynomial of low degree) are listed in EXACT
with the reason, and must then be exact to round-off.
"""

import numpy as np
import pytest
from test_fd_surfaces import SURFACES, slope

import cosserat_fem as cf
from cosserat_fem.errors import MeshError
from cosserat_fem.fd import difference_operators

KEYS = ("r1", "r2", "r11", "r12", "r22")
SIZES = (9, 17, 33, 65)
ALL = {(k, region) for k in KEYS for region in ("interior", "border")}
EXACT = {
    # quadratic surface: every second-order stencil reproduces its derivatives
    ("one-sided", "saddle"): ALL,
    # r is affine in a2: every a2-difference is exact
    ("one-sided", "cylinder"): {(k, reg) for k in ("r2", "r12", "r22") for reg in ("interior", "border")},
    # affine in a2 (but the paper drops r2 on the border l = n2 - 1, whose exact value is not 0)
    ("paper", "cylinder"): {("r2", "interior")} | {(k, reg) for k in ("r12", "r22") for reg in ("interior", "border")},
    # quadratic with no a1 a2 term: central second differences exact, forward mixed difference 0
    ("paper", "saddle"): {("r11", "interior"), ("r22", "interior"), ("r12", "interior"), ("r12", "border")},
}


def _errors(stencil, name):
    fun, exact, r1, r2 = SURFACES[name]
    h, out = [], {key: {"interior": [], "border": []} for key in KEYS}
    scale = {}
    for n in SIZES:
        g = cf.rectangle(r1, r2, nodes=(n, n))
        ops = difference_operators(g, stencil)
        a = g.nodes()
        X = np.stack(fun(a[:, 0], a[:, 1]), axis=-1)
        d = exact(a[:, 0], a[:, 1])
        k, l = g.node_kl().T
        border = (k == 0) | (l == 0) | (k == n - 1) | (l == n - 1)
        h.append(g.a1[1] - g.a1[0])
        for key, D in zip(KEYS, ops.all):
            e = np.linalg.norm(D @ X - d[key], axis=1)
            out[key]["interior"].append(e[~border].max())
            out[key]["border"].append(e[border].max())
            scale[key, "border"] = np.linalg.norm(d[key][border], axis=1).max()
    return np.array(h), out, scale


@pytest.mark.parametrize("name", sorted(SURFACES))
@pytest.mark.parametrize("stencil", ["one-sided", "paper"])
def test_difference_orders(stencil, name):
    h, err, scale = _errors(stencil, name)
    exact = EXACT.get((stencil, name), set())
    for key in KEYS:
        for region in ("interior", "border"):
            e = np.array(err[key][region])
            label = f"{stencil} {name} {key} {region}: errors {e}"
            if (key, region) in exact:
                assert e.max() < 1e-9, label
            elif stencil == "one-sided" or key in ("r11", "r22") and region == "interior":
                assert 1.8 <= slope(h, e) <= 2.3, label  # central / second-order one-sided
            elif region == "interior":
                assert 0.9 <= slope(h, e) <= 1.1, label  # forward
            else:
                # the paper's dropped border differences: an O(1) error that does not converge
                assert abs(slope(h, e)) < 0.1, label
                assert e[-1] > 0.25 * scale[key, region], label


def test_paper_drops_exactly_the_out_of_grid_rows():
    g = cf.rectangle(nodes=(6, 5))
    ops = difference_operators(g, "paper")
    k, l = g.node_kl().T
    n1, n2 = g.shape
    expect = np.column_stack(
        [k == n1 - 1, l == n2 - 1, (k == 0) | (k == n1 - 1), (k == n1 - 1) | (l == n2 - 1), (l == 0) | (l == n2 - 1)]
    )
    assert np.array_equal(ops.dropped, expect)
    assert not difference_operators(g, "one-sided").dropped.any()


def test_one_sided_stencils_are_mirror_symmetric():
    # the same stencil on all four sides: reversing the grid order negates first differences
    n = 7
    g = cf.rectangle(nodes=(n, n))
    ops = difference_operators(g, "one-sided")
    P = np.eye(n * n)[::-1]  # node (k, l) -> (n-1-k, n-1-l)
    assert np.allclose(P @ ops.d1.toarray() @ P, -ops.d1.toarray())
    assert np.allclose(P @ ops.d11.toarray() @ P, ops.d11.toarray())
    assert np.allclose(P @ ops.d12.toarray() @ P, ops.d12.toarray())


def test_stencil_errors_name_the_problem():
    with pytest.raises(MeshError, match="uniform"):
        difference_operators(cf.grid([0, 0.1, 0.3, 0.6, 1.0], [0, 1, 2, 3]), "paper")
    with pytest.raises(MeshError, match="4 x 4"):
        difference_operators(cf.rectangle(nodes=(3, 8)), "paper")
    with pytest.raises(MeshError, match="stencil must be one of"):
        difference_operators(cf.rectangle(nodes=(5, 5)), "upwind")
