"""Assembly of the 3-D tangent into its fixed CSR pattern by one sparse matrix–vector product per element group.

:class:`.assembly.ReducedScatter` builds the pattern of the tangent on the free dofs and the map element entry →
CSR slot once; its ``matrix`` gathers the kept entries and sums them with ``bincount``. :class:`GatherScatter`
keeps that pattern and map, and turns the map into a 0/1 matrix G (nnz × entries of a group's element-matrix
array, in the array's *storage* order, so that a permuted view such as the box kernel's of :mod:`.forms3d` is
read without a copy): the CSR values are Σ_groups G @ (the array's memory), one compiled pass that reads each
kept entry once. Built once per layout (shape and strides) and group; same values as ``ReducedScatter.matrix``
up to the order of the floating-point additions.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .assembly import ReducedScatter


def _storage(ke: np.ndarray) -> np.ndarray:
    """The memory of ``ke`` (a contiguous array or an axis permutation of one) as a flat array."""
    if ke.flags.c_contiguous:
        return ke.reshape(-1)
    base = ke
    while base.base is not None and isinstance(base.base, np.ndarray):
        base = base.base
    if (base.size != ke.size or not base.flags.c_contiguous or base.ctypes.data != ke.ctypes.data
            or min(ke.strides) <= 0):
        raise ValueError("GatherScatter: element matrices must be a permuted view of a contiguous array")
    return base.reshape(-1)


class GatherScatter(ReducedScatter):
    """:class:`.assembly.ReducedScatter` whose :meth:`matrix` is a sparse gather product per group (module doc)."""

    def __init__(self, groups, free_mask: np.ndarray, upper: bool = False):
        super().__init__(groups, free_mask, upper=upper)
        counts = [int(np.count_nonzero(k)) for k in self.keep]
        self._slot_ranges = np.concatenate([[0], np.cumsum(counts)])
        self._gathers: dict = {}

    def _gather(self, i: int, ke: np.ndarray) -> sp.csr_matrix:
        key = (i, ke.shape, ke.strides)
        G = self._gathers.get(key)
        if G is None:
            keep = self.keep[i]
            if ke.size != keep.size:
                raise ValueError(f"GatherScatter: group {i} has {ke.size} element-matrix entries, expected {keep.size}")
            idx = np.unravel_index(np.flatnonzero(keep), ke.shape)
            off = sum(j * (st // ke.itemsize) for j, st in zip(idx, ke.strides))
            slots = self.slot[self._slot_ranges[i]:self._slot_ranges[i + 1]]
            G = sp.csr_matrix((np.ones(off.size), (slots, off)), shape=(self.nnz, ke.size))
            G.sum_duplicates()
            self._gathers[key] = G
        return G

    def matrix(self, element_matrices: list[np.ndarray]) -> sp.csr_matrix:
        data = np.zeros(self.nnz)
        for i, ke in enumerate(element_matrices):
            data += self._gather(i, ke) @ _storage(ke)
        K = sp.csr_matrix((data, self.indices, self.indptr), shape=(self.nfree, self.nfree))
        K.has_sorted_indices = True
        return K
