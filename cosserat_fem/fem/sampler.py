"""Derivatives of a Hermite surface at fixed parametric points, evaluated again and again.

:meth:`Shell.derivatives` locates its points and evaluates the 16 basis functions at every one of
them on every call. Samples laid out the same way in every element (a collision proxy's cells,
the chord bound's 5 x 5 points per cell) take few distinct local coordinates, so
:class:`DerivativeSampler` evaluates the basis once per distinct local point, and per call makes
one small product per derivative for all elements at all those local points and picks each
sample's value from it.
"""

from __future__ import annotations

import numpy as np

from .hermite import basis_2d

__all__ = ["DerivativeSampler"]

#: local coordinates equal to this many decimals share their basis values (their round-off, about
#: 1e-15 in [0, 1], is far below it; the value at the first of them is used for all)
_DECIMALS = 12


class DerivativeSampler:
    """``sampler(dofs)``: {(p, q): d^(p+q) r / da1^p da2^q at the points, shape + (3,)} for the
    ``derivatives`` asked (pairs (p, q), p + q <= 3), the same values as
    ``shell.derivatives(dofs, a1, a2, order)`` to round-off (the local coordinates of a sample
    are those of the first sample sharing them to 12 decimals).

    shell: a rectangle-grid Hermite :class:`~cosserat_fem.fem.shell.Shell`; a1, a2: parametric
    points of any (equal) shape [length]. Where the points take more distinct local coordinates
    than the elements' products would pay for (irregular samples), each call falls back to
    ``shell.derivatives``.
    """

    def __init__(self, shell, a1, a2, derivatives):
        self.shell = shell
        self.derivatives = tuple(tuple(d) for d in derivatives)
        a1 = np.asarray(a1, dtype=float)
        a2 = np.asarray(a2, dtype=float)
        self.shape = np.broadcast_shapes(a1.shape, a2.shape)
        self._a = (np.broadcast_to(a1, self.shape).ravel(), np.broadcast_to(a2, self.shape).ravel())
        e, s, t = shell.grid.locate(*self._a)
        key = np.column_stack([np.round(s, _DECIMALS), np.round(t, _DECIMALS)])
        _, first, local = np.unique(key, axis=0, return_index=True, return_inverse=True)
        self.fast = first.size * shell.elements.shape[0] <= 4 * s.size
        if not self.fast:
            return
        self._elements = np.unique(e)
        where = np.full(shell.elements.shape[0], -1)
        where[self._elements] = np.arange(self._elements.size)
        self._pick = local.ravel() * self._elements.size + where[e]  # row (local point, element) of a product
        hx, hy = shell.element_sizes[e, 0], shell.element_sizes[e, 1]
        self.inv_h = (1.0 / hx, 1.0 / hy)  # of each point's element [1 / length]
        self._basis, self._scale = {}, {}
        self._values = None  # products()'s buffer
        self._distinct = first.size  # distinct local points: the rows of each basis table
        for p, q in self.derivatives:
            self._basis[(p, q)] = np.ascontiguousarray(basis_2d(s[first], t[first], p, q).T)  # (distinct, 16)
            self._scale[(p, q)] = (1.0 / (hx**p * hy**q))[:, None]

    def products(self, dofs):
        """The unscaled values behind :meth:`__call__` (fast path only): (values, rows), values
        of shape (len(derivatives), rows, 3) and rows (npts,), so that derivative k = (p, q) at
        point i is values[k, rows[i]] * inv_h[0][i]**p * inv_h[1][i]**q. ``values`` is this
        sampler's own buffer, written again by the next call (read it before that): a fresh
        array of this size (19 MB for the 31 x 31 tablecloth's chord bound) cost more in page
        faults than its products (21 against 5 ms per call, measured)."""
        shell = self.shell
        c = shell.kernel.local_coefficients(shell._vector(dofs), self._elements)  # (elements, 16, 3)
        c = np.ascontiguousarray(c.transpose(1, 0, 2)).reshape(16, -1)  # (16, elements * 3)
        if self._values is None:
            self._values = np.empty((len(self.derivatives), self._distinct * self._elements.size, 3))
        for k, d in enumerate(self.derivatives):
            np.matmul(self._basis[d], c, out=self._values[k].reshape(self._distinct, -1))
        return self._values, self._pick

    def __call__(self, dofs):
        shell = self.shell
        if not self.fast:
            order = max(p + q for p, q in self.derivatives)
            out = shell.derivatives(dofs, *self._a, order=order)
            return {d: out[d].reshape(self.shape + (3,)) for d in self.derivatives}
        values, rows = self.products(dofs)
        out = {}
        for k, d in enumerate(self.derivatives):
            picked = np.take(values[k], rows, axis=0)
            picked *= self._scale[d]
            out[d] = picked.reshape(self.shape + (3,))
        return out
