"""Parametric domains: structured rectangle grids of the parameter plane (a1, a2).

Node (k, l) is 0-based, k along a1 and l along a2, as the paper counts nodes; its index in
every node array is ``k * n2 + l``.

A grid may be periodic along a1 and/or a2 (a tube, a sleeve, a torus): the last column (row) of
nodes is then the first one seen again, a seam rather than two edges. The node arrays keep all
n1 x n2 nodes (so that every array shaped like the grid stays so); the nodes of the last column
are *images* of those of the first (:meth:`Grid.seam_alias`), their dofs are not unknowns, and a
selection of nodes picks the first column for them.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass

import numpy as np

from .errors import MeshError

__all__ = ["Grid", "rectangle", "grid"]


@dataclass(frozen=True, eq=False)
class Grid:
    """A tensor-product grid of the parametric rectangle Omega.

    a1: node coordinates along a1, shape (n1,), strictly increasing.
    a2: node coordinates along a2, shape (n2,), strictly increasing.
    """

    a1: np.ndarray
    a2: np.ndarray
    periodic: tuple = ()  # the periodic directions: () or a subset of ("a1", "a2")

    def __post_init__(self):
        axes = (self.periodic,) if isinstance(self.periodic, str) else tuple(self.periodic or ())
        if any(a not in ("a1", "a2") for a in axes) or len(set(axes)) != len(axes):
            raise MeshError(f"periodic must be None, 'a1', 'a2' or ('a1', 'a2'), got {self.periodic!r}")
        object.__setattr__(self, "periodic", tuple(a for a in ("a1", "a2") if a in axes))
        for name in ("a1", "a2"):
            v = np.asarray(getattr(self, name), dtype=float)
            if v.ndim != 1 or v.size < 2:
                raise MeshError(
                    f"grid coordinates {name} must be a 1-D array of at least 2 values, got shape {v.shape}"
                )
            if not np.all(np.isfinite(v)):
                raise MeshError(f"grid coordinates {name} contain non-finite values")
            if np.any(np.diff(v) <= 0):
                raise MeshError(f"grid coordinates {name} must be strictly increasing")
            step, extent = float(np.diff(v).min()), float(v[-1] - v[0])
            if not (step >= 1e-50 and extent <= 1e50):
                # element matrices hold powers of the element size up to h^4: keep them representable
                raise MeshError(
                    f"grid coordinates {name}: element sizes must lie between 1e-50 and 1e50 (rescale the "
                    f"units), got smallest {step:.3g}, extent {extent:.3g}"
                )
            if name in self.periodic and v.size < 4:
                raise MeshError(
                    f"a grid periodic along {name} needs at least 4 nodes along it (3 elements), got {v.size}"
                )
            v.setflags(write=False)
            object.__setattr__(self, name, v)

    def seam_alias(self):
        """The node each node stands for, shape (node_count,): itself, or for a node of the last
        column (a1) or row (a2) of a periodic direction its image in the first."""
        n1, n2 = self.shape
        k, l = np.meshgrid(np.arange(n1), np.arange(n2), indexing="ij")
        if "a1" in self.periodic:
            k = np.where(k == n1 - 1, 0, k)
        if "a2" in self.periodic:
            l = np.where(l == n2 - 1, 0, l)
        return (k * n2 + l).ravel()

    def seam_images(self):
        """Bool mask of the nodes that are images of others across a periodic seam (node_count,)."""
        return self.seam_alias() != np.arange(self.node_count)

    @property
    def shape(self):
        """(n1, n2): node counts along a1 and a2."""
        return (self.a1.size, self.a2.size)

    @property
    def node_count(self):
        return self.a1.size * self.a2.size

    @property
    def element_count(self):
        return (self.a1.size - 1) * (self.a2.size - 1)

    def node_index(self, k, l):
        """Index of node (k, l) in node arrays. k, l: ints or int arrays."""
        k = np.asarray(k)
        l = np.asarray(l)
        n1, n2 = self.shape
        if np.any((k < 0) | (k >= n1) | (l < 0) | (l >= n2)):
            raise MeshError(f"node index (k, l) outside the {n1} x {n2} grid")
        return k * n2 + l

    def node_kl(self):
        """(k, l) of every node, shape (node_count, 2), ints."""
        n1, n2 = self.shape
        k, l = np.meshgrid(np.arange(n1), np.arange(n2), indexing="ij")
        return np.column_stack([k.ravel(), l.ravel()])

    def nodes(self):
        """Parametric coordinates (a1, a2) of every node, shape (node_count, 2)."""
        A1, A2 = np.meshgrid(self.a1, self.a2, indexing="ij")
        return np.column_stack([A1.ravel(), A2.ravel()])

    def elements(self):
        """Node indices of every element, shape (element_count, 4), local order (0,0), (1,0),
        (1,1), (0,1) of the reference square; element (i, j) has index ``i * (n2 - 1) + j``."""
        n1, n2 = self.shape
        i, j = np.meshgrid(np.arange(n1 - 1), np.arange(n2 - 1), indexing="ij")
        i = i.ravel()
        j = j.ravel()
        return np.column_stack([i * n2 + j, (i + 1) * n2 + j, (i + 1) * n2 + j + 1, i * n2 + j + 1])

    def element_sizes(self):
        """(hx, hy) of every element, each shape (element_count,)."""
        hx = np.diff(self.a1)
        hy = np.diff(self.a2)
        HX, HY = np.meshgrid(hx, hy, indexing="ij")
        return HX.ravel(), HY.ravel()

    def element_origins(self):
        """Lower-left corner (a1, a2) of every element, shape (element_count, 2)."""
        X, Y = np.meshgrid(self.a1[:-1], self.a2[:-1], indexing="ij")
        return np.column_stack([X.ravel(), Y.ravel()])

    def refined(self, per_element):
        """Coordinates refining every element ``per_element`` times: (s1, s2), shapes
        (per_element (n1 - 1) + 1,) and (per_element (n2 - 1) + 1,); the nodes are among them."""

        def refine(v):
            t = np.linspace(0.0, 1.0, per_element + 1)[:-1]
            return np.concatenate([(v[:-1, None] + t[None, :] * np.diff(v)[:, None]).ravel(), v[-1:]])

        return refine(self.a1), refine(self.a2)

    def locate(self, a1, a2):
        """Element index and local coordinates (s, t) in [0, 1] of parametric points.

        a1, a2: arrays of equal shape inside Omega (a small tolerance is allowed). Returns
        (element, s, t), each of that shape.
        """
        a1 = np.asarray(a1, dtype=float)
        a2 = np.asarray(a2, dtype=float)
        if a1.shape != a2.shape:
            raise MeshError(f"a1 and a2 must have the same shape, got {a1.shape} and {a2.shape}")
        tol1 = 1e-10 * (self.a1[-1] - self.a1[0])
        tol2 = 1e-10 * (self.a2[-1] - self.a2[0])
        bad = (
            (a1 < self.a1[0] - tol1)
            | (a1 > self.a1[-1] + tol1)
            | (a2 < self.a2[0] - tol2)
            | (a2 > self.a2[-1] + tol2)
            | ~np.isfinite(a1)
            | ~np.isfinite(a2)
        )
        if np.any(bad):
            raise MeshError(
                f"{int(bad.sum())} parametric point(s) lie outside Omega = "
                f"[{self.a1[0]}, {self.a1[-1]}] x [{self.a2[0]}, {self.a2[-1]}]"
            )
        n1, n2 = self.shape
        i = np.clip(np.searchsorted(self.a1, a1, side="right") - 1, 0, n1 - 2)
        j = np.clip(np.searchsorted(self.a2, a2, side="right") - 1, 0, n2 - 2)
        s = (a1 - self.a1[i]) / (self.a1[i + 1] - self.a1[i])
        t = (a2 - self.a2[j]) / (self.a2[j + 1] - self.a2[j])
        return i * (n2 - 1) + j, np.clip(s, 0.0, 1.0), np.clip(t, 0.0, 1.0)

    def to_skfem(self):
        """The same grid as a scikit-fem ``MeshQuad`` (same node and element numbering)."""
        from skfem import MeshQuad

        return MeshQuad(self.nodes().T.copy(), self.elements().T.copy(), sort_t=False)

    def __repr__(self):
        n1, n2 = self.shape
        seam = f", periodic along {' and '.join(self.periodic)}" if self.periodic else ""
        return (
            f"Grid({n1} x {n2} nodes, a1 in [{self.a1[0]:g}, {self.a1[-1]:g}], a2 in [{self.a2[0]:g}, {self.a2[-1]:g}]"
            f"{seam})"
        )


def _check_range(name, r):
    try:
        lo, hi = (float(v) for v in r)
    except (TypeError, ValueError):
        raise MeshError(f"{name} must be a pair (low, high) of numbers, got {r!r}") from None
    if not (np.isfinite(lo) and np.isfinite(hi)) or hi <= lo:
        raise MeshError(f"{name} must satisfy low < high with finite numbers, got ({lo}, {hi})")
    return lo, hi


def rectangle(a1_range=(0.0, 1.0), a2_range=(0.0, 1.0), *, nodes=(11, 11), periodic=None):
    """A uniform grid of the parametric rectangle a1_range x a2_range.

    nodes: (n1, n2) node counts along a1 and a2, each >= 2 (>= 4 along a periodic direction).
    periodic: None, "a1", "a2" or ("a1", "a2"): close the grid across a seam, where a1 = a1_max
    meets a1 = a1_min (a tube, with a1 the angle around it: ``a1_range = (0, 2 pi)``). The rest
    shape must close there, with its derivatives (the shell checks it). Returns a :class:`Grid`.
    """
    lo1, hi1 = _check_range("a1_range", a1_range)
    lo2, hi2 = _check_range("a2_range", a2_range)
    try:
        n1, n2 = nodes
    except (TypeError, ValueError):
        raise MeshError(f"nodes must be a pair (n1, n2) of integers, got {nodes!r}") from None
    for name, n in (("nodes[0]", n1), ("nodes[1]", n2)):
        if not isinstance(n, numbers.Real) or isinstance(n, bool) or not float(n).is_integer() or int(n) < 2:
            raise MeshError(f"{name} must be an integer >= 2 (node count), got {n!r}")
    return Grid(np.linspace(lo1, hi1, int(n1)), np.linspace(lo2, hi2, int(n2)), periodic or ())


def grid(a1, a2):
    """A tensor-product grid with the given (possibly graded) node coordinates."""
    return Grid(np.asarray(a1, dtype=float), np.asarray(a2, dtype=float))
