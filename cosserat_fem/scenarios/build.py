"""Scenario files (TOML) -> shells, problems and run settings. The schema is in the README."""

from __future__ import annotations

import math
import numbers
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from ..constraints import Clamp, Pin, Symmetry
from ..domain import rectangle
from ..dynamics import INTEGRATORS
from ..errors import CosseratError, ScenarioError
from ..loads import EdgeLoad, Fluid, Gravity, NormalLoad, PatchLoad, PointLoad, SurfaceLoad
from ..materials import Material
from ..problem import Problem
from ..units import DEFAULT_SYSTEM, UNIT_SYSTEMS
from .meshspec import make_triangle_mesh, triangle_mesh_spec
from .schema import Fields, did_you_mean

__all__ = ["Scenario", "load_scenario", "builtin_names", "builtin_text", "discretization_name"]

_TOP = {
    "scenario",
    "units",
    "mesh",
    "material",
    "body",
    "constraints",
    "loads",
    "initial",
    "time",
    "render",
    "obstacles",
    "contact",
    "drape",
}
_MATERIAL_KEYS = {"model", "eta", "xi", "phi", "young", "poisson", "thickness", "fabric", "angle"}
_MATERIAL_KEYS |= {"membrane", "bending", "membrane_coupling"}
_WHERE = {"all", "disk", "box", "edge", "nodes", "points", "boundary"}
_EDGES = ("a1_min", "a1_max", "a2_min", "a2_max")
MAX_NODES = 4_000_000  # 48 million dofs: far beyond what fits in memory, but refused before trying


def builtin_names():
    """Names of the scenarios shipped with the package."""
    return sorted(p.name[:-5] for p in resources.files(__package__).iterdir() if p.name.endswith(".toml"))


def builtin_text(name):
    if name not in builtin_names():
        raise ScenarioError(
            f"no built-in scenario {name!r}{did_you_mean(name, builtin_names())}; built-in: {', '.join(builtin_names())} (or give a path to a .toml file)"
        )
    return resources.files(__package__).joinpath(f"{name}.toml").read_text()


def load_scenario(source):
    """A :class:`Scenario` from a built-in name or a path to a TOML file."""
    if not isinstance(source, (str, Path)):
        raise ScenarioError(f"a scenario is a built-in name or a path to a TOML file, got {type(source).__name__}")
    path = Path(str(source))
    if path.suffix == ".toml" or path.is_file():
        if not path.is_file():
            raise ScenarioError(f"scenario file {str(path)!r} not found (or not a file)")
        try:
            text, origin = path.read_text(encoding="utf-8"), str(path)
        except UnicodeDecodeError as exc:
            raise ScenarioError(f"{path}: not a text (UTF-8) file: {exc}") from None
        except OSError as exc:
            raise ScenarioError(f"{path}: cannot be read: {exc.strerror or exc}") from None
    else:
        text, origin = builtin_text(str(source)), str(source)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{origin}: not valid TOML: {exc}") from None
    return Scenario.from_dict(data, origin=origin)


@dataclass
class Scenario:
    """A validated scenario. ``build()`` makes the shell and problem."""

    name: str
    description: str
    size: list
    origin: list
    nodes: list
    material: object
    mass: float
    damping: float
    damping_rule: str
    constraints: list
    loads: list
    perturbation: dict | None
    time: dict
    render: dict
    source: str = ""
    raw: dict = field(default_factory=dict, repr=False)
    units: str = DEFAULT_SYSTEM
    fabric: str | None = None
    triangles: dict | None = None  # the triangle mesh of mesh.file / mesh.shape (meshspec.py)
    obstacles: list = field(default_factory=list)  # [(make, support flag)] (scenarios/contact.py)
    contact: dict | None = None  # Contact settings, with "support": "contact" or "held"
    drape_disc: float | None = None  # [drape] disc: report the drape coefficient (cosserat_fem.drape)
    drape_imperfection: dict | None = None  # [drape] imperfection: the start's fold lift (drape.imperfect_start)

    @staticmethod
    def from_dict(data, *, origin=""):
        """A validated Scenario from the parsed TOML ``data`` (a dict); raises
        :class:`~cosserat_fem.errors.ScenarioError` naming the field, the value and what is allowed."""
        if not isinstance(data, dict):
            raise ScenarioError(f"a scenario must be a table of tables (a dict), got {type(data).__name__}")
        top = Fields("", data, _TOP)
        meta = top.table("scenario", {"name", "description", "figure", "notes"})
        name = meta.text("name", default=Path(origin).stem or "scenario")
        description = meta.text("description", default="")
        meta.number("figure", integer=True, low=1)
        meta.text("notes")
        mesh = top.table("mesh", {"size", "nodes", "origin", "file", "shape"}, required=True)
        triangles = triangle_mesh_spec(mesh, origin)  # None: a rectangle grid
        drape = top.table("drape", {"disc", "imperfection"})
        drape_disc = drape.number("disc", default=None, low=0.0, low_open=True)
        drape_imperfection = _drape_imperfection(drape) if drape.has("imperfection") else None
        if drape_imperfection is not None and drape_disc is None:
            raise ScenarioError("drape.imperfection needs drape.disc (the diameter of the clamping disc [m])")
        if drape_disc is not None and triangles is None:
            raise ScenarioError(
                "drape.disc needs a triangle mesh of the specimen (mesh.shape = { disk = ... } or mesh.file)"
            )
        size = nodes = origin_ = None
        if triangles is None:
            size = mesh.vector("size", 2, required=True, positive=True)
            nodes = mesh.vector("nodes", 2, required=True, integer=True)
            if min(nodes) < 2:
                raise ScenarioError(f"mesh.nodes must be at least [2, 2], got {nodes}")
            if nodes[0] * nodes[1] > MAX_NODES:
                raise ScenarioError(
                    f"mesh.nodes = {nodes} asks for {nodes[0] * nodes[1]} nodes; at most {MAX_NODES} are allowed"
                )
            origin_ = mesh.vector("origin", 2, default=[0.0, 0.0])
        units = top.table("units", {"system"}).choice("system", tuple(UNIT_SYSTEMS), default=DEFAULT_SYSTEM)
        mat = top.table("material", _MATERIAL_KEYS, required=True)
        preset = _fabric(mat, units)
        material = preset.material(mat.number("angle", default=0.0)) if preset else _material(mat)
        body = top.table("body", {"mass", "damping", "damping_rule"}, required=True)
        if preset is not None and body.has("mass"):
            raise ScenarioError(
                f"body.mass: the fabric {preset.name!r} gives the mass (areal density {preset.density:g} kg/m^2 "
                "times the mesh's area); remove body.mass"
            )
        mass = (
            preset.density * (size[0] * size[1] if triangles is None else make_triangle_mesh(triangles).area())
            if preset
            else body.number("mass", required=True, low=0.0, low_open=True)
        )
        damping = body.number("damping", default=0.0, low=0.0)
        damping_rule = body.choice("damping_rule", ("paper", "constant"), default="paper")
        constraints = [_constraint(f"constraints[{i}]", c) for i, c in enumerate(top.tables("constraints"))]
        loads = [_load(f"loads[{i}]", ld) for i, ld in enumerate(top.tables("loads"))]
        initial = top.table("initial", {"perturbation"})
        perturbation = None
        if initial.has("perturbation"):
            p = initial.table("perturbation", {"amplitude", "modes", "component"})
            perturbation = {
                "amplitude": p.number("amplitude", required=True),
                "modes": p.vector("modes", 2, default=[1.0, 1.0]),
                "component": p.choice("component", ("x", "y", "z"), default="z"),
            }
        t = top.table("time", {"t_end", "dt", "every", "integrator", "rho_inf", "static", "load_steps"}, required=True)
        time = {
            "t_end": t.number("t_end", required=True, low=0.0, low_open=True),
            "dt": t.number("dt", required=True, low=0.0, low_open=True),
            "every": t.number("every", default=None, low=0.0, low_open=True),
            "integrator": t.choice("integrator", tuple(INTEGRATORS), default="newmark"),
            "rho_inf": t.number("rho_inf", default=0.8, low=0.0, high=1.0),
            "static": bool(t.choice("static", (True, False), default=False)),
        }
        if t.has("load_steps"):  # the static solve's first load increments (default 10)
            time["load_steps"] = t.number("load_steps", integer=True, low=1)
        r = top.table("render", {"camera", "table", "scalars"})
        render = {
            "camera": None,
            "table": None,
            "scalars": r.choice(
                "scalars", ("mean_curvature", "gaussian_curvature", "displacement"), default="mean_curvature"
            ),
        }
        if r.has("camera"):
            cam = r.data["camera"]
            if not (isinstance(cam, list) and len(cam) == 3):
                raise ScenarioError("render.camera must be [position, focal_point, view_up], three 3-vectors")
            cf = Fields(
                "render.camera",
                {"position": cam[0], "focal_point": cam[1], "view_up": cam[2]},
                {"position", "focal_point", "view_up"},
            )
            render["camera"] = [cf.vector(k, 3) for k in ("position", "focal_point", "view_up")]
        if r.has("table"):
            tb = r.table("table", {"shape", "center", "radius", "half_size", "height", "thickness"})
            render["table"] = {
                "shape": tb.choice("shape", ("disk", "box"), required=True),
                "center": tb.vector("center", 2, required=True),
                "radius": tb.number("radius", default=None, low=0.0, low_open=True),
                "half_size": tb.vector("half_size", 2, default=None, positive=True),
                "height": tb.number("height", default=0.0),
                "thickness": tb.number("thickness", default=1.0, low=0.0, low_open=True),
            }
            size_key = {"disk": "radius", "box": "half_size"}[render["table"]["shape"]]
            if render["table"][size_key] is None:
                raise ScenarioError(
                    f"render.table: a {render['table']['shape']} table needs {size_key} "
                    f"({'a number > 0' if size_key == 'radius' else 'two numbers > 0'}); add it to [render.table]"
                )
        from .contact import contact_entry, obstacle_entry

        obstacles = [obstacle_entry(f"obstacles[{i}]", o, origin) for i, o in enumerate(top.tables("obstacles"))]
        contact = contact_entry(top, dynamic=not time["static"])  # dynamic cloth: self-contact on by default
        if obstacles and contact is None:
            raise ScenarioError(
                "obstacles need a [contact] table with dhat (the activation distance); add [contact] dhat = ..."
            )
        return Scenario(
            name,
            description,
            size,
            origin_,
            nodes,
            material,
            mass,
            damping,
            damping_rule,
            constraints,
            loads,
            perturbation,
            time,
            render,
            origin,
            data,
            units,
            preset.name if preset else None,
            triangles=triangles,
            obstacles=obstacles,
            contact=contact,
            drape_disc=drape_disc,
            drape_imperfection=drape_imperfection,
        )

    # ------------------------------------------------------------------------------------------
    def mesh(self, nodes=None):
        """The grid, with the scenario's node counts or ``nodes`` = (n1, n2); or the triangle
        mesh of mesh.file / mesh.shape."""
        if self.triangles is not None:
            if nodes is not None:
                raise ScenarioError(
                    "--nodes sets a rectangle grid; this scenario's mesh is a triangle mesh (mesh.file or mesh.shape)"
                )
            return make_triangle_mesh(self.triangles)
        n = self.nodes if nodes is None else list(nodes)
        if len(n) == 2 and all(isinstance(k, numbers.Integral) for k in n) and n[0] * n[1] > MAX_NODES:
            raise ScenarioError(f"mesh.nodes = {n} asks for {n[0] * n[1]} nodes; at most {MAX_NODES} are allowed")
        (o1, o2), (s1, s2) = self.origin, self.size
        return _in_entry("mesh", rectangle, (o1, o1 + s1), (o2, o2 + s2), nodes=tuple(n))

    def build(self, *, nodes=None, discretization="fem", solver="auto", support=None):
        """(shell, problem, initial dofs). Errors of the pieces (a ``where`` that selects no
        node, a load on fixed nodes...) name the scenario entry they come from (the Problem
        names them ``constraints[i]``, ``loads[i]``). support: "contact" or "held" (default the
        file's ``[contact] support``): "contact" drops the constraints marked ``support = true``
        (the obstacles carry the cloth); "held" is the paper's setup: those constraints (its held
        nodes) and no contact at all."""
        variant = discretization_variant(discretization)
        grid = self.mesh(nodes)
        if self.triangles is not None:
            if discretization != "fem":
                raise ScenarioError(
                    "the finite-difference reference runs on rectangle grids only; use --discretization fem"
                )
            from ..fem.trishell import TriShell

            shell = TriShell(grid, self.material, mass=self.mass, damping=self.damping)
        elif discretization == "fem":
            from ..fem.shell import Shell

            shell = Shell(grid, self.material, mass=self.mass, damping=self.damping)
        else:
            from ..fd import FDShell

            shell = FDShell(grid, self.material, mass=self.mass, damping=self.damping, variant=variant)
        support = self.support_mode(support)
        constraints = [b(grid) for b in self.constraints if not (support == "contact" and getattr(b, "support", False))]
        loads = [build(grid) for build in self.loads]
        contact = self.make_contact(support)
        if contact is not None and discretization != "fem":
            raise ScenarioError(
                f"contact needs discretization 'fem' (the finite differences have no contact); got {discretization!r}: "
                'set [contact] support = "held" in the scenario file (the paper\'s held nodes) or remove its [[obstacles]]'
            )
        problem = Problem(shell, constraints=constraints, loads=loads, solver=solver, contact=contact)
        x0 = shell.rest_dofs.copy()
        if self.perturbation:
            p = self.perturbation
            if self.triangles is None:
                (o1, o2), (s1, s2) = self.origin, self.size
            else:  # the bounding box of the triangle mesh
                (o1, o2), (s1, s2) = grid.points.min(axis=0), np.ptp(grid.points, axis=0)
            m1, m2 = p["modes"]
            c = "xyz".index(p["component"])

            def bump(a1, a2):
                u = [0 * a1, 0 * a1, 0 * a1]
                u[c] = p["amplitude"] * np.sin(np.pi * m1 * (a1 - o1) / s1) * np.sin(np.pi * m2 * (a2 - o2) / s2)
                return tuple(u)

            rest = shell.interpolate(shell.rest)
            x0 = x0 + (shell.interpolate(lambda a1, a2: tuple(np.add(shell.rest(a1, a2), bump(a1, a2)))) - rest)
            x0[problem.fixed] = shell.rest_dofs[problem.fixed]
            if not np.all(np.isfinite(x0)):
                raise ScenarioError(f"initial.perturbation.amplitude = {p['amplitude']!r} gives non-finite positions")
        if self.drape_imperfection is not None:
            from ..drape import imperfect_start

            specimen = 2.0 * float(np.hypot(*grid.points.T).max())
            lift = imperfect_start(shell, problem.fixed, self.drape_disc, specimen, self.drape_imperfection)
            x0 = x0 + (lift - shell.rest_dofs)
        return shell, problem, x0

    def support_mode(self, support=None):
        """The support mode, "contact" or "held": ``support``, else the file's [contact] support."""
        if support is None:
            return (self.contact or {}).get("support", "contact")
        if support not in ("contact", "held"):
            raise ScenarioError(
                f"support must be 'contact' or 'held', got {support!r}{did_you_mean(support, ('contact', 'held'))}"
            )
        return support

    def make_contact(self, support="contact"):
        """The :class:`~cosserat_fem.contact.Contact` of the scenario, or None: without one, and
        with support "held", the paper's setup (its held nodes, and no contact of any kind: no
        obstacles, no self-contact, as the finite-difference reference needs)."""
        if self.contact is None or support == "held":
            return None
        obstacles = [make() for make, _ in self.obstacles]
        settings = {k: v for k, v in self.contact.items() if k != "support"}
        if not obstacles and not settings["self_contact"]:
            return None
        from ..contact import Contact

        return _in_entry("contact", Contact, obstacles, **settings)


def discretization_variant(discretization):
    """None for "fem", the FD variant for "fd" (the conservative one) or "fd:VARIANT"; any
    other name is refused with the list of names."""
    from ..fd.shell import VARIANTS

    names = ["fem", "fd"] + [f"fd:{v}" for v in VARIANTS]
    if discretization == "fem":
        return None
    if discretization == "fd":
        return "conservative"
    if isinstance(discretization, str) and discretization in names:
        return discretization.split(":", 1)[1]
    hint = did_you_mean(discretization, names)
    raise ScenarioError(f"discretization {discretization!r} is not known{hint}; choose one of {', '.join(names)}")


def discretization_name(discretization):
    """The full name of a discretization: "fem" or "fd:VARIANT" ("fd" is "fd:conservative")."""
    variant = discretization_variant(discretization)
    return "fem" if variant is None else f"fd:{variant}"


def _in_entry(path, make, *args, **kwargs):
    """``make(*args, **kwargs)``; an error of the family gets the scenario entry in front of its
    message."""
    try:
        return make(*args, **kwargs)
    except CosseratError as exc:
        message = str(exc)
        raise type(exc)(message if message.startswith(f"{path}:") else f"{path}: {message}") from None


# ----------------------------------------------------------------------------------------------
def _fabric(f, units):
    """The :class:`~cosserat_fem.fabrics.Fabric` of material.fabric, or None; a preset (SI
    values) in a scenario of the paper's dimensionless units is refused."""
    if not f.has("fabric"):
        if f.has("angle") and f.data.get("model") != "orthotropic":
            raise ScenarioError("material.angle (the weave angle) applies to a fabric or to model = 'orthotropic'")
        return None
    from ..fabrics import FABRICS, fabric

    name = f.text("fabric")
    others = sorted(set(f.data) - {"fabric", "angle"})
    if others:
        raise ScenarioError(
            f"material.fabric = {name!r} sets the whole material; remove material.{others[0]} (or drop the fabric)"
        )
    if name not in FABRICS:
        raise ScenarioError(
            f"material.fabric = {name!r} is not known{did_you_mean(name, sorted(FABRICS))}; "
            "list them with: cosserat-fem fabrics"
        )
    if units != "SI":
        raise ScenarioError(
            f"material.fabric = {name!r} is a measured fabric in SI units (N/m, N m, kg/m^2), but units.system = "
            f"{units!r} (the paper's dimensionless constants{'; the default without [units]' if units == DEFAULT_SYSTEM else ''}); "
            'add [units] system = "SI" and give sizes in metres, or use the model constants eta, xi, phi'
        )
    return fabric(name)


def _drape_imperfection(drape):
    """[drape] imperfection = { amplitude = A, modes = [k, ...], seed = S }: the start's lift of
    the free annulus (cosserat_fem.drape.imperfect_start); modes default 1 to 12, seed 0."""
    f = drape.table("imperfection", {"amplitude", "modes", "seed"})
    modes = f.data.get("modes", list(range(1, 13)))
    if not (
        isinstance(modes, list)
        and modes
        and all(isinstance(k, int) and not isinstance(k, bool) and k >= 1 for k in modes)
    ):
        raise ScenarioError(
            f"drape.imperfection.modes must be a list of whole numbers >= 1 (fold counts), got {modes!r}"
        )
    return {
        "amplitude": f.number("amplitude", required=True, low=0.0),
        "modes": tuple(modes),
        "seed": f.number("seed", default=0, integer=True, low=0),
    }


def _material(f):
    model = f.choice("model", ("simplified", "isotropic", "orthotropic"), default="simplified")
    if model == "orthotropic":
        return _orthotropic(f)
    for k in ("membrane", "bending", "membrane_coupling"):
        if f.has(k):
            raise ScenarioError(f"material.{k} belongs to model = 'orthotropic'")
    try:
        if model == "simplified":
            for k in ("young", "poisson", "thickness"):
                if f.has(k):
                    raise ScenarioError(
                        f"material.{k} belongs to model = 'isotropic'; the simplified model takes eta, xi, phi"
                    )
            return Material(
                f.scalar_or_triple("eta", required=True),
                f.scalar_or_triple("xi", required=True),
                f.scalar_or_triple("phi", default=0.0),
            )
        for k in ("eta", "xi", "phi"):
            if f.has(k):
                raise ScenarioError(
                    f"material.{k} belongs to model = 'simplified'; the isotropic model takes young, poisson, thickness"
                )
        return Material.isotropic(
            f.number("young", required=True), f.number("poisson", required=True), f.number("thickness", required=True)
        )
    except ScenarioError:
        raise
    except CosseratError as exc:
        raise ScenarioError(f"material: {exc}") from None


def _orthotropic(f):
    from ..orthotropic import OrthotropicMaterial

    for k in ("eta", "xi", "phi", "young", "poisson", "thickness"):
        if f.has(k):
            raise ScenarioError(
                f"material.{k} does not belong to model = 'orthotropic', which takes membrane = [warp, weft, shear], "
                "bending = [warp, weft, bias], membrane_coupling, angle"
            )
    try:
        return OrthotropicMaterial(
            f.vector("membrane", 3, required=True),
            f.vector("bending", 3, required=True),
            angle=f.number("angle", default=0.0),
            membrane_coupling=f.number("membrane_coupling", default=0.0),
        )
    except CosseratError as exc:
        if isinstance(exc, ScenarioError):
            raise
        raise ScenarioError(f"material: {exc}") from None


def _where(path, spec):
    """A selector -> callable(grid) returning a ``where`` for constraints and loads."""
    f = Fields(path, spec, _WHERE)
    kinds = [k for k in _WHERE if f.has(k)]
    if len(kinds) != 1:
        raise ScenarioError(f"{path} must have exactly one of {', '.join(sorted(_WHERE))}, got {sorted(spec)}")
    kind = kinds[0]
    if kind == "boundary":  # the whole boundary of any mesh
        f.choice("boundary", (True,))

        def boundary(grid):
            if hasattr(grid, "select"):
                return "boundary"
            lo1, hi1, lo2, hi2 = grid.a1[0], grid.a1[-1], grid.a2[0], grid.a2[-1]
            return lambda a1, a2: np.isclose(a1, lo1) | np.isclose(a1, hi1) | np.isclose(a2, lo2) | np.isclose(a2, hi2)

        return boundary
    if kind == "all":
        f.choice("all", (True,))
        return lambda grid: lambda a1, a2: np.ones(a1.shape, dtype=bool)
    if kind == "disk":
        d = f.table("disk", {"center", "radius"})
        c, r = d.vector("center", 2, required=True), d.number("radius", required=True, low=0.0, low_open=True)
        return lambda grid: lambda a1, a2: (a1 - c[0]) ** 2 + (a2 - c[1]) ** 2 <= r * r * (1 + 1e-12)
    if kind == "box":
        b = f.table("box", {"a1", "a2"})
        r1, r2 = b.vector("a1", 2, required=True), b.vector("a2", 2, required=True)
        return lambda grid: (
            lambda a1, a2: (a1 >= r1[0] - 1e-9) & (a1 <= r1[1] + 1e-9) & (a2 >= r2[0] - 1e-9) & (a2 <= r2[1] + 1e-9)
        )
    if kind == "edge":
        edges = spec["edge"] if isinstance(spec["edge"], list) else [spec["edge"]]
        for e in edges:
            if e not in _EDGES:
                raise ScenarioError(f"{path}.edge = {e!r} is not allowed; choose from {', '.join(_EDGES)}")

        def edge(grid):
            if not hasattr(grid, "a1"):
                raise ScenarioError(
                    f"{path}.edge names the sides of a rectangle grid; on a triangle mesh use boundary = true or a box"
                )

            def sel(a1, a2):
                m = np.zeros(a1.shape, dtype=bool)
                for e in edges:
                    v, lo, hi = (a1, grid.a1[0], grid.a1[-1]) if e.startswith("a1") else (a2, grid.a2[0], grid.a2[-1])
                    m |= np.isclose(v, lo if e.endswith("min") else hi)
                return m

            return sel

        return edge
    if kind == "nodes":
        kl = _pairs(f"{path}.nodes", spec["nodes"], "[k, l] pairs of node indices", integer=True)

        def indices(grid):
            if not hasattr(grid, "a1"):
                raise ScenarioError(f"{path}.nodes takes [k, l] grid indices; on a triangle mesh use points or a box")
            return kl

        return indices
    pts = _pairs(f"{path}.points", spec["points"], "[a1, a2] pairs of parametric points")

    def nearest(grid):
        if not hasattr(grid, "a1"):  # a triangle mesh: the nearest node of each point
            x = grid.points
            return [int(np.argmin((x[:, 0] - a1) ** 2 + (x[:, 1] - a2) ** 2)) for a1, a2 in pts]
        out = []
        for a1, a2 in pts:
            for name, v, axis in (("a1", a1, grid.a1), ("a2", a2, grid.a2)):
                slack = 1e-9 * max(1.0, abs(axis[-1] - axis[0]))
                if not axis[0] - slack <= v <= axis[-1] + slack:
                    raise ScenarioError(
                        f"{path}.points: [{a1:g}, {a2:g}] lies outside the domain ({name} from {axis[0]:g} to "
                        f"{axis[-1]:g}, mesh.origin + mesh.size); give a point of the sheet"
                    )
            out.append([int(np.argmin(np.abs(grid.a1 - a1))), int(np.argmin(np.abs(grid.a2 - a2)))])
        return out

    return nearest


def _pairs(path, value, what, integer=False):
    """A non-empty list of number pairs (integers >= 0 if ``integer``)."""
    if not (isinstance(value, list) and value and all(isinstance(p, list) and len(p) == 2 for p in value)):
        raise ScenarioError(f"{path} must be a non-empty list of {what}, got {value!r}")
    for i, pair in enumerate(value):
        for v in pair:
            if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v):
                raise ScenarioError(f"{path}[{i}] = {pair!r}: entries must be finite numbers")
            if integer and (not float(v).is_integer() or v < 0):
                raise ScenarioError(f"{path}[{i}] = {pair!r}: node indices must be integers >= 0")
    return [[int(a), int(b)] for a, b in value] if integer else [[float(a), float(b)] for a, b in value]


def _constraint(path, spec):
    f = Fields(path, spec, {"type", "where", "components", "normal", "support"})
    kind = f.choice("type", ("pin", "clamp", "symmetry"), required=True)
    if bool(f.choice("support", (True, False), default=False)):
        make = _constraint(path, {k: v for k, v in spec.items() if k != "support"})
        make.support = True  # the paper's held nodes: used with support = "held" only
        return make
    where = _where(f"{path}.where", f.data.get("where", None) if f.has("where") else _missing(path, "where"))
    if kind == "pin":
        comps = f.text("components", default="xyz")
        if not comps or set(comps) - set("xyz"):
            raise ScenarioError(f"{path}.components = {comps!r} must be a non-empty string of x, y, z (e.g. 'z')")
        return lambda grid: Pin(where(grid), components=comps)
    if f.has("components"):
        raise ScenarioError(f"{path}.components applies to type = 'pin' only")
    if kind == "symmetry":
        normal = f.choice("normal", ("x", "y", "z"), required=True)
        return lambda grid: Symmetry(where(grid), normal)
    if f.has("normal"):
        raise ScenarioError(f"{path}.normal applies to type = 'symmetry' only")
    return lambda grid: Clamp(where(grid))


def _missing(path, key):
    raise ScenarioError(f"{path}.{key} is missing (required)")


def _factor(f):
    ramp = f.number("ramp", default=0.0, low=0.0)
    until = f.number("until", default=None, low=0.0, low_open=True)

    def factor(t):
        value = 1.0 if ramp == 0.0 else min(1.0, t / ramp)
        return 0.0 if (until is not None and t > until) else value

    return factor


def _load(path, spec):
    common = {"type", "ramp", "until"}
    kind = Fields(path, {"type": spec.get("type")} if "type" in spec else {}, {"type"}).choice(
        "type", ("gravity", "fluid", "point", "patch", "normal", "surface", "edge"), required=True
    )
    allowed = (
        common
        | {
            "gravity": {"g"},
            "fluid": {"k", "velocity", "stiffness"},
            "point": {"where", "force"},
            "patch": {"centers", "radius", "force"},
            "normal": {"where", "magnitude"},
            "surface": {"traction"},
            "edge": {"where", "force_per_length"},
        }[kind]
    )
    f = Fields(path, spec, allowed)
    factor = _factor(f)
    if kind == "gravity":
        g = f.vector("g", 3, required=True)
        return lambda grid: Gravity(g, factor=factor)
    if kind == "fluid":
        k, u = f.number("k", required=True, low=0.0), f.vector("velocity", 3, required=True)
        stiffness = f.choice("stiffness", Fluid.STIFFNESS, "none")
        return lambda grid: Fluid(k, u, factor=factor, stiffness=stiffness)
    if kind == "surface":
        tr = f.vector("traction", 3, required=True)
        return lambda grid: SurfaceLoad(tr, factor=factor)
    if kind == "patch":
        centers = _pairs(
            f"{path}.centers",
            spec.get("centers", None) if f.has("centers") else _missing(path, "centers"),
            "[a1, a2] parametric points",
        )
        radius = f.number("radius", required=True, low=0.0, low_open=True)
        force = f.vector("force", 3, required=True)
        return lambda grid: PatchLoad(centers, radius, force, factor=factor)
    where = _where(f"{path}.where", spec["where"] if f.has("where") else _missing(path, "where"))
    if kind == "point":
        force = f.vector("force", 3, required=True)
        return lambda grid: PointLoad(where(grid), force, factor=factor)
    if kind == "normal":
        mag = f.number("magnitude", required=True)
        return lambda grid: NormalLoad(where(grid), mag, factor=factor)
    fpl = f.vector("force_per_length", 3, required=True)
    return lambda grid: EdgeLoad(where(grid), fpl, factor=factor)
