"""Re-render the README's scenario pictures from run folders (1200 x 900 PNGs in docs/images),
with the renderer's lights, ground, shadow and each run's camera (or the default one).

for n in tablecloth square-tablecloth flag folds creases handkerchief; do
    cosserat-fem run $n --out results/$n --no-render; done
# flag-si: its file with [time] integrator = "generalized-alpha", rho_inf = 0.8 (docs/fabrics.md)
cosserat-fem run docs/flag-si-alpha.toml --nodes 11x16 --t-end 1 --out results/flag-si --no-render
python docs/make_images.py results
cosserat-fem demo --out results/demo && cp results/demo/rollup.png docs/images/
"""

import json
import sys
from pathlib import Path

from cosserat_fem.render import render_mesh
from cosserat_fem.run import read_frame
from cosserat_fem.scenarios import load_scenario
from cosserat_fem.static import body_size


def main(root):
    out = Path(__file__).parent / "images"
    out.mkdir(exist_ok=True)
    for folder in sorted(Path(root).iterdir()):
        summary = folder / "summary.json"
        if not summary.exists():
            continue
        s = json.loads(summary.read_text())
        cfg = s.get("render", {})
        units = s.get("units") or {}
        time_unit = f" {units['time']}" if units.get("time") else ""
        title = f"{s['scenario']}, {s['nodes'][0]} x {s['nodes'][1]}, t = {s.get('t', 0):g}{time_unit}"
        table, obstacles = cfg.get("table"), ()
        if s.get("contact"):  # the obstacles the run met (the scenario's table is then one of them)
            shell, problem, _ = load_scenario(s["source"]).build(nodes=tuple(s["nodes"]))
            if problem.contact is not None and problem.contact.obstacles:
                table, obstacles = None, problem.contact.meshes(s.get("t", 0.0), body_size(shell))
        render_mesh(
            read_frame(folder),
            out / f"{s['scenario']}.png",
            camera=cfg.get("camera"),
            table=table,
            obstacles=obstacles,
            scalars=cfg.get("scalars") or "mean_curvature",
            gravity=s.get("gravity"),
            window_size=(1200, 900),
            title=title,
            units=units,
        )
        print(out / f"{s['scenario']}.png")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "results")
