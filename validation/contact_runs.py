"""Runs of the built-in contact scenarios with an independent crossing count on every frame.

:func:`crossing_run` integrates a built-in scenario as ``cosserat-fem run`` does (its integrator,
rho_inf, dt and frame interval) on a chosen grid and end time, and counts on every frame the
crossing edge-triangle pairs of the surface sampled ``per_element`` times per element and
direction (``cosserat_fem.contact.intersections``: orientation tests, no ipctk), by default twice
the collision proxy's sampling, so that the count is not made on the triangles the run's CCD kept
apart. Also usable by hand:

    python -m validation.contact_runs folds [--nodes 20] [--t-end 8] [--self on|off|file]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from cosserat_fem.contact.intersections import chord_error, crossing_pairs, sampled_surface
from cosserat_fem.scenarios import load_scenario

__all__ = ["crossing_run", "surface_clearance", "self_clearance", "CONTACT_SCENARIOS"]

#: the built-in scenarios with contact (obstacles or self-contact)
CONTACT_SCENARIOS = (
    "tablecloth",
    "square-tablecloth",
    "tablecloth-si",
    "sphere-drape",
    "sliding",
    "mesh-drape",
    "handkerchief",
    "folds",
    "creases",
)


def crossing_run(
    name,
    nodes=None,
    t_end=None,
    *,
    self_contact=None,
    per_element=None,
    every=None,
    scenario=None,
    guarantee=None,
    self_margin=None,
):
    """Run ``name`` (or a loaded ``scenario``) and count crossings on every frame.

    nodes: (n1, n2) or None (the file's); t_end: None (the file's); self_contact: None (the
    file's), True or False; per_element: sampling of the crossing check (None: twice the proxy's, 4 without contact;
    a number below the proxy's is refused: the count would not be independent of the run);
    every: frame interval (None: the file's); guarantee: None (the file's) or True / False (the
    chord bound and the dip folded into the obstacles' gaps, the proxy refined); self_margin:
    None (off) or True (self-contact's pairs get the chord bounds as minimum distances). Returns a dict: ``times``, ``crossings`` (per frame),
    ``surface`` and ``self`` (per frame, :func:`surface_clearance`, :func:`self_clearance`), ``seconds`` (the integration alone, without the counting), ``summary`` (the contact entry),
    ``steps``, ``iterations``, ``error`` (None or the message of a run that stopped)."""
    sc = scenario if scenario is not None else load_scenario(name)
    if self_contact is not None and sc.contact is not None:
        sc.contact = dict(sc.contact, self_contact=bool(self_contact))
    if guarantee is not None and sc.contact is not None:  # docs/contact.md, "The guarantee"
        sc.contact = dict(sc.contact, guarantee=bool(guarantee), chord_margins=bool(guarantee))
    if self_margin and sc.contact is not None:
        sc.contact = dict(sc.contact, self_margin=True)
    shell, problem, x0 = sc.build(nodes=nodes)
    tc = sc.time
    t_end = tc["t_end"] if t_end is None else t_end
    every = tc.get("every") if every is None else every
    out = {
        "times": [],
        "crossings": [],
        "chord": [],
        "surface": [],
        "self": [],
        "seconds": 0.0,
        "error": None,
        "summary": None,
        "steps": 0,
    }
    out["iterations"] = 0
    per = problem.contact.proxy.per_element if problem.contact is not None else 2
    per_element = 2 * per if per_element is None else int(per_element)
    if per_element <= per:
        raise ValueError(f"the crossing check samples {per_element} per element, not finer than the proxy's {per}")
    out["per_element"] = per_element
    out["dip"] = _dip(problem.contact)
    out["mesh"] = problem.contact is not None and any(o.kind == "mesh" for o in problem.contact.obstacles)
    gen = problem.simulate(
        t_end,
        tc["dt"],
        every=every,
        initial=x0,
        integrator=tc.get("integrator", "newmark"),
        rho_inf=tc.get("rho_inf"),
    )
    last = None
    start = time.perf_counter()
    try:
        for state in gen:
            out["seconds"] += time.perf_counter() - start
            pts, faces = sampled_surface(shell, state.dofs, per_element)
            out["times"].append(float(state.t))
            out["crossings"].append(crossing_pairs(pts, faces))
            out["chord"].append(chord_error(shell, state.dofs, per, fine=4))
            out["surface"].append(surface_clearance(shell, state.dofs, problem.contact, state.t, per))
            if problem.contact is not None and problem.contact.self_contact:
                out["self"].append(self_clearance(shell, state.dofs, per))
            last = state
            start = time.perf_counter()
    except Exception as exc:  # reported, not raised: the section turns it into a failed check
        out["error"] = f"{type(exc).__name__}: {exc}"[:300]
    if last is not None:
        out["steps"] = len(last.record.steps)
        out["iterations"] = int(last.record.iterations)
        if problem.contact is not None:
            out["summary"] = problem.contact.summary(last.dofs, last.t)
    return out


def surface_clearance(shell, dofs, contact, t, per_element, fine=4):
    """A lower estimate [length] of the true surface's smallest gap to the analytic obstacles at
    one state, independent of the run's chord bound: the surface sampled ``fine`` times finer
    than the proxy (``per_element`` samples per element), min over the samples of phi - offset,
    minus that sampling's chord error (measured on a grid twice finer,
    :func:`~cosserat_fem.contact.intersections.chord_error`) and its dip h^2 / (8 rho) (h its
    longest rest edge, ``fine`` times the proxy's shorter). The surface is within the chord error of
    the fine sampling's flat triangles, and each of those reaches at most its dip below its
    lowest corner. None without analytic obstacles (a mesh obstacle has no closed-form distance;
    its CCD keeps the proxy's triangles off its triangles)."""
    if contact is None:
        return None
    from cosserat_fem.contact.chordbound import obstacle_dip

    analytic = [o for o in contact.obstacles if hasattr(o, "distance") and o.kind != "mesh"]
    if not analytic:
        return None
    per = per_element * fine
    pts, _ = sampled_surface(shell, dofs, per)
    chord = chord_error(shell, dofs, per, fine=2)
    low = np.inf
    for o in analytic:
        dip = obstacle_dip(o, contact.proxy.spacing / fine)
        gap = o.distance(pts, t, False)[0] - contact.offset
        low = min(low, float(gap.min()) - chord - dip)
    return low


def self_clearance(shell, dofs, per_element, fine=4, near=3, probe=0.0):
    """A lower estimate [length] of the true surface's clearance from itself at one state,
    independent of the run's chord bound and proxy: the surface sampled ``fine`` times finer than
    the proxy (``per_element`` samples per element), and every pair of its primitives (ipctk's
    collisions within the largest of ``probe``, 3 x that sampling's chord error c and a tenth of its
    median edge) that lies
    more than ``near`` proxy cells apart on the parameter grid (two layers, not one patch): min of
    (distance - 2 c), or (that probe distance - 2 c) when no such pair is that close: a lower
    bound, not the distance itself (the probe is small by default: within one patch of the
    surface nearly every pair of a fine sampling is within the run's dhat, and reading them from
    ipctk took 18 s on one frame of the 16 x 16 handkerchief). The chord error c is measured on a grid twice
    finer (:func:`~cosserat_fem.contact.intersections.chord_error`); each layer lies within c of
    the sampling's triangles."""
    import ipctk

    per = per_element * fine
    pts, faces = sampled_surface(shell, dofs, per)
    chord = chord_error(shell, dofs, per, fine=2)
    edge = np.linalg.norm(pts[faces[:, 1]] - pts[faces[:, 0]], axis=1)
    probe = max(3.0 * chord, float(probe), 0.1 * float(np.median(edge)))  # > 0 on a flat sampling (c = 0)
    m2 = shell.grid.refined(per)[1].size
    F = np.asarray(faces, dtype=np.int32)
    E = np.asfortranarray(ipctk.edges(F), dtype=np.int32)
    X = np.asfortranarray(pts)
    mesh = ipctk.CollisionMesh(X, E, np.asfortranarray(F))
    col = ipctk.NormalCollisions()
    col.build(mesh, X, probe)
    low = probe - 2.0 * chord
    apart = near * fine
    for kind, ids in (
        ("fv", lambda c: (np.array([c.vertex_id]), F[c.face_id])),
        ("ee", lambda c: (E[c.edge0_id], E[c.edge1_id])),
        ("ev", lambda c: (E[c.edge_id], np.array([c.vertex_id]))),
        ("vv", lambda c: (np.array([c.vertex0_id]), np.array([c.vertex1_id]))),
    ):
        for c in getattr(col, f"{kind}_collisions"):
            a, b = ids(c)
            (ai, aj), (bi, bj) = np.divmod(a[0], m2), np.divmod(b[0], m2)
            if max(abs(ai - bi), abs(aj - bj)) <= apart:
                continue  # one patch of the surface
            d = np.sqrt(c.compute_distance(c.dof(X, E, F)))
            low = min(low, float(d) - 2.0 * chord)
    return low


def _dip(contact):
    """h_p^2 / (8 rho): how far a flat proxy triangle whose corners are clear can reach into the
    most curved analytic obstacle (rho its smallest radius of curvature: a sphere's radius, a
    table's rounding; a plane: 0 dip; a mesh: 0, its CCD keeps the proxy's triangles off its
    triangles). None without obstacles; inf for a sharp (unrounded) box or cylinder."""
    from cosserat_fem.contact.chordbound import obstacle_dip

    if contact is None or not contact.obstacles:
        return None
    return max(obstacle_dip(o, contact.proxy.spacing) for o in contact.obstacles)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("name")
    p.add_argument("--nodes", type=int, default=None)
    p.add_argument("--t-end", type=float, default=None)
    p.add_argument("--self", choices=("on", "off", "file"), default="file")
    p.add_argument("--guarantee", choices=("on", "off", "file"), default="file")
    p.add_argument("--self-margin", action="store_true", help="self-contact's chord bounds as minimum distances")
    a = p.parse_args(argv)
    r = crossing_run(
        a.name,
        None if a.nodes is None else (a.nodes, a.nodes),
        a.t_end,
        self_contact={"on": True, "off": False, "file": None}[a.self],
        guarantee={"on": True, "off": False, "file": None}[a.guarantee],
        self_margin=a.self_margin or None,
    )
    s = r["summary"] or {}
    print(
        f"{a.name} nodes={a.nodes} self={a.self}: {r['seconds']:.1f} s, {r['steps']} steps, {r['iterations']} "
        f"iterations, frames {len(r['times'])}, crossings max {max(r['crossings'], default=-1)} "
        f"last {r['crossings'][-1] if r['crossings'] else -1}, min self {s.get('min_distance_self')}, "
        f"min obstacle {s.get('min_distance_obstacles')}, max active {s.get('max_active_pairs')}, "
        f"chord error max {max(r['chord'], default=float('nan')):.3g}, dip {r['dip']}, per_element "
        f"{s.get('per_element')}, in-run clearance obstacles {s.get('clearance_obstacles')} self "
        f"{s.get('clearance_self')}, misses {s.get('guarantee_misses')}, error {r['error']}"
    )
    return 0


if __name__ == "__main__":
    np.seterr(all="ignore")
    raise SystemExit(main())
