"""Renders of FEM and the FD variants side by side (one PNG per scenario, one panel per
discretisation, the package's renderer in each)."""

from __future__ import annotations

import numpy as np

from cosserat_fem.render import surface_mesh

from .common import Section
from .runs import scenario

PANELS = ("fem", "fd:paper", "fd:one-sided")


def side_by_side(runs, path, *, camera=None, title="", table=None, size=(800, 600)):
    """One PNG, one panel per run (dict label -> Run), each a full scene of the package's renderer
    (lights, ground, shadow), all with one camera (the scenario's, or the default camera framing
    every panel's shape) and one colour scale of the mean curvature (its bar on the last panel)."""
    import imageio.v2 as imageio

    from cosserat_fem.render import Scene, default_camera, table_solids
    from cosserat_fem.run import gravity_of

    ok = {k: r for k, r in runs.items() if not r.error}
    meshes = {k: surface_mesh(r.shell, r.final, per_element=2) for k, r in ok.items()}
    hi = max([float(np.nanpercentile(np.abs(m.point_data["mean_curvature"]), 98)) for m in meshes.values()] + [1e-12])
    gravity = next((gravity_of(r.problem) for r in ok.values()), None)
    solids = table_solids(table) if table else []
    if camera is None and meshes:
        camera = default_camera(np.vstack([m.points for m in meshes.values()] + [s.points for s in solids]), gravity)
    panels = []
    for k, (label, run) in enumerate(runs.items()):
        scene = Scene(size=size, gravity=gravity, title=label + (" FAILED" if run.error else ""))
        if label in meshes:
            m = meshes[label]
            m.point_data["mean_curvature"] = np.nan_to_num(m.point_data["mean_curvature"])
            scene.surface(m, scalars="mean_curvature", clim=(-hi, hi), scalar_bar=k == len(runs) - 1)
            for solid in solids:
                scene.solid(solid)
            panels.append(np.asarray(scene.save(None, camera=camera))[..., :3])
        else:
            scene.plotter.close()
            panels.append(np.full((size[1], size[0], 3), 255, dtype=np.uint8))
    imageio.imwrite(str(path), np.concatenate(panels, axis=1))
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
        cfg = scenario(name).render
        cam, table = cfg.get("camera"), cfg.get("table")
        fname = f"render-{name}{'-static' if static else ''}.png"
        try:
            side_by_side(runs, out_dir / fname, camera=cam, table=table)
            sec.text.append(f"| {name} {n}x{n} {'static' if static else f't={t_end}'} | ![{name}]({fname}) |")
        except Exception as exc:
            sec.text.append(f"| {name} | render failed: {type(exc).__name__}: {exc} |")
    sec.add("")
    return sec
