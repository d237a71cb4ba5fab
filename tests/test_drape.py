"""The drape test's measurements on states of known shadow: the drape coefficient and the node
count (the draping itself is validation work, see docs/triangles.md)."""

import numpy as np
import pytest

import cosserat_fem as cf
from cosserat_fem.drape import cusick, drape_coefficient, node_count, specimen_area

R, DISC = 0.15, 0.18


@pytest.fixture(scope="module")
def specimen():
    shell, problem, x0 = cusick(cf.Material(1.0, 1e-3), 0.1, size=0.03, imperfection={"amplitude": 0.0})
    return shell, problem, x0


def _state(shell, radius):
    """The annulus outside the disc mapped by r -> radius(r, theta) (horizontal), or hung
    vertically where radius is None."""

    def shape(a1, a2):
        r, th = np.hypot(a1, a2), np.arctan2(a2, a1)
        rd = DISC / 2
        out = r > rd
        if radius is None:
            rr, z = np.where(out, rd, r), np.where(out, -(r - rd), 0.0)
        else:
            rr, z = np.where(out, radius(r, th), r), 0 * r
        return rr * np.cos(th), rr * np.sin(th), z

    return shell.interpolate(shape)


def test_drape_coefficient_of_known_shadows(specimen):
    shell, problem, x0 = specimen
    rd = DISC / 2
    A_disc = np.pi * rd**2
    # flat: the shadow is the specimen (DC 1); hung straight down: the disc (DC 0)
    assert drape_coefficient(shell, x0, DISC) == pytest.approx(1.0, abs=0.01)
    assert drape_coefficient(shell, _state(shell, None), DISC) == pytest.approx(0.0, abs=0.02)
    # the annulus shrunk radially to half its width: a disk of radius rd + (R - rd) / 2
    half = _state(shell, lambda r, th: rd + 0.5 * (r - rd))
    # the mesh is the free annulus; the specimen's area adds the disc (the inscribed polygons' deficit: 0.3 %)
    assert specimen_area(shell, DISC) == pytest.approx(np.pi * R**2, rel=0.005)
    expected = (np.pi * (rd + 0.5 * (R - rd)) ** 2 - A_disc) / (specimen_area(shell, DISC) - A_disc)
    assert drape_coefficient(shell, half, DISC) == pytest.approx(expected, abs=0.015)
    held = problem.fixed[problem.fixed < 18 * shell.node_count] // 18  # the clamped nodes: under the disc
    assert np.array_equal(np.unique(held), np.flatnonzero(np.hypot(*shell.mesh.points.T) <= rd * (1 + 1e-9)))


@pytest.mark.parametrize("k", [2, 5, 7])
def test_node_count_of_folded_shadows(specimen, k):
    shell, _, x0 = specimen
    rd = DISC / 2
    folded = _state(shell, lambda r, th: rd + (r - rd) * (0.7 + 0.25 * np.cos(k * th)))
    assert node_count(shell, folded, DISC) == k
    assert node_count(shell, x0, DISC) == 0


def test_drape_coefficient_in_a_run_summary(tmp_path):
    import json

    from cosserat_fem.cli import main

    text = """
[mesh]
shape = { disk = { radius = 0.15 }, size = 0.05 }
[material]
model = "isotropic"
young = 1.0e6
poisson = 0.3
thickness = 0.001
[body]
mass = 0.01
[[constraints]]
type = "clamp"
where = { disk = { center = [0.0, 0.0], radius = 0.09 } }
[[loads]]
type = "surface"
traction = [0.0, 0.0, -1.0e-6]
[drape]
disc = 0.18
[time]
t_end = 1.0
dt = 1.0
static = true
"""
    path = tmp_path / "drape.toml"
    path.write_text(text)
    assert main(["run", str(path), "--out", str(tmp_path / "run"), "--no-render"]) == 0
    metrics = json.loads((tmp_path / "run" / "summary.json").read_text())["metrics"]
    assert metrics["drape_coefficient"] == pytest.approx(1.0, abs=0.02)  # barely deflected
    assert metrics["drape_nodes"] == 0
    path.write_text(
        text.replace("shape = { disk = { radius = 0.15 }, size = 0.05 }", "size = [0.3, 0.3]\nnodes = [4, 4]")
    )
    with pytest.raises(cf.errors.ScenarioError, match="drape.disc needs a triangle mesh"):
        from cosserat_fem.scenarios import load_scenario

        load_scenario(str(path))


def test_fold_lift_weights_every_mode_and_peaks_at_the_amplitude():
    from cosserat_fem.drape import IMPERFECTION, fold_lift

    theta = np.linspace(0, 2 * np.pi, 20001)
    one = fold_lift(0.002, [5])  # no seed: phase 0
    assert np.allclose(one(theta), 0.002 * np.cos(5 * theta))
    f = fold_lift(IMPERFECTION["amplitude"], IMPERFECTION["modes"], IMPERFECTION["seed"])
    assert np.abs(f(theta)).max() == pytest.approx(IMPERFECTION["amplitude"], rel=1e-4)
    # every fold count 1..12 has the same weight in the lift's Fourier series
    c = np.abs(np.fft.rfft(f(theta[:-1]))[1:14]) / (theta.size - 1) * 2
    assert np.allclose(c[:12], c[0], rtol=1e-6) and c[12] < 1e-9 * c[0]


def test_cusick_scenario_and_drape_scenario_sizes():
    from cosserat_fem.cli_drape import drape_scenario
    from cosserat_fem.fabrics import fabric
    from cosserat_fem.scenarios import load_scenario

    s = load_scenario("cusick")
    assert s.units == "SI" and s.fabric == "cotton-broadcloth" and s.drape_disc == 0.18
    small = drape_scenario("polyester-tropical", specimen=0.24, disc=0.16, size=0.03)
    shell, problem, x0 = small.build()
    r = np.hypot(*shell.grid.points.T)
    assert r.min() == pytest.approx(0.08) and r.max() == pytest.approx(0.12)  # the free annulus
    held = np.unique(problem.fixed[problem.fixed < 18 * shell.node_count] // 18)
    assert np.array_equal(held, np.flatnonzero(np.isclose(r, 0.08)))  # clamped at the disc's edge
    assert small.mass == pytest.approx(fabric("polyester-tropical").density * shell.rest_area())
    lift = shell.positions(x0)[:, 2]
    assert np.abs(lift[np.isclose(r, 0.08)]).max() == 0.0
    assert 0.5e-3 < np.abs(lift).max() <= 1e-3 * (1 + 1e-9)  # at most the amplitude, at the free edge


@pytest.mark.parametrize(
    "args, message",
    [
        (["--fabric", "cotton-brodcloth"], "did you mean 'cotton-broadcloth'"),
        (["--fabric", "cotton-broadcloth", "--disc", "0.30"], "must be smaller than the specimen"),
        (["--fabric", "cotton-broadcloth", "--specimen", "-0.3"], "specimen must be a length > 0"),
        (["--fabric", "cotton-broadcloth", "--size", "0"], "size must be a length > 0"),
        (["--fabric", "cotton-broadcloth", "--size", "0.1"], "below the overhang"),
    ],
)
def test_drape_command_refuses_bad_input_in_one_line(tmp_path, capsys, args, message):
    from cosserat_fem.cli import main

    assert main(["drape", *args, "--out", str(tmp_path / "d")]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "d").exists()


def test_top_view_outlines_the_shadow(tmp_path, specimen):
    from PIL import Image

    from cosserat_fem.drape_render import render_top_view
    from cosserat_fem.render import surface_mesh
    from cosserat_fem.state import State

    shell, _, _ = specimen
    rd = DISC / 2
    folded = _state(shell, lambda r, th: rd + (r - rd) * (0.7 + 0.25 * np.cos(3 * th)))
    frame = surface_mesh(shell, State.of(shell, folded))
    path = render_top_view(frame, tmp_path / "top.png", disc=DISC, specimen=2 * R, size=(400, 400))
    image = np.asarray(Image.open(path).convert("RGB")).astype(int)
    red = (image[..., 0] > 200) & (image[..., 1] < 80) & (image[..., 2] < 80)
    assert red.sum() > 200  # the outline is drawn


def test_a_mesh_size_that_asks_for_too_many_triangles_is_refused():
    import tomllib

    from cosserat_fem.scenarios import Scenario, builtin_text

    data = tomllib.loads(builtin_text("cusick"))
    data["mesh"]["shape"]["size"] = 1e-5
    with pytest.raises(cf.errors.ScenarioError, match=r"mesh.shape.size = 1e-05 asks for about 1\.\de\+09 triangles"):
        Scenario.from_dict(data)
