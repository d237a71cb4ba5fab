"""SI scenarios with measured fabrics: they run from the CLI, state their units, and a fabric
preset is refused where the units do not match."""

import json
import re

import pytest

from cosserat_fem.cli import main
from cosserat_fem.errors import ScenarioError
from cosserat_fem.fabrics import fabric
from cosserat_fem.orthotropic import OrthotropicMaterial
from cosserat_fem.scenarios import builtin_names, builtin_text, load_scenario
from cosserat_fem.scenarios.build import Scenario

try:
    import tomllib
except ModuleNotFoundError:  # pragma: no cover
    import tomli as tomllib

# Regression values at a reduced grid and a short time (7 x 7 nodes, 5 steps of the scenario's
# dt: the stiff SI runs are slow today, issue 15), measured with this code when the scenarios
# were written: (nodes, t_end [s], a position metric and its value [m], elastic energy [J]). The
# curtain moves in y and +z (lowest point z stays 0): its centroid's z, pushed by the breeze.
SI_PINNED = {
    # tablecloth-si on its table by contact since 2026-12-17 (held nodes: -0.013411578988546533,
    # 0.0008323986120604425); with the guarantee since the 18th session of 2026-12-17 (the table
    # 6.5 mm below the cloth, the proxy refined to 16 samples per element). Pinned on 9 x 9 since:
    # on 7 x 7 (before, -0.014735815857536009, 0.000863554212119103) even 16 samples leave a dip
    # margin of 5.3 mm, so the barrier sees a start gap of 1.2 mm against the 4 mm at which it
    # carries the cloth, and the first step threw the cloth off its table (no active point after).
    # With self-contact and its table 7.5 mm below the cloth since 2026-12-18 (before:
    # -0.014296918779053387, 0.0007614981942005644)
    "tablecloth-si": ("9x9", 0.05, "lowest_point", -0.014118035787098158, 0.0007314210618589237),
    "curtain": ("7x7", 0.05, "centroid_z", 8.380824436653796e-05, 5.812877920800386e-06),
    # flag-si's gravity is along -x: since 2026-12-17 its lowest point is measured along gravity (the
    # height x; it was z, -0.00016590341741677542); the elastic energy, the physics, is unchanged
    "flag-si": ("7x7", 0.025, "lowest_point", -0.002962914115584539, 0.00013458264335256697),
}


@pytest.mark.parametrize("name", sorted(SI_PINNED))
def test_si_scenario_runs_from_the_cli(name, tmp_path, capsys):
    nodes, t_end, metric, value, elastic = SI_PINNED[name]
    assert main(["run", name, "--nodes", nodes, "--t-end", str(t_end), "--out", str(tmp_path), "--no-render"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"lowest point \((z|height along -g)\) \S+ m, sag along gravity \S+ m; area \S+ m\^2", out), out
    assert "units: SI" in out
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"] == "finished"
    assert summary["units"]["system"] == "SI" and summary["units"]["length"] == "m"
    scenario = load_scenario(name)
    assert summary["fabric"] == scenario.fabric
    # the mass is the preset's areal density times the cloth's area
    f = fabric(scenario.fabric)
    assert scenario.mass == pytest.approx(f.density * scenario.size[0] * scenario.size[1])
    assert isinstance(scenario.material, OrthotropicMaterial)
    m = summary["metrics"]
    measured = m["centroid"][2] if metric == "centroid_z" else m[metric]
    assert measured == pytest.approx(value, rel=1e-5, abs=1e-12)
    assert m["elastic_energy"] == pytest.approx(elastic, rel=1e-5)
    if scenario.obstacles:  # on its obstacles by contact: never through them, and carried by them
        c = summary["contact"]
        # carried: points within the barrier's reach (with the guarantee's margins it reaches
        # farther than dhat: the gap it sees is the distance minus the margin)
        assert c["min_distance_obstacles"] > 0 and c["max_active_pairs"] > 0
        assert c["normal_force"][2] > 0


def test_paper_scenarios_say_paper_units(tmp_path):
    for name in builtin_names():
        system = tomllib.loads(builtin_text(name)).get("units", {}).get("system")
        assert system in ("SI", "paper"), name
        # the fabric scenarios pinned here are SI; so is the contact helper's sliding sheet (pinned
        # in test_scenarios), which states its SI cloth without a fabric preset
        assert system == "SI" if name in SI_PINNED else system in ("SI", "paper"), name
    assert load_scenario("tablecloth").units == "paper"


def test_tablecloth_si_is_the_issue_s_cloth():
    s = load_scenario("tablecloth-si")
    assert s.size == [1.4, 1.4] and s.nodes == [41, 41] and s.fabric == "cotton-broadcloth"
    disk = tomllib.loads(builtin_text("tablecloth-si"))["constraints"][0]["where"]["disk"]
    assert disk["radius"] == pytest.approx(0.45)  # a 0.9 m round table (held nodes, support = "held")
    data = tomllib.loads(builtin_text("tablecloth-si"))
    (table,) = data["obstacles"]  # by default the table carries the cloth by contact
    assert table["type"] == "cylinder" and table["radius"] == pytest.approx(0.45)
    assert data["contact"]["support"] == "contact"


def _si(edit=None, drop=None):
    data = tomllib.loads(builtin_text("tablecloth-si"))
    if drop:
        section, key = drop
        if key:
            del data[section][key]
        else:
            data.pop(section)
    for (section, key), value in (edit or {}).items():
        data.setdefault(section, {})[key] = value
    return data


@pytest.mark.parametrize(
    "edit, drop, message",
    [
        ({("units", "system"): "paper"}, None, r"material.fabric = 'cotton-broadcloth' .* but units.system = 'paper'"),
        (None, ("units", None), r"units.system = 'paper' \(the paper's dimensionless constants; the default"),
        ({("material", "fabric"): "cotton-broadclth"}, None, r"did you mean 'cotton-broadcloth'"),
        ({("units", "system"): "si"}, None, r"units.system = 'si' is not allowed; choose one of 'SI', 'paper'"),
        ({("body", "mass"): 0.3}, None, r"body.mass: the fabric 'cotton-broadcloth' gives the mass"),
        ({("material", "eta"): 1.0}, None, r"remove material.eta"),
        ({("material", "angle"): float("nan")}, None, r"material.angle must be finite"),
    ],
)
def test_fabric_and_unit_errors_name_both(edit, drop, message):
    with pytest.raises(ScenarioError, match=message):
        Scenario.from_dict(_si(edit, drop))


def test_orthotropic_model_in_toml_and_angle_rules():
    data = tomllib.loads(builtin_text("flag"))
    data["material"] = {"model": "orthotropic", "membrane": [1.0, 0.5, 0.2], "bending": [1e-3, 5e-4, 8e-4], "angle": 45}
    s = Scenario.from_dict(data)
    assert isinstance(s.material, OrthotropicMaterial) and s.material.angle == 45.0
    data["material"] = {"eta": 0.8, "xi": 1e-3, "angle": 30}
    with pytest.raises(ScenarioError, match="material.angle"):
        Scenario.from_dict(data)
    data["material"] = {"model": "orthotropic", "membrane": [1.0, 0.5, 0.2], "bending": [1e-3, 5e-4, 1e-5]}
    with pytest.raises(ScenarioError, match="bias bending rigidity"):
        Scenario.from_dict(data)


def test_fabrics_command_lists_values_and_sources(capsys):
    assert main(["fabrics"]) == 0
    out = capsys.readouterr().out
    for name in ("cotton-broadcloth", "gray-interlock", "11oz-black-denim", "feng-2022-median"):
        assert f"{name}:" in out
    assert "Wang, O'Brien & Ramamoorthi 2011" in out and "Matsudaira et al. 2015" in out
    assert "N/m" in out and "N m" in out and "kg/m^2" in out
    assert main(["fabrics", "cotton-broadclth"]) == 2
    assert "did you mean 'cotton-broadcloth'" in capsys.readouterr().err


def test_calibrate_command(capsys):
    assert main(["calibrate", "cantilever", "--overhang", "0.05", "--angle", "41.5", "--areal-density", "0.15"]) == 0
    out = capsys.readouterr().out
    D = float(re.search(r"D = (\S+) N m \(exact", out).group(1))
    assert D == pytest.approx(0.15 * 9.80665 * 0.05**3 / 8.0042, rel=1e-4)
    assert re.search(r"Peirce 1930: D = \S+ N m \(\+5.75 %", out)
    for angle, message in (("90", r"outside \(0, 90\)"), ("89.9", "cannot be reached")):
        assert main(["calibrate", "cantilever", "--overhang", "0.05", "--angle", angle, "--areal-density", "0.15"]) == 2
        err = capsys.readouterr().err
        assert re.search(message, err) and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_a_paper_scenario_prints_bare_numbers_and_says_so(tmp_path, capsys):
    assert main(["run", "flag", "--nodes", "4x4", "--t-end", "0.1", "--out", str(tmp_path), "--no-render"]) == 0
    out = capsys.readouterr().out
    assert re.search(
        r"lowest point \((z|height along -g)\) \S+, sag along gravity \S+; area \S+ \(rest \S+\); units: paper", out
    ), out
    units = json.loads((tmp_path / "summary.json").read_text())["units"]
    assert units["system"] == "paper" and "no units" in units["note"]
