"""Vectorised assembly with cached sparsity patterns and scatter maps.

scikit-fem provides the mesh, the basis values at quadrature points and the dof numbering; the element
vectors and matrices are computed here as batched array operations (see :mod:`.kinematics`) and scattered
into a CSR matrix whose pattern and scatter map are computed once per set of constrained dofs.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from skfem import CellBasis


@dataclass
class ElementGroup:
    """A set of elements sharing one constitutive law.

    dN (ne, nq, nb, 2) reference shape-function gradients, W (ne, nq) quadrature weights × |J|,
    edofs (ne, 2·nb) interleaved vector dofs, xq (ne, nq, 2) quadrature point coordinates.
    """

    elements: np.ndarray
    dN: np.ndarray
    W: np.ndarray
    edofs: np.ndarray
    xq: np.ndarray

    @property
    def n_elements(self) -> int:
        return len(self.elements)


def make_group(basis: CellBasis, elements: np.ndarray) -> ElementGroup:
    nb = len(basis.basis)
    grads = np.stack([basis.basis[a][0].grad for a in range(nb)], axis=0)  # (nb, 2, NE, nq)
    dN = np.ascontiguousarray(grads[:, :, elements, :].transpose(2, 3, 0, 1))  # (ne, nq, nb, 2)
    W = np.ascontiguousarray(basis.dx[elements])
    sd = basis.element_dofs[:, elements].T  # (ne, nb) scalar dofs
    edofs = np.stack([2 * sd, 2 * sd + 1], axis=-1).reshape(len(elements), 2 * nb)
    xq = np.stack([basis.mapping.F(basis.X)[c][elements] for c in range(2)], axis=-1)
    return ElementGroup(elements=elements, dN=dN, W=W, edofs=edofs, xq=xq)


class ReducedScatter:
    """CSR pattern of the stiffness restricted to free dofs, and the map element entry → CSR slot.

    ``upper=True`` keeps only the upper triangle (for symmetric solvers that read that).
    """

    def __init__(self, groups: list[ElementGroup], free_mask: np.ndarray, upper: bool = False):
        ndof = free_mask.size
        ridx = np.full(ndof, -1, dtype=np.int64)
        free = np.flatnonzero(free_mask)
        ridx[free] = np.arange(free.size)
        self.free = free
        self.nfree = free.size
        keep_list, key_list = [], []
        for g in groups:
            m = g.edofs.shape[1]
            r = ridx[g.edofs][:, :, None]
            c = ridx[g.edofs][:, None, :]
            rr = np.broadcast_to(r, (g.n_elements, m, m)).ravel()
            cc = np.broadcast_to(c, (g.n_elements, m, m)).ravel()
            keep = (rr >= 0) & (cc >= 0)
            if upper:  # the matrix is symmetric: keep the upper triangle only
                keep &= rr <= cc
            keep_list.append(keep)
            key_list.append(rr[keep] * self.nfree + cc[keep])
        self.keep = keep_list
        keys = np.concatenate(key_list)
        uniq, inv = np.unique(keys, return_inverse=True)
        self.slot = inv
        rows = uniq // self.nfree
        self.indices = (uniq % self.nfree).astype(np.int32)
        self.indptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=self.nfree))]).astype(np.int32)
        self.nnz = uniq.size
        self.upper = upper

    def matrix(self, element_matrices: list[np.ndarray]) -> sp.csr_matrix:
        vals = np.concatenate([ke.ravel()[k] for ke, k in zip(element_matrices, self.keep)])
        data = np.bincount(self.slot, weights=vals, minlength=self.nnz)
        return sp.csr_matrix((data, self.indices, self.indptr), shape=(self.nfree, self.nfree))


def assemble_vector(groups: list[ElementGroup], element_vectors: list[np.ndarray], ndof: int) -> np.ndarray:
    out = np.zeros(ndof)
    for g, re in zip(groups, element_vectors):
        out += np.bincount(g.edofs.ravel(), weights=re.ravel(), minlength=ndof)
    return out
