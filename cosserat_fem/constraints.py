"""Constraints: small objects that name the dofs they hold fixed.

Every constraint has ``dofs(shell) -> int array``; the problem holds those dofs at their values in
the initial state. The shell decides what "holding" means in its own representation
(:meth:`Shell.pin_dofs`, :meth:`Shell.clamp_dofs`).
"""

from __future__ import annotations

import numpy as np

from .errors import ConstraintError, RigidMotionError
from .selection import select_nodes

__all__ = ["Clamp", "Pin", "Symmetry", "rigid_motions", "free_rigid_motions", "check_supports"]


def _components(components):
    if not isinstance(components, str) or not components or set(components) - set("xyz"):
        raise ConstraintError(f"components must be a non-empty string of x, y, z, got {components!r}")
    return tuple(sorted({"xyz".index(c) for c in components}))


class Pin:
    """Hold the positions of the selected nodes (only the given components if asked).

    where: callable (a1, a2) -> bool array, or node indices (k, l). components: e.g. "xyz", "z".
    On an edge (two or more neighbouring nodes selected) the whole edge is held.
    """

    def __init__(self, where, components="xyz"):
        self.where = where
        self.components = _components(components)

    def dofs(self, shell):
        mask = select_nodes(shell.grid, self.where, what="Pin")
        return shell.pin_dofs(mask, self.components)

    def __repr__(self):
        return f"Pin(where={self.where!r}, components={''.join('xyz'[c] for c in self.components)!r})"


class Clamp:
    """Hold the positions and tangent planes of the selected nodes (a built-in edge)."""

    def __init__(self, where):
        self.where = where

    def dofs(self, shell):
        mask = select_nodes(shell.grid, self.where, what="Clamp")
        return shell.clamp_dofs(mask)

    def __repr__(self):
        return f"Clamp(where={self.where!r})"


class Symmetry:
    """A symmetry plane through the selected nodes (quarter and half models): the displacement
    normal to the plane and the slopes of the surface across it vanish.

    where: callable (a1, a2) -> bool array, node indices, or "boundary" (triangle meshes); the
    selected nodes must lie on a line of the boundary of Omega that the rest shape maps into
    the plane. normal: "x", "y" or "z" (or an axis-aligned 3-vector), the plane's normal; the
    plane is the one the selected rest nodes lie in (they are refused if they do not).
    """

    def __init__(self, where, normal):
        self.where = where
        if isinstance(normal, str) and normal in ("x", "y", "z"):
            self.component = "xyz".index(normal)
        else:
            try:
                n = np.asarray(normal, dtype=float).reshape(3)
            except (TypeError, ValueError):
                raise ConstraintError(f"Symmetry: normal must be 'x', 'y', 'z' or a 3-vector, got {normal!r}") from None
            axis = np.flatnonzero(n)
            if axis.size != 1 or not np.all(np.isfinite(n)):
                raise ConstraintError(
                    f"Symmetry: normal must be along x, y or z (symmetry planes of the coordinate axes), got {normal!r}"
                )
            self.component = int(axis[0])

    def dofs(self, shell):
        mask = select_nodes(shell.grid, self.where, what="Symmetry")
        if not hasattr(shell, "symmetry_dofs"):
            raise ConstraintError(f"Symmetry is not available on {type(shell).__name__}")
        c = self.component
        x = shell.positions(shell.rest_dofs)
        on = x[mask, c]
        size = float(np.ptp(x, axis=0).max()) or 1.0
        if np.ptp(on) > 1e-9 * size:
            far = np.flatnonzero(mask)[np.argmax(np.abs(on - np.median(on)))]
            raise ConstraintError(
                f"Symmetry: the selected nodes do not lie in one plane {'xyz'[c]} = const: node {int(far)} is at "
                f"{'xyz'[c]} = {x[far, c]:.6g}, the others near {np.median(on):.6g}; select the nodes of the plane"
            )
        return shell.symmetry_dofs(mask, c)

    def __repr__(self):
        return f"Symmetry(where={self.where!r}, normal={'xyz'[self.component]!r})"


_MOTION_NAMES = (
    "translation along x",
    "translation along y",
    "translation along z",
    "rotation about x",
    "rotation about y",
    "rotation about z",
)


def rigid_motions(shell, pivot=None):
    """The six rigid-body motions of the rest state as dof vectors, shape (6, dof_count), or None
    when the dof layout is unknown.

    Rows: translations along x, y, z, then rotations about the axes x, y, z through ``pivot``
    (3,) [L] (default the centroid of the rest nodes), each rotation scaled by 1 / L (L the rest
    size) so that all six move the nodes by O(1). Hermite dofs (dof_count = 12 node_count, blocks
    (u, u_1, u_2, u_12) of 3 components): a translation moves the values only, a rotation w turns
    every kind as w x q. Plain positions (dof_count = 3 node_count): the same on the values.
    A discretisation may provide its own ``rigid_motions()``.
    """
    if hasattr(shell, "rigid_motions"):
        return np.asarray(shell.rigid_motions(), dtype=float)
    n = shell.node_count
    if shell.dof_count == 12 * n:
        kinds = 4
    elif shell.dof_count == 3 * n:
        kinds = 1
    else:
        return None
    q = np.asarray(shell.rest_dofs, dtype=float).reshape(n, kinds, 3).copy()
    x = q[:, 0]
    pivot = x.mean(axis=0) if pivot is None else np.asarray(pivot, dtype=float)
    size = float(np.ptp(x, axis=0).max()) or 1.0
    q[:, 0] -= pivot
    motions = np.zeros((6, n, kinds, 3))
    for i in range(3):
        motions[i, :, 0, i] = 1.0
        w = np.zeros(3)
        w[i] = 1.0 / size
        motions[3 + i] = np.cross(w, q)
    return motions.reshape(6, -1)


def free_rigid_motions(shell, fixed):
    """Descriptions of the rigid motions that the fixed dofs leave free (empty if none, or if the
    dof layout is unknown): a basis of the free combinations, rotations about the centroid of the
    held nodes."""
    return _descriptions(_free_basis(shell, fixed))


def _descriptions(null):
    return [_describe(row) for row in _echelon(null)]


def _free_basis(shell, fixed):
    """A basis (k, 6) of the free combinations of the six rigid motions (translations x, y, z,
    then rotations about the centroid of the held nodes); (0, 6) if none or the layout is unknown."""
    fixed = np.asarray(fixed, dtype=int)
    n = shell.node_count
    layout = getattr(shell, "node_dofs", 12 if shell.dof_count == 12 * n else 3)
    # rotations about the nodes held in all three positions (else about all held nodes) read best
    held = np.unique(fixed // layout)
    held = held[held < n]  # dofs past the node blocks (edge dofs of triangles) hold no node
    if fixed.size:
        values = fixed[(fixed % layout) < 3]
        v_nodes, v_counts = np.unique(values[values < layout * n] // layout, return_counts=True)
        if np.any(v_counts == 3):
            held = v_nodes[v_counts == 3]
    pivot = shell.positions(shell.rest_dofs)[held].mean(axis=0) if held.size else None
    motions = rigid_motions(shell, pivot)
    if motions is None:
        return np.zeros((0, 6))
    A = motions[:, fixed]  # (6, fixed count): what each motion does to the held dofs
    if A.shape[1] == 0:
        return np.eye(6)
    _, sv, vt = np.linalg.svd(A.T, full_matrices=True)
    rank = int(np.sum(sv > 1e-9 * max(sv.max(initial=0.0), 1e-300)))
    return vt[rank:]


def _echelon(rows, tol=1e-9):
    """Reduced row echelon form of a (k, 6) basis, small entries zeroed (readable combinations)."""
    B = np.array(rows, dtype=float)
    r = 0
    for c in range(B.shape[1]):
        if r == B.shape[0]:
            break
        p = r + int(np.argmax(np.abs(B[r:, c])))
        if abs(B[p, c]) <= tol:
            continue
        B[[r, p]] = B[[p, r]]
        B[r] /= B[r, c]
        for i in range(B.shape[0]):
            if i != r:
                B[i] -= B[i, c] * B[r]
        r += 1
    B[np.abs(B) <= tol] = 0.0
    return B[:r]


def _describe(row):
    text = ""
    for c, name in zip(row, _MOTION_NAMES):
        if c == 0.0:
            continue
        sign = " - " if c < 0 else " + "
        term = name if abs(abs(c) - 1.0) <= 1e-9 else f"{abs(c):.3g} x {name}"
        text = (("-" if c < 0 else "") + term) if not text else text + sign + term
    return text


def check_supports(shell, fixed):
    """Raise :class:`~cosserat_fem.errors.RigidMotionError` (a ConstraintError) if the fixed dofs
    leave a translation free (alone or combined with rotations): along it a load does unbounded
    work, or the sheet has no position at all, so a static problem has no solution. Rotations
    alone (a sheet hung from one point, from two, or along a line) are allowed: a dead load's
    potential is bounded along a rotation, so the hanging equilibria exist (the solver finds a
    stable one). Returns the free rotations' descriptions (empty if none)."""
    null = _free_basis(shell, fixed)
    free = _descriptions(null)
    if np.linalg.matrix_rank(null[:, 3:], tol=1e-9) < null.shape[0]:  # a combination without rotation
        raise RigidMotionError(
            f"the constraints leave {len(free)} rigid motion(s) free, among them a translation, so a static "
            f"solve has no solution: {'; '.join(free)}. Add constraints (Pin/Clamp) that hold them, e.g. pin "
            "one node in x, y and z (the sheet may then hang from it), or simulate the motion instead "
            "(dynamics allows free rigid motions)"
        )
    return free
