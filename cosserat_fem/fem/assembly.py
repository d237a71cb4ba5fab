"""Sparse assembly of element blocks into a node-blocked matrix, with no Python loop over elements.

Degrees of freedom are node-blocked: dof = node * block + local, so every element matrix is a
4 x 4 array of block x block node blocks. The node-level sparsity pattern and the map from element
blocks to it are built once; an assembly is then one sparse-times-dense product per chunk of
elements and one BSR -> CSR conversion.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = ["BlockPattern"]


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
        # CSR layout of the dof-level matrix, and the position of each entry in the BSR data
        n = node_count * block
        probe = sp.bsr_matrix(
            (
                np.arange(self.block_count * block * block, dtype=float).reshape(-1, block, block),
                self.indices,
                self.indptr,
            ),
            shape=(n, n),
        ).tocsr()
        probe.sort_indices()
        self.csr_indptr = probe.indptr
        self.csr_indices = probe.indices
        self.csr_from_bsr = probe.data.astype(np.int64)
        row = np.repeat(np.arange(n), np.diff(probe.indptr))
        self.upper = probe.indices >= row
        self.shape = (n, n)

    def zeros(self):
        """Empty BSR data, shape (block_count, block, block)."""
        return np.zeros((self.block_count, self.block, self.block))

    def add(self, data, element_slice, blocks):
        """Add element matrices of the elements in ``element_slice`` into BSR ``data``.

        blocks: shape (n, m, block, m, block) for the n elements of the slice.
        """
        m = self.nodes_per_element
        idx = self.element_block[element_slice]
        for i in range(m):
            for j in range(m):
                data[idx[:, i, j]] += blocks[:, i, :, j, :]

    def add_symmetric(self, data, element_slice, blocks, pairs):
        """Add symmetric element matrices given by their upper node blocks.

        blocks: shape (n, len(pairs), block, block); pairs: local node pairs (i, j), i <= j.
        """
        idx = self.element_block[element_slice]
        for p, (i, j) in enumerate(pairs):
            data[idx[:, i, j]] += blocks[:, p]
            if i != j:
                data[idx[:, j, i]] += blocks[:, p].transpose(0, 2, 1)

    def to_csr(self, data):
        """The assembled matrix as a CSR matrix with sorted indices."""
        values = data.ravel()[self.csr_from_bsr]
        A = sp.csr_matrix((values, self.csr_indices, self.csr_indptr), shape=self.shape)
        A.has_sorted_indices = True
        return A

    def scatter_vector(self, element_values, element_dofs, size):
        """Sum element vectors (element_count, dofs_per_element) into a global vector."""
        return np.bincount(element_dofs.ravel(), weights=element_values.ravel(), minlength=size)
