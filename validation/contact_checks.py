"""Contact (issue 14): no interpenetration on any frame of the built-in contact scenarios, and
the refinement of the contact-supported tablecloth drape.

Both are predictions (validation/verdicts.py matches no diagnosis to them, except the smallest
shrink with the scenario's proxy, whose control is the same refinement with one proxy spacing):

- **Crossings.** Every built-in scenario with contact runs (on the grids and end times of the
  mode's configuration: reduced where the file's would take too long, and the report says so),
  and on every written frame the crossing edge-triangle pairs of the surface sampled 4 times
  per element and direction (twice the proxy's density) are counted by orientation tests
  (``cosserat_fem.contact.intersections``, no ipctk: independent of the self-contact that uses
  it). The prediction: 0 on every frame. Scenarios without self-contact (the tablecloths,
  sphere-drape, sliding, mesh-drape: the file's settings) are counted too.
- **Refinement.** The tablecloth on its table by contact (IPC barrier, friction), Newmark to
  t_end on refining grids: the largest distance of the interior (at least 15 % of the side from
  every border) to the finest grid's shape, / the side, and its fitted rate against h. The
  held-node drape had no power rate (its support, a staircase of nodes, changes with the grid:
  the "table edge layer" diagnosis); with contact the support is the same table on every grid.
  The prediction: the distances shrink at a fitted rate > 1, and by more than 1.1 x at every
  refinement. Twice: with the scenario's proxy (chosen by the guarantee's dip rule: 5, 4, 3, 2
  samples per element on 11, 16, 21, 31 nodes, spacings 1.70, 1.41, 1.41, 1.41; before the
  guarantee was on in the file, 2 on every grid, so the proxy's spacing and where its points
  meet the table's rim changed with the grid), and with one proxy spacing on every grid (the
  finest grid's), which refines the shell with the contact's sampling fixed.
"""

from __future__ import annotations

from functools import partial

import numpy as np

from .common import Section, Timer, bound, failed, fitted_rate, shape_distance
from .contact_runs import crossing_run
from .memo import Memo

__all__ = ["contact_section", "TITLE"]

TITLE = "Contact: no interpenetration on any frame, and the refinement of the contact drape"


def _timed_crossing_run(name, n, t_end, guarantee):
    with Timer() as clock:
        r = crossing_run(name, None if n is None else (n, n), t_end, guarantee=guarantee)
    return dict(r, wall=clock.seconds), {}


def crossings(sec, runs, guarantee=None, memo=None):
    """runs: [(scenario, nodes or None, t_end or None)]; guarantee: None (the files'), True or
    False (docs/contact.md, "The guarantee"); memo: a :class:`validation.memo.Memo` (None: every
    run is computed)."""
    memo = memo or Memo()
    rows = []
    for name, n, t_end in runs:
        r, _ = memo.get(
            "crossings", [name, n, t_end, guarantee], partial(_timed_crossing_run, name, n, t_end, guarantee)
        )
        s = r["summary"] or {}
        grid = "file's" if n is None else f"{n} x {n}"
        until = "file's" if t_end is None else f"{t_end:g}"
        label = f"crossings {name} {grid if n is None else f'{n}x{n}'} t={until}: most on a frame"
        if r["error"] or not r["crossings"]:
            sec.checks.append(failed(label, "= 0", r["error"] or "no frame written"))
        else:
            sec.checks.append(
                bound(label, max(r["crossings"]), below=0.5, source="issue 14: every frame free of intersections")
            )
        chord = max(r["chord"], default=float("nan"))
        surface = [v for v in r.get("surface", []) if v is not None]
        gap = s.get("min_distance_obstacles")
        if r.get("mesh") and gap is not None:  # a triangulated obstacle: the proxy's triangles
            sec.checks.append(  # against its triangles (ipctk's distance), within the proxy's chord error of the surface
                bound(
                    f"clearance {name} {grid if n is None else f'{n}x{n}'} t={until}: proxy gap - chord - dip",
                    gap - chord,
                    above=0.0,
                    source="docs/contact.md, the guarantee: the surface is within the chord error of the proxy",
                )
            )
        if surface:  # the true surface's clearance from the obstacles, on every frame
            sec.checks.append(
                bound(
                    f"clearance {name} {grid if n is None else f'{n}x{n}'} t={until}: surface gap - chord - dip, 4 x finer",
                    min(surface),
                    above=0.0,
                    source="docs/contact.md, the guarantee: the surface sampled 4 x finer than the proxy, minus that "
                    "sampling's chord error and dip (validation.contact_runs.surface_clearance), every frame",
                )
            )
        for key, what in (("clearance_obstacles", "obstacles"), ("clearance_self", "self")):
            if s.get("guarantee") and s.get(key) is not None:  # the run's own, at every accepted state
                sec.checks.append(
                    bound(
                        f"in-run clearance {name} {grid if n is None else f'{n}x{n}'} t={until}: {what}",
                        s[key],
                        above=0.0,
                        source="docs/contact.md, the guarantee: proxy distance - chord bound (- dip), every accepted state",
                    )
                )
        selves = [v for v in r.get("self", []) if v is not None]
        if selves:  # the true surface's clearance from itself, on every frame
            sec.checks.append(
                bound(
                    f"clearance {name} {grid if n is None else f'{n}x{n}'} t={until}: self distance - 2 chord, 4 x finer",
                    min(selves),
                    above=0.0,
                    source="docs/contact.md, the guarantee: the surface sampled 4 x finer than the proxy, its pairs "
                    "more than 3 proxy cells apart, minus twice that sampling's chord error "
                    "(validation.contact_runs.self_clearance), every frame",
                )
            )
        rows.append(
            [
                name,
                grid,
                until,
                len(r["times"]),
                max(r["crossings"], default=-1),
                f"{chord:.3g}",
                _fmt(r["dip"]),
                "on" if (s.get("min_distance_self") is not None or _self_on(name)) else "off",
                f"{s.get('per_element', '-')} / {r.get('per_element', 4)}",
                _fmt(s.get("clearance_obstacles")) + " / " + _fmt(s.get("clearance_self")),
                _fmt(min([v for v in r.get("surface", []) if v is not None], default=None)),
                _fmt(s.get("min_distance_obstacles")),
                _fmt(s.get("min_distance_self")),
                s.get("max_active_pairs", "-"),
                f"{r['wall']:.0f}",
            ]
        )
    sec.add(
        "Every frame of every built-in scenario with contact, counted by orientation tests on the surface sampled "
        "twice as often per element as the proxy (the table's sampling column: the proxy's / the count's; before "
        "2026-12-18 the count sampled 4 x per element whatever the proxy, the same triangles as flag-si's 4 x proxy). Grids and end times as listed (\"file's\": the scenario's own). "
        "The obstacle clearance of the frames: the surface sampled 4 x finer than the proxy, its smallest gap minus "
        "that sampling's chord error (measured on a grid twice finer) and its dip into a curved obstacle, on every "
        "frame; against a triangulated obstacle (no closed-form distance) the proxy's smallest gap of the run (its triangles against the obstacle's, ipctk's distance) minus the frames' largest chord error (it replaced, on 2026-12-18, the proxy's smallest gap of the run minus the largest chord error of the "
        "frames, which paired a gap and a chord error from different places and times: tablecloth-si's frames had "
        "chord errors of 7.9 mm in the folds of the hanging cloth, far from the table). The self clearance of the frames "
        "likewise: the pairs of the 4 x finer sampling more than 3 proxy cells apart on the parameter grid, their "
        "distance less twice that sampling's chord error (it replaced the run's smallest proxy self distance less "
        "twice the frames' largest chord error: -0.19 on the 16 x 16 handkerchief, whose in-run refined certificate "
        "held at every accepted state).",
        "",
    )
    sec.table(
        [
            "scenario",
            "grid",
            "t_end",
            "frames",
            "most crossings on a frame",
            "chord error (max over frames)",
            "dip h^2/(8 rho)",
            "self-contact",
            "samples per element: proxy / count",
            "in-run clearance (obstacles / self)",
            "surface clearance (frames)",
            "min gap to obstacles",
            "min self distance",
            "max active pairs",
            "s",
        ],
        rows,
    )


def _self_on(name):
    from cosserat_fem.scenarios import load_scenario

    return bool((load_scenario(name).contact or {}).get("self_contact"))


def _fmt(v):
    return "-" if v is None else f"{v:.3g}"


def _refined_run(n, t_end, dt, per):
    """The contact tablecloth on n x n to t_end (per: the proxy's samples per element, None the
    scenario's): ({"seconds", "per", "error"}, {"dofs": the last state's}); the error's message
    instead of the arrays if it stopped."""
    from cosserat_fem.scenarios import load_scenario

    sc = load_scenario("tablecloth")
    if per is not None:
        sc.contact = dict(sc.contact, per_element=per)
    shell, problem, x0 = sc.build(nodes=(n, n))
    with Timer() as clock:
        try:
            last = None
            for state in problem.simulate(t_end, dt, every=t_end, initial=x0):
                last = state
        except Exception as exc:
            return {"error": f"{type(exc).__name__}: {exc}"}, {}
    return {"seconds": clock.seconds, "per": problem.contact.proxy.per_element, "error": None}, {"dofs": last.dofs}


def _refined_runs(sec, grids, t_end, dt, spacing=None, memo=None):
    """{n: (shell, last dofs, seconds, proxy per element)} of the contact tablecloth on each grid
    to t_end, the proxy's samples per element the scenario's (``spacing`` None) or h / spacing
    (one proxy spacing on every grid); None if a run failed (a failed check is added)."""
    from cosserat_fem.scenarios import load_scenario

    memo = memo or Memo()
    runs = {}
    label = "" if spacing is None else f" proxy spacing {spacing:g}"
    for n in grids:
        sc = load_scenario("tablecloth")
        if spacing is not None:
            per = 60.0 / (n - 1) / spacing
            if abs(per - round(per)) > 1e-9 or not 1 <= round(per) <= 16:
                reason = f"h / spacing = {per:.4g} is not a whole number of proxy samples from 1 to 16"
                sec.checks.append(failed(f"contact tablecloth {n}x{n}{label} t={t_end:g}", "runs", reason))
                return None
        per = None if spacing is None else int(round(per))
        meta, arrays = memo.get("refinement", [n, t_end, dt, per], partial(_refined_run, n, t_end, dt, per))
        if meta["error"]:
            sec.checks.append(failed(f"contact tablecloth {n}x{n}{label} t={t_end:g}", "runs", meta["error"]))
            return None
        shell = sc.build(nodes=(n, n))[0]
        runs[n] = (shell, arrays["dofs"], meta["seconds"], meta["per"])
    return runs


def _distances(runs, grids):
    finest = max(grids)
    fs, fdofs, _, _ = runs[finest]
    A1, A2 = np.meshgrid(np.linspace(0, 60, 121), np.linspace(0, 60, 121), indexing="ij")
    h, dist, rows = [], [], []
    for n in sorted(grids)[:-1]:
        shell, dofs, seconds, per = runs[n]
        d = shape_distance(shell, dofs, fs, fdofs, points=(A1, A2), size=60.0)
        h.append(60.0 / (n - 1))
        dist.append(d["interior"])
        rows.append(
            [
                f"{n} x {n}",
                f"{h[-1]:.3g}",
                per,
                f"{d['interior']:.3e}",
                f"{d['interior_rms']:.3e}",
                f"{seconds:.0f}",
            ]
        )
    shrink = min(dist[k] / dist[k + 1] for k in range(len(dist) - 1)) if len(dist) > 1 else float("nan")
    return fitted_rate(h, dist), shrink, rows


def refinement(sec, grids, t_end, dt=0.05, memo=None):
    """The contact tablecloth's interior distance to the finest grid, twice: with the scenario's
    proxy (the guarantee's choice, per grid) and with one proxy
    spacing on every grid (the finest grid's h / 2; the proxy points then lie at the same
    parameters on every grid), which refines the shell alone."""
    finest = max(grids)
    common = 60.0 / (finest - 1) / 2.0
    series = []
    for spacing in (None, common):
        runs = _refined_runs(sec, grids, t_end, dt, spacing, memo)
        if runs is not None:  # a failed series has its failed check; the other is still reported
            series.append((spacing, *_distances(runs, grids)))
    for spacing, rate, shrink, rows in series:
        label = "" if spacing is None else f" proxy spacing {spacing:g}"
        sec.checks.append(
            bound(
                f"contact tablecloth t={t_end:g}{label} grids {'/'.join(map(str, grids))}: interior rate to finest",
                rate,
                above=1.0,
                source="issue 14: the contact drape converges under refinement (the held-node staircase did not)",
            )
        )
        # a fitted rate can pass on one big first drop: every refinement must also shrink the distance
        sec.checks.append(
            bound(
                f"contact tablecloth t={t_end:g}{label}: smallest shrink of the interior distance per refinement",
                shrink,
                above=1.1,
                source="issue 14: the contact drape converges under refinement",
            )
        )
        what = (
            "the scenario's proxy (its samples per element chosen by the guarantee)"
            if spacing is None
            else f"one proxy spacing, {spacing:g}, on every grid"
        )
        sec.add(
            "",
            f"The tablecloth on its table by contact, Newmark dt = {dt:g} to t = {t_end:g}, {what}: interior distance "
            f"to the {finest} x {finest} shape (/ the side 60), fitted rate {rate:.2f}, smallest shrink {shrink:.2f}.",
            "",
        )
        sec.table(["grid", "h", "proxy per element", "interior max", "interior rms", "s"], rows)


def contact_section(cfg, memo=None):
    """cfg: {"crossings": [(name, n or None, t_end or None)], "refinement": (grids, t_end)};
    memo: a :class:`validation.memo.Memo` keeping each run's result (None: nothing kept)."""
    sec = Section(TITLE)
    crossings(sec, cfg["crossings"], cfg.get("guarantee"), memo)
    if cfg.get("refinement"):
        grids, t_end = cfg["refinement"]
        refinement(sec, grids, t_end, memo=memo)
    return sec
