"""The drape test's measurements on states of known shadow: the drape coefficient and the node
count (the draping itself is validation work, see docs/triangles.md)."""

import numpy as np
import pytest

import cosserat_fem as cf
from cosserat_fem.drape import cusick, drape_coefficient, node_count

R, DISC = 0.15, 0.18


@pytest.fixture(scope="module")
def specimen():
    shell, problem, x0 = cusick(cf.Material(1.0, 1e-3), 0.1, size=0.03, imperfection=(0.0, 0))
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
    expected = (np.pi * (rd + 0.5 * (R - rd)) ** 2 - A_disc) / (shell.rest_area() - A_disc)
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
