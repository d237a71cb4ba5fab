"""The refined self certificate's fast paths (contact/certify.py, contact/tridistloops.py) against
their references: the sub-cells' samples from grouped element polynomials against
``shell.derivatives`` at every sample, the compiled triangle distances against the numpy ones,
and the pruned pass over pairs of cells against measuring every sub-triangle pair."""

import numpy as np
import pytest

import cosserat_fem as cf
from cosserat_fem import Material, Shell, rectangle
from cosserat_fem.contact import certify, tridist, tridistloops
from cosserat_fem.contact.proxy import Proxy


def _wavy(a1, a2):
    a1, a2 = np.asarray(a1, dtype=float), np.asarray(a2, dtype=float)
    return a1, a2 + 0.1 * a1 * a1, 0.05 * np.sin(7.0 * a1) * np.cos(5.0 * a2)

def _cells(proxy, count, rng):
    m1, m2 = proxy.shape
    return np.column_stack([rng.integers(0, m1 - 1, count), rng.integers(0, m2 - 1, count)])

@pytest.mark.parametrize(
    "mesh",
    [
        rectangle((3.0, 4.0), (-2.0, -1.2), nodes=(7, 6)),  # offset from the origin
        cf.grid([0.0, 0.05, 0.2, 0.5, 1.0], [0.0, 0.3, 0.35, 1.0]),  # graded: sizes vary 10 x
    ],
    ids=["offset", "graded"],
)
@pytest.mark.parametrize("per_element", [2, 3])
def test_grouped_samples_equal_the_shells_derivatives_at_every_sample(mesh, per_element, rng):
    """The sub-triangles and sub-cell chord bounds of proxy cells from the cells' element
    polynomials (one basis table per place in the element) equal those of
    ``shell.derivatives`` at every sample, to round-off, on offset and graded grids."""
    shell = Shell(mesh, Material(10.0, 1e-3), mass=1.0, rest=_wavy)
    q = shell.rest_dofs + 1e-2 * rng.standard_normal(shell.dof_count)
    proxy = Proxy(shell, per_element)
    cells = _cells(proxy, 40, rng)
    for refine in (2, 4):
        x, b = certify._grouped_samples(shell, q, proxy, cells, refine)
        x0, b0 = certify._sampled(shell, q, proxy, cells, refine)
        print(f"r = {refine}: corners {np.abs(x - x0).max():.2e}, bounds {np.abs(b - b0).max():.2e} of {b0.max():.3g}")
        assert np.abs(x - x0).max() <= 1e-12 * np.abs(x0).max()
        assert np.abs(b - b0).max() <= 1e-10 * b0.max()
        assert b0.max() > 0

def test_compiled_triangle_distances_equal_the_numpy_ones(rng):
    """Random pairs (a sixth of them crossing), parallel ones, shared corners and a degenerate
    (collinear) triangle: the compiled distances equal the numpy ones to round-off, 0 exactly
    where the numpy ones are 0."""
    T = rng.standard_normal((5000, 3, 3))
    U = 0.7 * rng.standard_normal((5000, 3, 3)) + 0.5
    flat = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=float)
    line = np.array([[0, 0, 1], [1, 0, 1], [2, 0, 1]], dtype=float)
    T = np.concatenate([T, [flat, flat, flat, line]])
    U = np.concatenate([U, [flat + [0.2, 0.1, 0.3], flat[::-1] + [1.0, 0, 0], line, flat]])
    a = tridist.triangle_distance_sq(T, U)
    b = np.empty(len(T))
    tridistloops.distances_sq(T, U, b)
    print(f"{(a == 0).sum()} of {len(a)} at 0; largest difference {np.abs(a - b).max():.2e}")
    assert np.array_equal(a == 0, b == 0) and 500 < (a == 0).sum() < 4000
    np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-14)
    assert b[-4] == pytest.approx(0.09) and b[-3] == 0.0 and b[-1] == pytest.approx(1.0)

def _two_layers(rng):
    """A 13 x 13 sheet whose a1 > 0.5 half lies 0.012 above the other half's mirror image, both
    wavy: (shell, state, proxy, pairs of cells one above the other and their neighbours)."""
    gap = 0.012

    def folded(a1, a2):
        a1, a2 = np.asarray(a1, dtype=float), np.asarray(a2, dtype=float)
        upper = a1 > 0.5
        x = np.where(upper, 1.0 - a1, a1)
        wave = 0.01 * np.cos(2 * np.pi * x / 0.2) * np.cos(2 * np.pi * a2 / 0.2)
        return x, a2, np.where(upper, gap, 0.0) + wave

    shell = Shell(rectangle((0, 1), (0, 1), nodes=(13, 13)), Material(10.0, 1e-4), mass=1.0)
    q = shell.interpolate(folded)
    proxy = Proxy(shell, 2)
    m1, m2 = proxy.shape
    pairs = [
        (i, j, m1 - 2 - i + di, j + dj)
        for i in range(int(0.4 * (m1 - 1)))
        for j in range(m2 - 1)
        for di in (-1, 0, 1)
        for dj in (-1, 0, 1)
        if 0 <= j + dj < m2 - 1 and 0 <= m1 - 2 - i + di < m1 - 1
    ]
    pairs = np.array(pairs)
    return shell, q, proxy, pairs[rng.choice(len(pairs), 300, replace=False)]

def _every_sub_pair(shell, q, proxy, ca, cb, refine=certify.SUBCELLS_SELF):
    """The refined certificate of each pair of cells with every sub-triangle pair measured."""
    Ta, ba = certify._patch(shell, q, proxy, ca, refine)
    Tb, bb = certify._patch(shell, q, proxy, cb, refine)
    d = np.sqrt(tridist.triangle_distance_sq(Ta[:, :, None], Tb[:, None, :]))
    return (d - ba[:, :, None] - bb[:, None, :]).reshape(len(ca), -1).min(axis=1)

@pytest.mark.parametrize("kernel", ["numba", "numpy"])
def test_the_pruned_certificate_has_the_exact_least_and_lower_bounds_elsewhere(kernel, monkeypatch, rng):
    """Two wavy layers 0.012 apart, 300 pairs of cells: with only the sub-triangle pairs that can
    be below the least upper estimate measured, the least value equals the least of measuring
    every sub-triangle pair (to round-off), and every pair's value is at most its own (a lower
    bound, never above: the certificate stays safe), on both kernels."""
    monkeypatch.setenv("COSSERAT_KERNEL", kernel)
    shell, q, proxy, pairs = _two_layers(rng)
    fast = certify.refined_self_clearance(shell, q, proxy, pairs[:, :2], pairs[:, 2:])
    every = _every_sub_pair(shell, q, proxy, pairs[:, :2], pairs[:, 2:])
    exact = np.isclose(fast, every, rtol=0, atol=1e-13).mean()
    print(f"{kernel}: least {fast.min():.6g} against {every.min():.6g}; {100 * exact:.0f} % of pairs exact")
    assert 0 < every.min() < 0.012
    assert fast.min() == pytest.approx(every.min(), rel=1e-12, abs=1e-15)
    assert (fast <= every + 1e-13).all()
    one = certify.refined_self_clearance(shell, q, proxy, pairs[:1, :2], pairs[:1, 2:])  # alone: its least is its own
    assert one[0] == pytest.approx(every[0], rel=1e-12, abs=1e-15)

def test_a_commit_refines_the_least_first_and_stops_at_the_first_batch_with_a_miss(monkeypatch):
    """At the wavy fold's state (tests/test_selfcontact.py: pairs of cells whose own certificate
    is <= 0), the commit refines those pairs in batches, the least first. With a stand-in
    certificate that finds every pair clear, every batch is refined (one pair per batch: as many
    calls as pairs) and the commit's clearance is positive; with one that finds a miss, the
    first batch ends the refinement and the clearance is that miss."""
    from test_selfcontact import _wavy_fold

    from cosserat_fem import Problem
    from cosserat_fem.contact import Contact, selfcontact

    shell, q, _ = _wavy_fold()
    seen = []

    def run(answer, batch):
        def stand_in(shell, dofs, proxy, cells_a, cells_b):
            seen.append(len(cells_a))
            return np.full(len(cells_a), answer)

        monkeypatch.setattr(certify, "refined_self_clearance", stand_in)
        monkeypatch.setattr(selfcontact, "REFINED_BATCH", batch)
        seen.clear()
        contact = Contact([], dhat=0.03, stiffness=1.0, self_contact=True, guarantee=True, per_element=2)
        Problem(shell, contact=contact)
        contact.start(q, 0.0)
        return contact.models[0].clearance, list(seen)

    clear, calls = run(1.0, 10_000)
    assert len(calls) == 1 and calls[0] > 5
    pairs = calls[0]
    clear_one, calls_one = run(1.0, 1)
    missed, calls_missed = run(-0.5, 1)
    print(f"{pairs} pairs of cells refined; clear: {len(calls_one)} batches of one, clearance {clear_one:.3g}; "
          f"a miss: {len(calls_missed)} batch, clearance {missed:.3g}")
    assert calls_one == [1] * pairs and 0 < clear_one == clear
    assert calls_missed == [1] and missed == -0.5


def test_the_layers_mesh_collects_every_pair_of_two_layers_and_few_of_one_patch():
    """The commit's collision mesh (ipctk's sparse filter on the vertex pairs within NEAR proxy
    cells): at the wavy fold's state, within dhat + 2 x the largest chord bound, its pairs with a
    corner pair more than NEAR cells apart are exactly those of the unfiltered mesh, kind by
    kind, and it collects far fewer pairs of one patch."""
    import ipctk
    from test_selfcontact import _wavy_fold

    from cosserat_fem import Problem
    from cosserat_fem.contact import Contact
    from cosserat_fem.contact.chordbound import point_bounds
    from cosserat_fem.contact.selfcontact import NEAR

    shell, q, _ = _wavy_fold()
    contact = Contact([], dhat=0.03, stiffness=1.0, self_contact=True, per_element=2)
    Problem(shell, contact=contact)
    model = contact.models[0]
    X = np.asfortranarray(contact.proxy.points(q))
    within = 2 * float(point_bounds(shell, q, contact.proxy).max())
    found = {}
    for label, mesh in (("full", model.mesh), ("layers", model._layers_mesh())):
        col = ipctk.NormalCollisions()
        col.build(mesh, X, contact.dhat, within, model.broad)
        found[label] = {}
        for kind, objs, ids, A, B in model._table(col):
            far = model._cells_apart(A, B).max(axis=(1, 2)) > NEAR
            found[label][kind] = (len(objs), {model._key(kind, r) for r in ids[far].tolist()})  # (a, b) in either order
    counts = {label: sum(n for n, _ in kinds.values()) for label, kinds in found.items()}
    far = {label: sum(len(s) for _, s in kinds.values()) for label, kinds in found.items()}
    print(f"pairs within dhat + 2 max b: {counts['full']} unfiltered, {counts['layers']} filtered; of two layers {far}")
    for kind in set(found["full"]) | set(found["layers"]):
        assert found["full"].get(kind, (0, set()))[1] == found["layers"].get(kind, (0, set()))[1]
    assert far["full"] > 0 and counts["layers"] < counts["full"] / 2


def test_the_cells_triangle_distances_are_the_same_compiled_and_in_numpy(monkeypatch, rng):
    """The commit's distances of two cells' triangles (2 x 2 per pair of cells), compiled and in
    numpy, on random cells: equal to round-off."""
    from cosserat_fem.contact.selfcontact import _cell_pair_distances_sq

    Ta, Tb = rng.standard_normal((300, 2, 3, 3)), rng.standard_normal((300, 2, 3, 3)) + 0.3
    compiled = _cell_pair_distances_sq(Ta, Tb)
    monkeypatch.setenv("COSSERAT_KERNEL", "numpy")
    reference = _cell_pair_distances_sq(Ta, Tb)
    assert compiled.shape == (300, 4) and (reference == 0).any()
    np.testing.assert_allclose(compiled, reference, rtol=1e-12, atol=1e-14)
