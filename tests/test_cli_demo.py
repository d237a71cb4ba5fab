"""The README's main job: the built-in static example prints its result and writes a picture."""

import numpy as np

from cosserat_fem.cli import main


def png_pixels(path):
    from cosserat_fem.render import import_pyvista

    pv = import_pyvista()
    img = pv.read(str(path))
    arr = np.asarray(img.point_data.active_scalars)
    return arr.reshape(img.dimensions[1], img.dimensions[0], -1)


def test_demo_prints_and_renders(tmp_path, capsys):
    assert main(["demo", "--k", "0.5", "--nodes", "9", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "tip (x, z)" in out and "closed form" in out
    png = tmp_path / "rollup.png"
    assert png.exists()
    pixels = png_pixels(png)[..., :3].astype(float)
    background = np.all(pixels > 250, axis=-1)
    # the surface covers a visible part of the picture and is shaded, not a flat colour
    assert 0.01 < 1.0 - background.mean() < 0.9
    covered = pixels[~background]
    assert covered.std(axis=0).max() > 10.0
    # the mean-curvature colour map is red (positive H) on the rolled strip
    reddish = (covered[:, 0] > covered[:, 2] + 40).mean()
    assert reddish > 0.1


def test_cli_reports_errors_without_traceback(capsys):
    assert main(["demo", "--nodes", "1", "--out", "/tmp/cosserat-never"]) == 2
    err = capsys.readouterr().err
    assert "nodes[0] must be an integer >= 2" in err and "Traceback" not in err
