"""FD against FEM where the bending length is resolved by the grids.

The bending length of the simplified model, l_b = sqrt(xi / eta) [L], is the width over which a
change of curvature of 1 / l_b costs as much bending energy as a unit change of the metric costs
stretching energy (W = eta (dG)^2 + xi (dB)^2, MODEL.md eq. 29-30; the largest eta and the
smallest xi of the triples are taken). Folds, creases and the boundary layers along supports are
about this wide, or wider by 1 / sqrt(strain) under a membrane strain. Where l_b is much smaller
than the grid spacing h these features are one element or one node wide on every grid, so two
discretisations draw them differently and their shapes need not approach each other; the
comparison of the two schemes' limits is then not what is measured. The first table gives
l_b / h for the scenarios and grids of the FD-against-FEM section.

Some scenarios are then compared again with xi raised so that l_b equals the spacing of the
family's second-coarsest grid, xi = eta_max h^2 (the coarsest grid stays under-resolved),
everything else as the scenario (the same grids, time, variants, distances and tolerances as
the FD-against-FEM section): in full mode the square and the round tablecloth (a support's
edge, straight or a staircase of held nodes) and the flag (two pinned corners, wind). This is
not the paper's material: it tests the claim "FEM and FD converge to the same shapes where FD
is well defined" where the grids can show it, and the paper's border artefact (Figure 7),
whose band should then stay apart while the interior converges.
"""

from __future__ import annotations

import numpy as np

from .common import Section
from .runs import scenario_with
from .shapes import DISTANCE_COLUMNS, compare_dynamic


def bending_length(material):
    """sqrt(min xi / max eta) of a simplified material [L]."""
    return float(np.sqrt(np.min(material.xi) / np.max(material.eta)))


def resolving_xi(scenario, grids):
    """xi = eta_max h^2 with h the spacing of the second-coarsest of the grids (N x N nodes
    over the scenario's larger side), rounded to 3 significant digits."""
    n = sorted(grids)[1] if len(grids) > 1 else grids[0]
    h = max(scenario.size) / (n - 1)
    return float(f"{np.max(scenario.material.eta) * h * h:.3g}")


def resolved(runner, families, cases):
    """families: the (name, grids, t_end) of the FD-against-FEM section (for the table of
    l_b / h); cases: the (name, grids, t_end) compared again with the resolving xi."""
    sec = Section("FD against FEM where the bending length is resolved")
    sec.add(__doc__.strip(), "")
    rows = []
    for name, grids, _ in families:
        sc = scenario_with(name)
        lb = bending_length(sc.material)
        hs = [max(sc.size) / (n - 1) for n in grids]
        rows.append([name, lb, ", ".join(f"{h:.3g}" for h in hs), ", ".join(f"{lb / h:.2g}" for h in hs)])
    sec.table(["scenario", "l_b = sqrt(xi / eta)", "h on the grids compared", "l_b / h"], rows)
    rows = []
    for name, grids, t_end in cases:
        sc = scenario_with(name)
        xi = resolving_xi(sc, grids)
        lb = bending_length(scenario_with(name, xi=xi).material)
        sec.add(f"{name}: xi = {xi:g} (the scenario's {np.min(sc.material.xi):g}), l_b = {lb:.3g}.", "")
        compare_dynamic(sec, rows, runner, name, grids, t_end, xi=xi)
    sec.add("Relative distances, as in the FD-against-FEM section:", "")
    sec.table(DISTANCE_COLUMNS, rows)
    return sec


POLE_DOC = """The flag of the paper's Figure 3 hangs from two point pins, and its FD-FEM distance does not
shrink on refinement, neither with the paper's xi nor with xi raised until the bending length is
resolved (the two sections above). A point pin carries the flag's weight and drag as a
concentrated force, and near a concentrated force a membrane's displacement has no
grid-independent limit (it grows like log(1 / h) at the point), so each discretisation's shape
near the pins keeps changing with the grid. This section holds the same flag along its whole
pole edge instead (``validation/scenarios/flag-pole.toml``: the built-in flag with the left edge
a2 = 0 pinned; the paper's eta, xi, phi, loads, time and grids), which has a continuum limit: if
the point supports are what keeps the shapes apart, the FD and FEM shapes approach each other
here. Same distances, variants and tolerances as the FD-against-FEM section."""


def _family(title, doc, runner, cases, empty=None):
    """A section of FEM against every FD variant (and, for the buckling sheets, at the first
    output time) for the (name, grids, t_end) ``cases``; ``empty``: what to say when there are none."""
    sec = Section(title)
    sec.add(doc, "")
    if not cases and empty:
        sec.add(empty, "")
    rows = []
    for name, grids, t_end in cases:
        compare_dynamic(sec, rows, runner, name, grids, t_end)
    sec.add("Relative distances, as in the FD-against-FEM section:", "")
    sec.table(DISTANCE_COLUMNS, rows)
    return sec


def pole(runner, cases):
    """cases: the (name, grids, t_end) compared, FEM against every FD variant."""
    return _family("FD against FEM on a flag held along its pole", POLE_DOC, runner, cases)


PATCH_DOC = """The folds and creases sheets of the paper's Figures 4 and 5 are driven by four node forces, and
their FD-FEM distances do not shrink on refinement, neither at the compared time nor at the first
output time, before the folds have grown (the FD-against-FEM section). A force on one node is a
concentrated force on a membrane, whose displacement under it has no grid-independent limit (it
grows like log(1 / h)), the mechanism of the flag's point pins. This section spreads each force
over a disk of radius 1.5 around its point (``validation/scenarios/folds-patch.toml`` and
``creases-patch.toml``: ``PatchLoad``, a C1 bump carrying exactly the same total force on every
grid; everything else is the paper's), which has a continuum limit: if the point loads are what
keeps the shapes apart, the FD and FEM shapes approach each other here, at the compared time
and at the first output time. Same distances, variants and tolerances as the FD-against-FEM
section; the time steps are a quarter of the suite's (Newmark dt = 0.025, semi-implicit dt =
0.00125): at the suite's steps the time errors are a floor of the paper variant's distance
(measured 2026-12-17 on folds-patch at t = 0.25: on 20 nodes FEM at dt 0.1 and 0.025 differ by
0.0057 of the displacement, and the paper variant's distance to FEM falls from 0.021 to 0.0084
with both steps quartered; on 39 nodes from 0.017 to 0.0044)."""


def patch(runner, cases):
    """cases: the (name, grids, t_end) compared, FEM against every FD variant (and at the first
    output time)."""
    return _family(
        "FD against FEM on folds and creases with the forces spread over disks",
        PATCH_DOC,
        runner,
        cases,
        empty="Not run in this mode: the folds and creases are compared with the FD reference in full mode only.",
    )
