"""Constraints: small objects that name the dofs they hold fixed.

Every constraint has ``dofs(shell) -> int array``; the problem holds those dofs at their values in
the initial state. The shell decides what "holding" means in its own representation
(:meth:`Shell.pin_dofs`, :meth:`Shell.clamp_dofs`).
"""

from __future__ import annotations

import numpy as np

from .errors import ConstraintError
from .selection import select_nodes

__all__ = ["Clamp", "Pin"]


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


def fixed_dofs(shell, constraints):
    """Union of the dofs held by all constraints, sorted int array."""
    parts = [np.asarray(c.dofs(shell), dtype=int) for c in constraints]
    return np.unique(np.concatenate(parts)) if parts else np.zeros(0, dtype=int)
