"""Renders of FEM and the FD variants side by side (small PNGs, one row of panels each)."""

from __future__ import annotations

import numpy as np

from cosserat_fem.render import import_pyvista, surface_mesh

from .common import Section
from .runs import scenario

PANELS = ("fem", "fd:paper", "fd:one-sided")


def side_by_side(runs, path, *, camera=None, title=""):
    """One PNG, one panel per run (dict label -> Run), shaded by mean curvature on a common scale."""
    pv = import_pyvista()
    ok = {k: r for k, r in runs.items() if not r.error}
    meshes = {k: surface_mesh(r.shell, r.final, per_element=2) for k, r in ok.items()}
    hi = max([float(np.nanpercentile(np.abs(m.point_data["mean_curvature"]), 98)) for m in meshes.values()] + [1e-12])
    pl = pv.Plotter(off_screen=True, shape=(1, len(runs)), window_size=(300 * len(runs), 260), border=False)
    pl.set_background("white")
    for i, (label, run) in enumerate(runs.items()):
        pl.subplot(0, i)
        if label in meshes:
            m = meshes[label]
            m.point_data["H"] = np.nan_to_num(m.point_data["mean_curvature"])
            pl.add_mesh(m, scalars="H", cmap="coolwarm", clim=(-hi, hi), smooth_shading=True, show_scalar_bar=False)
        pl.add_text(f"{label}" + (" FAILED" if run.error else ""), font_size=9, color="black")
        if camera is not None:
            pl.camera_position = [tuple(c) for c in camera]
        else:
            pl.view_isometric()
    pl.screenshot(str(path))
    pl.close()
    return path


def renders(runner, cases, out_dir, panels=PANELS):
    """One side-by-side PNG per case (name, n, t_end, static grids or None); panels: the
    discretisations shown for the dynamic cases."""
    sec = Section("Renders: FEM and FD side by side")
    sec.add(
        "Shaded by the mean curvature H on a common colour scale per row (blue < 0 < red); "
        "states of the FD-against-FEM comparison at the scenario's paper grid.",
        "",
    )
    names = {
        "fem": "FEM",
        "fd:paper": "FD paper borders",
        "fd:one-sided": "FD one-sided",
        "fd:conservative": "FD conservative",
    }
    sec.add(f"| scenario | render ({', '.join(names.get(p, p) for p in panels)}) |", "|---|---|")
    for name, n, t_end, static in cases:
        if static:
            runs = {
                d: runner.static_drape(name, [g for g in static if g <= n], d)[n] for d in ("fem", "fd:conservative")
            }
        else:
            runs = {d: runner.dynamic(name, n, d, t_end) for d in panels}
        cam = scenario(name).render.get("camera")
        fname = f"render-{name}{'-static' if static else ''}.png"
        try:
            side_by_side(runs, out_dir / fname, camera=cam)
            sec.text.append(f"| {name} {n}x{n} {'static' if static else f't={t_end}'} | ![{name}]({fname}) |")
        except Exception as exc:
            sec.text.append(f"| {name} | render failed: {type(exc).__name__}: {exc} |")
    sec.add("")
    return sec
