"""What a user sees of a run (issue 19): the progress display, plots.png, the MP4, the default
camera and picture size, and the summary's heights along gravity."""

import io
import json
import re

import numpy as np
import pytest

import cosserat_fem as cf
from cosserat_fem.cli import main
from cosserat_fem.errors import RenderError
from cosserat_fem.progress import Progress

CURTAIN = """
[scenario]
name = "curtain"
[mesh]
size = [1.0, 1.0]
nodes = [6, 6]
[material]
eta = 2.0
xi = 0.01
phi = 0.0
[body]
mass = 1.0
damping = 1.0
[[constraints]]
type = "pin"
where = { edge = "a2_max" }
[[loads]]
type = "gravity"
g = [0.0, -1.0, 0.0]
[initial]
perturbation = { amplitude = 0.02, modes = [1.0, 1.0], component = "z" }
[time]
t_end = 1.0
dt = 0.1
every = 0.25
"""
CONTROL = re.compile(r"[\x00-\x09\x0b-\x1f\x7f]")  # every control character but the newline


class Clock:
    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


def test_progress_off_a_terminal_is_plain_lines_at_a_bounded_rate():
    stream, clock = io.StringIO(), Clock()
    bar = Progress(10.0, stream=stream, interval=5.0, clock=clock, label="run")
    for k in range(1, 1001):  # 1000 steps of 0.1 s wall each: 100 s
        clock.now += 0.1
        bar({"time": k * 0.01, "dt": 0.01, "iterations": 3, "converged": k % 100 != 0})
    bar.close()
    text = stream.getvalue()
    lines = text.splitlines()
    assert not CONTROL.search(text)
    assert text.endswith("\n") and all(line.startswith("progress: run: ") for line in lines)
    # one line per 5 s of wall time at most (100 s: 20 lines) and the closing line
    assert 19 <= len(lines) <= 21, len(lines)
    last = lines[-1]
    assert "t = 9.99/10" in last and "cut-backs 10" in last and "dt 0.01" in last and "Newton 3.0/step" in last
    assert "ETA 0:00" in last and "wall 1:40" in last
    middle = lines[len(lines) // 2]  # about half way: the ETA is the wall time so far
    t = float(re.search(r"t = ([0-9.]+)/10", middle).group(1))
    eta = re.search(r"ETA (\d+):(\d\d)", middle)
    assert int(eta.group(1)) * 60 + int(eta.group(2)) == pytest.approx((10 - t) / t * (t / 0.01 * 0.1), abs=2)


def test_progress_of_a_static_solve_shows_load_factor_and_residual():
    stream, clock = io.StringIO(), Clock()
    bar = Progress(None, stream=stream, interval=1.0, clock=clock)
    for lam in (0.1, 0.25, 0.5, 1.0):
        clock.now += 2.0
        bar({"load_factor": lam, "iterations": 4, "residuals": [1.0, 1e-3, 2.5e-9], "converged": True})
    bar.close()
    last = stream.getvalue().splitlines()[-1]
    assert "load factor 1/1" in last and "residual 2.50e-09" in last and "steps 4" in last


def test_library_is_silent_unless_asked(capsys):
    shell = cf.Shell(cf.rectangle((0.0, 1.0), (0.0, 1.0), nodes=(4, 4)), cf.Material(1.0, 0.01), mass=1.0)
    problem = cf.Problem(shell, constraints=cf.Clamp(lambda a1, a2: a1 == 0.0), loads=cf.Gravity([0, 0, -0.1]))
    list(problem.simulate(0.2, 0.1))
    problem.solve_static()
    assert capsys.readouterr().err == ""
    list(problem.simulate(0.2, 0.1, progress=True))
    problem.solve_static(progress=True)
    err = capsys.readouterr().err
    assert "t = 0.2/0.2 (100 %)" in err and "load factor 1/1" in err
    with pytest.raises(cf.SolverError, match="progress must be"):
        problem.solve_static(progress="yes")


def _curtain(tmp_path, extra=()):
    path = tmp_path / "curtain.toml"
    path.write_text(CURTAIN)
    out = tmp_path / "run"
    assert main(["run", str(path), "--out", str(out), "--quiet", *extra]) == 0
    return out, json.loads((out / "summary.json").read_text())


def test_curtain_heights_along_gravity_default_camera_and_plots(tmp_path, capsys):
    """Gravity along -y: the heights are measured along +y (the curtain's lowest edge was 0 in z
    before), the default camera shows it hanging, and the run writes plots.png."""
    from cosserat_fem.render import import_pyvista, render_mesh

    out, summary = _curtain(tmp_path, ["--size", "800x600"])
    printed = capsys.readouterr()
    assert "progress" not in printed.err  # --quiet
    m = summary["metrics"]
    assert m["height_along"] == "-gravity" and m["up"] == [0.0, 1.0, 0.0]
    assert m["lowest_point"] < -1e-3  # the rest sheet spans 0 <= y <= 1: it stretched down along -y
    assert m["sag"] == pytest.approx(-m["lowest_point"], abs=1e-12) and m["sag"] > 1e-3
    assert "height along -g" in printed.out
    assert (out / "plots.png").stat().st_size > 10_000
    assert _png_size(out / "final.png") == (800, 600)
    # the silhouette of the sheet alone (no ground, no colour bar) under the default camera
    pv = import_pyvista()
    frame = pv.read(str(sorted((out / "frames").glob("frame_*.vtu"))[-1]))
    picture = tmp_path / "silhouette.png"
    render_mesh(frame, picture, gravity=summary["gravity"], ground=False, scalar_bar=False, window_size=(400, 400))
    image = np.asarray(_read(picture))[..., :3].astype(int)
    rows, cols = np.nonzero((255 - image).sum(axis=-1) > 30)
    assert rows.size > 1000
    assert np.ptp(rows) > 1.15 * np.ptp(cols), (np.ptp(rows), np.ptp(cols))


def test_static_run_plots_its_residual_history(tmp_path):
    out, summary = _curtain(tmp_path, ["--static", "--no-render"])
    assert summary["mode"] == "static" and (out / "plots.png").stat().st_size > 10_000
    history = json.loads((out / "history.json").read_text())["static"]
    assert history and history[-1]["converged"] and history[-1]["load_factor"] == 1.0


def test_mp4_has_a_frame_per_output_time_at_the_output_rate(tmp_path):
    import imageio.v2 as imageio

    out, summary = _curtain(tmp_path, ["--animate", "--size", "320x240"])
    assert summary["animation"].endswith("animation.mp4") and summary["animation_fps"] == 4.0  # every = 0.25
    reader = imageio.get_reader(str(out / "animation.mp4"))
    assert reader.count_frames() == summary["frames"] == 5  # t = 0, 0.25, ..., 1
    assert reader.get_meta_data()["fps"] == pytest.approx(4.0)
    assert reader.get_data(0).shape == (240, 320, 3)


def test_animate_without_an_encoder_says_how_to_install_it_and_writes_a_gif(tmp_path, monkeypatch, capsys):
    import cosserat_fem.video as video

    monkeypatch.setattr(video, "have_encoder", lambda: None)
    out, summary = _curtain(tmp_path, ["--animate", "--size", "160x120", "--no-render"])
    assert "animation" not in summary  # --no-render: no pictures at all
    path = video.animate_frames(out, {}, fmt="mp4", size=(160, 120))
    assert path.name == "animation.gif" and path.stat().st_size > 0
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        "cosserat-fem: no H.264 encoder (imageio-ffmpeg is not installed): pip install imageio-ffmpeg "
        "(bash scripts/install.sh installs it); writing a GIF instead"
    ]


@pytest.mark.parametrize("size", ["0x600", "800", "800x-1", "axb", "800x600x2"])
def test_bad_size_is_one_line(size, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["run", "flag", "--size", size, "--out", str(tmp_path)])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "--size takes WIDTHxHEIGHT in pixels" in err and repr(size) in err
    with pytest.raises(RenderError, match="picture size must be two whole numbers"):
        from cosserat_fem.render import window_size

        window_size((1600.5, 1200))


def test_plot_of_a_folder_that_is_not_a_run_is_one_line(tmp_path, capsys):
    assert main(["plot", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "is not a run folder" in err[0] and "--out folder of a run" in err[0]


def _read(path):
    import imageio.v2 as imageio

    return imageio.imread(str(path))


def _png_size(path):
    image = _read(path)
    return image.shape[1], image.shape[0]


def test_a_contact_run_draws_its_obstacles_where_the_body_is_also_when_rendered_again(tmp_path, capsys):
    """The sliding sheet leaves the incline's anchor point behind: the plane is drawn under the
    sheet (around its centroid's projection), the run keeps the obstacles in obstacles.npz, and
    `cosserat-fem render RUN_DIR` draws them (not the scenario's render.table)."""
    from cosserat_fem.run import read_obstacles

    out = tmp_path / "slide"
    args = ["run", "sliding", "--nodes", "5x5", "--t-end", "0.2", "--size", "400x300", "--quiet"]
    assert main([*args, "--out", str(out)]) == 0
    ((V, F),) = read_obstacles(out)
    summary = json.loads((out / "summary.json").read_text())
    centroid = np.asarray(summary["metrics"]["centroid"])
    assert F.shape[1] == 3 and np.allclose(V[:, 2], -0.004)  # the incline z = -0.004
    assert np.allclose(V[:, :2].mean(axis=0), centroid[:2])  # centred under the sheet, not at its anchor point
    assert main(["render", str(out), "--out", str(tmp_path / "again.png"), "--size", "400x300"]) == 0
    assert _png_size(tmp_path / "again.png") == (400, 300)
    assert read_obstacles(tmp_path) == []  # a folder without obstacles has none


def test_colour_bar_names_the_run_units():
    from cosserat_fem.render import field_title
    from cosserat_fem.units import units_of

    si = units_of("SI")
    assert field_title("mean_curvature", si) == "mean curvature H [1/m]"
    assert field_title("velocity_norm", si) == "speed |v| [m/s]"
    assert field_title("energy_density", si) == "energy density [J/m^2]"
    # the paper's constants have no units: the dimensions stay
    assert field_title("gaussian_curvature", units_of("paper")) == "Gaussian curvature K [1/L^2]"
    assert field_title("a_field_without_units", si) == "a field without units"
