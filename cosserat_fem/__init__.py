"""cosserat-fem: elastically deformable surfaces with the elastic Cosserat surface model on C1
(Hermite) finite elements, with a finite-difference reference of the original scheme."""

from .constraints import Clamp, Pin, Symmetry
from .domain import Grid, grid, rectangle
from .errors import (
    ConstraintError,
    CosseratError,
    LoadError,
    MaterialError,
    MeshError,
    ScenarioError,
    SolverError,
)
from .fem.shell import Shell
from .fem.trishell import TriShell
from .geometry import SurfaceGeometry
from .loads import EdgeLoad, EdgeMoment, Fluid, Gravity, NormalLoad, PatchLoad, PointLoad, SurfaceLoad
from .materials import Material, MixedMaterial
from .orthotropic import OrthotropicMaterial
from .problem import Problem
from .state import SolveRecord, State
from .threads import configure_threads
from .trimesh import TriMesh

configure_threads()

__version__ = "0.1.0"

__all__ = [
    "Clamp",
    "Symmetry",
    "ConstraintError",
    "CosseratError",
    "EdgeLoad",
    "EdgeMoment",
    "Fluid",
    "Gravity",
    "NormalLoad",
    "Grid",
    "LoadError",
    "Material",
    "MaterialError",
    "MeshError",
    "MixedMaterial",
    "OrthotropicMaterial",
    "Pin",
    "PatchLoad",
    "PointLoad",
    "Problem",
    "ScenarioError",
    "Shell",
    "TriShell",
    "TriMesh",
    "SolveRecord",
    "SolverError",
    "State",
    "SurfaceGeometry",
    "SurfaceLoad",
    "grid",
    "rectangle",
]
