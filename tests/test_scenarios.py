"""The built-in scenarios run from the CLI; their outputs are complete and readable."""

import json
import re
import xml.etree.ElementTree as ET

import meshio
import numpy as np
import pytest
from test_cli_demo import png_pixels
from test_si_scenarios import SI_PINNED

from cosserat_fem.cli import main
from cosserat_fem.scenarios import builtin_names, load_scenario

# Regression values: lowest point and elastic energy after 1 time unit at the reduced grid,
# measured with this code when the scenarios were written (Newmark, the scenario's dt). They pin
# the whole pipeline (loader, loads, supports, integrator); a change beyond the tolerance means the
# physics or the numerics changed and must be explained in the commit that updates them.
PINNED = {
    # on their tables by contact since 2026-12-17 (IPC barrier and friction; the held nodes of the
    # paper are support = "held"): the cloth now sinks into the barrier's gap and slides.
    # The contact scenarios run with the guarantee since the 18th session of 2026-12-17 (the dip
    # and chord margins folded into the gaps; the tables 0.65 below the cloth instead of 0.4):
    # before, tablecloth -0.4525048165937363, 2.804177220116851; square-tablecloth
    # -0.4542095563266372, 3.250755205635286; sphere-drape -0.43084996797273756, 0.572369380846074;
    # mesh-drape -0.45956652039098295, 0.6400406813719461; sliding -0.4371331921129685,
    # 2.831160206463147e-06
    # Self-contact is on by default in dynamic runs since 2026-12-18; none of these five has a
    # pair within dhat to t = 1, but the proxy the guarantee picks is then the finest that keeps
    # self-contact's room (tablecloth 9 x 9: 8 samples per element instead of 7), and the finer
    # proxy's smaller dip margins move the cloth. Before (self = false gives them again):
    # tablecloth -0.44530918514749535, 3.065470919953041; square-tablecloth -0.44496711086168106,
    # 3.711492534347012; sphere-drape -0.4185430255997841, 1.2207541957371468; mesh-drape
    # -0.4654614471449017, 0.7910080210989365; sliding -0.4370705565202488, 3.252123412324919e-06
    "tablecloth": ("9x9", -0.43470095308226336, 2.392348151243536),
    "square-tablecloth": ("9x9", -0.4348254936611603, 2.93481121332116),
    "sphere-drape": ("9x9", -0.42999983399722697, 0.7761578749025888),
    # a triangulated obstacle (meshes/ball.obj through ipctk), written 2026-12-17
    "mesh-drape": ("5x5", -0.429307100152941, 0.25789791398149886),
    # the incline's gravity is tilted from -z: since 2026-12-17 the lowest point is measured along
    # gravity (it was z, 0.00021560962614465909)
    "sliding": ("5x5", -0.43712053392397443, 1.4085145158171622e-08),
    # the flag's gravity is along -x: since 2026-12-17 its lowest point is measured along gravity
    # (the height x; it was z, -0.006185351960307291); the elastic energy, the physics, is unchanged
    "flag": ("8x8", -0.04374766784499797, 0.0011410959908744768),
    "flag-20": ("8x8", -0.04374766784499797, 0.0011410959908744768),
    "folds": ("8x8", -0.00024881930826317866, 0.020421941206030976),
    "creases": ("8x8", -0.000248542452312106, 0.020997295860976255),
    "handkerchief": ("8x8", -0.5149655395258793, 1.8394642230138822),  # generalized-alpha since 2026-12-15
}


#: built-ins whose runs take minutes, tested elsewhere: their set-up in the tests named, their
#: runs in the validation suite
ELSEWHERE = {"cusick": "tests/test_drape.py (set-up, bad input); validation/drape.py (the drapes)"}


def test_every_builtin_scenario_is_pinned():
    # the SI ones in test_si_scenarios
    assert sorted({**PINNED, **SI_PINNED, **ELSEWHERE}) == builtin_names()


@pytest.mark.parametrize("name", sorted(PINNED))
def test_scenario_runs_from_the_cli(name, tmp_path, capsys):
    nodes, lowest, elastic = PINNED[name]
    assert main(["run", name, "--nodes", nodes, "--t-end", "1.0", "--out", str(tmp_path)]) == 0
    assert "result.pvd" in capsys.readouterr().out
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"] == "finished"
    assert summary["metrics"]["lowest_point"] == pytest.approx(lowest, rel=1e-5, abs=1e-9)
    assert summary["metrics"]["elastic_energy"] == pytest.approx(elastic, rel=1e-5)
    # the time series is complete and every frame is readable, with the promised point data
    entries = ET.parse(tmp_path / "result.pvd").getroot().findall(".//DataSet")
    every = load_scenario(name).time["every"]
    assert len(entries) == round(1.0 / every) + 1
    for entry in entries:
        mesh = meshio.read(tmp_path / entry.get("file"))
        for field in ("displacement", "mean_curvature", "gaussian_curvature", "energy_density", "codazzi"):
            assert np.all(np.isfinite(mesh.point_data[field]))
    assert "velocity" in mesh.point_data
    if "contact" in summary:  # contact scenarios: the gap and pressure fields, and the summary entry
        c = summary["contact"]
        if load_scenario(name).obstacles:
            gap, pressure = mesh.point_data["contact_gap"], mesh.point_data["contact_pressure"]
            assert gap.min() > 0 and np.all(pressure >= 0) and pressure.max() > 0
            assert c["min_distance_obstacles"] > 0 and c["max_active_pairs"] > 0 and c["barrier_energy"] > 0
            assert np.linalg.norm(c["normal_force"]) > 0
        assert c["min_distance_self"] is None or c["min_distance_self"] > 0
    # energy bookkeeping is written and balances to the integration error (with contact the
    # balance starts at the barrier energy of the initial state, and friction's work is dissipated)
    e = summary["energies"]
    start = summary.get("contact", {}).get("barrier_energy_start") or 0.0
    assert abs(e["balance"] - start) <= 1e-3 * max(e["kinetic"] + e["elastic"], e["external_work"], 1e-300)
    # the picture is shaded: no colour (the background, the ground) covers 95 % of it
    pixels = png_pixels(tmp_path / "final.png")[..., :3].reshape(-1, 3)
    _, counts = np.unique(pixels, axis=0, return_counts=True)
    assert counts.max() < 0.95 * len(pixels) and len(counts) > 1000


def test_tablecloth_comes_to_rest_with_fourfold_symmetry():
    """The drape of a square cloth on a round table, at rest (31 x 31, static, the paper's held
    nodes): the shape must be invariant under the symmetries of the square (D4) to near the
    solver tolerance."""
    scenario = load_scenario("tablecloth")
    shell, problem, x0 = scenario.build(support="held")
    state = problem.solve_static(load_steps=10, initial=x0)
    n1, n2 = shell.grid.shape
    X = state.x.reshape(n1, n2, 3) - np.array([30.0, 30.0, 0.0])
    size = np.abs(X).max()
    images = {
        "mirror a1": X[::-1, :, :] * [-1, 1, 1],
        "mirror a2": X[:, ::-1, :] * [1, -1, 1],
        "diagonal": X.transpose(1, 0, 2)[:, :, [1, 0, 2]],
    }
    for what, Y in images.items():
        deviation = np.abs(Y - X).max() / size
        assert deviation < 1e-8, f"{what}: {deviation:.2e}"
    assert X[:, :, 2].min() < -15.0  # it did drape: the corners hang well below the table


def test_list_and_show(capsys):
    assert main(["list"]) == 0
    listed = capsys.readouterr().out
    for name in builtin_names():
        assert name in listed
    assert main(["show", "flag"]) == 0
    shown = capsys.readouterr().out
    assert "[mesh]" in shown and "velocity = [0.0, 3.0, 0.0]" in shown


def test_render_a_run_folder(tmp_path):
    run = tmp_path / "run"
    assert main(["run", "folds", "--nodes", "6x6", "--t-end", "0.25", "--out", str(run)]) == 0
    out = tmp_path / "again.png"
    assert main(["render", str(run), "--out", str(out)]) == 0
    assert out.exists() and out.stat().st_size > 10_000


def test_a_users_own_scenario_file(tmp_path):
    """``cosserat-fem show`` prints a starting point; an edited copy runs from its path."""
    from cosserat_fem.scenarios import builtin_text

    mine = tmp_path / "mine.toml"
    mine.write_text(builtin_text("flag").replace("nodes = [15, 15]", "nodes = [6, 6]"))
    assert main(["run", str(mine), "--t-end", "0.25", "--out", str(tmp_path / "out")]) == 0
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["nodes"] == [6, 6]


@pytest.mark.parametrize(
    "edit, message",
    [
        (("nodes = [15, 15]", "nodez = [15, 15]"), "did you mean 'nodes'"),
        (("eta = 0.8", "eta = -0.8"), "eta_11"),
        (("mass = 5.0", "mass = 0.0"), "body.mass must be > 0"),
        (('type = "fluid"', 'type = "wind"'), "loads\\[0\\].type"),
        (("dt = 0.05", 'dt = "small"'), "time.dt must be a number"),
    ],
)
def test_scenario_errors_name_the_field(tmp_path, capsys, edit, message):
    from cosserat_fem.scenarios import builtin_text

    bad = tmp_path / "bad.toml"
    text = builtin_text("flag")
    assert edit[0] in text
    bad.write_text(text.replace(edit[0], edit[1]))
    assert main(["run", str(bad), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert re.search(message, err), err
