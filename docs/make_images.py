"""Re-render the README's scenario pictures from run folders (small PNGs in docs/images).

for n in tablecloth square-tablecloth flag flag-20 folds creases handkerchief; do
    cosserat-fem run $n --out results/$n; done
python docs/make_images.py results
"""

import json
import sys
from pathlib import Path

from cosserat_fem.render import render_mesh
from cosserat_fem.run import read_frame


def main(root):
    out = Path(__file__).parent / "images"
    out.mkdir(exist_ok=True)
    for folder in sorted(Path(root).iterdir()):
        summary = folder / "summary.json"
        if not summary.exists():
            continue
        s = json.loads(summary.read_text())
        cfg = s.get("render", {})
        title = f"{s['scenario']}, {s['nodes'][0]} x {s['nodes'][1]}, t = {s.get('t', 0):g}"
        render_mesh(
            read_frame(folder),
            out / f"{s['scenario']}.png",
            camera=cfg.get("camera"),
            table=cfg.get("table"),
            window_size=(480, 384),
            title=title,
        )
        print(out / f"{s['scenario']}.png")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "results")
