"""Bad inputs: every one raises an error of the documented family (cosserat_fem.errors) whose
message names the culprit (the field or argument, the bad value, or what is allowed), and the
CLI reports it in one line with a non-zero exit code."""

import copy

import numpy as np
import pytest

import cosserat_fem as cf
from cosserat_fem import (
    ConstraintError,
    CosseratError,
    LoadError,
    MaterialError,
    MeshError,
    ScenarioError,
    SolverError,
)
from cosserat_fem.cli import main
from cosserat_fem.scenarios import Scenario, load_scenario

BASE = {
    "mesh": {"size": [1.0, 1.0], "nodes": [4, 4]},
    "material": {"eta": 1.0, "xi": 0.01, "phi": 0.001},
    "body": {"mass": 1.0, "damping": 0.1},
    "constraints": [{"type": "pin", "where": {"edge": "a1_min"}}],
    "loads": [{"type": "gravity", "g": [0.0, 0.0, -1.0]}],
    "time": {"t_end": 1.0, "dt": 0.1},
}
DELETE = object()


def scenario(**edits):
    """BASE with edits: keys are dotted paths ("mesh.nodes", "loads.0.g"), values the new value
    (or DELETE)."""
    data = copy.deepcopy(BASE)
    for path, value in edits.items():
        *head, last = path.split(".")
        node = data
        for key in head:
            node = node[int(key)] if isinstance(node, list) else node.setdefault(key, {})
        if value is DELETE:
            del node[last]
        elif isinstance(node, list):
            node[int(last)] = value
        else:
            node[last] = value
    return data


def from_dict(**edits):
    return lambda: Scenario.from_dict(scenario(**edits))


def built(**edits):
    return lambda: Scenario.from_dict(scenario(**edits)).build()


def _where(spec):
    return {"constraints.0.where": spec}


SCENARIO_CASES = [
    (
        "unknown top-level key",
        from_dict(mesj={"size": [1, 1]}),
        ScenarioError,
        r"mesj: unknown key; did you mean 'mesh'",
    ),
    ("misspelled mesh key", from_dict(**{"mesh.nodez": [4, 4]}), ScenarioError, r"mesh\.nodez.*did you mean 'nodes'"),
    ("mesh not a table", from_dict(mesh=5), ScenarioError, r"mesh must be a table"),
    (
        "time.static a string",
        from_dict(**{"time.static": "yes"}),
        ScenarioError,
        r"time\.static = 'yes' is not allowed; choose one of true, false",
    ),
    ("time.static a number", from_dict(**{"time.static": 1}), ScenarioError, r"time\.static = 1 is not allowed"),
    (
        "disk table without radius",
        from_dict(render={"table": {"shape": "disk", "center": [0.0, 0.0]}}),
        ScenarioError,
        r"render\.table: a disk table needs radius",
    ),
    (
        "unknown key, no suggestion",
        from_dict(**{"mesh.zzz": 1}),
        ScenarioError,
        r"mesh\.zzz: unknown key\. Allowed keys",
    ),
    ("mesh.size wrong type", from_dict(**{"mesh.size": "10"}), ScenarioError, r"mesh\.size must be a list of 2"),
    ("mesh.size negative", from_dict(**{"mesh.size": [1.0, -2.0]}), ScenarioError, r"mesh\.size\[1\] must be > 0"),
    ("mesh.size infinite", from_dict(**{"mesh.size": [float("inf"), 1.0]}), ScenarioError, r"mesh\.size\[0\].*finite"),
    (
        "mesh.nodes too few",
        from_dict(**{"mesh.nodes": [1, 5]}),
        ScenarioError,
        r"mesh\.nodes must be at least \[2, 2\]",
    ),
    ("mesh.nodes fractional", from_dict(**{"mesh.nodes": [2.5, 4]}), ScenarioError, r"mesh\.nodes\[0\].*integer"),
    ("mesh missing", from_dict(mesh=DELETE), ScenarioError, r"mesh is missing \(required\)"),
    ("mass zero", from_dict(**{"body.mass": 0.0}), ScenarioError, r"body\.mass must be > 0"),
    ("mass negative", from_dict(**{"body.mass": -1.0}), ScenarioError, r"body\.mass must be > 0(\.0)?, got -1"),
    ("mass NaN", from_dict(**{"body.mass": float("nan")}), ScenarioError, r"body\.mass must be finite"),
    ("mass a string", from_dict(**{"body.mass": "heavy"}), ScenarioError, r"body\.mass must be a number, got 'heavy'"),
    ("damping negative", from_dict(**{"body.damping": -0.5}), ScenarioError, r"body\.damping must be >= 0"),
    ("damping rule misspelled", from_dict(**{"body.damping_rule": "papr"}), ScenarioError, r"did you mean 'paper'"),
    ("eta negative", from_dict(**{"material.eta": -1.0}), ScenarioError, r"material: eta_11 = -1 must be > 0"),
    ("eta NaN", from_dict(**{"material.eta": float("nan")}), ScenarioError, r"material\.eta must be finite"),
    (
        "eta wrong length",
        from_dict(**{"material.eta": [1.0, 2.0]}),
        ScenarioError,
        r"material\.eta must be a list of 3",
    ),
    ("not positive definite", from_dict(**{"material.phi": 1.0}), ScenarioError, r"phi_11\^2 < 4 eta_11 xi_11 fails"),
    (
        "thickness zero",
        from_dict(material={"model": "isotropic", "young": 1e3, "poisson": 0.3, "thickness": 0.0}),
        ScenarioError,
        r"thickness must be a finite number > 0, got 0",
    ),
    (
        "poisson out of range",
        from_dict(material={"model": "isotropic", "young": 1e3, "poisson": 0.7, "thickness": 0.1}),
        ScenarioError,
        r"poisson must satisfy -1 < poisson < 0.5, got 0.7",
    ),
    (
        "key of the other model",
        from_dict(**{"material.young": 1e3}),
        ScenarioError,
        r"material\.young belongs to model = 'isotropic'",
    ),
    ("unknown material model", from_dict(**{"material.model": "linear"}), ScenarioError, r"material\.model = 'linear'"),
    ("dt a string", from_dict(**{"time.dt": "small"}), ScenarioError, r"time\.dt must be a number"),
    ("t_end zero", from_dict(**{"time.t_end": 0.0}), ScenarioError, r"time\.t_end must be > 0"),
    ("integrator misspelled", from_dict(**{"time.integrator": "newmrk"}), ScenarioError, r"did you mean 'newmark'"),
    ("rho_inf above 1", from_dict(**{"time.rho_inf": 2.0}), ScenarioError, r"time\.rho_inf must be <= 1"),
    (
        "constraints not an array",
        from_dict(constraints={"type": "pin"}),
        ScenarioError,
        r"constraints must be an array of tables",
    ),
    (
        "constraint type misspelled",
        from_dict(**{"constraints.0.type": "pinn"}),
        ScenarioError,
        r"constraints\[0\]\.type.*did you mean 'pin'",
    ),
    (
        "constraint without where",
        from_dict(**{"constraints.0.where": DELETE}),
        ScenarioError,
        r"constraints\[0\]\.where is missing",
    ),
    (
        "where with two selectors",
        from_dict(**_where({"all": True, "edge": "a1_min"})),
        ScenarioError,
        r"exactly one of",
    ),
    ("where edge unknown", from_dict(**_where({"edge": "left"})), ScenarioError, r"edge = 'left'.*a1_min"),
    (
        "where nodes fractional",
        from_dict(**_where({"nodes": [[0.5, 1]]})),
        ScenarioError,
        r"where\.nodes\[0\] = \[0\.5, 1\]",
    ),
    ("where nodes empty", from_dict(**_where({"nodes": []})), ScenarioError, r"where\.nodes must be a non-empty list"),
    ("where points not numbers", from_dict(**_where({"points": [["a", 1.0]]})), ScenarioError, r"where\.points\[0\]"),
    (
        "where disk radius zero",
        from_dict(**_where({"disk": {"center": [0, 0], "radius": 0}})),
        ScenarioError,
        r"radius must be > 0",
    ),
    (
        "pin components",
        from_dict(**{"constraints.0.components": "xw"}),
        ScenarioError,
        r"constraints\[0\]\.components = 'xw'",
    ),
    ("load type unknown", from_dict(**{"loads.0.type": "wind"}), ScenarioError, r"loads\[0\]\.type = 'wind'"),
    (
        "gravity g too short",
        from_dict(**{"loads.0.g": [0.0, -1.0]}),
        ScenarioError,
        r"loads\[0\]\.g must be a list of 3",
    ),
    ("load ramp negative", from_dict(**{"loads.0.ramp": -1.0}), ScenarioError, r"loads\[0\]\.ramp must be >= 0"),
    (
        "key of another load",
        from_dict(**{"loads.0.force": [1, 0, 0]}),
        ScenarioError,
        r"loads\[0\]\.force: unknown key",
    ),
    (
        "perturbation component",
        from_dict(initial={"perturbation": {"amplitude": 0.1, "component": "w"}}),
        ScenarioError,
        r"initial\.perturbation\.component = 'w'",
    ),
    (
        "render camera",
        from_dict(render={"camera": [[0, 0, 1], [0, 0, 0], 5]}),
        ScenarioError,
        r"render\.camera\.view_up",
    ),
    ("scenario name a number", from_dict(scenario={"name": 5}), ScenarioError, r"scenario\.name must be a string"),
    ("not a table at all", lambda: Scenario.from_dict([1, 2]), ScenarioError, r"must be a table of tables"),
    # found when the pieces are built on the grid
    (
        "where selects no node",
        built(**_where({"disk": {"center": [0.5, 0.5], "radius": 0.01}})),
        ConstraintError,
        r"constraints\[0\]: Pin: where selects no node",
    ),
    (
        "point outside the domain",
        built(**_where({"points": [[0.5, 100.0]]})),
        ScenarioError,
        r"constraints\[0\]\.where\.points: \[0\.5, 100\] lies outside the domain \(a2 from 0 to",
    ),
    (
        "node index outside the grid",
        built(**_where({"nodes": [[9, 0]]})),
        ConstraintError,
        r"constraints\[0\]: .*\(9, 0\) outside the 4 x 4 grid",
    ),
    (
        "point load on pinned nodes only",
        built(**{"loads.0": {"type": "point", "where": {"nodes": [[0, 1], [0, 2]]}, "force": [0, 0, 1]}}),
        LoadError,
        r"loads\[0\] \(PointLoad\) acts only on node\(s\) \(k, l\) = \[\(0, 1\), \(0, 2\)\], which the constraints hold fixed",
    ),
    (
        "normal load on pinned nodes",
        built(**{"loads.0": {"type": "normal", "where": {"edge": "a1_min"}, "magnitude": 1.0}}),
        LoadError,
        r"\(k, l\) = \[\(0, 0\), \(0, 1\), \(0, 2\), \(0, 3\)\]",
    ),
    (
        "edge load off the boundary",
        built(**{"loads.0": {"type": "edge", "where": {"nodes": [[1, 1], [1, 2]]}, "force_per_length": [1, 0, 0]}}),
        LoadError,
        r"loads\[0\]: EdgeLoad: where selects no boundary segment",
    ),
]


def _static(constraints, loads=()):
    shell = cf.Shell(cf.rectangle((0, 1), (0, 1), nodes=(4, 4)), cf.Material(1.0, 0.01))
    return lambda: cf.Problem(shell, constraints=constraints, loads=list(loads)).solve_static()


def _shell(**kw):
    mesh = kw.pop("mesh", cf.rectangle((-1, 1), (0, 1), nodes=(5, 3)))
    return lambda: cf.Shell(mesh, kw.pop("material", cf.Material(1.0, 0.01)), **kw)


def _simulate(**kw):
    shell = cf.Shell(cf.rectangle((0, 1), (0, 1), nodes=(3, 3)), cf.Material(1.0, 0.01))
    args = {"t_end": 1.0, "dt": 0.1} | kw
    return lambda: next(cf.Problem(shell).simulate(args.pop("t_end"), args.pop("dt"), **args))


NAN_DOFS = np.full(12 * 9, np.nan)

API_CASES = [
    # materials
    ("Material eta NaN", lambda: cf.Material(np.nan, 0.01), MaterialError, r"eta must be finite"),
    ("Material eta text", lambda: cf.Material("soft", 0.01), MaterialError, r"eta must be a number or a triple"),
    ("Material xi zero", lambda: cf.Material(1.0, (0.01, 0.0, 0.01)), MaterialError, r"xi_12 = 0 must be > 0"),
    (
        "MixedMaterial coupling",
        lambda: cf.MixedMaterial((1, 1, 1), (1, 1, 1), (5, 5, 5)),
        MaterialError,
        r"not positive definite: \(beta7 \+ \(beta8 \+ beta9\)/2\)\^2",
    ),
    (
        "isotropic young negative",
        lambda: cf.Material.isotropic(-1.0, 0.3, 0.1),
        MaterialError,
        r"young must be a finite number > 0, got -1",
    ),
    # meshes and rest shapes
    ("rectangle one node", lambda: cf.rectangle(nodes=(1, 5)), MeshError, r"nodes\[0\] must be an integer >= 2"),
    ("rectangle reversed range", lambda: cf.rectangle((1.0, 0.0)), MeshError, r"a1_range must satisfy low < high"),
    ("grid not increasing", lambda: cf.grid([0.0, 1.0, 1.0], [0.0, 1.0]), MeshError, r"a1 must be strictly increasing"),
    ("grid NaN", lambda: cf.grid([0.0, np.nan], [0.0, 1.0]), MeshError, r"a1 contain non-finite"),
    (
        "Shell mesh not a grid",
        lambda: cf.Shell("mesh.msh", cf.Material(1, 0.01)),
        MeshError,
        r"mesh must be a Grid.*got str",
    ),
    ("Shell mass zero", _shell(mass=0.0), MeshError, r"mass must be a finite number > 0, got 0"),
    ("Shell mass NaN", _shell(mass=np.nan), MeshError, r"mass must be a finite number > 0, got nan"),
    ("Shell damping negative", _shell(damping=-1.0), MeshError, r"damping must be a finite number >= 0"),
    ("rest degenerate", _shell(rest=lambda a1, a2: (a1, 0 * a2, 0 * a1)), MeshError, r"degenerate \(det G0 <= 0\)"),
    (
        "rest inverted",
        _shell(rest=lambda a1, a2: (a1**2, a2, 0 * a1)),
        MeshError,
        r"inverted \(it folds over\).*a1, a2",
    ),
    (
        "rest NaN",
        _shell(rest=lambda a1, a2: (a1, a2, np.sqrt(np.where(a1 >= 0, a1, np.nan)))),
        MeshError,
        r"non-finite",
    ),
    ("rest raises", _shell(rest=lambda a1, a2: 1 / 0), MeshError, r"rest shape callable failed.*ZeroDivisionError"),
    # loads
    ("PointLoad force inf", lambda: cf.PointLoad([(0, 0)], (0, 0, np.inf)), LoadError, r"force must be finite"),
    ("Gravity g shape", lambda: cf.Gravity((0, -1)), LoadError, r"g must be a 3-vector"),
    ("Fluid k negative", lambda: cf.Fluid(-1.0, (1, 0, 0)), LoadError, r"k must be a finite number >= 0, got -1"),
    (
        "NormalLoad magnitude NaN",
        lambda: cf.NormalLoad([(0, 0)], np.nan),
        LoadError,
        r"magnitude must be a finite number",
    ),
    (
        "load factor text",
        lambda: cf.Gravity((0, 0, -1), factor="ramp"),
        LoadError,
        r"factor must be a finite number or a callable",
    ),
    (
        "point load on a clamped node",
        _static([cf.Clamp([(1, 1)])], [cf.PointLoad([(1, 1)], (0, 0, 1))]),
        LoadError,
        r"loads\[0\].*\(k, l\) = \[\(1, 1\)\]",
    ),
    # constraints, and what a static solve needs of them
    ("Pin selects no node", _static([cf.Pin(lambda a1, a2: a1 > 2)]), ConstraintError, r"Pin: where selects no node"),
    (
        "Pin components",
        lambda: cf.Pin([(0, 0)], components="q"),
        ConstraintError,
        r"components must be a non-empty string of x, y, z",
    ),
    ("static solve, nothing held", _static([]), ConstraintError, r"6 rigid motion\(s\) free.*translation along x"),
    (
        "static solve, an edge held in x and y only",  # (a hinge held in x, y, z is allowed: hanging)
        _static([cf.Pin(lambda a1, a2: np.isclose(a1, 0), components="xy")]),
        ConstraintError,
        r"3 rigid motion\(s\) free, among them a translation.*: translation along z; rotation about x; rotation about y\.",
    ),
    (
        "static solve, z pinned only",
        _static([cf.Pin(lambda a1, a2: np.isclose(a1, 0) | np.isclose(a1, 1), components="z")]),
        ConstraintError,
        r"translation along x; translation along y; rotation about z",
    ),
    # solver settings and states
    ("dt zero", _simulate(dt=0.0), SolverError, r"dt must be a finite number > 0, got 0"),
    ("t_end NaN", _simulate(t_end=np.nan), SolverError, r"t_end must be a finite number > 0, got nan"),
    ("integrator unknown", _simulate(integrator="euler"), SolverError, r"integrator must be one of.*'euler'"),
    ("initial state NaN", _simulate(initial=NAN_DOFS), SolverError, r"initial has 108 non-finite dofs"),
    ("initial velocity shape", _simulate(velocity=np.zeros(5)), SolverError, r"velocity has shape \(5,\)"),
    (
        "rho_inf out of range",
        _simulate(integrator="generalized-alpha", rho_inf=1.5),
        SolverError,
        r"rho_inf must be a number in \[0, 1\]",
    ),
]


@pytest.mark.parametrize(
    "make, error, message", [c[1:] for c in SCENARIO_CASES + API_CASES], ids=[c[0] for c in SCENARIO_CASES + API_CASES]
)
def test_bad_input_raises_the_documented_error_naming_the_culprit(make, error, message):
    with pytest.raises(error, match=message) as info:
        make()
    assert isinstance(info.value, CosseratError)


def test_there_are_at_least_forty_distinct_cases():
    ids = [c[0] for c in SCENARIO_CASES + API_CASES]
    assert len(set(ids)) == len(ids) >= 40


def test_free_rigid_motions_are_a_constraint_error_and_dynamics_is_fine():
    shell = cf.Shell(cf.rectangle((0, 1), (0, 1), nodes=(3, 3)), cf.Material(1.0, 0.01))
    problem = cf.Problem(shell, loads=[cf.Gravity((0, 0, -1))])
    with pytest.raises(cf.errors.RigidMotionError) as info:
        problem.solve_static()
    assert isinstance(info.value, ConstraintError) and isinstance(info.value, SolverError)
    last = list(problem.simulate(0.2, 0.1))[-1]  # a free sheet falls: no error
    assert last.t == pytest.approx(0.2)


@pytest.mark.parametrize(
    "content, message",
    [
        (b"[mesh\nsize = [1, 1]\n", r"bad\.toml: not valid TOML"),
        (b"[mesh]\nsize = [1, 1\n", r"bad\.toml: not valid TOML"),
        (b"\xff\xfe\x00binary", r"bad\.toml: not a text \(UTF-8\) file"),
        (b"[mesh]\nsize = [1, 1]\nnodes = [4, 4]\nnodes = [5, 5]\n", r"not valid TOML: .*line 4"),
    ],
    ids=["unclosed table header", "unclosed array", "binary file", "duplicate key"],
)
def test_malformed_files(tmp_path, content, message):
    path = tmp_path / "bad.toml"
    path.write_bytes(content)
    with pytest.raises(ScenarioError, match=message):
        load_scenario(path)


def test_missing_files_and_names(tmp_path):
    with pytest.raises(ScenarioError, match=r"nowhere\.toml' not found"):
        load_scenario(tmp_path / "nowhere.toml")
    with pytest.raises(
        ScenarioError,
        match=r"no built-in scenario 'tablecloht' \(did you mean 'tablecloth'\?\); built-in: .*tablecloth",
    ):
        load_scenario("tablecloht")


def test_the_cli_prints_one_line_and_exits_non_zero(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[mesh]\nsize = [1.0, 1.0]\nnodes = [4, 4]\nnodez = 3\n")
    assert main(["run", str(bad), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.startswith("cosserat-fem: error: ") and "did you mean 'nodes'" in err
    with pytest.raises(ScenarioError):  # --debug shows the traceback
        main(["--debug", "run", str(bad), "--out", str(tmp_path / "out")])


def test_the_cli_refuses_a_static_solve_of_a_free_sheet(tmp_path, capsys):
    assert main(["run", "folds", "--nodes", "4x4", "--static", "--no-render", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and "rigid motion(s) free" in err and "translation along x" in err


@pytest.mark.parametrize("fd", [False, True])
def test_shell_methods_refuse_a_vector_of_another_length_and_an_unknown_tangent(fd):
    from cosserat_fem.fd import FDShell

    mesh = cf.rectangle((0, 1), (0, 1), nodes=(5, 5))
    shell = (FDShell if fd else cf.Shell)(mesh, cf.Material(1.0, 0.01))
    for method in (shell.energy, shell.gradient, shell.hessian, shell.area):
        with pytest.raises(MeshError, match=rf"has {shell.dof_count} dofs .*got an array of shape \(5,\)"):
            method(np.zeros(5))
    with pytest.raises(MeshError, match=r"kind must be .*'bogus'"):
        shell.hessian(shell.rest_dofs, "bogus")


def test_simulate_checks_its_settings_when_called_not_at_the_first_step():
    problem = cf.Problem(cf.Shell(cf.rectangle((0, 1), (0, 1), nodes=(3, 3)), cf.Material(1.0, 0.01)))
    cases = [
        ({"dt": -5.0}, r"dt must be a finite number > 0"),
        ({"tangent": "foo"}, r"tangent must be one of .*'foo'"),
        ({"damping_rule": "nonsense"}, r"damping_rule must be 'paper' or 'constant'"),  # even with no damping
        ({"tolerance": -1.0}, r"tolerance must be a finite number > 0"),
        ({"max_iterations": 0}, r"max_iterations must be a whole number >= 1"),
        ({"integrator": "euler"}, r"integrator must be one of"),
    ]
    for options, message in cases:
        args = {"t_end": 1.0, "dt": 0.1} | options
        with pytest.raises(SolverError, match=message):
            problem.simulate(args.pop("t_end"), args.pop("dt"), **args)  # no next(): raised at the call


def test_small_api_inputs_are_refused_by_name():
    shell = cf.Shell(cf.rectangle((0, 1), (0, 1), nodes=(3, 3)), cf.Material(1.0, 0.01))
    with pytest.raises(MeshError, match=r"nodes\[0\] must be an integer >= 2"):
        cf.rectangle((0, 1), (0, 1), nodes=("5", 5))
    with pytest.raises(LoadError, match="magnitude must be a finite number"):
        cf.NormalLoad([(1, 1)], True)
    with pytest.raises(LoadError, match=r"traction callable failed.*ZeroDivisionError"):
        cf.Problem(shell, loads=[cf.SurfaceLoad(lambda a1, a2: 1 / 0)])
    with pytest.raises(MeshError, match=r"a1 and a2 must have shapes that broadcast, got \(3,\) and \(2,\)"):
        shell.evaluate(shell.rest_dofs, np.zeros(3), np.zeros(2))
    with pytest.raises(MeshError, match="order must be 0, 1, 2 or 3"):
        shell.derivatives(shell.rest_dofs, np.zeros(1), np.zeros(1), order=4)
