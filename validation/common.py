"""Shared pieces of the validation suite: check records, timing, shape transfer and distances."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import RectBivariateSpline

__all__ = [
    "Check",
    "Timer",
    "SplineSurface",
    "fem_dofs_like",
    "node_params",
    "shape_distance",
    "fitted_rate",
    "discretizations",
    "integrator_for",
    "SECTION_ORDER",
]

#: the sections' titles in the order of the steps (the report lists them so, also after
#: reruns of single sections with --only)
SECTION_ORDER = (
    "Benchmarks: Kirchhoff plates and the roll-up",
    "The energy of a prescribed shape: FEM and FD against an independent quadrature of W",
    "FD against FEM on the paper's scenarios",
    "FD against FEM where the bending length is resolved",
    "FD against FEM on a flag held along its pole",
    "FD against FEM on folds and creases with the forces spread over disks",
    "The border artefact: 4-fold symmetry of the square tablecloth",
    "Mesh invariance of eta, xi, phi",
    "Mainardi-Codazzi residual over time",
    "The effect of phi: folds and creases",
    "Contact: no interpenetration on any frame, and the refinement of the contact drape",
    "Renders: FEM and FD side by side",
    "The Cusick drape test against measured fabrics",
    "Calibration by drape: the round trip of a simulated drape coefficient (issue 18)",
)


#: the discretisations compared everywhere, with the time integrator each one uses
DISCRETIZATIONS = ("fem", "fd:paper", "fd:one-sided", "fd:conservative")


def discretizations():
    return DISCRETIZATIONS


def integrator_for(discretization):
    """The paper's semi-implicit step for the paper-force FD variants; Newmark otherwise."""
    return "semi-implicit" if discretization in ("fd:paper", "fd:one-sided") else "newmark"


@dataclass
class Check:
    """One line of the suite: a measured number against a tolerance, with its sources."""

    name: str
    value: float
    tolerance: str  # e.g. "< 0.01" or "> 1.8"
    passed: bool
    source: str = ""  # where the reference number / tolerance comes from
    detail: str = ""  # extra information (e.g. the failure's message)

    def line(self):
        v = "nan" if self.value is None or not np.isfinite(self.value) else f"{self.value:.4g}"
        return f"{self.name:<58s} {v:>11s}  tol {self.tolerance:<12s} {'PASS' if self.passed else 'FAIL'}"


def bound(name, value, *, below=None, above=None, source="", detail=""):
    """A :class:`Check` that value < below and/or value > above (NaN fails)."""
    ok = value is not None and np.isfinite(value)
    parts = []
    if below is not None:
        ok = ok and value < below
        parts.append(f"< {below:g}")
    if above is not None:
        ok = ok and value > above
        parts.append(f"> {above:g}")
    return Check(name, float("nan") if value is None else float(value), " & ".join(parts), bool(ok), source, detail)


def failed(name, tolerance, reason, source=""):
    return Check(name, float("nan"), tolerance, False, source, reason)


class Timer:
    def __enter__(self):
        self.start = time.perf_counter()
        return self

    def __exit__(self, *exc):
        self.seconds = time.perf_counter() - self.start


def fitted_rate(h, err):
    """Least-squares slope of log(err) against log(h) (the skfem convention)."""
    h, err = np.asarray(h, float), np.asarray(err, float)
    good = err > 0
    if good.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.log(h[good]), np.log(err[good]), 1)[0])


class SplineSurface:
    """A bicubic spline through node positions on a tensor grid, as a callable (a1, a2) -> (x, y, z)
    with exact ``derivatives`` (r, r_1, r_2, r_12): to move a shape from one discretisation to
    another (a FEM start from an FD solution, FEM at other grids)."""

    def __init__(self, a1, a2, X):
        X = np.asarray(X, float).reshape(a1.size, a2.size, 3)
        self.s = [RectBivariateSpline(a1, a2, X[..., c], kx=3, ky=3, s=0) for c in range(3)]

    def _eval(self, a1, a2, d1=0, d2=0):
        a1, a2 = np.broadcast_arrays(np.asarray(a1, float), np.asarray(a2, float))
        return [s.ev(a1.ravel(), a2.ravel(), dx=d1, dy=d2).reshape(a1.shape) for s in self.s]

    def __call__(self, a1, a2):
        return tuple(self._eval(a1, a2))

    def derivatives(self, a1, a2):
        return tuple(np.stack(self._eval(a1, a2, d1, d2), axis=-1) for d1, d2 in ((0, 0), (1, 0), (0, 1), (1, 1)))


def node_params(shell):
    """Parametric coordinates of the nodes, (n1, n2) each, indexing 'ij'."""
    return np.meshgrid(shell.grid.a1, shell.grid.a2, indexing="ij")


def fem_dofs_like(fem_shell, shell, state):
    """FEM dofs of a shape given by any shell's node positions (bicubic spline through them)."""
    a1, a2 = shell.grid.a1, shell.grid.a2
    return fem_shell.interpolate(SplineSurface(a1, a2, state.x if hasattr(state, "x") else shell.positions(state)))


def shape_distance(shell_a, state_a, shell_b, state_b, *, points, size, band=0.15, free=None):
    """Distances between two shapes at the parametric points (A1, A2) (arrays (m1, m2), a
    tensor grid spanning the domain). Returns dict: interior (max |ra - rb| over the points at
    least ``band`` * side from every border and not held, ``free`` a boolean (m1, m2) mask), and
    per border (a1_min, a1_max, a2_min, a2_max) the max over the outermost row of points without
    its first and last ``band`` (so that the corners, shared by two borders, do not decide every
    border); interior_rms, the root mean square over the interior points; bulk, the max over the
    interior points that are also at least ``band`` * side from every held point (the edge of a
    support is a border too: the bending boundary layer along it is left out); all divided by
    ``size`` (a length scale)."""
    A1, A2 = points
    ra = shell_a.evaluate(state_a, A1, A2)
    rb = shell_b.evaluate(state_b, A1, A2)
    d = np.linalg.norm(ra - rb, axis=-1) / size
    lo1, hi1, lo2, hi2 = A1.min(), A1.max(), A2.min(), A2.max()
    inner = ((A1 - lo1) >= band * (hi1 - lo1) - 1e-12) & ((hi1 - A1) >= band * (hi1 - lo1) - 1e-12)
    inner &= ((A2 - lo2) >= band * (hi2 - lo2) - 1e-12) & ((hi2 - A2) >= band * (hi2 - lo2) - 1e-12)
    bulk = inner.copy()
    if free is not None:
        inner &= free
        held = ~free
        if held.any():
            # Chebyshev distance (in fractions of the sides) to the nearest held point
            u1, u2 = (A1 - lo1) / (hi1 - lo1), (A2 - lo2) / (hi2 - lo2)
            gap = np.maximum(
                np.abs(u1.reshape(-1, 1) - u1[held][None, :]), np.abs(u2.reshape(-1, 1) - u2[held][None, :])
            ).min(axis=1)
            bulk &= (gap >= band - 1e-12).reshape(A1.shape)
    s1, s2 = A1[:, 0], A2[0, :]
    along1 = ((s1 - lo1) >= band * (hi1 - lo1) - 1e-12) & ((hi1 - s1) >= band * (hi1 - lo1) - 1e-12)
    along2 = ((s2 - lo2) >= band * (hi2 - lo2) - 1e-12) & ((hi2 - s2) >= band * (hi2 - lo2) - 1e-12)

    def peak(values):
        return float(values.max()) if values.size else float("nan")

    return {
        "interior": peak(d[inner]),
        "interior_rms": float(np.sqrt(np.mean(d[inner] ** 2))) if inner.any() else float("nan"),
        "bulk": peak(d[bulk]),
        "a1_min": peak(d[0, along2]),
        "a1_max": peak(d[-1, along2]),
        "a2_min": peak(d[along1, 0]),
        "a2_max": peak(d[along1, -1]),
        "all": float(d.max()),
    }


@dataclass
class Section:
    """A part of the report: a title, Markdown text (tables, figures) and its checks."""

    title: str
    text: list = field(default_factory=list)
    checks: list = field(default_factory=list)

    def add(self, *lines):
        self.text.extend(lines)

    def to_json(self):
        """The section as results.json stores it."""
        import dataclasses

        return {"title": self.title, "text": self.text, "checks": [dataclasses.asdict(c) for c in self.checks]}

    @classmethod
    def from_json(cls, data):
        """A section of results.json (:meth:`to_json`) back."""
        return cls(data["title"], data["text"], [Check(**c) for c in data["checks"]])

    def table(self, header, rows):
        self.text.append("| " + " | ".join(header) + " |")
        self.text.append("|" + "---|" * len(header))
        for r in rows:
            self.text.append("| " + " | ".join(_fmt(c) for c in r) + " |")
        self.text.append("")


def _fmt(c):
    if isinstance(c, float):
        return "nan" if not np.isfinite(c) else f"{c:.3g}"
    return str(c)
