"""The finite-difference Cosserat surface (paper section 5), behind the discretisation protocol.

The unknowns are the node positions r(k, l), node-blocked: ``dof = 3 * node + component``,
``node = k * n2 + l``. Each node carries the difference vectors q = (r_1, r_2, r_11, r_12, r_22)
of its variant's stencils (:mod:`cosserat_fem.fd.stencils`); its energy density W = s^T Q s
(eq. 29-30, ``material.quadratic_form``) times its rest area sums to the energy.

Rest measures (nodal rest areas, the inverse rest metric in Q, ``rest_area``, ``area``) always
use the well-defined second-order "one-sided" stencils, whatever the variant: they describe the
given rest shape, not the scheme under test. The strains eps = (G - G0) / 2, kappa = -(B - B0)
use the variant's stencils for both G and G0, so the rest state is strain-free in every variant.
"""

from __future__ import annotations

import functools
import numbers

import numpy as np
import scipy.sparse as sp

from ..domain import Grid
from ..errors import MaterialError, MeshError
from ..geometry import SurfaceGeometry
from ..state import dof_vector
from . import operators as ops_
from .integrator import simulate_semi_implicit
from .kernel import curvature, frame, metric, second_variation, strain_jacobian, strains
from .nodal_geometry import nodal_geometry
from .rigidity import paper_terms
from .stencils import difference_operators, grid_spacing
from .stiffness import PaperStiffness

__all__ = ["FDShell", "VARIANTS"]

VARIANTS = ("paper", "one-sided", "conservative")
KINDS = ("exact", "gauss-newton", "projected")


def _positive(name, value, allow_zero=False):
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool) and np.isfinite(value)
    if not ok or value < 0 or (value == 0 and not allow_zero):
        raise MeshError(f"{name} must be a finite number {'>= 0' if allow_zero else '> 0'}, got {value!r}")
    return float(value)


def _plane(a1, a2):
    return a1, a2, np.zeros_like(a1)


def _sample(rest, nodes):
    try:
        out = rest(nodes[:, 0], nodes[:, 1])
        X = np.stack([np.broadcast_to(np.asarray(c, dtype=float), nodes[:, 0].shape) for c in out], axis=-1)
    except Exception as exc:  # the user's callable: say what it did
        raise MeshError(
            f"rest must be a callable (a1, a2) -> (x, y, z) of arrays shaped like a1; it failed: {exc!r}"
        ) from exc
    if X.shape != (nodes.shape[0], 3) or not np.all(np.isfinite(X)):
        raise MeshError("rest(a1, a2) must return three finite coordinate arrays (x, y, z) shaped like a1")
    return X


class FDShell:
    """A Cosserat surface on a uniform parametric grid, discretised by finite differences.

    mesh: a uniform :class:`~cosserat_fem.Grid` (``cosserat_fem.rectangle``), >= 4 x 4 nodes.
    material: :class:`~cosserat_fem.Material` or :class:`~cosserat_fem.MixedMaterial`.
    rest: callable (a1, a2) -> (x, y, z), sampled at the nodes; default the plane (a1, a2, 0).
    mass: total mass m [mass]; damping: total damping c [mass/time] (eq. 35).
    variant: "paper" (the paper's differences and force), "one-sided" (well-defined borders,
        paper force) or "conservative" (exact gradient and Hessian of the discrete energy); see
        :mod:`cosserat_fem.fd`.
    ``dof_scale`` is all ones: every dof is a position [length].
    """

    discretization = "fd"
    #: the paper's own time stepping, run by ``problem.simulate(..., integrator="semi-implicit")``
    native_integrators = {"semi-implicit": simulate_semi_implicit}

    def __init__(self, mesh, material, *, rest=None, mass=1.0, damping=0.0, variant="paper"):
        if not isinstance(mesh, Grid):
            raise MeshError(f"mesh must be a Grid from cosserat_fem.rectangle(...), got {type(mesh).__name__}")
        if mesh.periodic:
            raise MeshError(
                f"the finite-difference reference runs on open grids only, this one is periodic along "
                f"{' and '.join(mesh.periodic)}: use the FEM shell (cosserat_fem.Shell) for a periodic seam"
            )
        if not hasattr(material, "quadratic_form"):
            raise MaterialError(f"material must be a Material or MixedMaterial, got {type(material).__name__}")
        if variant not in VARIANTS:
            raise MeshError(f"variant must be one of {VARIANTS}, got {variant!r}")
        self.grid, self.material, self.variant = mesh, material, variant
        self.mass = _positive("mass", mass)
        self.damping = _positive("damping", damping, allow_zero=True)
        self.rest = _plane if rest is None else rest
        self.spacing = (grid_spacing(mesh.a1, "a1"), grid_spacing(mesh.a2, "a2"))
        self.ops = difference_operators(mesh, "paper" if variant == "paper" else "one-sided")
        self.reference_ops = self.ops if variant != "paper" else difference_operators(mesh, "one-sided")
        self.node_count = mesh.node_count
        self.dof_count = 3 * self.node_count
        self.dof_scale = np.ones(self.dof_count)
        X0 = _sample(self.rest, mesh.nodes())
        self.rest_dofs = X0.ravel()
        # dofs -> q (15 per node, row 15 node + 3 x + c)
        self.stacked_operator = ops_.expand(self.ops.stacked())
        self._reference_tangents = ops_.expand(sp.vstack([self.reference_ops.d1, self.reference_ops.d2]))
        t1, t2 = self._tangents_reference(self.rest_dofs)
        G0ref = metric(t1, t2)
        det = G0ref[:, 0] * G0ref[:, 2] - G0ref[:, 1] ** 2
        if not np.all(det > 1e-14 * np.max(np.abs(G0ref)) ** 2):
            bad = np.flatnonzero(~(det > 1e-14 * np.max(np.abs(G0ref)) ** 2))
            raise MeshError(f"the rest shape is degenerate (det G0 <= 0) at {bad.size} node(s), first node {bad[0]}")
        self.trapezoid = ops_.trapezoid_weights(mesh)
        self.node_area = self.trapezoid * np.sqrt(det)  # nodal rest areas [length^2], (n,)
        Ginv = np.empty((self.node_count, 2, 2))
        Ginv[:, 0, 0], Ginv[:, 1, 1] = G0ref[:, 2] / det, G0ref[:, 0] / det
        Ginv[:, 0, 1] = Ginv[:, 1, 0] = -G0ref[:, 1] / det
        self.Q = material.quadratic_form(Ginv)  # (n, 6, 6)
        q0 = self.difference_vectors(self.rest_dofs)
        self.G0 = metric(q0[:, 0], q0[:, 1])
        self.B0 = curvature(q0, frame(q0[:, 0], q0[:, 1])[2])

    # ---------------------------------------------------------------- kinematics
    def positions(self, dofs):
        """Node positions r(k, l), shape (node_count, 3) [length]."""
        return np.asarray(dofs, dtype=float).reshape(self.node_count, 3).copy()

    def interpolate(self, shape):
        """Dofs (node positions, flat) of a callable (a1, a2) -> (x, y, z) sampled at the nodes,
        shape (dof_count,) (the protocol's ``interpolate``, used e.g. for initial perturbations)."""
        return _sample(shape, self.grid.nodes()).ravel()

    def _vector(self, dofs):
        """dofs (a vector or a State) as floats, checked against this shell's dof count."""
        return dof_vector(dofs, self.dof_count, "x, y, z of each node")

    def difference_vectors(self, dofs):
        """q = (r_1, r_2, r_11, r_12, r_22) at the nodes, (node_count, 5, 3), variant stencils."""
        return (self.stacked_operator @ self._vector(dofs)).reshape(self.node_count, 5, 3)

    def _tangents_reference(self, dofs):
        t = (self._reference_tangents @ dofs).reshape(2, self.node_count, 3)
        return t[0], t[1]

    def normals(self, dofs, previous_normals=None):
        """Nodal unit normals (node_count, 3) by the rule of :mod:`cosserat_fem.fd.rigidity`."""
        from .rigidity import paper_normals

        return paper_normals(self.difference_vectors(dofs), self.spacing, previous_normals)

    # ---------------------------------------------------------------- protocol: selections
    def _mask(self, node_mask):
        sel = np.asarray(node_mask, dtype=bool)
        if sel.shape != (self.node_count,):
            raise MeshError(f"node mask must have shape ({self.node_count},), got {sel.shape}")
        return sel

    def pin_dofs(self, node_mask, components=(0, 1, 2)):
        """Dofs of the given components (0, 1, 2 = x, y, z) of the selected nodes."""
        nodes = np.flatnonzero(self._mask(node_mask))
        c = np.asarray(components, dtype=int)
        if c.size == 0 or np.any((c < 0) | (c > 2)):
            raise MeshError(f"components must be a non-empty tuple of 0, 1, 2, got {components!r}")
        return np.unique((3 * nodes[:, None] + c[None, :]).ravel())

    def clamp_dofs(self, node_mask):
        """All dofs of the selected nodes and of their grid neighbours (rule:
        :func:`cosserat_fem.fd.operators.clamp_nodes`), which fixes position and tangent plane.

        The clamp therefore acts between the edge row and the row inside it: a grid edge clamped
        this way behaves as a built-in edge about half a spacing inside the grid, and the energy
        of the held edge row (one-sided stencils) stiffens it a little more, so a clamped plate
        converges at first order in h (tests/test_fd_static.py)."""
        held = ops_.clamp_nodes(self.grid, self._mask(node_mask))
        return self.pin_dofs(held)

    # ---------------------------------------------------------------- protocol: operators
    def point_operator(self, a1, a2, p=0, q=0):
        """Sparse (3 m, N): dofs -> d^(p+q) r / da1^p da2^q at m points (p + q <= 2): bilinear
        interpolation of nodal values and nodal differences.

        The differences are the second-order one-sided stencils in every variant: loads and
        pictures (edge moments, fluid normals) need a derivative everywhere, and the paper's
        dropped border differences are a property of its energy (``self.ops``), not of the
        surface."""
        interp = ops_.interpolation(self.grid, a1, a2)
        return ops_.expand(interp @ self.reference_ops.by_order(p, q))

    def node_operator(self, nodes):
        """Sparse (3 m, N): dofs -> positions of the given nodes."""
        nodes = np.asarray(nodes, dtype=int).ravel()
        if np.any((nodes < 0) | (nodes >= self.node_count)):
            raise MeshError(f"node indices must lie in 0..{self.node_count - 1}")
        sel = sp.csr_matrix((np.ones(nodes.size), (np.arange(nodes.size), nodes)), shape=(nodes.size, self.node_count))
        return ops_.expand(sel)

    def surface_quadrature(self):
        """(a1, a2, weight): the nodes with their rest areas [length^2] (sum = rest area)."""
        nodes = self.grid.nodes()
        return nodes[:, 0].copy(), nodes[:, 1].copy(), self.node_area.copy()

    def quadrature_tensor_matrix(self, D):
        """sum over the points of :meth:`surface_quadrature` (the nodes) of P_q^T D_q P_q for a
        3 x 3 tensor D_q per point (shape (node_count, 3, 3), weights included): the point-value
        operator at a node is the identity on its position, so this is block-diagonal. CSR (N, N)."""
        D = np.asarray(D, dtype=float)
        n = self.node_count
        if D.shape != (n, 3, 3):
            raise MeshError(f"D must have shape ({n}, 3, 3), one tensor per node, got {D.shape}")
        rows = np.repeat(np.arange(3 * n), 3)
        cols = (3 * np.arange(n)[:, None, None] + np.arange(3)[None, None, :]).repeat(3, axis=1).ravel()
        return sp.csr_matrix((D.ravel(), (rows, cols)), shape=(3 * n, 3 * n))

    def edge_quadrature(self, node_mask, points=2):
        """:class:`~cosserat_fem.quadrature.EdgeQuadrature` of the boundary segments with both
        end nodes selected (Gauss points, weights = rest chord length)."""
        return ops_.edge_quadrature(self.grid, self.positions(self.rest_dofs), self._mask(node_mask), points)

    # ---------------------------------------------------------------- protocol: evaluation
    def evaluate(self, state, a1, a2):
        """Positions at parametric points (bilinear), shape a1.shape + (3,) [length]."""
        a1 = np.asarray(a1, dtype=float)
        shape = np.broadcast_shapes(a1.shape, np.shape(a2))
        a1, a2 = np.broadcast_to(a1, shape), np.broadcast_to(np.asarray(a2, dtype=float), shape)
        X = self.positions(self._vector(state))
        return (ops_.interpolation(self.grid, a1, a2) @ X).reshape(shape + (3,))

    def geometry(self, state, a1, a2, previous_normals=None):
        """:class:`~cosserat_fem.geometry.SurfaceGeometry` at parametric points: the nodal
        values of :func:`~cosserat_fem.fd.nodal_geometry.nodal_geometry` interpolated
        bilinearly (n renormalised). NaN where the variant leaves the metric singular."""
        a1 = np.asarray(a1, dtype=float)
        shape = np.broadcast_shapes(a1.shape, np.shape(a2))
        a1, a2 = np.broadcast_to(a1, shape), np.broadcast_to(np.asarray(a2, dtype=float), shape)
        dofs = self._vector(state)
        normal = None if previous_normals is None else self.normals(dofs, previous_normals)
        nodal = nodal_geometry(self.ops, self.positions(dofs), normal)
        interp = ops_.interpolation(self.grid, a1, a2)
        out = {}
        for key, val in nodal.items():
            flat = interp @ val.reshape(self.node_count, -1)
            out[key] = flat.reshape(shape + val.shape[1:])
        norm = np.linalg.norm(out["n"], axis=-1, keepdims=True)
        out["n"] = np.divide(out["n"], norm, out=np.zeros_like(out["n"]), where=norm > 0)
        return SurfaceGeometry(**out)

    # ---------------------------------------------------------------- energy
    def _node_terms(self, dofs, kind):
        """(E, per-node dE/dq (n, 15), per-node Hessian (n, 15, 15) or None)."""
        q = self.difference_vectors(dofs)
        s, ds = strain_jacobian(q, self.G0, self.B0)
        Q2 = 2.0 * self.Q
        sigma = np.einsum("nij,nj->ni", Q2, s)  # dW/ds
        A = self.node_area
        E = float(0.5 * np.einsum("ni,ni->n", s, sigma) @ A)
        gq = np.einsum("nm,nmv->nv", sigma, ds) * A[:, None]
        if kind is None:
            return E, gq, None
        if kind not in KINDS:
            raise MeshError(f"kind must be one of {KINDS} or None, got {kind!r}")
        H = np.matmul(np.swapaxes(ds, 1, 2), np.matmul(Q2, ds))
        if kind != "gauss-newton":
            H += second_variation(q, sigma)
        if kind == "projected":
            lam, V = np.linalg.eigh(H)
            H = np.einsum("nij,nj,nkj->nik", V, np.maximum(lam, 0.0), V)
        return E, gq, H * A[:, None, None]

    def energy(self, dofs):
        """E = sum over nodes of W times the nodal rest area [energy]."""
        q = self.difference_vectors(dofs)
        s = strains(q, self.G0, self.B0)
        return float(np.einsum("ni,nij,nj->n", s, self.Q, s) @ self.node_area)

    def energy_gradient(self, dofs):
        """The exact dE/d(dofs) of the discrete energy, (N,), for every variant."""
        _, gq, _ = self._node_terms(self._vector(dofs), None)
        return self.stacked_operator.T @ gq.ravel()

    def energy_hessian(self, dofs, kind="exact"):
        """The exact Hessian of the discrete energy (or its "gauss-newton" / "projected" forms),
        CSR (N, N), for every variant."""
        _, _, H = self._node_terms(self._vector(dofs), kind)
        S = self.stacked_operator
        return (S.T @ ops_.block_diagonal(H) @ S).tocsr()

    # ---------------------------------------------------------------- the paper's force
    @functools.cached_property
    def paper_stiffness(self):
        """The :class:`~cosserat_fem.fd.stiffness.PaperStiffness` of this shell's difference
        operators (the pattern and the linear map of the paper's rigidity matrix), made on
        first use."""
        return PaperStiffness(self.ops.stacked())

    def paper_terms(self, dofs, previous_normals=None):
        """:class:`~cosserat_fem.fd.rigidity.PaperTerms` (K(r), t0, l, normals) at dofs."""
        return paper_terms(self, self._vector(dofs), previous_normals)

    def stiffness_matrix(self, dofs, previous_normals=None):
        """The rigidity matrix K(r) of eq. 34, CSR (N, N) [force/length]."""
        return self.paper_terms(dofs, previous_normals).stiffness

    def coupling_force(self, dofs, previous_normals=None):
        """The coupling force l (Theta terms), (N,) [force]."""
        return self.paper_terms(dofs, previous_normals).coupling

    def internal_force(self, dofs, previous_normals=None):
        """The paper's internal force t + l = K(r) r - t0 + l, (N,) [force]."""
        K, t0, l, _ = self.paper_terms(dofs, previous_normals)
        return K @ self._vector(dofs) - t0 + l

    # ---------------------------------------------------------------- protocol: assembly
    def assemble(self, dofs, kind="exact"):
        """(E, force (N,), tangent CSR (N, N) or None for kind None).

        "conservative": the exact gradient and the Hessian of ``kind`` ("exact",
        "gauss-newton", "projected"). "paper" / "one-sided": the paper's internal force
        K(r) r - t0 + l and the rigidity matrix K(r) (any kind but None) -- this is the paper's
        force, NOT the exact gradient of the discrete energy (see ``energy_gradient``).
        """
        dofs = self._vector(dofs)
        if kind is not None and kind not in KINDS:
            raise MeshError(f"kind must be one of {KINDS} or None, got {kind!r}")
        if self.variant == "conservative":
            E, gq, H = self._node_terms(dofs, kind)
            S = self.stacked_operator
            T = None if H is None else (S.T @ ops_.block_diagonal(H) @ S).tocsr()
            return E, S.T @ gq.ravel(), T
        K, t0, l, _ = self.paper_terms(dofs)
        return self.energy(dofs), K @ dofs - t0 + l, (None if kind is None else K)

    def gradient(self, dofs):
        """The force of :meth:`assemble`: exact dE/d(dofs) for "conservative", the paper's
        internal force otherwise."""
        return self.assemble(dofs, kind=None)[1]

    def hessian(self, dofs, kind="exact"):
        """The tangent of :meth:`assemble` (K(r) for "paper" / "one-sided")."""
        return self.assemble(dofs, kind=kind)[2]

    def energy_density(self, dofs, a1, a2):
        """W per unit rest area at parametric points (nodal values, bilinear), a1.shape."""
        q = self.difference_vectors(dofs)
        s = strains(q, self.G0, self.B0)
        W = np.einsum("ni,nij,nj->n", s, self.Q, s)
        a1 = np.asarray(a1, dtype=float)
        shape = np.broadcast_shapes(a1.shape, np.shape(a2))
        interp = ops_.interpolation(self.grid, np.broadcast_to(a1, shape), np.broadcast_to(a2, shape))
        return (interp @ W).reshape(shape)

    def rest_area(self):
        """Area of the rest surface [length^2] (sum of the nodal rest areas)."""
        return float(self.node_area.sum())

    def area(self, dofs):
        """Area of the surface at dofs [length^2]: trapezoidal sum of |r_1 x r_2| with the
        second-order one-sided stencils (every variant)."""
        t1, t2 = self._tangents_reference(self._vector(dofs))
        return float(np.linalg.norm(np.cross(t1, t2), axis=1) @ self.trapezoid)

    # ---------------------------------------------------------------- dynamics helpers
    def mass_matrix(self, *, lumped=True):
        """Diagonal mass matrix M [mass], CSR (N, N): m times each node's share of the rest area
        (mu0 = m / rest area per unit rest area; mass is conserved, eq. 35). Finite differences
        have only the lumped form; ``lumped`` is accepted for the protocol and ignored."""
        return sp.diags(self.lumped_mass()).tocsr()

    def damping_matrix(self, dofs=None, *, rule="paper", lumped=True):
        """Diagonal damping matrix C [mass/time], CSR (N, N), from the total damping c,
        lambda0 = c / rest area. rule "paper": density lambda0 A(t) / A(0) per unit current area
        (eq. 35), integrated over the nodes' current areas; "constant" (or dofs None): lambda0
        per unit rest area. ``lumped`` is accepted for the protocol and ignored."""
        return sp.diags(self.lumped_damping(dofs, rule=rule)).tocsr()

    def lumped_mass(self):
        """Diagonal of :meth:`mass_matrix`, (N,) [mass]."""
        return np.repeat(self.mass * self.node_area / self.rest_area(), 3)

    def lumped_damping(self, dofs=None, *, rule="paper"):
        """Diagonal of :meth:`damping_matrix`, (N,) [mass/time]."""
        if rule not in ("paper", "constant"):
            raise MeshError(f"damping rule must be 'paper' or 'constant', got {rule!r}")
        lam0 = self.damping / self.rest_area()
        if rule == "constant" or dofs is None:
            return np.repeat(lam0 * self.node_area, 3)
        t1, t2 = self._tangents_reference(self._vector(dofs))
        current = self.trapezoid * np.linalg.norm(np.cross(t1, t2), axis=1)  # nodal current areas
        return np.repeat(lam0 * (current.sum() / self.rest_area()) * current, 3)

    def __repr__(self):
        n1, n2 = self.grid.shape
        return f"FDShell({n1} x {n2} nodes, variant={self.variant!r}, {self.material!r})"
