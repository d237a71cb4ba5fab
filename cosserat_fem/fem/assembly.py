"""Sparse assembly of element blocks into a node-blocked matrix, with no Python loop over elements.

Degrees of freedom are node-blocked: dof = node * block + local, so every element matrix is a
4 x 4 array of block x block node blocks. The node-level sparsity pattern and the map from element
blocks to it are built once. The values are accumulated directly in the CSR order of the final
matrix, so an assembly ends without a conversion: in CSR every row of a node block is a run of
``block`` consecutive values, and an element block is added as ``block`` such runs.

The hot path (the tangent of the shell) adds whole element matrices of a chunk of elements at
once through a precomputed :class:`ScatterPlan`: the CSR position of every entry, relative to
the start of the slice of the data that the chunk touches (on a grid numbered row by row,
consecutive elements touch consecutive node rows), so that the chunk is added with one
``np.bincount`` on that slice. Measured on 2026-12-16 (128 elements of a 31 x 31 grid,
2 cores): 1.2 to 1.5 ms, against 3 to 6 ms for the sixteen gathers and scatters of node blocks.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = ["BlockPattern", "ScatterPlan"]


class ScatterPlan:
    """CSR positions of the entries of a chunk's element matrices: ``start`` (int) and
    ``offsets`` (one per entry of the matrices in their C order), relative to start.

    The offsets are kept in numpy's index type (8 bytes per entry, 18 kB per element: 0.18 GB
    at 101 x 101 nodes): np.bincount converts 4-byte indices on every call, which measured
    0.5 ms more per chunk of 128 elements (2026-12-16)."""

    __slots__ = ("start", "stop", "offsets")

    def __init__(self, positions):
        positions = np.asarray(positions, dtype=np.int64).reshape(-1)
        self.start = int(positions.min())
        self.stop = int(positions.max()) + 1
        self.offsets = (positions - self.start).astype(np.intp)


class BlockPattern:
    """Pattern of a matrix coupling every pair of nodes that share an element.

    elements: node indices, shape (element_count, nodes_per_element); node_count: int;
    block: dofs per node.
    """

    def __init__(self, elements, node_count, block):
        elements = np.asarray(elements)
        self.elements = elements
        self.node_count = int(node_count)
        self.block = int(block)
        ne, m = elements.shape
        self.nodes_per_element = m
        rows = np.repeat(elements, m, axis=1).ravel()
        cols = np.tile(elements, (1, m)).ravel()
        key = rows.astype(np.int64) * node_count + cols
        uniq, inverse = np.unique(key, return_inverse=True)
        self.block_count = uniq.size
        brow = uniq // node_count
        self.indices = (uniq % node_count).astype(np.int32)
        self.indptr = np.searchsorted(brow, np.arange(node_count + 1)).astype(np.int32)
        # element block (e, i, j) -> node block index; for a fixed local pair (i, j) no two
        # elements share a node block (each node is local node i of one element at most), so
        # element blocks can be added with plain fancy indexing, one local pair at a time
        self.element_block = inverse.reshape(ne, m, m)
        for i in range(m):
            for j in range(m):
                if np.unique(self.element_block[:, i, j]).size != ne:
                    raise ValueError("elements repeat a node pair: not a conforming mesh")
        # CSR layout of the dof-level matrix: position of every BSR entry in the CSR data
        n = node_count * block
        bb = block * block
        probe = sp.bsr_matrix(
            (np.arange(self.block_count * bb, dtype=float).reshape(-1, block, block), self.indices, self.indptr),
            shape=(n, n),
        ).tocsr()
        probe.sort_indices()
        self.csr_indptr = probe.indptr
        self.csr_indices = probe.indices
        csr_of_bsr = np.empty(probe.nnz, dtype=np.int64)
        csr_of_bsr[probe.data.astype(np.int64)] = np.arange(probe.nnz)
        # every CSR row holds whole block rows, so a run starts at a multiple of block:
        # run[b, r] = index of row r of node block b among the CSR data viewed as (-1, block)
        self.runs = (csr_of_bsr[::block] // block).reshape(self.block_count, block)
        self.runs = self.runs.astype(np.intp)  # the index type numpy uses without a cast
        self.nnz = probe.nnz
        row = np.repeat(np.arange(n), np.diff(probe.indptr))
        self.upper = probe.indices >= row
        self.shape = (n, n)

    def zeros(self):
        """Empty matrix values in CSR order, viewed as runs: shape (nnz // block, block)."""
        return np.zeros((self.nnz // self.block, self.block))

    def _add_block(self, data, blocks_index, values, transposed=False):
        """data[node blocks] += values (or their transposes), one element block per node block.

        values: (n, block, block), or (n, k, c, k, c) with k c = block (rows and columns each
        split in two indices), any strides: the transposes and strided views of the element
        matrices are read in place, without a copy.
        """
        runs = self.runs[blocks_index]  # (n, block)
        acc = data[runs]  # (n, block, block), a copy
        if transposed:
            h = (values.ndim - 1) // 2
            values = values.transpose(0, *range(1 + h, values.ndim), *range(1, 1 + h))
        view = acc.reshape(values.shape)
        np.add(view, values, out=view)
        data[runs] = acc

    def add(self, data, element_slice, blocks):
        """Add element matrices of the elements in ``element_slice`` into ``data``.

        blocks: shape (n, m, block, m, block) for the n elements of the slice.
        """
        m = self.nodes_per_element
        idx = self.element_block[element_slice]
        for i in range(m):
            for j in range(m):
                self._add_block(data, idx[:, i, j], blocks[:, i, :, j, :])

    def add_symmetric(self, data, element_slice, blocks, pairs):
        """Add symmetric element matrices given by their upper node blocks.

        blocks: shape (n, len(pairs), block, block) or (n, len(pairs), k, c, k, c) with
        k c = block, any strides; pairs: local node pairs (i, j), i <= j.
        """
        idx = self.element_block[element_slice]
        for p, (i, j) in enumerate(pairs):
            self._add_block(data, idx[:, i, j], blocks[:, p])
            if i != j:
                self._add_block(data, idx[:, j, i], blocks[:, p], transposed=True)

    def element_plan(self, element_slice, kinds):
        """The :class:`ScatterPlan` of full element matrices of the elements in
        ``element_slice``, laid out as (n, m, kinds, c, c, m, kinds) with c = block // kinds:
        element, row node, row kind, row component, column component, column node, column kind
        (a node's local dof is kind * c + component). This is the layout in which
        :mod:`cosserat_fem.fem.kernel` computes them, so they are added without a transpose."""
        m, c = self.nodes_per_element, self.block // kinds
        idx = self.element_block[element_slice]  # (n, m, m) node blocks
        n = idx.shape[0]
        # row run of (row node i, column node j, row r = kind * c + component), as (n, i, k, a, j)
        runs = self.runs[idx].reshape(n, m, m, kinds, c).transpose(0, 1, 3, 4, 2)
        column = np.arange(c)[:, None, None] + c * np.arange(kinds)[None, None, :]  # (b, 1, l)
        positions = runs[..., None, :, None] * self.block + column[None, None, None, None]
        return ScatterPlan(positions)

    def element_sums(self, plan, values):
        """The element matrices ``values`` (any shape of plan.offsets.size entries, in the
        layout the plan was made for) summed into the slice data[plan.start : plan.stop] of the
        flat CSR data: an array of that slice's length, to be added by :meth:`add_sums`."""
        return np.bincount(plan.offsets, weights=values.reshape(-1), minlength=plan.stop - plan.start)

    def add_sums(self, data, plan, sums):
        """data += sums from :meth:`element_sums` (the flat CSR slice of the plan)."""
        flat = data.reshape(-1)
        flat[plan.start : plan.stop] += sums

    def to_csr(self, data):
        """The assembled matrix as a CSR matrix with sorted indices (shares ``data``)."""
        A = sp.csr_matrix((data.reshape(-1), self.csr_indices, self.csr_indptr), shape=self.shape)
        A.has_sorted_indices = True
        return A

    def scatter_vector(self, element_values, element_dofs, size):
        """Sum element vectors (element_count, dofs_per_element) into a global vector."""
        return np.bincount(element_dofs.ravel(), weights=element_values.ravel(), minlength=size)
