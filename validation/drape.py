"""The Cusick drape test against measured fabrics (issue 17): ``python -m validation --sections drape``.

Matsudaira et al. 2015 (J. Textile Eng. 61(6); second-hand, via ``../shared/FABRICS.md``)
measured on a 30 cm specimen and an 18 cm disc:

- cotton broadcloth: KES B 0.118 gf cm^2/cm, W 12.38 mg/cm^2, DC 82.9 %, 2 nodes;
- polyester tropical: B 0.077 gf cm^2/cm, W 11.65 mg/cm^2, DC 50.7 %, 5 nodes.

The fabrics are built with :func:`cosserat_fem.fabrics.from_kes` from these values; the paper
gives no tensile or shear measurement, so the membrane stiffness is from_kes's default (Penava et
al. 2014's woven cotton, 10.4 / 3.9 kN/m) and the shear rigidity its assumed 1.5 gf/(cm deg) (the
low end of the J. Textiles 2016 denim range): the same for both fabrics. Each drape is the
built-in ``cusick`` scenario run to rest (``cosserat-fem drape``) on the meshes of ``sizes``.

Predictions (the issue's): DC within 8 percentage points of the measured one and the node count
within one, on the finest mesh; the DC converging (the difference between the two finer meshes
below that between the two coarser); every rest state a converged equilibrium (relative residual
below the solver's 1e-8). The run folders are kept in ``OUT/drape-runs`` and a finished one is
reused (``cosserat-fem drape --resume``), so a rerun of the section recomputes nothing.
"""

from __future__ import annotations

import numpy as np

from .common import Check, Section, bound

TITLE = "The Cusick drape test against measured fabrics"
SOURCE = "Matsudaira et al. 2015, J. Textile Eng. 61(6) (second-hand, FABRICS.md)"
#: name: (KES B [gf cm^2/cm], W [mg/cm^2], measured DC, measured nodes)
MEASURED = {
    "cotton-broadcloth": (0.118, 12.38, 0.829, 2),
    "polyester-tropical": (0.077, 11.65, 0.507, 5),
}


def _same_fabric(name, B, W):
    """The largest relative difference between the preset ``name`` and from_kes(B, W)."""
    from cosserat_fem.fabrics import fabric, from_kes

    preset, built = fabric(name), from_kes(name, B=B, W=W)
    a = np.array([preset.density, *preset.membrane, *preset.bending])
    b = np.array([built.density, *built.membrane, *built.bending])
    return float(np.max(np.abs(a - b) / np.abs(b)))


def frame_crossings(folder, index=-1):
    """Crossing edge-triangle pairs of a run folder's frame (default the last; a static drape
    writes its rest state), on the cells the frame was written with (a triangle mesh's: every
    triangle split by the writer's samples per element; a grid's quadrilaterals split in two):
    the independent test of :mod:`cosserat_fem.contact.intersections` on the output a user opens."""
    from cosserat_fem.contact.intersections import crossing_pairs
    from cosserat_fem.run import read_frame

    mesh = read_frame(folder, index)
    cells = mesh.cells_dict
    faces = [np.asarray(cells[k]) for k in cells if int(k) == 5]  # VTK_TRIANGLE
    faces += [np.asarray(cells[k])[:, q] for k in cells if int(k) == 9 for q in ([0, 1, 2], [0, 2, 3])]  # VTK_QUAD
    return crossing_pairs(np.asarray(mesh.points), np.concatenate(faces))


def drape(sizes, out):
    """The section: each fabric of MEASURED on each mesh size [m] (coarse to fine)."""
    from pathlib import Path

    from cosserat_fem.cli_drape import drape_scenario, run_drape

    sec = Section(TITLE)
    if not sizes:
        sec.add("Not run in this mode: each drape takes minutes (the full mode runs them).")
        return sec
    runs = Path(out) / "drape-runs"
    rows = []
    for name, (B, W, dc_measured, nodes_measured) in MEASURED.items():
        sec.checks.append(
            bound(f"drape {name}: preset = from_kes(B, W)", _same_fabric(name, B, W), below=1e-12, source=SOURCE)
        )
        found = []
        for h in sizes:
            scenario = drape_scenario(name, size=h)
            folder = runs / f"{name}-{1000 * h:.0f}mm"
            summary = run_drape(scenario, folder, resume=True)
            d = summary["drape"]
            found.append(d)
            rows.append(
                [
                    name,
                    f"{100 * h:g}",
                    str(d["mesh_nodes"]),
                    str(d["dofs"]),
                    f"{100 * d['drape_coefficient']:.1f}",
                    str(d["nodes"]),
                    f"{d['residual']:.1e}",
                    f"{d['wall_seconds']:.0f}",
                    d["solve"],
                ]
            )
            sec.checks.append(
                bound(
                    f"drape {name} h={100 * h:g}cm: crossing pairs of the rest state",
                    frame_crossings(folder),
                    below=0.5,
                    source="issue 14: every frame free of intersections (the written frame's triangles, "
                    "cosserat_fem.contact.intersections)",
                )
            )
            sec.checks.append(
                bound(
                    f"drape {name} h={100 * h:g}cm: rest residual",
                    d["residual"],
                    below=1e-8,
                    source="the static solver's tolerance (relative max-norm)",
                )
            )
        last = found[-1]
        sec.checks.append(
            bound(
                f"drape {name} h={100 * sizes[-1]:g}cm: |DC - measured| (points)",
                100 * abs(last["drape_coefficient"] - dc_measured),
                below=8.0,
                source=f"{SOURCE}: DC {100 * dc_measured:.1f} %; tolerance of issue 17",
                detail=f"predicted {100 * last['drape_coefficient']:.1f} %",
            )
        )
        sec.checks.append(
            bound(
                f"drape {name} h={100 * sizes[-1]:g}cm: |nodes - measured|",
                abs(last["nodes"] - nodes_measured),
                below=1.5,
                source=f"{SOURCE}: {nodes_measured} nodes; tolerance of issue 17 (within one)",
                detail=f"predicted {last['nodes']} nodes",
            )
        )
        if len(sizes) >= 3:
            dcs = np.array([d["drape_coefficient"] for d in found])
            diffs = np.abs(np.diff(dcs))
            ratio = float(diffs[-1] / diffs[-2]) if diffs[-2] > 0 else float("inf")
            rate = float(np.log(diffs[-2] / diffs[-1]) / np.log(sizes[-2] / sizes[-1])) if diffs[-1] > 0 else np.inf
            sec.checks.append(
                Check(
                    f"drape {name}: DC change under refinement, last / previous",
                    ratio,
                    "< 1",
                    bool(ratio < 1),
                    "a converging sequence: the DC changes less from mesh to mesh",
                    "DCs "
                    + ", ".join(f"{100 * v:.1f} %" for v in dcs)
                    + f"; fitted rate {rate:.2f}"
                    + (" (negative: the changes grow, pre-asymptotic)" if rate < 0 else ""),
                )
            )
    sec.add(
        "The Cusick drape test (BS 5058, ISO 9073-9) of two fabrics measured by "
        f"{SOURCE}, 30 cm specimen on an 18 cm disc. The fabrics are `from_kes(B, W)`: bending rigidity and "
        "weight as published; membrane stiffness (Penava et al. 2014's cotton, 10.4 / 3.9 kN/m) and shear "
        "rigidity (1.5 gf/(cm deg)) assumed, the same for both (the source gives none). Each drape is "
        "`cosserat-fem drape --fabric NAME --size H`: the free annulus clamped at the disc's edge, started "
        "flat with a 1 mm lift of every fold count 1 to 12 (equal weights, random phases), brought to rest by "
        "the static solver (gravity ramped in load steps, descent steps only, damping-driven relaxation where "
        "the load stepping stalls at a snap into folds).",
        "",
    )
    sec.table(["fabric", "size (cm)", "mesh nodes", "dofs", "DC (%)", "nodes", "residual", "wall (s)", "solve"], rows)
    return sec
