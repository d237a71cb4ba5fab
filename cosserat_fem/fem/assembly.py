"""Sparse assembly of element blocks into a node-blocked matrix, with no Python loop over elements.

Degrees of freedom are node-blocked: dof = node * block + local, so every element matrix is a
4 x 4 array of block x block node blocks. The node-level sparsity pattern and the map from element
blocks to it are built once. The values are accumulated directly in the CSR order of the final
matrix, so an assembly ends without a conversion: in CSR every row of a node block is a run of
``block`` consecutive values, and an element block is added as ``block`` such runs.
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

    def to_csr(self, data):
        """The assembled matrix as a CSR matrix with sorted indices (shares ``data``)."""
        A = sp.csr_matrix((data.reshape(-1), self.csr_indices, self.csr_indptr), shape=self.shape)
        A.has_sorted_indices = True
        return A

    def scatter_vector(self, element_values, element_dofs, size):
        """Sum element vectors (element_count, dofs_per_element) into a global vector."""
        return np.bincount(element_dofs.ravel(), weights=element_values.ravel(), minlength=size)
