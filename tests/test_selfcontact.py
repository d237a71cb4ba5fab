"""Self-contact through ipctk, judged by the independent crossing counter
(cosserat_fem.contact.intersections, which does not use ipctk)."""

import math

import ipctk  # noqa: E402, F401  (the test extra installs it: a missing ipctk fails, not skips)
import numpy as np
import pytest

from cosserat_fem import Gravity, Material, Problem, Shell, rectangle
from cosserat_fem.contact import Contact, Plane
from cosserat_fem.contact.intersections import crossing_pairs, sampled_surface
from cosserat_fem.contact.proxy import grid_triangles
from cosserat_fem.errors import ContactError

R = 0.2 / math.pi  # the fold's radius: the fold takes a1 in [0.4, 0.6]


def folded(a1, a2):
    """A 1 x 1 sheet folded over itself along a1 = 0.5: the upper layer 2R = 0.127 above."""
    a1 = np.asarray(a1, dtype=float)
    th = np.clip((a1 - 0.4) / 0.2, 0, 1) * np.pi
    x = np.where(a1 < 0.4, a1, np.where(a1 > 0.6, 0.4 - (a1 - 0.6), 0.4 + R * np.sin(th)))
    z = np.where(a1 < 0.4, 0.0, np.where(a1 > 0.6, 2 * R, R - R * np.cos(th)))
    return x, np.asarray(a2, dtype=float) + 0 * a1, z


def test_the_crossing_counter_finds_crossings_and_none_on_a_flat_sheet():
    """Two 10 x 10 grids of triangles: crossing at right angles they have crossing pairs (a
    line of them), disjoint or flat they have none."""
    u, v = np.meshgrid(np.linspace(0, 1, 10), np.linspace(0, 1, 10), indexing="ij")
    flat = np.column_stack([u.ravel(), v.ravel(), 0 * u.ravel()])
    F = grid_triangles(10, 10)
    upright = np.column_stack([u.ravel(), 0 * u.ravel() + 0.55, v.ravel() - 0.5])
    both = np.concatenate([flat, upright])
    faces = np.concatenate([F, F + 100])
    assert crossing_pairs(flat, F) == 0
    assert crossing_pairs(np.concatenate([flat, upright + [0, 0, 2.0]]), faces) == 0
    crossings = crossing_pairs(both, faces)
    print(f"crossing pairs of two perpendicular sheets: {crossings}")
    assert crossings >= 9  # the upright sheet's 9 horizontal edges of the row z = 0 (nearly) at least


def test_the_sampled_surface_of_a_triangle_mesh_shows_its_crossings():
    """On a disk mesh (Argyris triangles) the sampled surface of the flat disk, and of the disk
    bent into a loop that stays clear of itself, has no crossing pair; bent into the nodal cubic
    x = s^2 - 1, z = s (s^2 - 1) (s = 1.5 a1), whose two sheets cross along x = z = 0 at
    s = +-1, it has some, and more when sampled finer (a line of crossing edges). The samples
    shared by neighbouring triangles are merged: the flat disk's point count is that of one
    triangulation, not of separate triangles."""
    from cosserat_fem.fem.trishell import TriShell
    from cosserat_fem.meshes import disk

    shell = TriShell(disk(1.0, size=0.25), Material(1.0, 1.0))

    def cubic(a1, a2):
        s = 1.5 * np.asarray(a1, dtype=float)
        return s * s - 1.0, np.asarray(a2, dtype=float) + 0 * s, s * (s * s - 1.0)

    def loop(a1, a2):  # a circular arc of 300 degrees: clear of itself
        t = (np.asarray(a1, dtype=float) + 1.0) * (5 * np.pi / 6)
        return np.cos(t), np.asarray(a2, dtype=float) + 0 * t, np.sin(t)

    flat_x, flat_f = sampled_surface(shell, shell.rest_dofs, 4)
    nodes, triangles = len(shell.grid.points), len(shell.grid.triangles)
    assert len(flat_f) == 16 * triangles and len(flat_x) < 16 * triangles  # merged, not 15 per triangle
    assert crossing_pairs(flat_x, flat_f) == 0 and len(flat_x) > nodes
    assert crossing_pairs(*sampled_surface(shell, shell.interpolate(loop), 4)) == 0
    counts = [crossing_pairs(*sampled_surface(shell, shell.interpolate(cubic), k)) for k in (2, 4)]
    print(f"crossing pairs of the nodal cubic sampled 2 and 4 x per triangle: {counts}")
    assert 0 < counts[0] < counts[1]


@pytest.mark.slow  # about 15 s (self-contact on) and 3 s (off) on a quiet machine
@pytest.mark.parametrize("self_contact", [True, False])
def test_a_folded_sheet_falling_on_itself_never_crosses_itself_with_self_contact(self_contact):
    """The upper layer of a folded sheet falls 0.127 onto the lower one, which lies on a plane
    (g = 9.81, 0.2 time units, dt 0.02). With self-contact (dhat 0.035 < the shortest proxy
    edge / sqrt 2 = 0.039, in the fold) the surface sampled 4 x per element (twice the proxy's density) has no crossing
    edge-triangle pair and the proxy keeps a positive distance; without it, the layers cross."""
    shell = Shell(rectangle((0, 1), (0, 1), nodes=(9, 9)), Material(10.0, 1e-4), mass=1.0, rest=folded)
    contact = Contact([Plane((0, 0, -0.03))], dhat=0.035, self_contact=self_contact)
    problem = Problem(shell, loads=[Gravity((0, 0, -9.81))], contact=contact)
    last = list(problem.simulate(0.2, 0.02, every=0.2))[-1]
    x, F = sampled_surface(shell, last.dofs, per_element=4)
    crossings = crossing_pairs(x, F)
    top = last.x.reshape(9, 9, 3)[-1, :, 2].mean()
    print(f"self_contact={self_contact}: crossing pairs {crossings}, upper edge at z = {top:.4f}")
    if self_contact:
        assert crossings == 0
        assert contact.history["min_self"] > 0
        assert top > 0.01  # it lies on the lower layer (at z ~ 0), not passed through it
    else:
        assert crossings > 0


def test_self_contact_refuses_a_dhat_too_large_for_the_proxy():
    shell = Shell(rectangle((0, 1), (0, 1), nodes=(9, 9)), Material(10.0, 1e-4), mass=1.0)
    with pytest.raises(ContactError, match=r"dhat = 0.1 is too large for self-contact .* keep dhat < 0.04419"):
        Problem(shell, loads=[Gravity((0, 0, -9.81))], contact=Contact([], dhat=0.1, self_contact=True))


def _squeezed_fold(**kw):
    """The folded sheet (dhat 0.035) with self-contact (``kw``: more Contact settings), and its
    proxy points with the upper layer squeezed to 0.02 above the lower: (contact, its
    self-contact model, points)."""
    shell = Shell(rectangle((0, 1), (0, 1), nodes=(9, 9)), Material(10.0, 1e-4), mass=1.0, rest=folded)
    contact = Contact([], dhat=0.035, stiffness=1.0, self_contact=True, **kw)
    Problem(shell, contact=contact)

    def squeezed(a1, a2):
        x, y, z = folded(a1, a2)
        return x, y, z * 0.02 / (2 * R)

    return contact, contact.models[0], contact.proxy.points(shell.interpolate(squeezed))


def test_kept_candidates_give_the_energy_gradient_and_step_bound_of_a_fresh_broad_phase():
    """The folded sheet's proxy, its upper layer 0.02 above the lower (pairs within dhat): the
    barrier, its gradient and the CCD step bound from candidates kept since a state up to
    margin / 2 away equal those of ipctk's own broad phase at each state; a state farther away
    rebuilds them."""
    contact, model, x0 = _squeezed_fold()
    ipc = model.ipc
    rng = np.random.default_rng(2)

    def fresh(x):
        col = ipc.NormalCollisions()
        col.use_area_weighting = True
        col.build(model.mesh, np.asfortranarray(x), contact.dhat, 0.0, model.broad)
        X = np.asfortranarray(x)
        return model.potential(col, model.mesh, X), model.potential.gradient(col, model.mesh, X)

    model.terms(x0, 0.0, None, False)  # builds the candidates at x0
    assert model.stats["builds"] == 1
    for scale in (0.1, 0.45):  # of the margin: kept
        x = x0 + scale * model.margin * rng.uniform(-1, 1, x0.shape) / math.sqrt(3)
        B, _, g, _ = model.terms(x, 0.0, None, False)
        B_ref, g_ref = fresh(x)
        assert B > 0 and B == pytest.approx(B_ref, rel=1e-12)
        assert np.allclose(g, contact.proxy.WT @ g_ref, rtol=1e-12, atol=1e-12 * np.abs(g).max())
        step = model.max_step(x0, x, 0.0)
        full = ipc.compute_collision_free_stepsize(
            model.mesh, np.asfortranarray(x0), np.asfortranarray(x), 0.0, model.broad, model.ccd
        )
        assert step == pytest.approx(full, rel=1e-12)
    assert model.stats["builds"] == 1 and model.stats["ccd_reuses"] + model.stats["ccd_skipped"] == 2
    model.terms(x0 + 0.6 * model.margin, 0.0, None, False)  # every point moved 0.6 margin * sqrt 3: rebuilt
    assert model.stats["builds"] == 2


def test_a_step_too_short_to_close_any_gap_skips_the_ccd_and_a_crossing_step_does_not():
    """The folded sheet's layers 0.02 apart (dhat 0.035): a step whose largest point displacement
    is below half the smallest distance cannot bring two primitives together, and the CCD, run
    anyway, gives the full step 1 there; a step that pushes the upper layer through the lower is
    not skipped, and the CCD cuts it."""
    contact, model, x0 = _squeezed_fold()
    X0 = np.asfortranarray(x0)
    ipc = model.ipc
    model.terms(x0, 0.0, None, False)
    d = math.sqrt(model._build(X0).compute_minimum_distance(model.mesh, X0))
    assert 0.0 < d < 0.021  # the layers 0.02 apart, closer inside the fold
    rng = np.random.default_rng(4)
    u = rng.uniform(-1, 1, x0.shape)
    u /= np.linalg.norm(u, axis=1).max()
    for size, skipped in ((0.45 * d, True), (0.55 * d, False)):
        x1 = x0 + size * u
        full = ipc.compute_collision_free_stepsize(model.mesh, X0, np.asfortranarray(x1), 0.0, model.broad, model.ccd)
        assert model._clear_along(x0, x1) is skipped
        if skipped:
            assert full == 1.0 and model.max_step(x0, x1, 0.0) == 1.0
    upper = x0[:, 2] > 0.01
    through = x0.copy()
    through[upper, 2] -= 0.05  # the upper layer 0.03 below the lower
    assert not model._clear_along(x0, through)
    assert model.max_step(x0, through, 0.0) < 1.0


def test_a_self_margin_capped_at_a_commit_never_shrinks_and_stays_below_the_distance():
    """With self_margin the pairs of the squeezed fold (layers 0.02 apart) want the minimum
    distance safety x (b_A + b_B) = 0.06 (bounds of 0.02 put in by hand), more than their distance:
    each is capped below its distance. Committed again with the upper layer lowered by 5 % of
    that distance (a state solved with those dmins: still outside them), every pair's dmin grows
    or stays and stays below its new distance. (Before 2026-12-17 a dmin was capped at 0.9 x the
    distance, so it fell at every such commit, 0.9 x 0.019 < 0.9 x 0.02; and the pairs were capped
    only within dhat + 2 max b of each other, not within dhat + the reach 2 max (safety b) that
    the barrier collects them in, and a cap was keyed by its pair's ids in ipctk's order, which
    changes from build to build: measured, that first commit left pairs with dmin above their
    distance, an inadmissible state.)"""
    contact, model, x0 = _squeezed_fold(guarantee=True, self_margin=True)
    assert contact.proxy.per_element == 2
    contact.growth = math.inf
    contact.bounds = np.full(len(x0), 0.02)

    def dmins(x):
        X = np.asfortranarray(x)
        col = model._build(X)
        out = {}
        for key, pair, want in model._pairs(col, model.vertex_bound):
            if want > 0:
                out[key] = (pair.dmin, math.sqrt(pair.compute_distance(pair.dof(X, model.E, model.F))), want)
        return out

    model.commit(x0, 0.0)
    first = dmins(x0)
    capped = {k for k, (m, d, want) in first.items() if m < want}
    assert len(capped) > 10 and all(first[k][0] < first[k][1] for k in first)
    x1 = x0.copy()
    x1[x0[:, 2] > 0.01, 2] -= 0.05 * 0.02
    model.commit(x1, 0.0)
    second = dmins(x1)
    both = capped & set(second)
    assert len(both) > 10
    for k in both:
        assert second[k][0] >= first[k][0] and second[k][0] < second[k][1]


def test_the_candidates_floor_skips_only_what_a_fresh_check_would_find_empty_or_clear():
    """The folded sheet with its layers 0.127 apart (no pair within dhat = 0.035 + the margin):
    the kept candidates' floor gives an empty collision set where ipctk's own broad phase and
    narrow phase find none, and a state near the accepted one clear without ipctk's intersection
    test; the upper layer pushed through the lower is not clear (the test runs and finds it), and
    the squeezed fold (layers 0.02 apart, inside dhat) gets its pairs."""
    contact, model, squeezed = _squeezed_fold()
    x0 = contact.proxy.points(contact.shell.rest_dofs)
    ipc = model.ipc
    calls = {"has_intersections": 0}

    class Counting:
        def __getattr__(self, name):
            return getattr(ipc, name)

        def has_intersections(self, *args):
            calls["has_intersections"] += 1
            return ipc.has_intersections(*args)

    model.ipc = Counting()
    model.commit(x0, 0.0)  # the accepted state (rest: free of intersections)
    rng = np.random.default_rng(5)
    x = x0 + 0.3 * model.margin * rng.uniform(-1, 1, x0.shape) / math.sqrt(3)
    B, _, g, _ = model.terms(x, 0.0, None, False)
    fresh = ipc.NormalCollisions()
    fresh.build(model.mesh, np.asfortranarray(x), contact.dhat, 0.0, model.broad)
    print(f"floor {model._floor:.4f}, dhat + margin {contact.dhat + model.margin:.4f}, fresh pairs {len(fresh)}")
    assert len(fresh) == 0 and B == 0.0 and not g.any()
    assert model.stats["floor_skips"] >= 1
    assert model.clear(x, 0.0) and calls["has_intersections"] == 0
    upper = (x0[:, 2] > 0.1) & (x0[:, 1] < 0.5)
    through = x0.copy()
    through[upper, 2] -= 0.2  # half the upper layer 0.07 below the lower: the sheet crosses it
    assert ipc.has_intersections(model.mesh, np.asfortranarray(through), model.broad)
    assert not model.clear(through, 0.0) and calls["has_intersections"] == 1
    assert model.max_step(x0, through, 0.0) < 1.0
    B, _, _, _ = model.terms(squeezed, 0.0, None, False)
    assert B > 0  # the squeezed layers are within dhat: not skipped


def test_the_floor_counts_both_primitives_motion():
    """Layers whose closest pair is just inside the candidates' reach (dhat + margin) where they
    are built; both its edges then move towards each other by 0.95 x margin / 2 (every point
    within the kept candidates' range), which brings the pair within dhat: the collision set is
    built (the pair's barrier is > 0, as ipctk's own broad phase finds), not skipped. A floor less
    only once the motion (a bound that ignored the second primitive) would have skipped it."""
    contact, model, _ = _squeezed_fold()
    ipc, shell = model.ipc, contact.shell

    def layers(L):  # the fold with its upper layer L above the lower
        def f(a1, a2):
            x, y, z = folded(a1, a2)
            return x, y, z * L / (2 * R)

        return contact.proxy.points(shell.interpolate(f))

    def closest(x):
        col = ipc.NormalCollisions()
        X = np.asfortranarray(x)
        col.build(model.mesh, X, 0.2, 0.0, model.broad)
        return math.sqrt(col.compute_minimum_distance(model.mesh, X))

    cover = contact.dhat + model.margin
    target = cover - 0.4 * model.margin  # inside the reach, above dhat + margin / 2
    lo, hi = 0.02, 2 * R
    for _ in range(25):  # the layer height whose closest pair is at target
        L = 0.5 * (lo + hi)
        lo, hi = (L, hi) if closest(layers(L)) < target else (lo, L)
    base = layers(L)
    model.terms(base, 0.0, None, False)  # candidates built here
    X = np.asfortranarray(base)
    col = ipc.NormalCollisions()
    col.build(model.mesh, X, 0.2, 0.0, model.broad)
    d, key, pa, pb = min(
        ((model._exact_d(p, X), k, a, b) for k, p, a, b in model._primitives(col) if k[0] == "ee"), key=lambda r: r[0]
    )
    assert contact.dhat + 0.5 * model.margin < model._floor < cover
    a0, a1, b0, b1 = base[pa[0]], base[pa[1]], base[pb[0]], base[pb[1]]
    n = np.cross(a1 - a0, b1 - b0)
    n *= np.sign(n @ (b0 - a0)) / np.linalg.norm(n)
    m = 0.95 * 0.5 * model.margin
    x = base.copy()
    x[list(pa)] += m * n
    x[list(pb)] -= m * n
    fresh = ipc.NormalCollisions()
    fresh.build(model.mesh, np.asfortranarray(x), contact.dhat, 0.0, model.broad)
    B = model.terms(x, 0.0, None, False)[0]
    print(f"floor {model._floor:.5f}, moved {model._moved(x):.5f}, fresh pairs within dhat {len(fresh)}, B {B:.3g}")
    assert model.stats["builds"] == 1 and model._moved(x) <= 0.5 * model.margin  # the kept candidates
    assert model._floor - model._moved(x) > contact.dhat > model._floor - 2 * model._moved(x)
    assert len(fresh) >= 1 and B > 0


def _against_global(contact, model, X):
    """The self_margin model's collision set at X against ipctk's global broad phase within dhat +
    the reach, each pair given its dmin: (kept set, pairs needed, barrier, reference barrier,
    gradient, reference gradient)."""
    from cosserat_fem.contact.selfcontact import _parts_of

    kept = model._build(X)
    fresh = model.ipc.NormalCollisions()  # the reference: every pair within dhat + the reach
    fresh.use_area_weighting = True
    fresh.build(model.mesh, X, contact.dhat, model.reach, model.broad)
    want = set()
    for key, pair, pa, pb in model._primitives(fresh):
        pair.dmin = min(model._need(pa, pb, model.vertex_bound), model._caps.get(key, math.inf))
        if model._exact_d(pair, X) < contact.dhat + pair.dmin:
            want.add(key)
    have = {key for key, _, _, _ in model._primitives(kept)}
    assert want and want <= have  # no pair within dhat + its dmin is missing
    parts = [q for q in _parts_of(kept) if len(q)]
    B = sum(model.potential(q, model.mesh, X) for q in parts)
    g = sum(model.potential.gradient(q, model.mesh, X) for q in parts)
    B_ref, g_ref = model.potential(fresh, model.mesh, X), model.potential.gradient(fresh, model.mesh, X)
    print(f"pairs kept {len(kept)}, global set {len(fresh)}, within their dmin {len(want)}, B {B:.6g}")
    assert 0 < len(kept) < len(fresh)
    assert B > 0 and B == pytest.approx(B_ref, rel=1e-12)
    assert np.allclose(g, g_ref, rtol=0, atol=1e-12 * np.abs(g_ref).max())
    return kept


def test_with_a_reach_the_kept_pairs_give_the_energy_and_gradient_of_the_global_set():
    """Self-contact with minimum distances (self_margin, bounds up to 0.02 put in by hand) collects
    its pairs from candidates inflated per point (the ring max of the bounds), built twice by ipctk:
    every pair, of which one patch's are kept (minimum distance 0, within dhat), and two layers'
    through the sparse filter (within dhat + their own dmin, by
    numpy distances over ipctk's distance types): on the squeezed fold made uneven by 1e-3 of
    noise (the layers' edges not exactly parallel), for bounds smooth along a2, on every second
    point only (where a point's own bound would miss its neighbours'), and grown at a second
    commit past what the kept candidates were built for, the barrier and its gradient equal those
    of ipctk's own broad phase over every pair within dhat + the largest dmin, each given its
    dmin, and no pair within dhat + its dmin is missing; the numpy distances equal ipctk's to
    ROUND."""
    from cosserat_fem.contact.selfcontact import ROUND

    contact, model, x0 = _squeezed_fold(guarantee=True, self_margin=True)
    contact.growth = math.inf
    x0 = x0 + 1e-3 * np.random.default_rng(8).uniform(-1, 1, x0.shape)
    X = np.asfortranarray(x0)
    every_second = np.where(np.arange(len(x0)) % 2 == 0, 0.02, 0.0)
    for bounds in (0.02 * np.clip(x0[:, 1], 0.0, 1.0) ** 2, every_second):
        model.commit(x0, 0.0)  # (a second commit at the same state keeps the larger vertex bounds)
        contact.bounds = bounds
        model.commit(x0, 0.0)
        _against_global(contact, model, X)
    contact2, model2, _ = _squeezed_fold(guarantee=True, self_margin=True)
    contact2.growth = math.inf
    contact2.bounds = np.full(len(x0), 0.004)
    model2.commit(x0, 0.0)
    model2._build(X)  # candidates for bounds of 0.004
    builds = model2.stats["builds"]
    contact2.bounds = every_second  # grown past them: rebuilt
    model2.commit(x0, 0.0)
    _against_global(contact2, model2, X)
    assert model2.stats["builds"] == builds + 1
    checked = 0
    for kind, objs, ids, A, Bv in model._table(model._build(X, every=True)):
        d = np.sqrt(model._approx_d2(kind, ids, A, Bv, X))
        for i in np.flatnonzero(np.isfinite(d)).tolist():
            exact = model._exact_d(objs[i], X)
            assert abs(d[i] - exact) <= ROUND * (1.0 + exact)
            checked += 1
    assert checked > 100


def test_triangle_distances_match_ipctk_and_crossing_triangles_are_at_zero():
    """contact/tridist.py against ipctk's point-triangle and edge-edge distances (the least of the
    15, exact for triangles that do not cross) on 300 random pairs, some of them crossing
    each other (those at 0, as their orientation tests say); and parallel or touching pairs."""
    from cosserat_fem.contact.tridist import triangle_distance_sq

    rng = np.random.default_rng(11)
    T = rng.uniform(-1, 1, (300, 3, 3))
    U = rng.uniform(-1, 1, (300, 3, 3)) + rng.uniform(0, 0.6, (300, 1, 3))
    got = triangle_distance_sq(T, U)
    crossing = 0
    for t, u, g in zip(T, U, got):
        pt = [ipctk.point_triangle_distance(p, *u) for p in t] + [ipctk.point_triangle_distance(p, *t) for p in u]
        ee = [ipctk.edge_edge_distance(t[i], t[(i + 1) % 3], u[j], u[(j + 1) % 3]) for i in range(3) for j in range(3)]
        x = np.concatenate([t, u])
        crosses = crossing_pairs(x, np.array([[0, 1, 2], [3, 4, 5]])) > 0
        crossing += crosses
        assert g == (0.0 if crosses else pytest.approx(min(pt + ee), rel=1e-9, abs=1e-14))
    print(f"{crossing} of 300 random pairs cross")
    assert 30 <= crossing <= 270
    flat = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=float)
    assert triangle_distance_sq(flat, flat + [0.2, 0.1, 0.3]) == pytest.approx(0.09)  # parallel, 0.3 above
    assert triangle_distance_sq(flat, flat[::-1] + [1.0, 0, 0]) == 0.0  # sharing a corner


def _wavy_fold():
    """The folded sheet (9 x 9 nodes) squeezed to 0.02 between its layers, both layers given the
    same wave of amplitude 0.02 and wavelength 0.25 up to x = 0.25, fading out by x = 0.35 (a
    chord bound of the proxy comparable with the gap): (shell, state, proxy)."""
    from cosserat_fem.contact.proxy import Proxy

    shell = Shell(rectangle((0, 1), (0, 1), nodes=(9, 9)), Material(10.0, 1e-4), mass=1.0, rest=folded)

    def wavy(a1, a2):
        x, y, z = folded(a1, a2)
        u = np.clip((0.35 - x) / 0.1, 0.0, 1.0)  # the wave fades out (smoothstep) before the fold at x = 0.4
        wave = 0.02 * np.cos(2 * np.pi * x / 0.25) * np.cos(2 * np.pi * y / 0.25) * u * u * (3 - 2 * u)
        return x, y, z * 0.02 / (2 * R) + wave

    return shell, shell.interpolate(wavy), Proxy(shell, 2)


def test_the_refined_self_certificate_is_below_the_true_distance_of_two_layers_and_sharper():
    """Two cells of the wavy fold, one in each layer, one above the other: the refined
    certificate (both cells split 4 x 4, distance of the sub-triangles minus their chord bounds)
    lies below the distance of the two surfaces sampled 40 x 40 per cell (points on them: an
    upper estimate of their distance), within twice the largest sub-cell bound of it, and above
    the proxy's certificate (distance of the cells' two triangles minus both chord bounds),
    which is below 0 here."""
    from cosserat_fem.contact.certify import refined_self_clearance
    from cosserat_fem.contact.chordbound import cell_bounds
    from cosserat_fem.contact.tridist import triangle_distance_sq

    shell, q, proxy = _wavy_fold()
    b = cell_bounds(shell, q, proxy)
    a1, a2 = proxy.A1[:, 0], proxy.A2[0, :]
    x = proxy.points(q).reshape(proxy.shape + (3,))
    s = np.linspace(0, 1, 41)
    rows = []
    for lower, upper in (((2, 5), (13, 5)), ((1, 8), (14, 8)), ((3, 3), (12, 3))):  # x = a1 and x = 1 - a1
        refined = float(refined_self_clearance(shell, q, proxy, [lower], [upper])[0])

        def dense(c):
            A1, A2 = np.meshgrid(
                a1[c[0]] + (a1[c[0] + 1] - a1[c[0]]) * s, a2[c[1]] + (a2[c[1] + 1] - a2[c[1]]) * s, indexing="ij"
            )
            return shell.evaluate(q, A1, A2).reshape(-1, 3)

        P, Q = dense(lower), dense(upper)
        cloud = min(
            float(np.sqrt(((P[k : k + 400, None] - Q[None]) ** 2).sum(-1).min())) for k in range(0, len(P), 400)
        )

        def tris(c):
            i, j = c
            a, bb, cc, d = x[i, j], x[i + 1, j], x[i + 1, j + 1], x[i, j + 1]
            return np.array([[a, bb, cc], [a, cc, d]])

        coarse = (
            float(np.sqrt(triangle_distance_sq(tris(lower)[:, None], tris(upper)[None]).min())) - b[lower] - b[upper]
        )
        rows.append((coarse, refined, cloud))
        print(
            f"cells {lower} / {upper}: proxy certificate {coarse:.4g}, refined {refined:.4g}, sampled distance {cloud:.4g}"
        )
        assert coarse < refined <= cloud + 1e-12
        assert cloud - refined <= 2 * (b[lower] + b[upper]) / 16 + 0.02 / 40
    assert min(r[0] for r in rows) < 0 < min(r[1] for r in rows)


def test_the_in_run_self_clearance_refines_its_failing_pairs(monkeypatch):
    """At the wavy fold's state (layers about 0.018 apart, chord bounds of the proxy comparable
    with that) the self-contact model's clearance at a commit is the refined certificate of its
    failing pairs on their pairs of cells: with REFINED_CELL_PAIRS above their count, positive and at
    most the sampled distance of the layers; with REFINED_CELL_PAIRS = 0 only the cells' own
    certificate (their triangles' distance less their bounds), below 0 and at least the proxy's
    per primitive (the commit without any refinement)."""
    from cosserat_fem.contact import selfcontact

    shell, q, _ = _wavy_fold()
    values = {}
    for refined in (5000, 0):  # 5000: all of them (the wave's cells against the layer above)
        monkeypatch.setattr(selfcontact, "REFINED_CELL_PAIRS", refined)
        contact = Contact([], dhat=0.03, stiffness=1.0, self_contact=True, guarantee=True, per_element=2)
        Problem(shell, contact=contact)
        contact.start(q, 0.0)
        values[refined] = contact.models[0].clearance
    monkeypatch.setattr(selfcontact, "at_anchor", lambda c, x: False)  # no refinement at all
    contact = Contact([], dhat=0.03, stiffness=1.0, self_contact=True, guarantee=True, per_element=2)
    Problem(shell, contact=contact)
    contact.start(q, 0.0)
    coarse = contact.models[0].clearance
    print(f"self clearance at the commit: refined {values[5000]:.4g}, proxy's {values[0]:.4g} ({coarse:.4g} unrefined)")
    assert coarse <= values[0] < 0 < values[5000] <= 0.0181


def test_the_validations_frame_self_clearance_is_below_the_layers_distance_and_fails_when_they_touch():
    """validation.contact_runs.self_clearance (pairs of a 4 x finer sampling more than 3 proxy
    cells apart, distance - 2 x its chord error): on the wavy fold, positive and below the layers'
    sampled distance 0.018; with the upper layer pushed 0.019 down (the layers about 0.001 apart,
    less than twice the sampling's chord error), <= 0. (Layers that cross are the crossing
    count's to find: crossing triangles have positive vertex-face and edge-edge distances.)"""
    from validation.contact_runs import self_clearance

    shell, q, _ = _wavy_fold()
    clear = self_clearance(shell, q, 2, probe=0.03)  # the probe reaches the other layer
    z = shell.dof_index(np.arange(shell.node_count), (0,), (2,))
    upper = shell.grid.nodes()[:, 0] > 0.6 + 1e-9  # the upper layer's nodes (a1 > 0.6, above x < 0.4)
    close = q.copy()
    close[z[upper]] -= 0.019
    touching = self_clearance(shell, close, 2)
    print(f"self clearance of the frames' check: layers 0.018 apart {clear:.4g}, 0.001 apart {touching:.4g}")
    assert 0 < clear < 0.0181 and touching <= 0


def _fold_dofs(shell, gap):
    """The dofs of the folded sheet with its upper layer ``gap`` above the lower one."""

    def squeezed(a1, a2):
        x, y, z = folded(a1, a2)
        return x, y, z * gap / (2 * R)

    return shell.interpolate(squeezed)


def _friction_setup(mu=0.4, dt=0.01, **kw):
    """The folded sheet with its layers 0.02 apart (dhat 0.035), self-contact lagged there:
    (shell, lagged dofs q0, the upper layer's sliding direction along a2, contact)."""
    shell = Shell(rectangle((0, 1), (0, 1), nodes=(9, 9)), Material(10.0, 1e-4), mass=1.0, rest=folded)
    q0 = _fold_dofs(shell, 0.02)
    X0 = shell.positions(q0)
    upper = (X0[:, 0] < 0.35) & (X0[:, 2] > 0.01)  # the upper layer, away from the fold
    slide = np.zeros_like(q0)
    slide[shell.dof_index(np.flatnonzero(upper), components=(1,))] = 1.0  # along a2 (y)
    contact = Contact([], dhat=0.035, stiffness=1.0, eps_v=0.05, self_contact=True, self_friction=mu, **kw)
    Problem(shell, contact=contact)
    contact.start(q0, 0.0)
    return shell, q0, slide, contact


def test_self_friction_gradient_and_hessian_match_finite_differences():
    """Self-friction (ipctk's lagged smoothed Coulomb potential) on the folded sheet whose layers
    are 0.02 apart (dhat 0.035): lagged there, with the upper layer slid along a2 by 2e-4 (within
    eps_u = eps_v dt = 5e-4), the friction part of the contact's gradient (the contact with mu
    less the one without) matches central differences of the friction energy, and its Hessian
    differences of that gradient; the friction energy grows with the slide and has no force at
    the lagged state; without self-friction it is 0."""
    dt = 0.01
    shell, q0, slide, contact = _friction_setup(0.4, dt)
    plain = _friction_setup(0.0, dt)[3]  # the barrier alone (its Hessian is ipctk's PSD projection: not compared)
    q = q0 + 2e-4 * slide
    D = contact.terms(q, 0.0, dt, tangent=False)[1]
    D0, g0 = contact.terms(q0, 0.0, dt, tangent=False)[1:3]
    assert plain.terms(q, 0.0, dt, tangent=False)[1] == 0.0
    # at the lagged state: ipctk's f0(0) = eps_u / 3 per unit normal force, and no friction force
    g_plain = plain.terms(q0, 0.0, dt, tangent=False)[2]
    assert 0 < D0 < D and np.allclose(g0, g_plain, rtol=0, atol=1e-12 * np.abs(g_plain).max())

    def friction(y, tangent=False):
        _, d, gf, Hf = contact.terms(y, 0.0, dt, tangent=tangent)
        _, _, gb, Hb = plain.terms(y, 0.0, dt, tangent=tangent)
        return d, gf - gb, (Hf - Hb) if tangent else None

    _, g_f, H_f = friction(q, tangent=True)
    total = contact.terms(q, 0.0, dt, tangent=False)[2]
    rng = np.random.default_rng(7)
    for _ in range(3):
        p = rng.standard_normal(q0.shape) * shell.dof_scale * 1e-3
        h = 1e-4
        fd = (friction(q + h * p)[0] - friction(q - h * p)[0]) / (2 * h)
        assert abs(g_f @ p) > 0.05 * abs(total @ p)  # the friction is a real part of the force here
        assert g_f @ p == pytest.approx(fd, rel=1e-5)
        # the mollified friction is C^{1,1} where a pair's slide is 0 (the fold's pairs, its
        # gradient has a |u| u term): there central differences of the gradient err by O(h), so
        # their convergence is asserted
        errors = []
        for h in (1e-2, 1e-3, 1e-4):
            fd_H = (friction(q + h * p)[1] - friction(q - h * p)[1]) / (2 * h)
            errors.append(float(np.abs(H_f @ p - fd_H).max() / np.abs(fd_H).max()))
        print(f"friction Hessian against differences of the gradient, h = 1e-2, 1e-3, 1e-4: {errors}")
        assert errors[2] < 1e-3 and errors[0] > 5 * errors[1] > 25 * errors[2]


def test_self_frictions_sliding_force_is_the_step_friction_of_that_velocity():
    """The friction force of a sliding start (velocity v, the contact's eps_v) equals the step
    friction's gradient at the displacement v dt with eps_u = eps_v dt (the smoothed law depends
    on |u| / eps only), for any dt; and it opposes the slide."""
    shell, q0, slide, contact = _friction_setup(0.4, 0.01)
    model = contact.models[0]
    x0 = contact.proxy.points(q0)
    v = contact.proxy.points(q0 + 0.03 * slide) - x0  # a velocity of 0.03 along a2 of the upper layer
    force = model.sliding_force(x0, v, 0.0)
    for dt in (0.01, 0.002):
        contact.last_eps = contact.eps_v * dt
        step = model._step_friction(x0 + v * dt, 0.0)[1]
        assert np.allclose(force, step, rtol=1e-10, atol=1e-12 * np.abs(step).max())
    assert float(force @ slide) > 0  # a gradient: the force -force pulls the layer back


def test_self_friction_is_lagged_with_the_minimum_distances_the_state_was_solved_with():
    """With self_margin a commit raises the pairs' minimum distances (the chord bounds, lagged):
    the wavy fold (its layers' chord bounds comparable with their gap) started with the wave
    of amplitude 0.02 and committed with 0.026. The friction lagged at that commit takes each
    pair's normal force with the distances the state was solved with, not the new ones (those
    would change the pairs' lambda)."""
    shell = Shell(rectangle((0, 1), (0, 1), nodes=(9, 9)), Material(10.0, 1e-4), mass=1.0, rest=folded)

    def wavy(amplitude):
        def shape(a1, a2):
            x, y, z = folded(a1, a2)
            u = np.clip((0.35 - x) / 0.1, 0.0, 1.0)
            wave = amplitude * np.cos(2 * np.pi * x / 0.25) * np.cos(2 * np.pi * y / 0.25) * u * u * (3 - 2 * u)
            return x, y, z * 0.02 / (2 * R) + wave

        return shell.interpolate(shape)

    contact = Contact(
        [],
        dhat=0.035,
        stiffness=1.0,
        eps_v=0.05,
        self_contact=True,
        self_friction=0.4,
        guarantee=True,
        self_margin=True,
        per_element=2,
    )
    Problem(shell, contact=contact)
    contact.start(wavy(0.02), 0.0)
    model = contact.models[0]
    solved = model.vertex_bound
    q = wavy(0.026)
    contact.commit(q, 0.1)
    assert np.any(model.vertex_bound > solved + 1e-4)  # the commit moved minimum distances
    x = contact.proxy.points(q)

    def lagged_normal_force(lag):
        return sum(tc[i].normal_force_magnitude * tc[i].weight for tc in lag[1] for i in range(len(tc)))

    def lag_with(bounds, caps):
        now = model.vertex_bound, model._caps, model._lag, model._lag_solved
        model.vertex_bound, model._caps = bounds, caps
        try:
            model._lag_friction(x)
            return lagged_normal_force(model._lag)
        finally:
            model.vertex_bound, model._caps, model._lag, model._lag_solved = now

    kept = lagged_normal_force(model._lag)
    with_solved = lag_with(*model._lag_solved)
    with_new = lag_with(model.vertex_bound, model._caps)
    print(f"lagged normal force {kept:.6g}; with the solved distances {with_solved:.6g}, with the new {with_new:.6g}")
    assert model._lag_solved[0] is solved and kept == pytest.approx(with_solved, rel=1e-12)
    assert abs(with_new - kept) > 1e-3 * kept


@pytest.mark.slow  # about 30 s on a quiet machine
def test_self_friction_holds_back_a_layer_sliding_on_the_layer_below_and_dissipates():
    """A sheet folded flat (its rest shape: the upper layer 0.02 above the lower, dhat 0.018),
    the lower layer clamped, gravity tilted along the fold (tan theta = 0.5): the upper layer
    slides down the slope on the lower one. Self-friction holds it back, the more the larger mu,
    and its work is > 0 exactly when mu > 0. (It does not show Coulomb's sticking threshold: the
    layer bounces on the barrier from the start, the fold's inner pairs being within dhat, and
    slides while it is lifted; the threshold is the resting layer's test below.)"""
    from cosserat_fem import Clamp

    theta = math.atan(0.5)
    g = 9.81 * np.array([0.0, math.sin(theta), -math.cos(theta)])

    def flat_fold(a1, a2):
        x, y, z = folded(a1, a2)
        return x, y, z * 0.02 / (2 * R)

    slid, work = {}, {}
    for mu in (0.0, 0.25, 1.0):
        shell = Shell(rectangle((0, 1), (0, 1), nodes=(9, 9)), Material(10.0, 1e-4), mass=1.0, rest=flat_fold)
        contact = Contact([], dhat=0.018, eps_v=0.01, self_contact=True, self_friction=mu)
        lower = Clamp(lambda a1, a2: a1 < 0.35)
        problem = Problem(shell, loads=[Gravity(g)], constraints=[lower], contact=contact)
        start = shell.positions(shell.rest_dofs)
        upper = (start[:, 0] < 0.3) & (start[:, 2] > 0.01)  # the upper layer, away from the fold
        last = list(problem.simulate(0.1, 0.02, every=0.1))[-1]
        slid[mu] = float((shell.positions(last.dofs) - start)[upper, 1].mean())
        work[mu] = contact.history["friction_work"]
        assert contact.history["min_self"] > 0
    print(f"the upper layer's slide along the slope in 0.1 time units: {slid}; friction's work {work}")
    assert slid[0.0] > 0.01  # without friction, it slides
    assert 0.0 < slid[1.0] < slid[0.25] < slid[0.0]
    assert slid[1.0] < 0.6 * slid[0.0]
    assert work[0.0] == 0.0 and 0 < work[0.25] and 0 < work[1.0]


def _resting_fold(mu, theta, dhat=0.018, eps_v=1e-2):
    """A sheet folded flat whose upper layer rests on the lower one: the fold and the lower
    layer clamped (a1 < 0.63), the upper layer free and soft in shear (eta_12 = 0.02, so that its
    connection to the clamped fold does not hold it: 3e-3 N at a 2 cm slide against a pull of
    1.1 N), lying at the gap where the self-contact barrier carries its weight g cos(theta)
    (found by bisection of the barrier's force on it), gravity tilted by theta along a2 (the
    fold's axis). Returns (shell, problem, contact, free nodes)."""
    from scipy.optimize import brentq

    from cosserat_fem import Clamp

    g = 9.81 * np.array([0.0, math.sin(theta), -math.cos(theta)])

    def build(gap, mu):
        def flat_fold(a1, a2):
            x, y, z = folded(a1, a2)
            return x, y, z * gap / (2 * R)

        shell = Shell(rectangle((0, 1), (0, 1), nodes=(9, 9)), Material((10.0, 0.02, 10.0), 1e-4), rest=flat_fold)
        contact = Contact([], dhat=dhat, stiffness=1.0, eps_v=eps_v, self_contact=True, self_friction=mu)
        problem = Problem(shell, loads=[Gravity(g)], constraints=[Clamp(lambda a1, a2: a1 < 0.63)], contact=contact)
        return shell, problem, contact

    def imbalance(gap):  # barrier force on the free layer + its weight, along z
        shell, problem, contact = build(gap, 0.0)
        contact.start(shell.rest_dofs, 0.0)
        grad = contact.terms(shell.rest_dofs, 0.0, 0.01, tangent=False)[2]
        z = shell.dof_index(np.flatnonzero(shell.grid.nodes()[:, 0] > 0.63), (0,), (2,))
        return float(-grad[z].sum() + problem.load_terms(shell.rest_dofs, 0.0)[0][z].sum())

    shell, problem, contact = build(brentq(imbalance, 0.5 * dhat, 0.95 * dhat, xtol=1e-9), mu)
    return shell, problem, contact, shell.grid.nodes()[:, 0] > 0.63


@pytest.mark.parametrize("ratio", [0.5, 1.5])
def test_self_friction_holds_a_resting_layer_below_mu_equal_tan_theta_and_lets_it_slide_above(ratio):
    """Coulomb's threshold between two layers of one sheet: the upper layer of a flat fold rests
    on the lower at the barrier's equilibrium gap, gravity tilted by theta = 20 degrees along the
    fold, mu = ratio x tan(theta), dt = 0.01 to t = 0.2 (eps_v = 1e-2).
    Sticking (mu = 1.5 tan): over t in [0.1, 0.2] the centre of the layer creeps by less than
    eps_v x 0.1 (the smoothed law's steady creep: f1(v / eps_v) = tan / mu, 0.42 eps_v here),
    where the frictionless layer would move 0.5 g sin (0.2^2 - 0.1^2) = 0.050.
    Sliding (mu = 0.5 tan): it moves by more than 5 x that bound, and over a step the friction
    force on the layer opposes the slide with the magnitude mu x the normal force of the barrier
    on the layer at the step's start, to 2 % (every pair slides by more than eps_u = eps_v dt).
    (The layer is not rigid: its sliding acceleration is not a fixed g (sin - mu cos), since the
    barrier's support of it varies as it bounces on it.)"""
    theta = math.radians(20.0)
    mu = ratio * math.tan(theta)
    shell, problem, contact, free = _resting_fold(mu, theta)
    nodes = shell.grid.nodes()
    centre = free & (nodes[:, 0] > 0.8) & (nodes[:, 1] > 0.3) & (nodes[:, 1] < 0.7)
    rest = shell.positions(shell.rest_dofs)
    states = list(problem.simulate(0.2, 0.01, every=0.01))
    moved = {round(s.t, 6): float((s.x[centre, 1] - rest[centre, 1]).mean()) for s in states}
    bound = contact.eps_v * 0.1
    creep = moved[0.2] - moved[0.1]
    print(f"mu / tan = {ratio}: the layer's centre moved {moved[0.1]:.4g} by t = 0.1, {moved[0.2]:.4g} by 0.2")
    assert contact.history["min_self"] > 0
    if ratio > 1:
        assert abs(creep) < bound
        return
    assert creep > 5 * bound
    # the friction of the last step: lagged at the state before it, evaluated at its end
    q0, q1 = states[-2].dofs, states[-1].dofs
    contact.commit(q0, 0.19)
    model = contact.models[0]
    contact.last_eps = contact.eps_v * 0.01
    x0, x1 = contact.proxy.points(q0), contact.proxy.points(q1)
    friction = -model._step_friction(x1, 0.2)[1]
    barrier = contact.terms(q0, 0.19, 0.01, tangent=False)[2]  # the lag's friction is 0 at its own state
    y = shell.dof_index(np.flatnonzero(free), (0,), (1,))
    z = shell.dof_index(np.flatnonzero(free), (0,), (2,))
    normal, along = float(-barrier[z].sum()), float(friction[y].sum())
    print(
        f"normal force on the layer {normal:.4g}, friction along the slope {along:.4g}, mu x normal {mu * normal:.4g}"
    )
    assert np.abs((x1 - x0)[:, 1]).max() > 10 * contact.last_eps
    assert along < 0 and abs(-along - mu * normal) <= 0.02 * mu * normal


def test_a_run_with_self_friction_resumes_from_its_checkpoint_file_as_if_uninterrupted(tmp_path):
    """The flat fold sliding on itself with self-friction and the guarantee with minimum
    distances (self_margin): 6 steps in one run, against 3, a checkpoint file written and read
    back, and 3 more in a fresh problem. The lag is made again at the checkpoint's state with the
    minimum distances it was solved with: the final dofs agree to round-off (1e-12 of their
    size, as without friction: 1.2e-12 measured, the order of ipctk's parallel broad phase's pairs
    changing the sums; without the lag made again at the resume they differ by 0.24)."""
    from cosserat_fem import Clamp
    from cosserat_fem.output import load_checkpoint, save_checkpoint

    theta = math.atan(0.5)
    g = 9.81 * np.array([0.0, math.sin(theta), -math.cos(theta)])

    def flat_fold(a1, a2):
        x, y, z = folded(a1, a2)
        return x, y, z * 0.02 / (2 * R)

    def problem():
        shell = Shell(rectangle((0, 1), (0, 1), nodes=(9, 9)), Material(10.0, 1e-4), mass=1.0, rest=flat_fold)
        contact = Contact(
            [],
            dhat=0.018,
            eps_v=0.01,
            self_contact=True,
            self_friction=0.5,
            guarantee=True,
            self_margin=True,
            per_element=2,
        )
        return Problem(shell, loads=[Gravity(g)], constraints=[Clamp(lambda a1, a2: a1 < 0.35)], contact=contact)

    whole = problem()
    end = list(whole.simulate(0.06, 0.01, every=0.03))[-1]
    first = problem()
    middle = list(first.simulate(0.03, 0.01, every=0.03))[-1]
    model = first.contact.models[0]
    assert model._lag is not None and len(model._lag[1]) and len(model._lag[1][0]) > 0  # friction lagged
    save_checkpoint(tmp_path, middle.checkpoint, entries=[], settings={})
    checkpoint, _, _ = load_checkpoint(tmp_path)
    second = problem()
    resumed = list(second.simulate(0.06, 0.01, every=0.03, resume=checkpoint))[-1]
    difference = float(np.abs(resumed.dofs - end.dofs).max())
    print(f"resumed against uninterrupted: dofs differ by {difference:.3g}")
    assert resumed.t == end.t and difference <= 1e-10
    assert second.contact.history["friction_work"] == pytest.approx(whole.contact.history["friction_work"], rel=1e-9)
    assert whole.contact.history["friction_work"] > 0


def test_two_collinear_edges_are_as_far_apart_as_their_segments_in_the_certificate():
    """ipctk gives two nearly parallel edges of the lines' distance type (EA_EB) the distance of
    their lines: two collinear diagonals of a flat proxy, one diagonal apart, at about 0 (it made
    the 30 x 30 handkerchief's certified clearance 5e-15). The certificate's distance of such a
    pair is its segments': the gap between them along the line; a pair of skew edges keeps ipctk's."""
    shell = Shell(rectangle((0, 1), (0, 1), nodes=(9, 9)), Material(10.0, 1e-4), mass=1.0)
    contact = Contact([], dhat=0.02, stiffness=1.0, self_contact=True)
    Problem(shell, contact=contact)
    model = contact.models[0]
    X = np.asfortranarray(contact.proxy.points(shell.rest_dofs))
    n = contact.proxy.shape[1]
    index = {tuple(sorted(e)): k for k, e in enumerate(model.E.tolist())}
    first, second = index[(0, n + 1)], index[(2 * n + 2, 3 * n + 3)]  # diagonals (0,0)-(1,1) and (2,2)-(3,3)
    X[n + 1, 2] += 1e-9  # nearly collinear (exactly: ipctk's lines' distance is NaN, 0 / 0)
    pair = model.ipc.EdgeEdgeNormalCollision(first, second, 0.0, model.ipc.EdgeEdgeDistanceType.EA_EB)
    lines = math.sqrt(pair.compute_distance(pair.dof(X, model.E, model.F)))
    gap = float(np.linalg.norm(X[2 * n + 2] - X[n + 1]))  # from (1,1) to (2,2)
    assert lines < 1e-8 * gap and model._exact_d(pair, X) == pytest.approx(gap, rel=1e-12)
    skew = model.ipc.EdgeEdgeNormalCollision(first, index[(3 * n, 3 * n + 1)], 0.0)  # not parallel
    assert model._exact_d(skew, X) == pytest.approx(math.sqrt(skew.compute_distance(skew.dof(X, model.E, model.F))))


def test_the_validations_crossing_count_samples_finer_than_the_proxy_it_checks():
    """validation.contact_runs.crossing_run counts on twice the proxy's sampling by default
    (flag-si's proxy samples 4 x per element: its count had been made on the proxy's own
    triangles, which the run's CCD keeps apart), and refuses a sampling not finer than it."""
    from cosserat_fem.scenarios import load_scenario
    from validation.contact_runs import crossing_run

    with pytest.raises(ValueError, match="not finer than the proxy's 4"):
        crossing_run("flag-si", t_end=0.0, per_element=4)
    sliding = load_scenario("sliding")
    dt, per = sliding.time["dt"], sliding.build()[1].contact.proxy.per_element  # the guarantee refines it
    r = crossing_run("sliding", t_end=dt, every=dt)  # one step: the frames at 0 and dt
    assert r["per_element"] == 2 * per and r["crossings"] == [0, 0] and r["error"] is None
