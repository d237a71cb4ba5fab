"""Triangle meshes in scenario files: [mesh] shape / file, where = { boundary = true }, and a
run from the CLI (frames of triangles, a picture)."""

import json
from pathlib import Path

import meshio
import numpy as np
import pytest

from cosserat_fem.cli import main
from cosserat_fem.errors import ScenarioError
from cosserat_fem.fem.trishell import TriShell
from cosserat_fem.scenarios import load_scenario

REPO = Path(__file__).resolve().parents[1]

DISK_PLATE = """
[scenario]
name = "clamped-disk"
description = "A clamped circular Kirchhoff plate under a uniform load"

[mesh]
shape = { disk = { radius = 1.0 }, size = 0.25 }

[material]
model = "isotropic"
young = 1.0e4
poisson = 0.3
thickness = 0.01

[body]
mass = 1.0

[[constraints]]
type = "clamp"
where = { boundary = true }

[[loads]]
type = "surface"
traction = [0.0, 0.0, -1.0e-5]

[time]
t_end = 1.0
dt = 1.0
static = true
"""


def test_disk_plate_scenario_runs_from_the_cli(tmp_path, capsys):
    path = tmp_path / "disk.toml"
    path.write_text(DISK_PLATE)
    shell, problem, _ = load_scenario(str(path)).build()
    assert isinstance(shell, TriShell) and problem.fixed.size > 0
    out = tmp_path / "run"
    assert main(["run", str(path), "--out", str(out)]) == 0
    assert "nodes" in capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "finished" and summary["nodes"] == [shell.node_count]
    frame = meshio.read(sorted((out / "frames").glob("*.vtu"))[-1])
    assert frame.cells[0].type == "triangle"
    # the centre deflection: q a^4 / (64 D) (Timoshenko & Woinowsky-Krieger, ch. 3, art. 15), 1.4 % at h = 0.25
    D = shell.material.bending_stiffness
    w = -frame.point_data["displacement"][:, 2].min()  # at the centre
    assert w == pytest.approx(1.0e-5 / (64 * D), rel=0.03)
    assert (out / "final.png").stat().st_size > 1000


def test_mesh_file_and_selections(tmp_path):
    text = DISK_PLATE.replace(
        "shape = { disk = { radius = 1.0 }, size = 0.25 }", f'file = "{REPO / "meshes" / "cusick_specimen.msh"}"'
    ).replace("where = { boundary = true }", "where = { disk = { center = [0.0, 0.0], radius = 0.09 } }")
    path = tmp_path / "file.toml"
    path.write_text(text)
    shell, problem, _ = load_scenario(str(path)).build()
    assert shell.node_count == 600
    inside = np.hypot(*shell.mesh.points.T) <= 0.09 * (1 + 1e-12)
    assert np.array_equal(np.unique(problem.fixed // 18)[: inside.sum()], np.flatnonzero(inside))
    # relative to the scenario file
    (tmp_path / "m").mkdir()
    (tmp_path / "m" / "c.msh").write_bytes((REPO / "meshes" / "cusick_specimen.msh").read_bytes())
    path.write_text(text.replace(str(REPO / "meshes" / "cusick_specimen.msh"), "m/c.msh"))
    assert load_scenario(str(path)).build()[0].node_count == 600


@pytest.mark.parametrize(
    "change, message",
    [
        (
            ("shape = { disk = { radius = 1.0 }, size = 0.25 }", 'file = "nowhere.msh"'),
            "mesh: mesh file .*does not exist",
        ),
        (("size = 0.25 }", "size = 0.25 }\nnodes = [3, 3]"), "mesh.nodes belongs to rectangle grids"),
        (
            ("{ disk = { radius = 1.0 }, size = 0.25 }", "{ disc = { radius = 1.0 }, size = 0.25 }"),
            "did you mean 'disk'",
        ),
        (("where = { boundary = true }", 'where = { edge = "a1_min" }'), "edge names the sides of a rectangle grid"),
    ],
)
def test_bad_triangle_scenarios_are_refused_by_name(tmp_path, change, message):
    path = tmp_path / "bad.toml"
    path.write_text(DISK_PLATE.replace(*change))
    with pytest.raises(ScenarioError, match=message):
        load_scenario(str(path)).build()


def test_periodic_tube_scenario(tmp_path):
    text = DISK_PLATE.replace(
        "shape = { disk = { radius = 1.0 }, size = 0.25 }",
        'shape = { rectangle = { a1 = [0.0, 6.0], a2 = [0.0, 1.0], nodes = [13, 4] }, periodic = "a1" }',
    )
    path = tmp_path / "tube.toml"
    path.write_text(text)
    shell, problem, _ = load_scenario(str(path)).build()
    assert shell.node_count == 12 * 4  # the column at a1 = 6 is the column at 0
    assert shell.mesh.boundary_nodes.sum() == 24  # the two end rings
    path.write_text(text.replace('periodic = "a1"', 'periodic = "a3"'))
    with pytest.raises(ScenarioError, match="periodic = 'a3' is not allowed"):
        load_scenario(str(path))
